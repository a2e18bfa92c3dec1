#pragma once
//! Robot files (YAML): parsing and validation at the edge. Errors name the file, line and key.

#include <string>

#include "tripod/robot.hpp"

namespace tripod::io {

//! Loads and validates a robot file. Nothing partial: either a whole valid Robot or an Error whose
//! message reads "FILE:LINE: KEY: what was expected".
Outcome<Robot> load_robot(const std::string& path);
//! The same from text already in memory; `name` stands for the file in messages.
Outcome<Robot> parse_robot(const std::string& text, const std::string& name);

}  // namespace tripod::io
