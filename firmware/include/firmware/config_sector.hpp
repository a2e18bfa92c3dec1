#pragma once
// The configuration's records in the DCU's flash: sector 10 (128 KB at 0x080C0000), beside the key's
// sector 11. A CONFIG the unit accepted is appended in the next erased slot of 512 bytes (programming a
// few hundred bytes takes about a millisecond; erasing the sector takes one to two seconds, longer than
// the independent watchdog allows, so the firmware never erases it: scripts/flash.sh --erase-config
// does, and 256 configurations fit before it must). At start the firmware uses the last slot whose record
// is whole (dcu/config_record.hpp: magic, version, size, hash, values); none: it starts unconfigured.
// The PIL's loader puts a record in slot 0, as a board flashed once and configured once would have it.

#include <cstddef>
#include <cstdint>

#include "dcu/config_record.hpp"

namespace fw {

constexpr uint32_t kConfigAddress = 0x080C0000;  // flash sector 10 (128 KB)
constexpr uint32_t kConfigSector = 10;
constexpr size_t kConfigSlot = 512, kConfigSlots = 128 * 1024 / kConfigSlot;
static_assert(dcu::record::kRecordSize <= kConfigSlot, "a record fits its slot");

//! A slot never programmed since the sector was erased: its first word is all ones.
inline bool slot_erased(const uint8_t* slot) { return slot[0] == 0xFF && slot[1] == 0xFF && slot[2] == 0xFF && slot[3] == 0xFF; }

//! The last whole record of the sector and its contents (null: none); *next: the first erased slot
//! after the programmed ones (kConfigSlots: the sector is full).
inline const uint8_t* current_record(const uint8_t* sector, dcu::record::Contents& out, size_t* next) {
  const uint8_t* found = nullptr;
  size_t k = 0;
  for (; k < kConfigSlots && !slot_erased(sector + k * kConfigSlot); ++k) {
    dcu::record::Contents c;
    if (dcu::record::decode(sector + k * kConfigSlot, dcu::record::kRecordSize, c) == dcu::record::Check::ok)
      found = sector + k * kConfigSlot, out = c;
  }
  if (next) *next = k;
  return found;
}

}  // namespace fw
