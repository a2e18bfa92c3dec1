#pragma once
// The independent watchdog's feed (main.cpp): fed from the main loop, and only when the control
// interrupt has ticked since the last feed, so that either context hung lets the watchdog reset the
// board. Freestanding; tested on the host with a fake board (test/firmware_regs_test.cpp).

#include <cstdint>

namespace fw {

class WatchdogFeed {
 public:
  //! True when the watchdog is to be fed now: the control interrupt's tick count has moved since the
  //! last feed (feed at most once per tick).
  bool due(uint32_t ticks) {
    if (ticks == fed_at_) return false;
    fed_at_ = ticks;
    return true;
  }
  uint32_t fed_at() const { return fed_at_; }

 private:
  uint32_t fed_at_ = 0;
};

}  // namespace fw
