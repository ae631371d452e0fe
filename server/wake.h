// Handler memory a connection owns, so that its steady-state operations do not allocate.
//
// Asio allocates an operation (a post, a socket send) through the handler's associated
// allocator (Asio "Custom memory allocation"), which Beast's composed operations pass up from the
// final handler; with the default allocator that is operator new, or a small per-thread cache
// that runs dry when many connections have an operation in flight at once. Where a connection
// has at most one such operation at a time, one fixed block it owns serves them all:
// HandlerSlot is that block, SlotAllocator hands it out, and SlotHandler carries it as its
// associated allocator.
//   - Waking (WakeSlot): a WebSocket session is woken from a simulation worker at most once at a
//     time (StreamSink hands out one wake per idle -> busy transition); the post comes from a
//     thread that is not running the io_context.
//   - Writing (WriteSlot): a session has exactly one async_write in flight; its socket send
//     operation wraps Beast's write operations around the completion handler, hence the larger
//     block.
// If the block is ever busy or too small the allocator falls back to operator new, so
// correctness never depends on the bound (the fan-out rows count what is left:
// docs/performance.md).
#pragma once

#include <atomic>
#include <cstddef>
#include <new>
#include <utility>

namespace shiptwin::server {

template <std::size_t Bytes>
class HandlerSlot {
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
  alignas(std::max_align_t) unsigned char storage_[Bytes];
  std::atomic<bool> in_use_{false};
};

using WakeSlot = HandlerSlot<256>;
using WriteSlot = HandlerSlot<2048>;

template <class T, std::size_t Bytes = 256>
class SlotAllocator {
 public:
  using value_type = T;
  template <class U>
  struct rebind {
    using other = SlotAllocator<U, Bytes>;
  };
  explicit SlotAllocator(HandlerSlot<Bytes>* slot) noexcept : slot_(slot) {}
  template <class U>
  SlotAllocator(const SlotAllocator<U, Bytes>& other) noexcept : slot_(other.slot()) {}  // NOLINT
  T* allocate(std::size_t n) { return static_cast<T*>(slot_->Allocate(sizeof(T) * n)); }
  void deallocate(T* p, std::size_t) noexcept { slot_->Deallocate(p); }
  HandlerSlot<Bytes>* slot() const noexcept { return slot_; }
  template <class U>
  bool operator==(const SlotAllocator<U, Bytes>& o) const noexcept {
    return slot_ == o.slot();
  }
  template <class U>
  bool operator!=(const SlotAllocator<U, Bytes>& o) const noexcept {
    return slot_ != o.slot();
  }

 private:
  HandlerSlot<Bytes>* slot_;
};

template <class T>
using WakeAllocator = SlotAllocator<T, 256>;

// A handler whose operation memory comes from `slot`; it forwards its arguments to `f`.
template <class Function, std::size_t Bytes = 256>
class SlotHandler {
 public:
  using allocator_type = SlotAllocator<void, Bytes>;
  SlotHandler(HandlerSlot<Bytes>* slot, Function f) : slot_(slot), f_(std::move(f)) {}
  allocator_type get_allocator() const noexcept { return allocator_type(slot_); }
  template <class... Args>
  void operator()(Args&&... args) {
    f_(std::forward<Args>(args)...);
  }

 private:
  HandlerSlot<Bytes>* slot_;
  Function f_;
};

template <class Function, std::size_t Bytes>
SlotHandler(HandlerSlot<Bytes>*, Function) -> SlotHandler<Function, Bytes>;

}  // namespace shiptwin::server
