#include "host/station_log.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>
#include <memory>

#include "dcu/core.hpp"

namespace host {

using tripod::Error;

std::string status_words(uint32_t s) {
  static const char* names[] = {"running", "done", "fault", "sensor", "stall", "driver", "watchdog", "estop",
                                "limit", "contour", "holding", "stopping", "starved", "session", "turntable",
                                "turntable-now"};
  std::string out;
  for (int b = 0; b < 16; ++b)
    if (s & (1u << b)) out += (out.empty() ? "" : " ") + std::string(names[b]);
  for (int i = 0; i < 4; ++i)
    if (s & (1u << (dcu::kFaultLinkShift + i))) out += (out.empty() ? "" : " ") + std::string("link") + char('1' + i);
  if (s & dcu::kLeased) out += (out.empty() ? "" : " ") + std::string("leased");
  if (s & dcu::kLapsed) out += (out.empty() ? "" : " ") + std::string("lapsed");
  if (s & dcu::kUnconfigured) out += (out.empty() ? "" : " ") + std::string("unconfigured");
  // the turntable's homing, once one was asked for (none, and not homed, add no word)
  const auto h = dcu::homing_of(s);
  static const char* hw[] = {"", "", "homing", "homed", "homing-error", "homing-timed-out", "homing-aborted", ""};
  if (hw[uint8_t(h) & 7][0]) out += (out.empty() ? "" : " ") + std::string(hw[uint8_t(h) & 7]);
  return out.empty() ? "idle" : out;
}

namespace {

const char* kSchema = R"(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE commands(id INTEGER PRIMARY KEY, t REAL NOT NULL, client TEXT NOT NULL, request TEXT NOT NULL,
                      body TEXT NOT NULL, code INTEGER NOT NULL, answer TEXT NOT NULL);
CREATE TABLE events(id INTEGER PRIMARY KEY, t REAL NOT NULL, kind TEXT NOT NULL, detail TEXT NOT NULL);
CREATE TABLE plans(id INTEGER PRIMARY KEY, t REAL NOT NULL, preview TEXT NOT NULL, feasible INTEGER NOT NULL, json TEXT NOT NULL);
CREATE TABLE moves(id INTEGER PRIMARY KEY, preview TEXT NOT NULL, kind TEXT NOT NULL, program INTEGER NOT NULL,
                   t_start REAL NOT NULL, t_end REAL, outcome TEXT, first_seq INTEGER, last_seq INTEGER,
                   start_tick INTEGER, json TEXT);
CREATE TABLE telemetry(seq INTEGER PRIMARY KEY, t REAL NOT NULL, tick INTEGER NOT NULL, status INTEGER NOT NULL,
                       status_words TEXT NOT NULL, program INTEGER NOT NULL, clock INTEGER NOT NULL, kappa REAL NOT NULL,
                       measured_l1 REAL, measured_l2 REAL, measured_l3 REAL, measured_l4 REAL,
                       reference_l1 REAL, reference_l2 REAL, reference_l3 REAL, reference_l4 REAL,
                       duty1 REAL, duty2 REAL, duty3 REAL, duty4 REAL,
                       turntable REAL, turntable_target REAL, ring INTEGER NOT NULL, moves INTEGER NOT NULL,
                       resent INTEGER NOT NULL);
)";

struct Db {
  sqlite3* db = nullptr;
  ~Db() {
    if (db) sqlite3_close(db);
  }
};

std::string text_col(sqlite3_stmt* st, int i) {
  const unsigned char* p = sqlite3_column_text(st, i);
  return p ? reinterpret_cast<const char*>(p) : "";
}

}  // namespace

tripod::Outcome<std::unique_ptr<StationLog>> StationLog::create(const std::string& path) {
  // a new file, ours alone; never one that is there
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) return Error{Error::Code::invalid_argument, path + ": " + (errno == EEXIST ? "exists (a log is never overwritten)" : std::strerror(errno))};
  ::close(fd);
  std::unique_ptr<StationLog> l(new StationLog);
  l->path_ = path;
  if (sqlite3_open_v2(path.c_str(), &l->db_, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK)
    return Error{Error::Code::invalid_argument, path + ": cannot open as SQLite"};
  char* err = nullptr;
  const std::string setup = std::string("PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;") + kSchema;
  if (sqlite3_exec(l->db_, setup.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    std::string m = err ? err : "?";
    sqlite3_free(err);
    return Error{Error::Code::invalid_argument, path + ": " + m};
  }
  auto prep = [&](const char* sql, sqlite3_stmt** st) { return sqlite3_prepare_v2(l->db_, sql, -1, st, nullptr) == SQLITE_OK; };
  if (!prep("INSERT INTO commands(t, client, request, body, code, answer) VALUES(?,?,?,?,?,?)", &l->cmd_) ||
      !prep("INSERT INTO events(t, kind, detail) VALUES(?,?,?)", &l->ev_) ||
      !prep("INSERT INTO plans(t, preview, feasible, json) VALUES(?,?,?,?)", &l->plan_) ||
      !prep("INSERT OR REPLACE INTO moves(id, preview, kind, program, t_start) VALUES(?,?,?,?,?)", &l->mv0_) ||
      !prep("UPDATE moves SET t_end=?, outcome=?, first_seq=?, last_seq=?, start_tick=?, json=? WHERE id=?", &l->mv1_) ||
      !prep("INSERT OR IGNORE INTO telemetry VALUES(?,?,?,?,?,?,?,?, ?,?,?,?, ?,?,?,?, ?,?,?,?, ?,?,?,?,?)", &l->tel_) ||
      !prep("INSERT OR REPLACE INTO meta(key, value) VALUES(?,?)", &l->meta_))
    return Error{Error::Code::internal, path + ": " + sqlite3_errmsg(l->db_)};
  l->worker_ = std::thread([p = l.get()] { p->run(); });
  l->meta("schema", std::to_string(kLogSchema));
  l->post([p = l.get()] { p->exec("BEGIN"); });
  return l;
}

void StationLog::post(std::function<void()> f) {
  {
    std::lock_guard<std::mutex> g(mu_);
    q_.push_back(std::move(f));
  }
  cv_.notify_one();
}

void StationLog::run() {
  for (;;) {
    std::deque<std::function<void()>> batch;
    {
      std::unique_lock<std::mutex> g(mu_);
      cv_.wait(g, [&] { return stop_ || !q_.empty(); });
      if (q_.empty() && stop_) return;
      batch.swap(q_);
    }
    for (auto& f : batch) f();
  }
}

StationLog::~StationLog() {
  if (!db_) return;
  post([this] { exec("COMMIT"); });
  {
    std::lock_guard<std::mutex> g(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  if (worker_.joinable()) worker_.join();
  for (auto* st : {cmd_, ev_, plan_, mv0_, mv1_, tel_, meta_}) sqlite3_finalize(st);
  sqlite3_close(db_);
}

void StationLog::exec(const char* sql) { sqlite3_exec(db_, sql, nullptr, nullptr, nullptr); }

void StationLog::commit() {
  post([this] {
    exec("COMMIT");
    exec("BEGIN");
  });
}

void StationLog::meta(const std::string& key, const std::string& value) {
  post([this, key, value] {
    sqlite3_bind_text(meta_, 1, key.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(meta_, 2, value.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_step(meta_);
    sqlite3_reset(meta_);
  });
}

void StationLog::command(double t, const std::string& client, const std::string& request, const std::string& body, int code,
                         const std::string& answer) {
  post([this, t, client, request, body, code, answer] {
    sqlite3_bind_double(cmd_, 1, t);
    sqlite3_bind_text(cmd_, 2, client.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(cmd_, 3, request.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(cmd_, 4, body.c_str(), int(body.size()), SQLITE_TRANSIENT);
    sqlite3_bind_int(cmd_, 5, code);
    sqlite3_bind_text(cmd_, 6, answer.c_str(), int(answer.size()), SQLITE_TRANSIENT);
    sqlite3_step(cmd_);
    sqlite3_reset(cmd_);
  });
}

void StationLog::event(double t, const std::string& kind, const std::string& detail) {
  post([this, t, kind, detail] {
    sqlite3_bind_double(ev_, 1, t);
    sqlite3_bind_text(ev_, 2, kind.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(ev_, 3, detail.c_str(), int(detail.size()), SQLITE_TRANSIENT);
    sqlite3_step(ev_);
    sqlite3_reset(ev_);
  });
}

void StationLog::plan(double t, const std::string& preview, bool feasible, const std::string& json) {
  post([this, t, preview, feasible, json] {
    sqlite3_bind_double(plan_, 1, t);
    sqlite3_bind_text(plan_, 2, preview.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int(plan_, 3, feasible);
    sqlite3_bind_text(plan_, 4, json.c_str(), int(json.size()), SQLITE_TRANSIENT);
    sqlite3_step(plan_);
    sqlite3_reset(plan_);
  });
}

void StationLog::move_start(int64_t move, double t, const std::string& preview, const std::string& kind, uint32_t program) {
  post([this, move, t, preview, kind, program] {
    sqlite3_bind_int64(mv0_, 1, move);
    sqlite3_bind_text(mv0_, 2, preview.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(mv0_, 3, kind.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(mv0_, 4, program);
    sqlite3_bind_double(mv0_, 5, t);
    sqlite3_step(mv0_);
    sqlite3_reset(mv0_);
  });
}

void StationLog::move_end(int64_t move, double t, const std::string& outcome, uint32_t first_seq, uint32_t last_seq,
                          uint64_t start_tick, const std::string& json) {
  post([this, move, t, outcome, first_seq, last_seq, start_tick, json] {
    sqlite3_bind_double(mv1_, 1, t);
    sqlite3_bind_text(mv1_, 2, outcome.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(mv1_, 3, first_seq);
    sqlite3_bind_int64(mv1_, 4, last_seq);
    sqlite3_bind_int64(mv1_, 5, int64_t(start_tick));
    sqlite3_bind_text(mv1_, 6, json.c_str(), int(json.size()), SQLITE_TRANSIENT);
    sqlite3_bind_int64(mv1_, 7, move);
    sqlite3_step(mv1_);
    sqlite3_reset(mv1_);
  });
}

void StationLog::sample(double t, const dcu::wire::TelemetryMsg& m, bool resent) {
  post([this, t, m, resent] {
    int k = 1;
    sqlite3_bind_int64(tel_, k++, m.seq);
    sqlite3_bind_double(tel_, k++, t);
    sqlite3_bind_int64(tel_, k++, int64_t(m.tick));
    sqlite3_bind_int64(tel_, k++, m.status);
    const std::string w = status_words(m.status);
    sqlite3_bind_text(tel_, k++, w.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(tel_, k++, m.program);
    sqlite3_bind_int64(tel_, k++, int64_t(m.clock));
    sqlite3_bind_double(tel_, k++, m.kappa);
    for (float v : m.measured) sqlite3_bind_double(tel_, k++, v);
    for (float v : m.reference) sqlite3_bind_double(tel_, k++, v);
    for (float v : m.duty) sqlite3_bind_double(tel_, k++, v);
    sqlite3_bind_double(tel_, k++, m.turntable);
    sqlite3_bind_double(tel_, k++, m.turntable_target);
    sqlite3_bind_int(tel_, k++, m.ring);
    sqlite3_bind_int(tel_, k++, m.moves);
    sqlite3_bind_int(tel_, k++, resent);
    if (sqlite3_step(tel_) == SQLITE_DONE) ++samples_;
    sqlite3_reset(tel_);
  });
}

// --- reading ---------------------------------------------------------------------------------------

namespace {

tripod::Outcome<bool> open_ro(const std::string& path, Db& d) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return Error{Error::Code::invalid_argument, path + ": " + std::strerror(errno)};
  if (!S_ISREG(st.st_mode)) return Error{Error::Code::invalid_argument, path + ": not a regular file"};
  if (sqlite3_open_v2(path.c_str(), &d.db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK)
    return Error{Error::Code::invalid_argument, path + ": cannot open as SQLite"};
  sqlite3_busy_timeout(d.db, 2000);
  sqlite3_stmt* st2 = nullptr;
  bool ok = sqlite3_prepare_v2(d.db, "SELECT value FROM meta WHERE key='schema'", -1, &st2, nullptr) == SQLITE_OK &&
            sqlite3_step(st2) == SQLITE_ROW && text_col(st2, 0) == std::to_string(kLogSchema);
  sqlite3_finalize(st2);
  if (!ok) return Error{Error::Code::invalid_argument, path + ": not a tripod station log (schema " + std::to_string(kLogSchema) + ")"};
  return true;
}

}  // namespace

tripod::Outcome<LogSummary> read_log(const std::string& path) {
  Db d;
  if (auto o = open_ro(path, d); !o) return o.error();
  LogSummary s;
  auto each = [&](const char* sql, auto f) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(d.db, sql, -1, &st, nullptr) != SQLITE_OK) return false;
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) f(st);
    sqlite3_finalize(st);
    return rc == SQLITE_DONE;
  };
  bool ok = each("SELECT key, value FROM meta ORDER BY key", [&](sqlite3_stmt* st) { s.meta.emplace_back(text_col(st, 0), text_col(st, 1)); }) &&
            each("SELECT (SELECT count(*) FROM commands), (SELECT count(*) FROM events), (SELECT count(*) FROM plans),"
                 " (SELECT count(*) FROM telemetry), (SELECT coalesce(min(t),0) FROM telemetry), (SELECT coalesce(max(t),0) FROM telemetry)",
                 [&](sqlite3_stmt* st) {
                   s.commands = sqlite3_column_int64(st, 0), s.events = sqlite3_column_int64(st, 1), s.plans = sqlite3_column_int64(st, 2);
                   s.samples = sqlite3_column_int64(st, 3), s.t_first = sqlite3_column_double(st, 4), s.t_last = sqlite3_column_double(st, 5);
                 }) &&
            each("SELECT id, preview, kind, t_start, t_end, outcome, first_seq, last_seq, start_tick, json FROM moves ORDER BY id",
                 [&](sqlite3_stmt* st) {
                   LogMove m;
                   m.id = sqlite3_column_int64(st, 0);
                   m.preview = text_col(st, 1), m.kind = text_col(st, 2);
                   m.t_start = sqlite3_column_double(st, 3);
                   m.ended = sqlite3_column_type(st, 4) != SQLITE_NULL;
                   m.t_end = sqlite3_column_double(st, 4);
                   m.outcome = text_col(st, 5);
                   m.first_seq = uint32_t(sqlite3_column_int64(st, 6)), m.last_seq = uint32_t(sqlite3_column_int64(st, 7));
                   m.start_tick = uint64_t(sqlite3_column_int64(st, 8));
                   m.json = text_col(st, 9);
                   s.moves.push_back(m);
                 }) &&
            each("SELECT t, kind, detail FROM events ORDER BY id",
                 [&](sqlite3_stmt* st) { s.event_list.emplace_back(sqlite3_column_double(st, 0), text_col(st, 1) + ": " + text_col(st, 2)); }) &&
            each("SELECT preview, json FROM plans ORDER BY rowid", [&](sqlite3_stmt* st) { s.previews[text_col(st, 0)] = text_col(st, 1); });
  if (!ok) return Error{Error::Code::invalid_argument, path + ": " + sqlite3_errmsg(d.db)};
  return s;
}

tripod::Outcome<std::vector<LogSample>> read_log_samples(const std::string& path, uint32_t first_seq, uint32_t last_seq) {
  Db d;
  if (auto o = open_ro(path, d); !o) return o.error();
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(d.db, "SELECT * FROM telemetry WHERE seq >= ? AND seq <= ? ORDER BY seq", -1, &st, nullptr) != SQLITE_OK)
    return Error{Error::Code::invalid_argument, path + ": " + sqlite3_errmsg(d.db)};
  sqlite3_bind_int64(st, 1, first_seq);
  sqlite3_bind_int64(st, 2, last_seq);
  std::vector<LogSample> out;
  int rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    LogSample s;
    int k = 0;
    s.m.seq = uint32_t(sqlite3_column_int64(st, k++));
    k++;  // t
    s.m.tick = uint64_t(sqlite3_column_int64(st, k++));
    s.m.status = uint32_t(sqlite3_column_int64(st, k++));
    s.words = text_col(st, k++);
    s.m.program = uint32_t(sqlite3_column_int64(st, k++));
    s.m.clock = uint64_t(sqlite3_column_int64(st, k++));
    s.m.kappa = float(sqlite3_column_double(st, k++));
    for (float& v : s.m.measured) v = float(sqlite3_column_double(st, k++));
    for (float& v : s.m.reference) v = float(sqlite3_column_double(st, k++));
    for (float& v : s.m.duty) v = float(sqlite3_column_double(st, k++));
    s.m.turntable = float(sqlite3_column_double(st, k++));
    s.m.turntable_target = float(sqlite3_column_double(st, k++));
    s.m.ring = uint16_t(sqlite3_column_int(st, k++));
    s.m.moves = uint16_t(sqlite3_column_int(st, k++));
    s.resent = sqlite3_column_int(st, k++) != 0;
    out.push_back(s);
  }
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) return Error{Error::Code::invalid_argument, path + ": " + sqlite3_errmsg(d.db)};
  return out;
}

}  // namespace host
