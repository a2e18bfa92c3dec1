#pragma once
// The command line's edge: the tool's global options, the table's commands on their CLI::Apps, unknown
// names and empty values refused, --help (with --json, as one JSON object), the command run, and its
// exceptions made exit codes with one line on stderr (UsageError 2, RunError 1, ExitError its own).

#include <cstddef>

#include "commands/command.hpp"

namespace tripod::cli {

int run_tool(int argc, char** argv, const CommandEntry* table, size_t count);

}  // namespace tripod::cli
