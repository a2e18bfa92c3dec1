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
  //! `timeout` [s] or until `stop()` says so. 0 when ready; else 3 (no link, no WELCOME, the handshake
  //! refused; `error` says why) or 5 (stopped).
  int open(const std::string& url, const Key& key, const SessionOptions& o, double timeout,
           const std::function<bool()>& stop = {});

  //! Moves frames: waits up to timeout_ms for one from the DCU, takes what else is there, runs the
  //! session's timers and sends what it has to send.
  void pump(int timeout_ms);
  //! Pumps until done() or timeout [s] or stop(); false on the timeout or the stop.
  bool until(const std::function<bool()>& done, double timeout_s, const std::function<bool()>& stop = {});
  //! One command, answered (nullptr when the link failed or the wait ended first).
  const Reply* call(dcu::Op op, uint32_t program = 0, uint16_t knot_ticks = 0, float value = 0, double timeout_s = 10,
                    const std::function<bool()>& stop = {});

  Session& session() { return *s_; }
  const Session& session() const { return *s_; }
  bool has_session() const { return s_ != nullptr; }
  //! The link's descriptor to wait on for the next frame (-1: none).
  int fd() const { return link_ ? link_->fd() : -1; }
  bool ready() const { return s_ && s_->state() == Session::State::ready; }
  const std::string& error() const { return error_; }

  //! A capture of every frame (tripod run --pcap).
  std::unique_ptr<Pcap> pcap;

 private:
  void flush();
  std::unique_ptr<Transport> link_;
  std::unique_ptr<Session> s_;
  std::vector<Session::Logged> log_;
  std::string error_;
};

}  // namespace host
