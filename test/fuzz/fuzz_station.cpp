// The station's request parser under libFuzzer (test/fuzz_parsers.sh builds it beside the file
// parsers): the bytes of an HTTP request, parsed by Boost.Beast with the station's own limits, through
// the gate (Host, Origin, token, content type), the body's JSON, and the fields of the path it names
// (a move, a jog, a program's steps, a teach, a go). Besides no crash, leak or undefined behaviour, every
// refusal must be one of docs/station.md's codes with a one-line message, and every request let through
// must hold what it promises: one target, finite values within their ranges.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "station_api.hpp"

namespace {

namespace http = boost::beast::http;
namespace api = tripod::cli::api;

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "fuzz_station: %s\n", what);
  std::abort();
}

// a refusal as docs/station.md promises one
void refusal(const api::Refused& r) {
  static const std::set<std::pair<int, std::string>> codes = {
      {400, "json"}, {400, "field"}, {400, "value"}, {401, "token"}, {403, "origin"}, {404, "path"},
      {404, "point"}, {415, "type"}, {421, "host"}};
  if (!codes.count({r.code, r.word})) broken("a refusal with a code the documentation does not list");
  const std::string m = r.what();
  if (m.empty() || m.find('\n') != std::string::npos || m.size() > 1000) broken("a refusal's message is not one line");
  for (unsigned char c : m)
    if (c < 0x20 || c == 0x7f) broken("a control byte in a refusal's message");
  (void)api::error_body(r).dump();
}

void fields(const std::string& p, const api::json& b) {
  if (p == "move") {
    const api::MoveRequest m = api::parse_move(b);
    if (int(m.to.has_value()) + int(m.lengths.has_value()) + int(m.point.has_value()) != 1) broken("a move without exactly one target");
    if (m.to)
      for (int i = 0; i < 3; ++i)
        if (!std::isfinite((*m.to)[i]) || std::abs((*m.to)[i]) > 1e3) broken("a target out of range");
    if (m.lengths)
      for (double v : *m.lengths)
        if (!std::isfinite(v) || std::abs(v) > 1e3) broken("lengths out of range");
    const auto& o = m.options;
    if (o.T && !(*o.T >= 1e-3 && *o.T <= 1e4)) broken("a duration out of range");
    if (!(o.payload >= 0 && o.payload <= 1e6)) broken("a payload out of range");
    if (!(o.hold_fraction > 0 && o.hold_fraction <= 1)) broken("a hold fraction out of range");
    if (m.yaw && !(std::abs(*m.yaw) <= 3.1)) broken("a yaw out of range");
    if (!std::isfinite(o.mu) || o.mu <= -12) broken("a mu out of range");
  } else if (p == "jog") {
    const api::JogRequest j = api::parse_jog(b);
    if (int(j.rod > 0) + int(j.axis >= 0) + int(j.tilt) != 1) broken("a jog of not exactly one thing");
    if (j.rod > 4 || j.axis > 2) broken("a jog's rod or axis out of range");
    const double lim = j.rod ? 1 : j.tilt ? 0.2 : 0.1;
    if (!(std::abs(j.speed) <= lim) || j.speed == 0) broken("a jog's speed out of range");
    if (!(j.payload >= 0 && j.payload <= 1e6)) broken("a jog's payload out of range");
  } else if (p == "program") {
    const auto steps = api::parse_steps(b);
    if (steps.empty() || steps.size() > 1000) broken("a program of no steps or too many");
  } else if (p == "teach") {
    api::only_fields(b, {"name"});
    if (b.contains("name")) api::point_name(b, "name");
  } else if (p == "go") {
    api::only_fields(b, {"preview"});
    if (b.contains("preview")) api::string_field(b, "preview", 32);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // the station's parser and limits
  http::request_parser<http::string_body> parser;
  parser.header_limit(8 * 1024);
  parser.body_limit(64 * 1024);
  parser.eager(true);
  boost::beast::error_code ec;
  if (size == 0) return 0;
  size_t used = parser.put(boost::asio::buffer(data, size), ec);
  (void)used;
  // (the end of the stream, as a closed connection gives it: Beast takes it only once something came)
  if (ec == http::error::need_more && parser.got_some()) parser.put_eof(ec);
  if (ec || !parser.is_done()) return 0;
  const auto& req = parser.get();
  api::Head h;
  h.method = std::string(req.method_string());
  h.target = std::string(req.target());
  auto field = [&](http::field f) {
    auto it = req.find(f);
    return it == req.end() ? std::string() : std::string(it->value());
  };
  h.host = field(http::field::host);
  h.origin = field(http::field::origin);
  h.authorization = field(http::field::authorization);
  h.content_type = field(http::field::content_type);
  h.user_agent = field(http::field::user_agent);
  h.client = api::client_name("", h.user_agent);
  h.has_body = !req.body().empty();
  h.upgrade = boost::beast::websocket::is_upgrade(req);
  for (unsigned char c : h.client)
    if (c < 0x20 || c >= 0x7f) broken("a client's name with a byte that is not printable ASCII");
  api::Gate g;
  g.token = "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff";
  g.origins = {"http://127.0.0.1:8765"};
  g.hosts = {"127.0.0.1:8765", "localhost:8765"};
  try {
    if (auto r = api::check(g, h)) {
      refusal(*r);
      return 0;
    }
    if (h.authorization != "Bearer " + g.token && !(h.upgrade && api::query(h.target, "token") == g.token)) broken("the gate let a wrong token in");
    if (!g.hosts.count(h.host)) broken("the gate let another Host in");
    const std::string p = api::api_path(h.target);
    const api::json b = api::parse_body(h.method, req.body());
    if (!b.is_object()) broken("a body that is not an object");
    fields(p, b);
  } catch (const api::Refused& r) {
    refusal(r);
  }
  return 0;
}
