// Recycled buffers for the frames a twin publishes (server/twin_entry.cpp PublishTelemetry).
//
// A frame is a SharedText: serialised once, shared by every subscriber, released by the I/O
// thread once the last write of it completes. Made the plain way it costs two allocations (the
// shared_ptr's control block with the string, and the string's characters), which on a per-twin
// stream (one subscriber per frame) is two allocations per delivered frame. The pool keeps the
// released strings with their capacity and the released control blocks, and hands them out
// again, so a steady stream allocates nothing (docs/performance.md, "Allocations per delivered
// frame"). Producers are the simulation workers, the releasing side the I/O threads: one mutex,
// held for a pointer push or pop. At most kMaxFree of each are kept; beyond, they are freed as
// usual, so a burst does not pin memory for good.
#pragma once

#include <cstddef>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include "server/stream_sink.h"

namespace shiptwin::server {

class FramePool {
 public:
  static constexpr size_t kMaxFree = 4096;
  // A fresh string reserves this much: a JSON telemetry frame is ~1.1 KB (docs/api.md).
  static constexpr size_t kInitialCapacity = 1536;

  // The process-wide pool. Never destroyed: a frame may be released by a thread still running
  // while statics are torn down.
  static FramePool& Shared() {
    static FramePool* const pool = new FramePool();
    return *pool;
  }

  // A frame whose text fill(std::string&) appends to an empty, possibly recycled, string.
  template <class Fill>
  SharedText Make(Fill&& fill) {
    std::string* text = TakeString();
    try {
      std::forward<Fill>(fill)(*text);
    } catch (...) {
      PutString(text);
      throw;
    }
    return SharedText(text, Recycle{this}, BlockAllocator<char>(this));
  }

  size_t free_strings() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return strings_.size();
  }
  size_t free_blocks() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return blocks_.size();
  }

 private:
  struct Recycle {
    FramePool* pool;
    void operator()(std::string* text) const noexcept { pool->PutString(text); }
  };

  // The control blocks' allocator: blocks of the one size shared_ptr asks for are recycled.
  template <class T>
  class BlockAllocator {
   public:
    using value_type = T;
    explicit BlockAllocator(FramePool* pool) noexcept : pool_(pool) {}
    template <class U>
    BlockAllocator(const BlockAllocator<U>& o) noexcept : pool_(o.pool()) {}  // NOLINT
    T* allocate(size_t n) { return static_cast<T*>(pool_->TakeBlock(sizeof(T) * n)); }
    void deallocate(T* p, size_t n) noexcept { pool_->PutBlock(p, sizeof(T) * n); }
    FramePool* pool() const noexcept { return pool_; }
    template <class U>
    bool operator==(const BlockAllocator<U>& o) const noexcept {
      return pool_ == o.pool();
    }
    template <class U>
    bool operator!=(const BlockAllocator<U>& o) const noexcept {
      return pool_ != o.pool();
    }

   private:
    FramePool* pool_;
  };

  std::string* TakeString() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!strings_.empty()) {
        std::string* s = strings_.back();
        strings_.pop_back();
        return s;
      }
    }
    auto* s = new std::string();
    s->reserve(kInitialCapacity);
    return s;
  }
  void PutString(std::string* s) noexcept {
    s->clear();  // keeps the capacity
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (strings_.size() < kMaxFree) {
        strings_.push_back(s);
        return;
      }
    }
    delete s;
  }
  void* TakeBlock(size_t bytes) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (block_bytes_ == 0) block_bytes_ = bytes;
      if (bytes == block_bytes_ && !blocks_.empty()) {
        void* p = blocks_.back();
        blocks_.pop_back();
        return p;
      }
    }
    return ::operator new(bytes);
  }
  void PutBlock(void* p, size_t bytes) noexcept {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (bytes == block_bytes_ && blocks_.size() < kMaxFree) {
        blocks_.push_back(p);
        return;
      }
    }
    ::operator delete(p);
  }

  FramePool() {
    strings_.reserve(kMaxFree);
    blocks_.reserve(kMaxFree);
  }

  mutable std::mutex mutex_;
  std::vector<std::string*> strings_;
  std::vector<void*> blocks_;
  size_t block_bytes_ = 0;  // the control block's size, from the first request
};

}  // namespace shiptwin::server
