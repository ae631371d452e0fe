// A twin's bounded telemetry history: the last `capacity` frames (history_s x telemetry_hz),
// kept as compact samples (core::TelemetrySample + the tick's wall time, 320 bytes) rather than
// JSON, in fixed-size chunks allocated on first use. A twin that has run for 20 s holds 20 s of
// memory, not 300 s; once full, the oldest frame is overwritten. Serves GET .../telemetry (JSON or
// CSV), `resume since_seq` replays, and `gap` detection. Not thread-safe: the owning shard's lock
// guards it.
#pragma once

#include <array>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <type_traits>
#include <vector>

#include "core/twin.h"

namespace shiptwin::server {

struct HistoryRecord {
  core::TelemetrySample sample;
  int64_t wall_unix_ns = 0;
};

class HistoryRing {
 public:
  static constexpr size_t kChunkRecords = 256;

  explicit HistoryRing(size_t capacity = 0);
  HistoryRing(const HistoryRing&) = delete;
  HistoryRing& operator=(const HistoryRing&) = delete;
  HistoryRing(HistoryRing&&) noexcept = default;
  HistoryRing& operator=(HistoryRing&&) noexcept = default;

  void Push(const core::TelemetrySample& sample, int64_t wall_unix_ns);
  // Changes the capacity keeping the newest min(size, capacity) frames.
  void Resize(size_t capacity);
  void Clear();

  size_t size() const { return size_; }
  size_t capacity() const { return capacity_; }
  bool empty() const { return size_ == 0; }
  // i = 0 is the oldest record held.
  const HistoryRecord& at(size_t i) const;
  const HistoryRecord& newest() const { return at(size_ - 1); }
  // Bytes allocated for records.
  size_t allocated_bytes() const;

  // Records with seq > since_seq, oldest first, keeping every `stride`-th seq (seq % stride == 0)
  // when stride > 1.
  std::vector<HistoryRecord> Since(uint64_t since_seq, uint64_t stride = 1) const;
  // The records of the last `last_s` simulated seconds up to the newest (stops at a reset, where
  // t_s goes back), oldest first.
  std::vector<HistoryRecord> Last(double last_s) const;
  // One page of at most `limit` records, oldest first: those after `after_seq` when given, else
  // those of the last `last_s` seconds (as Last). `more` tells whether records follow the page.
  std::vector<HistoryRecord> Page(std::optional<uint64_t> after_seq, double last_s, size_t limit,
                                  bool& more) const;
  // Index of the record with `seq`, or size() when not held.
  size_t IndexOfSeq(uint64_t seq) const;

 private:
  using Chunk = std::array<HistoryRecord, kChunkRecords>;
  // A chunk is raw storage (HistoryRecord is an implicit-lifetime aggregate; a slot is read
  // only after Push wrote it), so allocating one touches none of its 80 KB: the pages fault in
  // one by one as frames arrive, or the HistoryChunkPool faulted them in. Zeroing the chunk at
  // allocation instead made every twin of a fleet created together pay 20 page faults and an
  // 80 KB memset in the same second, the whole fleet's history crossing a chunk boundary at
  // once (ticks late by tens of ms).
  struct ChunkFree {
    void operator()(Chunk* c) const { ::operator delete(c); }
  };
  static_assert(std::is_trivially_copyable_v<HistoryRecord> &&
                std::is_trivially_destructible_v<HistoryRecord>);
  // Index of the first record with a seq after `seq` (size() when none).
  size_t FirstAfter(uint64_t seq) const;
  // Index of the oldest record of the last `last_s` seconds before the newest, stopping at a reset.
  size_t FirstWithin(double last_s) const;
  HistoryRecord& Slot(size_t position);
  const HistoryRecord& Slot(size_t position) const;

  size_t capacity_ = 0;
  size_t size_ = 0;
  size_t start_ = 0;  // ring position of the oldest record
  std::vector<std::unique_ptr<Chunk, ChunkFree>> chunks_;
};

// Frames a ring for `history_s` simulated seconds at `telemetry_hz` holds (at least 1; none
// when history_s is 0).
size_t HistoryCapacity(double history_s, double telemetry_hz);

// Chunks whose pages are already faulted in, so that a growing ring does not take its page
// faults in the simulation worker that pushes the frame (docs/performance.md: ~20 us a fault
// on the VMs measured, 17,000 a second at 20,000 twins filling their rings). A thread at idle
// priority keeps `reserve` chunks ready, refilling when fewer than half are; a ring takes one
// whenever it needs a chunk and allocates its own when none is ready, so an empty pool only
// costs what no pool did. Rings take from the pool installed with Install(), process-wide (the
// server installs one for its lifetime; unit tests run without). Thread-safe.
inline constexpr size_t kHistoryPoolChunks = 64;  // the server's reserve (~5 MB)
class HistoryChunkPool {
 public:
  explicit HistoryChunkPool(size_t reserve);
  ~HistoryChunkPool();  // stops the thread, uninstalls itself, frees the chunks still ready
  HistoryChunkPool(const HistoryChunkPool&) = delete;
  HistoryChunkPool& operator=(const HistoryChunkPool&) = delete;

  void Start();  // the refill thread (idempotent)
  void Stop();
  // Storage for one chunk (HistoryRing's, freed with ::operator delete), or nullptr (none
  // ready, or the refill thread holds the lock this instant: Take never waits).
  void* Take();
  size_t ready() const;
  uint64_t taken() const;  // chunks handed out since construction

  static size_t ChunkBytes();
  // Makes `pool` the one rings take from (nullptr: none). The pool must outlive its use.
  static void Install(HistoryChunkPool* pool);
  static HistoryChunkPool* Installed();

 private:
  void Refill();
  const size_t reserve_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<void*> ready_;
  uint64_t taken_ = 0;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace shiptwin::server
