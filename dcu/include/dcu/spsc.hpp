#pragma once
// A bounded single-producer, single-consumer queue: the hand-over between the DCU's main loop and its
// control interrupt. One context pushes, the other pops; each index is written by one side only, with
// release stores and acquire loads, so no lock and no critical section is needed (on the Cortex-M4,
// 32-bit atomics are plain loads and stores with barriers). Freestanding: fixed storage, no heap.

#include <atomic>
#include <cstdint>

namespace dcu {

template <class T, uint32_t N>
class Spsc {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "a power of two");

 public:
  //! The producer's side: false (nothing stored) when full.
  bool push(const T& v) {
    const uint32_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_.load(std::memory_order_acquire) >= N) return false;
    slots_[h & (N - 1)] = v;
    head_.store(h + 1, std::memory_order_release);
    return true;
  }
  //! The producer's side, in place: the slot to fill, or null when full; then commit().
  T* claim() {
    const uint32_t h = head_.load(std::memory_order_relaxed);
    return h - tail_.load(std::memory_order_acquire) >= N ? nullptr : &slots_[h & (N - 1)];
  }
  void commit() { head_.store(head_.load(std::memory_order_relaxed) + 1, std::memory_order_release); }
  //! The consumer's side: the oldest entry, or null when empty; then pop().
  const T* front() const {
    const uint32_t t = tail_.load(std::memory_order_relaxed);
    return head_.load(std::memory_order_acquire) == t ? nullptr : &slots_[t & (N - 1)];
  }
  void pop() { tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release); }
  bool empty() const { return front() == nullptr; }
  //! The consumer's side, in bulk: up to cap of the oldest entries into out, their count returned.
  uint32_t take(T* out, uint32_t cap) {
    uint32_t t = tail_.load(std::memory_order_relaxed), n = 0;
    const uint32_t h = head_.load(std::memory_order_acquire);
    while (t != h && n < cap) out[n++] = slots_[t++ & (N - 1)];
    tail_.store(t, std::memory_order_release);
    return n;
  }
  //! The producer's side: the entries push() can still store (the consumer may free more meanwhile).
  uint32_t room() const { return N - (head_.load(std::memory_order_relaxed) - tail_.load(std::memory_order_acquire)); }
  bool full() const { return room() == 0; }

 private:
  T slots_[N]{};
  std::atomic<uint32_t> head_{0}, tail_{0};
};

}  // namespace dcu
