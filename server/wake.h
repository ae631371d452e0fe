// Waking a connection from a simulation worker without allocating per frame.
//
// asio::post() allocates its operation through the handler's associated allocator (Asio
// "Custom memory allocation"); from a thread that is not running the io_context, the default
// allocator falls back to operator new. A WebSocket session is woken at most once at a time
// (StreamSink hands out one wake per idle -> busy transition), so one fixed block owned by the
// session serves every wake: WakeSlot is that block, WakeAllocator hands it out, and
// SlotHandler carries it as its associated allocator. If the block is ever busy or too small
// the allocator falls back to operator new, so correctness never depends on the bound.
#pragma once

#include <atomic>
#include <cstddef>
#include <new>
#include <utility>

namespace shiptwin::server {

class WakeSlot {
 public:
  void* Allocate(std::size_t bytes) {
    bool expected = false;
    if (bytes <= sizeof(storage_) && in_use_.compare_exchange_strong(expected, true)) {
      return storage_;
    }
    return ::operator new(bytes);
  }
  void Deallocate(void* p) {
    if (p == static_cast<void*>(storage_)) {
      in_use_.store(false);
    } else {
      ::operator delete(p);
    }
  }
  bool in_use() const { return in_use_.load(); }

 private:
  alignas(std::max_align_t) unsigned char storage_[256];
  std::atomic<bool> in_use_{false};
};

template <class T>
class WakeAllocator {
 public:
  using value_type = T;
  explicit WakeAllocator(WakeSlot* slot) noexcept : slot_(slot) {}
  template <class U>
  WakeAllocator(const WakeAllocator<U>& other) noexcept : slot_(other.slot()) {}  // NOLINT
  T* allocate(std::size_t n) { return static_cast<T*>(slot_->Allocate(sizeof(T) * n)); }
  void deallocate(T* p, std::size_t) noexcept { slot_->Deallocate(p); }
  WakeSlot* slot() const noexcept { return slot_; }
  template <class U>
  bool operator==(const WakeAllocator<U>& o) const noexcept {
    return slot_ == o.slot();
  }
  template <class U>
  bool operator!=(const WakeAllocator<U>& o) const noexcept {
    return slot_ != o.slot();
  }

 private:
  WakeSlot* slot_;
};

// A nullary handler whose operation memory comes from `slot`.
template <class Function>
class SlotHandler {
 public:
  using allocator_type = WakeAllocator<void>;
  SlotHandler(WakeSlot* slot, Function f) : slot_(slot), f_(std::move(f)) {}
  allocator_type get_allocator() const noexcept { return allocator_type(slot_); }
  void operator()() { f_(); }

 private:
  WakeSlot* slot_;
  Function f_;
};

}  // namespace shiptwin::server
