#pragma once
// Helpers of the command-line tool: strict number parsing, JSON of core results, readable text.

#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tripod/limits.hpp"
#include "tripod/workspace.hpp"

namespace tripod::cli {

// bad input on the command line: exit 2 with one line
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// a failure while doing the work (an invalid robot file, lengths that cannot be assembled): exit 1
struct RunError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// a failure with an exit code of its own (3 no link, 4 the DCU refused or is faulted, 5 interrupted;
// docs/cli.md): exit `code` with one line
struct ExitError : std::runtime_error {
  int code;
  ExitError(int c, const std::string& what) : std::runtime_error(what), code(c) {}
};
// the exit code of a link that failed: 5 when a signal stopped it (Error::Code::stopped), else 3
inline int link_exit(const Error& e) { return e.code == Error::Code::stopped ? 5 : 3; }

// a finite number, or UsageError naming the option
double parse_number(const std::string& option, const std::string& text);
// exactly `count` comma-separated finite numbers
std::vector<double> parse_list(const std::string& option, const std::string& text, size_t count);
// the same, each of magnitude at most `limit` (positions, lengths [m]; angles [rad])
std::vector<double> parse_list(const std::string& option, const std::string& text, size_t count, double limit);
// a finite number of magnitude at most `limit`
double parse_number(const std::string& option, const std::string& text, double limit);
// magnitudes the tool accepts: positions and lengths within 1e3 m, angles within 1e2 rad
inline constexpr double kMaxMetres = 1e3, kMaxRadians = 1e2;

nlohmann::json to_json(const Violation& v);
nlohmann::json to_json(const std::vector<Violation>& vs);
nlohmann::json to_json(const Vec3& v);
nlohmann::json to_json(const Singularity& s);

std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));

}  // namespace tripod::cli
