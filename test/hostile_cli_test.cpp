// The command line under hostile input, seeded and bounded: every command with its options' values
// replaced by hostile ones (empty, NaN, infinities, huge and subnormal numbers, wrong counts, bytes,
// paths to devices and folders), options dropped, doubled and invented; mutated robot files, readings
// and report folders. Each run is a process of its own, under a 2 GiB address-space limit and a time
// limit, in a folder of the test's own. What must hold: no crash, no hang, and either exit 0 (with --json: one JSON object whose only
// nulls are answers the tool documents as null) or one line on stderr, "tripod: error: ...", with
// nothing on stdout and no control bytes.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "tripod/io/files.hpp"

using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

const std::string& dir() {
  static const std::string d = [] {
    char tmpl[] = "/tmp/tripod_hostile_XXXXXX";
    return std::string(mkdtemp(tmpl));
  }();
  return d;
}

// the folder and all the tool wrote there go when the tests end
class RemoveFolder : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir(), ec);
  }
};
const ::testing::Environment* const kRemoveFolder = ::testing::AddGlobalTestEnvironment(new RemoveFolder);

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Outcome {
  int code = 0;             // the exit status
  int signal = 0;           // the signal that ended it, if one did
  bool timed_out = false;
  double seconds = 0;
  std::string out, err;
};

// runs the tool with argv (no shell: any bytes pass as they are), stdin from /dev/null
Outcome spawn(const std::vector<std::string>& args, double limit_s) {
  const std::string o = dir() + "/stdout", e = dir() + "/stderr";
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    const int in = open("/dev/null", O_RDONLY), fo = open(o.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600),
              fe = open(e.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (in < 0 || fo < 0 || fe < 0) _exit(126);
    dup2(in, 0), dup2(fo, 1), dup2(fe, 2);
    // in the test's own folder: a hostile value taken as a relative output path (a key file named
    // "abc", a demo folder "-1e308") is written there, never into the working tree
    if (chdir(dir().c_str()) != 0) _exit(126);
    const rlimit as{2ull << 30, 2ull << 30};
    setrlimit(RLIMIT_AS, &as);
    std::vector<char*> argv;
    std::string bin = TRIPOD_BIN;
    argv.push_back(bin.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(TRIPOD_BIN, argv.data());
    _exit(127);
  }
  Outcome r;
  int st = 0;
  for (;;) {
    const pid_t w = waitpid(pid, &st, WNOHANG);
    if (w == pid) break;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > limit_s) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      r.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (WIFEXITED(st)) r.code = WEXITSTATUS(st);
  if (WIFSIGNALED(st)) r.signal = WTERMSIG(st);
  r.out = slurp(o), r.err = slurp(e);
  return r;
}

// the keys whose value may be null: answers the tool documents as "none"
// (each written as null on purpose where the answer is "none": no duration, no second root, no fault,
// never reached the safe state, ...; every other null would be a number that is not finite)
const std::set<std::string> kNullable = {"T", "least_T", "mu", "phi", "at_phi", "analysed_T", "OA_alternative", "OK",
                                         "OK_alternative", "safe_state_after_last_frame_s", "final_error", "fault",
                                         "t_safe", "time_to_safe_state", "t_stopped", "t_driven", "t_done",
                                         "time_driven_to_safe_state", "stack_bytes", "sitl_max_difference_m", "closed_loop",
                                         "distance_to_go", "stopped_at"};

// the first null at a key not in kNullable, as its path; empty when there is none
std::string bad_null(const json& j, const std::string& path = "") {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.value().is_null() && !kNullable.count(it.key())) return path + "/" + it.key();
      const std::string b = bad_null(it.value(), path + "/" + it.key());
      if (!b.empty()) return b;
    }
  } else if (j.is_array()) {
    for (size_t k = 0; k < j.size(); ++k) {
      if (j[k].is_null()) return path + "/" + std::to_string(k);
      const std::string b = bad_null(j[k], path + "/" + std::to_string(k));
      if (!b.empty()) return b;
    }
  }
  return "";
}

struct Tally {
  int cases = 0, ok = 0, refused = 0, waiting = 0;
};
std::map<std::string, Tally> tally;

// checks one run's promise; `network`: a valid command may wait for a unit that is not there
void check(const std::string& what, const std::vector<std::string>& args, const Outcome& r, bool network, bool json_out) {
  std::string shown;
  for (const auto& a : args) shown += " '" + a.substr(0, 60) + "'";
  Tally& t = tally[what];
  ++t.cases;
  if (r.timed_out) {  // (then killed by the test)
    ASSERT_TRUE(network) << what << shown << ": no answer in time (a hang)";
    ++t.waiting;
    return;
  }
  ASSERT_EQ(r.signal, 0) << what << shown << ": killed by signal " << r.signal << "\n" << r.err;
  ASSERT_LT(r.code, 126) << what << shown << ": exit " << r.code << "\n" << r.err;
  if (r.code == 0) {
    ++t.ok;
    if (json_out) {
      json j;
      try {
        j = json::parse(r.out);
      } catch (const std::exception& ex) {
        FAIL() << what << shown << ": not one JSON object: " << ex.what() << "\n" << r.out.substr(0, 300);
      }
      const std::string b = bad_null(j);
      EXPECT_TRUE(b.empty()) << what << shown << ": a non-finite answer (null) at " << b;
    }
    return;
  }
  ++t.refused;
  EXPECT_TRUE(r.out.empty()) << what << shown << ": printed on stdout: " << r.out.substr(0, 200);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << what << shown << ": not one line: " << r.err.substr(0, 400);
  EXPECT_EQ(r.err.rfind("tripod: error: ", 0), 0u) << what << shown << ": " << r.err.substr(0, 200);
  for (size_t k = 0; k + 1 < r.err.size(); ++k) {
    const unsigned char c = static_cast<unsigned char>(r.err[k]);
    if (c < 0x20 || c == 0x7f) {
      ADD_FAILURE() << what << shown << ": a control byte in the message: " << r.err;
      break;
    }
  }
}

void print_tally() {
  std::printf("[ hostile  ] cases (answered / refused with one line / waiting for a unit that is not there):\n");
  int all = 0;
  for (const auto& [name, t] : tally) {
    std::printf("[ hostile  ]   %-36s %4d: %4d / %4d / %d\n", name.c_str(), t.cases, t.ok, t.refused, t.waiting);
    all += t.cases;
  }
  std::printf("[ hostile  ] %d cases\n", all);
  tally.clear();
}

const std::vector<std::string> kHostile = {
    "", "nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e-320", "4.9e-324", "0", "-0", "-1", "1e999", "abc",
    "1,2", "1,2,3,4,5", ",,,", "0x1p3", " 1", "1 ", "+1", "1.0.0", std::string(400, '9'), "\x01\x02\x1b[2J",
    "\xc3\xa9", "\xff\xfe", "-", "--", "/dev/zero", "/dev/null", "/tmp", "/nonexistent/x", "1,nan,2,3", "1,1,1,inf",
    "0.1,1.4,1e308", "1e-300,1e-300,1e-300,1e-300", "udp://", "udp://127.0.0.1:99999", "serial://", "z=", "q=1"};

// a command: its name, its options with valid values, and whether it may wait for a unit
struct Command {
  std::string name;
  std::vector<std::pair<std::string, std::string>> opts;
  bool network = false;
  double limit = 20;
  size_t fixed = 0;  // the last `fixed` options are kept as they are (pil: the emulator it would start)
};

std::vector<std::string> args_of(const Command& c, bool json_out) {
  std::vector<std::string> a;
  if (json_out) a.push_back("--json");
  std::istringstream words(c.name);
  for (std::string w; words >> w;) a.push_back(w);
  for (const auto& [k, v] : c.opts) {
    a.push_back(k);
    if (!v.empty()) a.push_back(v);
  }
  return a;
}

// a text with one of its numbers replaced, a line dropped or doubled, bytes inserted, or cut short
std::string mutate(const std::string& text, std::mt19937_64& rng) {
  std::uniform_int_distribution<int> kind(0, 5);
  std::string s = text;
  auto pick = [&](size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(rng); };
  switch (kind(rng)) {
    case 0: {  // a number replaced by a hostile value
      std::vector<size_t> at;
      for (size_t k = 0; k < s.size(); ++k)
        if (std::isdigit(static_cast<unsigned char>(s[k])) &&
            (k == 0 || (!std::isdigit(static_cast<unsigned char>(s[k - 1])) && s[k - 1] != '.')))
          at.push_back(k);
      if (at.empty()) break;
      const size_t b = at[pick(at.size())];
      size_t e = b;
      while (e < s.size() && (std::isdigit(static_cast<unsigned char>(s[e])) || s[e] == '.' || s[e] == 'e' || s[e] == '-')) ++e;
      s = s.substr(0, b) + kHostile[pick(kHostile.size())] + s.substr(e);
      break;
    }
    case 1:
    case 2: {  // a line dropped, or doubled
      std::vector<std::string> lines;
      std::istringstream in(s);
      for (std::string l; std::getline(in, l);) lines.push_back(l);
      if (lines.empty()) break;
      const size_t k = pick(lines.size());
      if (kind(rng) % 2) lines.erase(lines.begin() + static_cast<long>(k));
      else lines.insert(lines.begin() + static_cast<long>(k), lines[k]);
      s.clear();
      for (const auto& l : lines) s += l + "\n";
      break;
    }
    case 3: {  // random bytes inserted
      std::string junk;
      for (int k = 0; k < 1 + static_cast<int>(pick(12)); ++k) junk += static_cast<char>(pick(256));
      s.insert(pick(s.size() + 1), junk);
      break;
    }
    case 4:  // cut short
      s.resize(pick(s.size() + 1));
      break;
    case 5:  // a line repeated many times (a long file of the same record)
      s += std::string(s.substr(0, s.find('\n') + 1)).append(1, '\n');
      for (int k = 0; k < 12; ++k) s += s.substr(s.size() / 2);
      break;
  }
  return s;
}

}  // namespace

TEST(Hostile, EveryCommandsOptions) {
  const std::string key = dir() + "/k.key";
  ASSERT_EQ(spawn({"keygen", "--out", key}, 20).code, 0);
  const std::string readings = dir() + "/readings.csv";
  std::ofstream(readings) << "l1,l2,l3,l4,x,y,z,phi\n1.400,1.500,1.352,0.903,-0.297,1.117,0.759,0.323\n";
  const std::string L = "1.4,1.5,1.352,0.903", P = "0.1,1.4,0.2";
  const std::string demo = dir() + "/demo_for_report";
  ASSERT_EQ(spawn({"demo", "--out", demo}, 120).code, 0);
  const std::vector<Command> commands = {
      {"ik", {{"--x", "0.1"}, {"--y", "1.4"}, {"--z", "0.2"}, {"--phi", "0.3"}}},
      {"fk", {{"--l", L}, {"--branch", "working"}}},
      {"position", {{"--from", L}, {"--to", P}}},
      {"workspace", {{"--n", "16"}, {"--phi", "0.3"}, {"--contains", P}}},
      {"identify", {{"--readings", readings}}},
      {"robot", {}},
      {"plan", {{"--from", L}, {"--to", P}, {"--law", "line-cubic"}, {"--T", "8"}, {"--payload", "5"}, {"--dt", "0.05"}}},
      {"plan", {{"--from", L}, {"--to", P}, {"--law", "line-soft"}, {"--phi-law", "eq17"}, {"--mu", "1"}, {"--hold-forces", ""}, {"--hold-fraction", "0.9"}}},
      {"dynamics", {{"--q", "0.1,1.4,0.2,0.3"}, {"--qdd", "0,0,0,0"}, {"--payload", "5"}}},
      {"dynamics", {{"--q", "0.1,1.4,0.2,0.3"}, {"--F", "100,200,300,400"}}},
      {"export", {{"--mjcf", dir() + "/model.xml"}, {"--payload", "5"}}},
      {"simulate", {{"--from", L}, {"--to", P}, {"--T", "6"}, {"--payload", "5"}, {"--seed", "3"}, {"--yaw", "0.1"}}},
      {"keygen", {{"--out", dir() + "/new.key"}}},
      {"key-record", {{"--key", key}, {"--out", dir() + "/new.rec"}}},
      {"dcu-sim", {{"--key", key}, {"--listen", "udp://127.0.0.1:0"}, {"--exit-after", "0.2"}, {"--speed", "4"}, {"--watchdog", "0.5"}}, true, 8},
      {"run", {{"--dcu", "udp://127.0.0.1:9"}, {"--key", key}, {"--to", P}, {"--T", "8"}, {"--realtime", "10"}}, true, 4},
      {"dcu status", {{"--dcu", "udp://127.0.0.1:9"}, {"--key", key}}, true, 4},
      {"pil", {{"--to", P}, {"--T", "8"}, {"--payload", "5"}, {"--qemu", "/nonexistent/qemu-system-arm"}}, true, 4, 1},
      {"report", {{"--from", demo}, {"--out", dir() + "/page.html"}}},
      {"demo", {{"--out", dir() + "/demo2"}}, false, 60},
      // the station (no DCU there: it waits, then exit 3) and its clients (no station: exit 3)
      {"station", {{"--dcu", "udp://127.0.0.1:9"}, {"--key", key}, {"--listen", "http://127.0.0.1:0"}, {"--log", dir()}, {"--exit-after", "1"}}, true, 4},
      {"move", {{"--to", P}, {"--law", "line-cubic"}, {"--T", "8"}, {"--payload", "5"}, {"--yes", ""}}},
      {"jog", {{"--rod", "1"}, {"--speed", "0.5"}, {"--for", "1"}}},
      {"status", {}},
      {"hold", {}},
      {"teach", {{"--station", "http://127.0.0.1:9"}}},
      {"log show", {{"--move", "1"}}},
  };
  std::mt19937_64 rng(20261215);
  for (const Command& c : commands) {
    const bool json_out = c.name != "demo";
    // the command as given must be answered
    {
      const auto a = args_of(c, json_out);
      const Outcome r = spawn(a, c.limit);
      check(c.name, a, r, c.network, json_out);
      fs::remove(dir() + "/new.key"), fs::remove(dir() + "/new.rec");
    }
    const int per_option = c.name == "demo" || c.name == "station" ? 4 : 10;  // (a station waits for its DCU)
    for (size_t k = 0; k + c.fixed < c.opts.size(); ++k)
      for (int m = 0; m < per_option; ++m) {
        Command h = c;
        h.opts[k].second = kHostile[std::uniform_int_distribution<size_t>(0, kHostile.size() - 1)(rng)];
        if (c.opts[k].second.empty()) h.opts[k].second = "";  // a flag: doubled below instead
        if (m == 0) h.opts.erase(h.opts.begin() + static_cast<long>(k));           // dropped
        if (m == 1) h.opts.insert(h.opts.begin(), h.opts[k]);                     // given twice
        if (m == 2) h.opts.push_back({"--no-such-option", "1"});                  // invented
        const auto a = args_of(h, json_out);
        const Outcome r = spawn(a, c.limit);
        check(c.name, a, r, c.network, json_out);
        fs::remove(dir() + "/new.key"), fs::remove(dir() + "/new.rec");
      }
  }
  // the global options, on a command that uses them
  for (const std::string& v : kHostile) {
    const std::vector<std::string> a = {"--json", "--config", v, "robot"};
    check("--config", a, spawn(a, 20), false, true);
  }
  print_tally();
}

TEST(Hostile, MutatedRobotFilesAndReadings) {
  std::mt19937_64 rng(7);
  const std::string paper = slurp(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  ASSERT_FALSE(paper.empty());
  const std::string f = dir() + "/robot.yaml";
  for (int k = 0; k < 150; ++k) {
    std::ofstream(f, std::ios::binary) << mutate(paper, rng);
    const std::vector<std::string> a = {"--json", "--config", f, "robot"};
    check("robot file", a, spawn(a, 20), false, true);
    const std::vector<std::string> b = {"--json", "--config", f, "plan", "--from", "1.4,1.5,1.352,0.903", "--to", "0.1,1.4,0.2", "--T", "8"};
    check("robot file: plan", b, spawn(b, 20), false, true);
  }
  std::string readings = "# readings\nphi,x,y,z,l1,l2,l3,l4\n";
  readings += "0.323,-0.297,1.117,0.7595,1.4,1.5,1.352,0.903\n0.1,0.1,1.4,0.2,1.49,1.43,1.48,1.07\n";
  readings += "-0.3,0.2,1.3,0.4,1.31,1.52,1.61,1.12\n";
  const std::string g = dir() + "/readings.csv";
  for (int k = 0; k < 150; ++k) {
    std::ofstream(g, std::ios::binary) << mutate(readings, rng);
    const std::vector<std::string> a = {"--json", "identify", "--readings", g};
    check("readings", a, spawn(a, 20), false, true);
  }
  print_tally();
}

TEST(Hostile, MutatedReportFolders) {
  const std::string base = dir() + "/demo";
  ASSERT_EQ(spawn({"demo", "--out", base}, 120).code, 0);
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(base))
    if (e.path().extension() != ".html") files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 8u);
  std::mt19937_64 rng(11);
  const std::string d = dir() + "/rep";
  for (int k = 0; k < 40; ++k) {
    fs::remove_all(d);
    fs::create_directories(d);
    for (const auto& n : files) fs::copy_file(base + "/" + n, d + "/" + n);
    const std::string victim = files[std::uniform_int_distribution<size_t>(0, files.size() - 1)(rng)];
    // large files: only their first 64 KiB, mutated (the rest is cut)
    std::string text = slurp(d + "/" + victim);
    if (text.size() > 65536) text.resize(65536);
    std::ofstream(d + "/" + victim, std::ios::binary | std::ios::trunc) << mutate(text, rng);
    const std::vector<std::string> a = {"report", "--from", d, "--out", d + "/page.html"};
    const Outcome r = spawn(a, 60);
    check("report folder (" + victim + ")", a, r, false, false);
    // a refused folder leaves no page behind
    if (r.code != 0) {
      EXPECT_FALSE(fs::exists(d + "/page.html")) << victim;
    }
  }
  print_tally();
}
