#pragma once
// The host's link loop: a transport and a session, the frames moved between them, and commands waited
// for. `tripod run`, `tripod dcu` and `tripod station` drive the DCU through it.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "host/link.hpp"
#include "host/session.hpp"

namespace host {

//! The steady clock [s] and the wall clock [µs since 1970], as the session takes them.
double steady_now();
uint64_t wall_now_us();

class Driver {
 public:
  //! Opens the link (udp://HOST:PORT or serial://PATH) and starts the handshake; waits for it up to
  //! `timeout` [s] or until `stop()` says so. The error's code: link (no link, no WELCOME), refused (the
  //! HELLO refused, another robot's hash) or stopped. A session exists once the link opened, ready or not
  //! (has_session()), so that a caller can read the WELCOME that was refused.
  tripod::Outcome<void> open(const std::string& url, const Key& key, const SessionOptions& o, double timeout,
                             const std::function<bool()>& stop = {});

  //! Moves frames: waits up to timeout_ms for one from the DCU, takes what else is there, runs the
  //! session's timers and sends what it has to send.
  void pump(int timeout_ms);
  //! Pumps until done(); an error (timeout or stopped) when timeout [s] passes or stop() says so first.
  tripod::Outcome<void> until(const std::function<bool()>& done, double timeout_s, const std::function<bool()>& stop = {});
  //! One command, answered (its ACK or STATE, whatever the DCU's result); an error when the link failed
  //! (the session's failure), the wait ran out or stop() said so first.
  tripod::Outcome<Reply> call(dcu::Op op, uint32_t program = 0, uint16_t knot_ticks = 0, float value = 0, double timeout_s = 10,
                              const std::function<bool()>& stop = {});

  Session& session() { return *s_; }
  const Session& session() const { return *s_; }
  bool has_session() const { return s_ != nullptr; }
  //! The link's descriptor to wait on for the next frame (-1: none).
  int fd() const { return link_ ? link_->fd() : -1; }
  bool ready() const { return s_ && s_->state() == Session::State::ready; }

  //! A capture of every frame (tripod run --pcap).
  std::unique_ptr<Pcap> pcap;

 private:
  void flush();
  std::unique_ptr<Transport> link_;
  std::unique_ptr<Session> s_;
  std::vector<Session::Logged> log_;
};

}  // namespace host
