#include "server/history_ring.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cmath>

#include "server/thread_name.h"

namespace shiptwin::server {

size_t HistoryCapacity(double history_s, double telemetry_hz) {
  if (!(history_s > 0)) return 0;  // --history-s 0: no history at all
  const double frames = std::ceil(history_s * telemetry_hz - 1e-9);
  return frames < 1 ? 1 : static_cast<size_t>(frames);
}

HistoryRing::HistoryRing(size_t capacity) : capacity_(capacity) {
  chunks_.resize((capacity + kChunkRecords - 1) / kChunkRecords);
}

HistoryRecord& HistoryRing::Slot(size_t position) {
  auto& chunk = chunks_[position / kChunkRecords];
  if (!chunk) {
    HistoryChunkPool* pool = HistoryChunkPool::Installed();
    void* raw = pool ? pool->Take() : nullptr;
    chunk.reset(static_cast<Chunk*>(raw ? raw : ::operator new(sizeof(Chunk))));
  }
  return (*chunk)[position % kChunkRecords];
}

const HistoryRecord& HistoryRing::Slot(size_t position) const {
  return (*chunks_[position / kChunkRecords])[position % kChunkRecords];
}

void HistoryRing::Push(const core::TelemetrySample& sample, int64_t wall_unix_ns) {
  if (capacity_ == 0) return;
  // start_ < capacity_ and size_ <= capacity_, so one conditional subtraction wraps (no
  // division by the run-time capacity on every tick).
  size_t position;
  if (size_ < capacity_) {
    position = start_ + size_;
    if (position >= capacity_) position -= capacity_;
    ++size_;
  } else {
    position = start_;
    if (++start_ == capacity_) start_ = 0;
  }
  HistoryRecord& slot = Slot(position);
  slot.sample = sample;
  slot.wall_unix_ns = wall_unix_ns;
}

const HistoryRecord& HistoryRing::at(size_t i) const {
  assert(i < size_);
  return Slot((start_ + i) % capacity_);
}

void HistoryRing::Resize(size_t capacity) {
  if (capacity == capacity_) return;
  HistoryRing next(capacity);
  const size_t keep = std::min(size_, capacity);
  for (size_t i = size_ - keep; i < size_; ++i) next.Push(at(i).sample, at(i).wall_unix_ns);
  *this = std::move(next);
}

void HistoryRing::Clear() {
  size_ = 0;
  start_ = 0;
}

size_t HistoryRing::allocated_bytes() const {
  size_t n = 0;
  for (const auto& c : chunks_) n += c ? sizeof(Chunk) : 0;
  return n;
}

size_t HistoryRing::IndexOfSeq(uint64_t seq) const {
  if (size_ == 0) return size_;
  const uint64_t first = at(0).sample.seq;
  // Frames are pushed once per seq, so seqs are consecutive; verify before trusting it.
  if (seq >= first && seq - first < size_) {
    const size_t i = static_cast<size_t>(seq - first);
    if (at(i).sample.seq == seq) return i;
  }
  for (size_t i = 0; i < size_; ++i) {
    if (at(i).sample.seq == seq) return i;
  }
  return size_;
}

size_t HistoryRing::FirstAfter(uint64_t seq) const {
  if (size_ == 0) return 0;
  const uint64_t first = at(0).sample.seq;
  if (seq < first) return 0;
  size_t i = static_cast<size_t>(std::min<uint64_t>(seq - first + 1, size_));
  // Consecutive seqs assumed above; step back or on if that did not hold.
  while (i > 0 && at(i - 1).sample.seq > seq) --i;
  while (i < size_ && at(i).sample.seq <= seq) ++i;
  return i;
}

size_t HistoryRing::FirstWithin(double last_s) const {
  if (size_ == 0) return 0;
  const double newest_t = newest().sample.t_s;
  size_t i = size_;
  double later_t = newest_t;
  while (i > 0) {
    const HistoryRecord& r = at(i - 1);
    if (r.sample.t_s > later_t) break;  // a reset: t_s went back to 0 after this record
    if (newest_t - r.sample.t_s > last_s + 1e-9) break;
    later_t = r.sample.t_s;
    --i;
  }
  return i;
}

std::vector<HistoryRecord> HistoryRing::Since(uint64_t since_seq, uint64_t stride) const {
  std::vector<HistoryRecord> out;
  if (stride == 0) stride = 1;
  for (size_t i = FirstAfter(since_seq); i < size_; ++i) {
    const HistoryRecord& r = at(i);
    if (r.sample.seq > since_seq && r.sample.seq % stride == 0) out.push_back(r);
  }
  return out;
}

std::vector<HistoryRecord> HistoryRing::Page(std::optional<uint64_t> after_seq, double last_s,
                                             size_t limit, bool& more) const {
  const size_t i = after_seq ? FirstAfter(*after_seq) : FirstWithin(last_s);
  const size_t n = std::min(limit, size_ - i);
  std::vector<HistoryRecord> out;
  out.reserve(n);
  for (size_t k = 0; k < n; ++k) out.push_back(at(i + k));
  more = i + n < size_;
  return out;
}

std::vector<HistoryRecord> HistoryRing::Last(double last_s) const {
  std::vector<HistoryRecord> out;
  const size_t i = FirstWithin(last_s);
  out.reserve(size_ - i);
  for (size_t k = i; k < size_; ++k) out.push_back(at(k));
  return out;
}

namespace {
std::atomic<HistoryChunkPool*> installed_pool{nullptr};
constexpr size_t kPageBytes = 4096;
}  // namespace

HistoryChunkPool::HistoryChunkPool(size_t reserve) : reserve_(reserve) {}

HistoryChunkPool::~HistoryChunkPool() {
  HistoryChunkPool* self = this;
  installed_pool.compare_exchange_strong(self, nullptr);
  Stop();
  for (void* p : ready_) ::operator delete(p);
}

size_t HistoryChunkPool::ChunkBytes() {
  return sizeof(std::array<HistoryRecord, HistoryRing::kChunkRecords>);
}

void HistoryChunkPool::Install(HistoryChunkPool* pool) { installed_pool.store(pool); }

HistoryChunkPool* HistoryChunkPool::Installed() {
  return installed_pool.load(std::memory_order_acquire);
}

void HistoryChunkPool::Start() {
  std::lock_guard lock(mutex_);
  if (thread_.joinable() || reserve_ == 0) return;
  stop_ = false;
  // Normal priority on purpose: the refill runs the kernel's page-fault and heap code, whose
  // locks the workers' own allocations and faults take too; at SCHED_IDLE it could be left
  // off the CPU holding one while the workers keep both cores busy.
  thread_ = std::thread([this] {
    NameThisThread("history-pool");
    Refill();
  });
}

void HistoryChunkPool::Stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void* HistoryChunkPool::Take() {
  // Never wait: a simulation worker must not sit behind the refill thread's hold of the lock
  // (it may be preempted holding it while the workers keep both cores busy). Busy counts as
  // empty.
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || ready_.empty()) return nullptr;
  void* p = ready_.back();
  ready_.pop_back();
  ++taken_;
  if (ready_.size() < reserve_ / 2) wake_.notify_one();
  return p;
}

size_t HistoryChunkPool::ready() const {
  std::lock_guard lock(mutex_);
  return ready_.size();
}

uint64_t HistoryChunkPool::taken() const {
  std::lock_guard lock(mutex_);
  return taken_;
}

void HistoryChunkPool::Refill() {
  const size_t bytes = ChunkBytes();
  std::unique_lock lock(mutex_);
  while (!stop_) {
    while (!stop_ && ready_.size() < reserve_) {
      lock.unlock();
      // Fault every page in here, off the simulation workers (what the ring writes later is
      // then a plain store to resident memory).
      void* p = ::operator new(bytes);
      auto* touch = static_cast<volatile unsigned char*>(p);
      for (size_t off = 0; off < bytes; off += kPageBytes) touch[off] = 0;
      touch[bytes - 1] = 0;
      lock.lock();
      ready_.push_back(p);
    }
    wake_.wait(lock, [&] { return stop_ || ready_.size() < reserve_ / 2; });
  }
}

}  // namespace shiptwin::server
