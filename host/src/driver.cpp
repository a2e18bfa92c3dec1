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

tripod::Outcome<void> Driver::open(const std::string& url, const Key& key, const SessionOptions& o, double timeout,
                                   const std::function<bool()>& stop) {
  auto l = open_link(url);
  if (!l) return tripod::Error{tripod::Error::Code::link, l.error().message};
  link_ = std::move(l.value());
  s_ = std::make_unique<Session>(key.data(), o);
  if (pcap) s_->log = &log_;
  s_->connect(steady_now());
  until([&] { return s_->state() != Session::State::connecting; }, timeout, stop);
  if (s_->state() == Session::State::ready) return {};
  if (stop && stop()) return tripod::Error{tripod::Error::Code::stopped, "interrupted"};
  if (s_->failure()) return *s_->failure();
  return tripod::Error{tripod::Error::Code::link, "no WELCOME from the DCU"};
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

tripod::Outcome<void> Driver::until(const std::function<bool()>& done, double timeout_s, const std::function<bool()>& stop) {
  const double end = steady_now() + timeout_s;
  while (!done()) {
    if (stop && stop()) return tripod::Error{tripod::Error::Code::stopped, "interrupted"};
    if (steady_now() > end) return tripod::Error{tripod::Error::Code::timeout, "no answer within " + std::to_string(timeout_s) + " s"};
    pump(2);
  }
  return {};
}

tripod::Outcome<Reply> Driver::call(dcu::Op op, uint32_t program, uint16_t knot_ticks, float value, double timeout_s,
                                    const std::function<bool()>& stop) {
  const uint32_t id = s_->command(op, program, knot_ticks, value);
  auto waited = until([&] { return s_->reply(id) != nullptr || s_->state() != Session::State::ready; }, timeout_s, stop);
  if (const Reply* r = s_->reply(id)) return *r;
  if (!waited) return tripod::Error{waited.error().code, std::string(dcu::op_name(op)) + ": " + waited.error().message};
  return s_->failure() ? *s_->failure() : tripod::Error{tripod::Error::Code::link, "the link was lost"};
}

}  // namespace host
