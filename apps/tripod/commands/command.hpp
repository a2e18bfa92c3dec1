#pragma once
// One command of the tool: its options, declared on its own CLI::App, and what it does once parsed
// (parse the options, call the library, print one answer). main.cpp lists them in a table; the
// command line's edge (unknown names, empty values, errors to exit codes) is in dispatch.cpp.

#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "../app.hpp"

namespace tripod::cli {

//! What a command sees when it runs: the global options and what was given on the line.
struct Invocation {
  const Globals& g;
  const CLI::App& tool;     //!< the tool's own options (--config, --json, --no-hinge-limits)
  const CLI::App& command;  //!< the command's
  //! the command's option `name` (--x) was given
  bool given(const std::string& name) const {
    const CLI::Option* o = command.get_option_no_throw(name);
    return o && o->count() > 0;
  }
  //! --config was given (not the default robot file)
  bool config_given() const { return tool.get_option("--config")->count() > 0; }
};

class Command {
 public:
  virtual ~Command() = default;
  //! Declares the command's options on `s`, bound to the command's members.
  virtual void options(CLI::App& s) = 0;
  //! Does the work once the line is parsed: the exit code. Bad input throws UsageError (exit 2), a
  //! failure of the work RunError (exit 1).
  virtual int run(const Invocation& in) = 0;
};

//! A row of the command table: the name, what --help says of it, and the command.
struct CommandEntry {
  const char* name;
  const char* description;
  std::unique_ptr<Command> (*make)();
};

}  // namespace tripod::cli
