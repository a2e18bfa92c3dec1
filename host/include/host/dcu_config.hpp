#pragma once
//! The DCU's configuration from a robot file: the one place that makes it. The host sends it in a
//! CONFIG message (`tripod dcu configure`), the virtual DCU and the simulator run it, the firmware keeps
//! the record the host sent (docs/model.md: `links`, `actuator`, `sensors`, `dcu`).

#include "dcu/config_record.hpp"
#include "dcu/core.hpp"
#include "dcu/epos.hpp"
#include "tripod/result.hpp"
#include "tripod/robot.hpp"

namespace host {

//! The core's configuration for this robot (in S: float for a DCU, double for the reference runs).
//! Fails, naming the key, when a setting does not make a configuration the DCU takes.
template <class S>
tripod::Outcome<dcu::Config<S>> dcu_config(const tripod::Robot& r);
//! The turntable's EPOS client's configuration for this robot's drive.
dcu::epos::Config epos_config(const tripod::Robot& r);
//! The whole record's contents: the core's configuration, the EPOS's, and the robot file's hash.
tripod::Outcome<dcu::record::Contents> dcu_contents(const tripod::Robot& r);
//! Its record's bytes (dcu/config_record.hpp) and hash.
struct DcuRecord {
  uint8_t bytes[dcu::record::kRecordSize]{};
  const uint8_t* hash() const { return dcu::record::hash_of(bytes); }
};
tripod::Outcome<DcuRecord> dcu_record(const tripod::Robot& r);

}  // namespace host
