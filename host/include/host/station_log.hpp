#pragma once
// The station's log: one SQLite file a run (WAL mode), always on. Commands with their client and time,
// the previews and plans, the moves and how they ended, every state change and fault, and every
// telemetry sample with its status in words. Written by a thread of its own (the station's loop only
// queues records: a disk's fsync at a checkpoint never keeps the DCU's link waiting), in transactions
// committed every quarter of a second, so that a station killed mid-move leaves a readable file missing
// at most its last quarter second. The schema is in docs/station.md.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <atomic>
#include <memory>
#include <optional>
#include <map>
#include <string>
#include <vector>

#include "dcu/wire.hpp"
#include "tripod/result.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace host {

//! The status word in words ("running holding session"; "idle" for none).
std::string status_words(uint32_t status);

//! The schema's version (meta key `schema`).
inline constexpr int kLogSchema = 1;

class StationLog {
 public:
  //! Creates the file (never overwrites one). Errors: invalid_argument with the reason.
  static tripod::Outcome<std::unique_ptr<StationLog>> create(const std::string& path);
  ~StationLog();
  StationLog(const StationLog&) = delete;
  StationLog& operator=(const StationLog&) = delete;

  void meta(const std::string& key, const std::string& value);
  //! A request: the client's name, the request (method and path), its body, the HTTP status and answer.
  void command(double t, const std::string& client, const std::string& request, const std::string& body, int code,
               const std::string& answer);
  //! A state change, a fault, a link event ... (kind: a word; detail: JSON or text).
  void event(double t, const std::string& kind, const std::string& detail);
  //! A preview: its id, whether feasible, and the plan as JSON.
  void plan(double t, const std::string& preview, bool feasible, const std::string& json);
  //! A move started (its number, from 1) and ended.
  void move_start(int64_t move, double t, const std::string& preview, const std::string& kind, uint32_t program);
  void move_end(int64_t move, double t, const std::string& outcome, uint32_t first_seq, uint32_t last_seq,
                uint64_t start_tick, const std::string& json);
  //! A telemetry sample as it first arrived (resent: by RESEND); t: the wall clock when it arrived.
  void sample(double t, const dcu::wire::TelemetryMsg& m, bool resent);
  //! Commits what is written so far (and begins the next transaction).
  void commit();
  const std::string& path() const { return path_; }
  uint64_t samples() const { return samples_; }

 private:
  StationLog() = default;
  void post(std::function<void()> f);
  void run();
  void exec(const char* sql);
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> q_;
  bool stop_ = false;
  std::thread worker_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt *cmd_ = nullptr, *ev_ = nullptr, *plan_ = nullptr, *mv0_ = nullptr, *mv1_ = nullptr, *tel_ = nullptr, *meta_ = nullptr;
  std::string path_;
  std::atomic<uint64_t> samples_{0};
};

//! A log read back (tripod log, tripod report --from-log): read-only, whatever a writer is doing.
struct LogMove {
  int64_t id = 0;
  std::string preview, kind, outcome, json;
  double t_start = 0, t_end = 0;
  uint32_t first_seq = 0, last_seq = 0;
  uint64_t start_tick = 0;
  bool ended = false;
};
struct LogSummary {
  std::vector<std::pair<std::string, std::string>> meta;
  int64_t commands = 0, events = 0, plans = 0, samples = 0;
  double t_first = 0, t_last = 0;  //!< the first and last telemetry sample's arrival (0: none)
  std::vector<LogMove> moves;
  std::vector<std::pair<double, std::string>> event_list;  //!< (t, "kind: detail"), in order
  std::map<std::string, std::string> previews;              //!< each preview's JSON, by its id (the last of an id)
};
tripod::Outcome<LogSummary> read_log(const std::string& path);
//! The telemetry of a move (0: every sample) as rows of the columns of kTelemetryHeader, t from the
//! move's start tick (or from the first sample's), plus the status in words.
struct LogSample {
  dcu::wire::TelemetryMsg m;
  bool resent = false;
  std::string words;
};
tripod::Outcome<std::vector<LogSample>> read_log_samples(const std::string& path, uint32_t first_seq, uint32_t last_seq);

}  // namespace host
