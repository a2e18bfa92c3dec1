// What several commands share (commands.hpp): the station's clients' options, the limits in words.
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

void add_client_options(CLI::App& s, ClientArgs& c) {
  s.add_option("--station", c.station, "the station's URL (default: the one running on this machine)");
  s.add_option("--token-file", c.token_file, "the station's token file (default: the one it wrote on this machine)");
}

std::string limits_text(const std::vector<Violation>& vs, const Singularity& s) {
  std::string t = vs.empty() ? "within every limit\n" : "past limits:\n" + list_violations(vs, "  ");
  if (s.singular) t += fmt("singular pose (measure %.2e)\n", s.measure);
  return t;
}

}  // namespace tripod::cli
