#pragma once
// The station's requests as they come in, checked before anything is done with them (docs/station.md):
// the gate every request passes (its Host, its Origin, its token, its body's type), the body's JSON,
// and the fields of a move, a jog and a program's steps, each refused with a code and one line. No
// state, no I/O: tripod station calls these, and so does the API's fuzz test (test/fuzz/fuzz_station.cpp).

#include <initializer_list>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tripod/planner.hpp"

namespace tripod::cli::api {

using nlohmann::json;

//! The API's version (the paths' /api/v1 and every answer's "api").
inline constexpr int kVersion = 1;

//! A request refused: its HTTP status, a word for what (docs/station.md's table), one line, and more
//! for the answer's object.
struct Refused : std::runtime_error {
  int code;
  std::string word;
  json extra;
  Refused(int c, std::string wd, const std::string& m, json e = json::object())
      : std::runtime_error(m), code(c), word(std::move(wd)), extra(std::move(e)) {}
};
//! The answer's object for a refusal.
json error_body(const Refused& r);

//! The edit distance (insertions, deletions, substitutions) between two words: the near miss of a name.
size_t edit_distance(const std::string& a, const std::string& b);

//! At most 200 bytes of an input, control bytes as \xNN: fit for a one-line message.
std::string printable(const std::string& in);

//! The parts of a request the gate looks at.
struct Head {
  std::string method, target, host, origin, authorization, content_type, user_agent, client;
  std::string session;   //!< X-Tripod-Session (a console's), or the WebSocket's session= (checked by session_id)
  bool upgrade = false;  //!< a WebSocket's
  bool has_body = false;
};
//! What the gate lets in: the token, the station's own origin, the Host headers that name it.
struct Gate {
  std::string token;
  std::set<std::string> origins;  //!< http:// and each of the hosts
  std::set<std::string> hosts;
};
//! The refusal of a request that may not pass (a wrong Host, Origin or token, a body not JSON), if any.
//! need_token false: the console's own files (the same bytes for everyone, nothing of the machine in
//! them), which pass the Host and Origin rules only.
std::optional<Refused> check(const Gate& g, const Head& h, bool need_token = true);
//! Who may command (docs/station.md, "Control"): the console that holds control (its session), or,
//! while none holds it, a client with no session (the command line's). holder: the holding console's
//! session and its name and address for the refusal, or none. The refusal (409 control), if any.
std::optional<Refused> check_control(const std::optional<std::pair<std::string, std::string>>& holder, const std::string& session,
                                     const std::string& what);
//! A console's session: 1 to 64 letters, digits, '-' and '_' (empty: none); refused (400) otherwise.
std::string session_id(const std::string& s);
//! The query's value of key (no decoding: tokens are hex), empty when none.
std::string query(const std::string& target, const std::string& key);
//! The client's name: X-Tripod-Client, else the User-Agent, printable ASCII, at most 64 bytes.
std::string client_name(const std::string& x_tripod_client, const std::string& user_agent);
//! The path under /api/v1/ (without its query); refused (404) for any other.
std::string api_path(const std::string& target);
//! A POST's body as a JSON object (none: {}); refused (400) when it is not one.
json parse_body(const std::string& method, const std::string& body);

// the fields of an object: each refused (400) with its name when it is not what it must be
void only_fields(const json& b, std::initializer_list<const char*> allowed);  //!< names the near miss of an unknown one
double number_field(const json& b, const char* k, double lo, double hi);
std::vector<double> list_field(const json& b, const char* k, size_t n, double limit);
bool bool_field(const json& b, const char* k);
std::string string_field(const json& b, const char* k, size_t max = 64);
//! A taught point's name: letters, digits, '-', '_', '.', 1 to 64 of them.
std::string point_name(const json& b, const char* k);

//! A move's fields (POST move; a program's step without its dwell).
struct MoveRequest {
  std::optional<Vec3> to;
  std::optional<Lengths> lengths;
  std::optional<std::string> point;
  PlanOptions options;
  std::optional<double> yaw;
  bool nearest = false, go = false;
};
MoveRequest parse_move(const json& b);

//! A jog's fields (POST jog): one of rod (1..4), axis (0..2: x, y, z) and tilt, and its speed.
struct JogRequest {
  int rod = 0;      //!< 1..4, 0 for none
  int axis = -1;    //!< 0..2, -1 for none
  bool tilt = false, turntable = false;
  double speed = 0;     //!< a rod's fraction of its limit in [-1, 1]; m/s within 0.1; rad/s within 0.2; never 0
  double payload = 0;   //!< [kg]
};
JogRequest parse_jog(const json& b);

//! A program's steps (POST program): 1 to 1000, each a move's fields and a dwell [s] in [0, 3600].
//! Refused with the step's number; a point's name is checked, its being taught is the station's to see.
std::vector<json> parse_steps(const json& b);

}  // namespace tripod::cli::api
