#include "host/driver.hpp"

#include <chrono>

namespace host {

namespace w = dcu::wire;

double steady_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
uint64_t wall_now_us() {
  return uint64_t(std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

int Driver::open(const std::string& url, const Key& key, const SessionOptions& o, double timeout,
                 const std::function<bool()>& stop) {
  auto l = open_link(url);
  if (!l) {
    error_ = l.error().message;
    return 3;
  }
  link_ = std::move(l.value());
  s_ = std::make_unique<Session>(key.data(), o);
  if (pcap) s_->log = &log_;
  s_->connect(steady_now());
  until([&] { return s_->state() != Session::State::connecting; }, timeout, stop);
  if (s_->state() == Session::State::ready) return 0;
  if (stop && stop()) {
    error_ = "interrupted";
    return 5;
  }
  error_ = s_->why().empty() ? "no WELCOME from the DCU" : s_->why();
  return 3;
}

void Driver::flush() {
  uint8_t buf[w::kMaxFrame + 64];
  s_->poll(steady_now());
  size_t f;
  while ((f = s_->next_frame(buf))) link_->send(buf, f);
  if (pcap) {
    const double wall = double(wall_now_us()) * 1e-6;
    for (const auto& e : log_) pcap->write(e.from_host, e.bytes.data(), e.bytes.size(), wall);
    log_.clear();
  }
}

void Driver::pump(int timeout_ms) {
  uint8_t buf[w::kMaxFrame + 64];
  // what the session has to send now goes before the wait (a command just queued is not held back)
  if (timeout_ms > 0) flush();
  const long n = link_->receive(buf, sizeof buf, timeout_ms);
  if (n > 0) s_->on_frame(buf, size_t(n), steady_now());
  // drain what else is there without waiting
  for (int k = 0; k < 64; ++k) {
    const long m = link_->receive(buf, sizeof buf, 0);
    if (m <= 0) break;
    s_->on_frame(buf, size_t(m), steady_now());
  }
  flush();
}

bool Driver::until(const std::function<bool()>& done, double timeout_s, const std::function<bool()>& stop) {
  const double end = steady_now() + timeout_s;
  while (!done()) {
    if (steady_now() > end || (stop && stop())) return false;
    pump(2);
  }
  return true;
}

const Reply* Driver::call(dcu::Op op, uint32_t program, uint16_t knot_ticks, float value, double timeout_s,
                          const std::function<bool()>& stop) {
  const uint32_t id = s_->command(op, program, knot_ticks, value);
  until([&] { return s_->reply(id) != nullptr || s_->state() != Session::State::ready; }, timeout_s, stop);
  return s_->reply(id);
}

}  // namespace host
