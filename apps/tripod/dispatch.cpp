// The command line's edge (dispatch.hpp).
#include "dispatch.hpp"

#include <typeinfo>
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "station_api.hpp"

namespace tripod::cli {

namespace {

// one line for the terminal: line breaks and tabs (a YAML block scalar's) as blanks, other control
// bytes (an escape sequence from a file) as \xNN, trailing blanks dropped
std::string one_line(const std::string& in) {
  std::string out;
  for (const unsigned char c : in) {
    if (c == '\n' || c == '\r' || c == '\t') {
      out += ' ';
    } else if (c < 0x20 || c == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", c);
      out += b;
    } else {
      out += char(c);
    }
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// the whole command line, quoted where a word needs it: what a report says reproduces it
std::string quoted_command_line(int argc, char** argv) {
  std::string line = "tripod";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool plain = !a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_=.,:/+@%") == std::string::npos;
    line += " " + (plain ? a : "'" + a + "'");
  }
  return line;
}

std::string nearest_name(const std::string& w, const std::vector<std::string>& names) {
  std::string best;
  size_t bd = 99;
  for (const auto& n : names)
    if (const size_t d = api::edit_distance(w, n); d < bd) bd = d, best = n;
  return bd <= std::max<size_t>(2, w.size() / 3) ? best : std::string();
}

// an unknown command is an error, with --help or not; an unknown option is named with its near miss
void refuse_unknown_names(CLI::App& app, int argc, char** argv) {
  int i = 1;
  while (i < argc && argv[i][0] == '-') i += std::string(argv[i]) == "--config" ? 2 : 1;
  if (i >= argc) return;
  const std::string cmd = argv[i];
  CLI::App* sc = nullptr;
  std::vector<std::string> names;
  for (CLI::App* s : app.get_subcommands({})) {
    names.push_back(s->get_name());
    if (s->get_name() == cmd) sc = s;
  }
  if (!sc) {
    const std::string n = nearest_name(cmd, names);
    throw UsageError("unknown command '" + cmd + "'" + (n.empty() ? std::string() : " (did you mean '" + n + "'?)") + "; tripod --help lists them");
  }
  std::vector<std::string> opts;
  for (const CLI::Option* o : sc->get_options())
    for (const auto& l : o->get_lnames()) opts.push_back("--" + l);
  for (const CLI::Option* o : app.get_options())
    for (const auto& l : o->get_lnames()) opts.push_back("--" + l);
  for (int k = i + 1; k < argc; ++k) {
    std::string a = argv[k];
    if (a.size() <= 2 || a.rfind("--", 0) != 0) continue;
    a = a.substr(0, a.find('='));
    if (std::find(opts.begin(), opts.end(), a) != opts.end()) continue;
    // (a value of the option before it, such as a negative number, is not an option)
    if (k > i + 1) {
      const CLI::Option* before = sc->get_option_no_throw(std::string(argv[k - 1]).substr(0, std::string(argv[k - 1]).find('=')));
      if (before && before->get_type_size_max() > 0 && std::string(argv[k - 1]).find('=') == std::string::npos) continue;
    }
    const std::string n = nearest_name(a, opts);
    throw UsageError(cmd + ": unknown option " + a + (n.empty() ? std::string() : " (did you mean " + n + "?)"));
  }
}

// an option given an empty value (--phi '') is refused: it would read as "not given"
void refuse_empty_values(const CLI::App& app) {
  std::vector<const CLI::App*> apps{&app};
  for (size_t k = 0; k < apps.size(); ++k)
    for (const CLI::App* sub : apps[k]->get_subcommands()) apps.push_back(sub);
  for (const CLI::App* a : apps)
    for (const CLI::Option* o : a->get_options())
      if (o->count() > 0 && o->get_type_size_max() > 0)
        for (const auto& v : o->results())
          if (v.empty()) throw UsageError(o->get_name() + ": an empty value (leave the option out for its default)");
}

// --help, --help-all and --version: their text, or with --json one JSON object holding it
int answer_help(const CLI::App& app, const Globals& g, const CLI::Error& e) {
  const bool json = g.json || app.get_option("--json")->count() > 0;
  std::string text, key = "help";
  if (dynamic_cast<const CLI::CallForVersion*>(&e)) text = std::string(e.what()) + "\n", key = "version";
  else if (dynamic_cast<const CLI::CallForAllHelp*>(&e)) text = app.help("", CLI::AppFormatMode::All);
  else text = app.help();
  if (json) std::cout << nlohmann::json{{key, text}}.dump(2) << "\n";
  else std::cout << text;
  return e.get_exit_code();
}

int run_parsed(CLI::App& app, Globals& g, int argc, char** argv, const std::vector<std::pair<CLI::App*, Command*>>& commands) {
  refuse_unknown_names(app, argc, argv);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return answer_help(app, g, e);
  } catch (const CLI::CallForAllHelp& e) {
    return answer_help(app, g, e);
  } catch (const CLI::CallForVersion& e) {
    return answer_help(app, g, e);
  } catch (const CLI::ParseError& e) {
    throw UsageError(e.what());
  }
  refuse_empty_values(app);
  for (const auto& [s, c] : commands)
    if (s->parsed()) return c->run(Invocation{g, app, *s});
  throw UsageError("a command is required; tripod --help lists them");
}

}  // namespace

int run_tool(int argc, char** argv, const CommandEntry* table, size_t count) {
  Globals g;
  CLI::App app{"tripod: plan, simulate and control a parallel manipulator-tripod"};
  app.set_help_all_flag("--help-all", "all commands' help");
  app.set_version_flag("--version", std::string("tripod ") + TRIPOD_VERSION);
  app.require_subcommand(1);
  if (g.config.empty())
    app.add_option("--config", g.config, "robot file (YAML); no default found (share/tripod/config/paper.yaml beside bin/ has none)");
  else
    app.add_option("--config", g.config, "robot file (YAML)")->capture_default_str();
  app.add_flag("--json", g.json, "print exactly one JSON object on stdout");
  app.add_flag("--no-hinge-limits", g.no_hinge_limits, "analyse with the length ranges alone");
  std::vector<std::unique_ptr<Command>> owned;
  std::vector<std::pair<CLI::App*, Command*>> commands;
  for (size_t k = 0; k < count; ++k) {
    CLI::App* s = app.add_subcommand(table[k].name, table[k].description);
    s->fallthrough();
    owned.push_back(table[k].make());
    owned.back()->options(*s);
    commands.emplace_back(s, owned.back().get());
  }
  g.command_line = quoted_command_line(argc, argv);
  try {
    return run_parsed(app, g, argc, argv, commands);
  } catch (const UsageError& e) {
    std::cerr << "tripod: error: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const RunError& e) {
    std::cerr << "tripod: error: " << one_line(e.what()) << "\n";
    return 1;
  } catch (const ExitError& e) {
    std::cerr << "tripod: error: " << one_line(e.what()) << "\n";
    return e.code;
  } catch (const std::bad_alloc&) {
    std::cerr << "tripod: error: out of memory (an input far larger than the tool needs?)\n";
    return 1;
  } catch (const std::exception& e) {
    // (a library's own text does not reach the user; a bug report can name the kind)
    std::cerr << "tripod: error: an unexpected failure (" << one_line(typeid(e).name()) << "); please report it\n";
    return 1;
  }
}

}  // namespace tripod::cli
