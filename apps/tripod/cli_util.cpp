#include "cli_util.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>

namespace tripod::cli {

double parse_number(const std::string& option, const std::string& text) {
  const char* s = text.c_str();
  char* end = nullptr;
  const double v = std::strtod(s, &end);
  if (text.empty() || end != s + text.size() || text.find_first_of(" \t") != std::string::npos)
    throw UsageError(option + ": expected a number, got '" + text + "'");
  if (!std::isfinite(v)) throw UsageError(option + ": expected a finite number, got '" + text + "'");
  return v;
}

std::vector<double> parse_list(const std::string& option, const std::string& text, size_t count) {
  std::vector<double> out;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    out.push_back(parse_number(option, text.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (out.size() != count)
    throw UsageError(option + ": expected " + std::to_string(count) + " comma-separated numbers, got " +
                     std::to_string(out.size()));
  return out;
}

double parse_number(const std::string& option, const std::string& text, double limit) {
  const double v = parse_number(option, text);
  if (std::abs(v) > limit) throw UsageError(option + ": expected a magnitude of at most " + fmt("%g", limit) + ", got '" + text + "'");
  return v;
}

std::vector<double> parse_list(const std::string& option, const std::string& text, size_t count, double limit) {
  auto v = parse_list(option, text, count);
  for (double x : v)
    if (std::abs(x) > limit) throw UsageError(option + ": expected magnitudes of at most " + fmt("%g", limit) + ", got '" + text + "'");
  return v;
}

nlohmann::json to_json(const Violation& v) {
  nlohmann::json j{{"kind", kind_name(v.kind)}, {"link", v.link}, {"amount", v.amount}, {"message", describe(v)}};
  // a move's: when; a pose's: the value and the bound
  if (v.during) j["t_first"] = v.during->t_first, j["t_worst"] = v.during->t_worst;
  else j["value"] = v.value, j["limit"] = v.limit;
  if (v.kind == Violation::Kind::hinge) j["hinge"] = hinge_name(v.hinge);
  return j;
}

nlohmann::json to_json(const std::vector<Violation>& vs) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& v : vs) a.push_back(to_json(v));
  return a;
}

nlohmann::json to_json(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

nlohmann::json to_json(const Singularity& s) {
  return {{"measure", s.measure}, {"gripper", s.gripper}, {"base", s.base}, {"singular", s.singular}};
}

std::string fmt(const char* f, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

}  // namespace tripod::cli
