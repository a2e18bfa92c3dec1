#pragma once
// Helpers of the tests that run the tool as processes (control_test, station_test): a temporary folder,
// processes spawned and waited for within a bound, tripod itself, a virtual DCU in the background.
#include <fcntl.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <arpa/inet.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace {

using nlohmann::json;
namespace fs = std::filesystem;
const std::string kTripod = TRIPOD_BIN;

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> v;
  std::istringstream in(s);
  for (std::string w; in >> w;) v.push_back(w);
  return v;
}

struct Dir {
  std::string path;
  Dir() {
    char t[] = "/tmp/tripod_ctl_XXXXXX";
    path = mkdtemp(t);
  }
  ~Dir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string operator/(const std::string& f) const { return path + "/" + f; }
};

pid_t spawn(const std::vector<std::string>& args, const std::string& out, const std::string& err) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600), e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int in = open("/dev/null", O_RDONLY);
    dup2(o, 1), dup2(e, 2), dup2(in, 0);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

// the exit code (-signal when killed); killed with SIGKILL after the timeout
int wait_for(pid_t pid, double timeout) {
  const double end = now() + timeout;
  int st = 0;
  while (waitpid(pid, &st, WNOHANG) == 0) {
    if (now() > end) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      ADD_FAILURE() << "process " << pid << " did not end within " << timeout << " s";
      return -999;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
}

bool wait_file(const std::string& p, double timeout) {
  const double end = now() + timeout;
  while (now() < end) {
    if (fs::exists(p) && !slurp(p).empty()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

struct Result {
  int code;
  std::string out, err;
  json j() const {
    try {
      return json::parse(out);
    } catch (...) {
      ADD_FAILURE() << "not one JSON object: " << out << "\n" << err;
      return json();
    }
  }
};

// tripod ARGS in dir, its exit code and output
Result tripod(const Dir& d, const std::string& args, double timeout = 60) {
  std::vector<std::string> a = {kTripod};
  for (auto& w : split(args)) a.push_back(w);
  static int n = 0;
  const std::string o = d / ("out" + std::to_string(++n)), e = d / ("err" + std::to_string(n));
  const int code = wait_for(spawn(a, o, e), timeout);
  return Result{code, slurp(o), slurp(e)};
}


// a virtual DCU in the background: its link's address, and its JSON once stopped
struct DcuSim {
  const Dir& d;
  pid_t pid = -1;
  std::string url;
  std::string name;
  DcuSim(const Dir& dir, const std::string& args, const std::string& nm = "dcu") : d(dir), name(nm) {
    std::vector<std::string> a = {kTripod};
    for (auto& w : split(args)) a.push_back(w);
    for (auto w : {"--json", "--ready"}) a.push_back(w);
    a.push_back(d / (name + ".ready"));
    pid = spawn(a, d / (name + ".json"), d / (name + ".err"));
    EXPECT_TRUE(wait_file(d / (name + ".ready"), 10)) << slurp(d / (name + ".err"));
    url = slurp(d / (name + ".ready"));
    while (!url.empty() && url.back() == '\n') url.pop_back();
  }
  json stop() {
    if (pid < 0) return json();
    kill(pid, SIGTERM);
    const int code = wait_for(pid, 10);
    pid = -1;
    EXPECT_EQ(code, 0) << slurp(d / (name + ".err"));
    try {
      return json::parse(slurp(d / (name + ".json")));
    } catch (...) {
      ADD_FAILURE() << "dcu-sim printed: " << slurp(d / (name + ".json")) << slurp(d / (name + ".err"));
      return json();
    }
  }
  ~DcuSim() {  // (a test that failed half-way: its unit ends as SIGINT would end it, else killed)
    if (pid > 0) kill(pid, SIGTERM), wait_for(pid, 5);
    if (pid > 0 && testing::Test::HasFailure())
      ADD_FAILURE() << "the " << name << " printed: " << slurp(d / (name + ".json")) << slurp(d / (name + ".err"));
  }
};


std::string key(const Dir& d, const std::string& name = "k.key") {
  const Result r = tripod(d, "keygen --out " + d / name);
  EXPECT_EQ(r.code, 0) << r.err;
  return d / name;
}

}  // namespace
