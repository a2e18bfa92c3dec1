#pragma once
// The DCU's configuration as bytes: the record the host sends in a CONFIG message (docs/protocol.md,
// section 5.10) and the firmware keeps in flash beside the key's record. Freestanding, like dcu/.
//
// The record (version 2, kRecordSize bytes, every field little-endian, floats IEEE 754 binary32):
//   0  magic "TRIPODC1"                      8
//   8  version (1)                  u16      10 size (kRecordSize)  u16
//  12  robot: the SHA-256 of the robot file's canonical text the host made it from      32
//  44  the core's configuration (dcu::Config, in the order of encode()), then the turntable's EPOS
//      client's (dcu::epos::Config) and its flags (bit 2: the turntable must be homed), the windows, and
//      the homing's switch and zero speeds
// 252  SHA-256 of bytes 0..251: the record's hash                                             32
// A version 1 record (protocol 1.1: bytes 244..251 reserved, 0; flag bit 2 not defined) is read as a
// version 2 one without homing (not required, speeds 0); encode() writes version 2.
// A record is whole when its magic, version, size and hash check; its values are then checked by
// Core::valid() and epos::Client's rules before any is used.

#include <cstddef>
#include <cstdint>

#include "dcu/core.hpp"
#include "dcu/epos.hpp"
#include "dcu/wire.hpp"

namespace dcu::record {

constexpr uint16_t kVersion = 2;  //!< 2 (protocol 1.2): the homing's speeds and flag
constexpr size_t kRecordSize = wire::kConfigRecord;
constexpr size_t kHashAt = kRecordSize - 32;
constexpr size_t kRobotAt = 12;

//! What a record holds.
struct Contents {
  Config<float> core;
  epos::Config turntable;
  bool has_turntable = true;  //!< the turntable is commanded through its EPOS
  uint8_t robot[32]{};        //!< the robot file's hash
};

//! Writes the record (kRecordSize bytes) with its hash.
void encode(const Contents& c, uint8_t out[kRecordSize]);
//! Why a record is refused.
enum class Check : uint8_t { ok = 0, short_record, magic, version, size, hash, values };
const char* check_name(Check c);
//! Reads a record of n bytes: its magic, version, size and hash, then its fields into c; then the
//! values (Core::valid, epos::Client's ranges). Nothing of c is meaningful unless ok.
Check decode(const uint8_t* p, size_t n, Contents& c);
//! The hash a whole record carries (its last 32 bytes).
inline const uint8_t* hash_of(const uint8_t* rec) { return rec + kHashAt; }

}  // namespace dcu::record
