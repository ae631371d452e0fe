// server/history_ring: bounded, oldest overwritten, chunks allocated on first use, replay by
// seq (with strides), last_s windows that stop at a reset, capacity changes; the pool of
// pre-faulted chunks the rings take from.
#include "server/history_ring.h"

#include <chrono>
#include <optional>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace shiptwin::server {
namespace {

core::TelemetrySample Sample(uint64_t seq, double t) {
  core::TelemetrySample s;
  s.seq = seq;
  s.t_s = t;
  s.phi_rad = 0.001 * static_cast<double>(seq);
  return s;
}

TEST(HistoryRing, CapacityFromHistoryAndRate) {
  EXPECT_EQ(HistoryCapacity(300, 10), 3000u);
  EXPECT_EQ(HistoryCapacity(300, 50), 15000u);
  EXPECT_EQ(HistoryCapacity(0.05, 10), 1u);
  EXPECT_EQ(HistoryCapacity(1.25, 10), 13u);
  EXPECT_EQ(HistoryCapacity(0, 10), 0u);  // --history-s 0
}

TEST(HistoryRing, ZeroCapacityHoldsNothing) {
  HistoryRing ring(0);
  for (uint64_t i = 1; i <= 300; ++i) ring.Push(Sample(i, 0.1 * static_cast<double>(i)), 100);
  EXPECT_TRUE(ring.empty());
  EXPECT_EQ(ring.allocated_bytes(), 0u);
  EXPECT_TRUE(ring.Since(0).empty());
  EXPECT_TRUE(ring.Last(10).empty());
  EXPECT_EQ(ring.IndexOfSeq(5), 0u);  // == size(): not held
  ring.Resize(0);
  ring.Clear();
  EXPECT_TRUE(ring.empty());
}

// Pages: at most `limit` records; following the cursor (the last seq of a page) gives every
// record of the window once, in order, whatever the page size; an old cursor starts at the
// oldest record held; `more` is false on the last page.
TEST(HistoryRing, PagesCoverTheWindowOnceInOrder) {
  HistoryRing ring(1000);
  for (uint64_t i = 1; i <= 2500; ++i) ring.Push(Sample(i, 0.1 * static_cast<double>(i)), 100);
  for (size_t limit : {1u, 7u, 333u, 1000u, 5000u}) {
    std::vector<uint64_t> seqs;
    bool more = true;
    std::optional<uint64_t> after;
    size_t pages = 0;
    while (more) {
      auto page = ring.Page(after, 50.0, limit, more);  // the last 50 s: 501 records
      ASSERT_LE(page.size(), limit);
      ASSERT_TRUE(!page.empty() || !more);
      for (const auto& r : page) seqs.push_back(r.sample.seq);
      if (!page.empty()) after = page.back().sample.seq;
      ASSERT_LT(++pages, 1000u);
    }
    ASSERT_EQ(seqs.size(), 501u) << limit;
    for (size_t k = 0; k < seqs.size(); ++k) EXPECT_EQ(seqs[k], 2000 + k) << limit;
  }
  bool more = false;
  auto first = ring.Page(std::optional<uint64_t>(3), 1.0, 10, more);  // older than the ring
  ASSERT_EQ(first.size(), 10u);
  EXPECT_EQ(first.front().sample.seq, 1501u);
  EXPECT_TRUE(more);
  auto none = ring.Page(std::optional<uint64_t>(2500), 1.0, 10, more);  // the newest: nothing after
  EXPECT_TRUE(none.empty());
  EXPECT_FALSE(more);
  none = ring.Page(std::optional<uint64_t>(99999), 1.0, 10, more);  // a future seq
  EXPECT_TRUE(none.empty());
  EXPECT_FALSE(more);
}

TEST(HistoryRing, KeepsTheNewestAndAllocatesLazily) {
  HistoryRing ring(1000);
  EXPECT_EQ(ring.allocated_bytes(), 0u);
  for (uint64_t i = 1; i <= 10; ++i) ring.Push(Sample(i, 0.1 * static_cast<double>(i)), 100 + i);
  EXPECT_EQ(ring.size(), 10u);
  // Only the first chunk exists after 10 frames.
  EXPECT_EQ(ring.allocated_bytes(), HistoryRing::kChunkRecords * sizeof(HistoryRecord));
  for (uint64_t i = 11; i <= 2500; ++i) ring.Push(Sample(i, 0.1 * static_cast<double>(i)), 100 + i);
  EXPECT_EQ(ring.size(), 1000u);
  EXPECT_EQ(ring.at(0).sample.seq, 1501u);
  EXPECT_EQ(ring.newest().sample.seq, 2500u);
  EXPECT_EQ(ring.newest().wall_unix_ns, 2600);
  EXPECT_LE(ring.allocated_bytes(), (1000 / HistoryRing::kChunkRecords + 1) *
                                        HistoryRing::kChunkRecords * sizeof(HistoryRecord));
  EXPECT_EQ(ring.IndexOfSeq(1501), 0u);
  EXPECT_EQ(ring.IndexOfSeq(2000), 499u);
  EXPECT_EQ(ring.IndexOfSeq(1500), ring.size());
}

TEST(HistoryRing, SinceReplaysAfterASeqWithStrides) {
  HistoryRing ring(100);
  for (uint64_t i = 1; i <= 150; ++i) ring.Push(Sample(i, static_cast<double>(i)), 0);
  auto all = ring.Since(140);
  ASSERT_EQ(all.size(), 10u);
  EXPECT_EQ(all.front().sample.seq, 141u);
  EXPECT_EQ(all.back().sample.seq, 150u);
  // Older than held: everything held.
  EXPECT_EQ(ring.Since(3).size(), 100u);
  EXPECT_EQ(ring.Since(3).front().sample.seq, 51u);
  EXPECT_TRUE(ring.Since(150).empty());
  EXPECT_TRUE(ring.Since(1000).empty());
  auto strided = ring.Since(130, 5);
  ASSERT_EQ(strided.size(), 4u);
  EXPECT_EQ(strided[0].sample.seq, 135u);
  EXPECT_EQ(strided[3].sample.seq, 150u);
}

TEST(HistoryRing, LastStopsAtAReset) {
  HistoryRing ring(100);
  for (uint64_t i = 1; i <= 30; ++i) ring.Push(Sample(i, 0.1 * static_cast<double>(i)), 0);
  auto last = ring.Last(1.0);
  ASSERT_EQ(last.size(), 11u);  // t 2.0 .. 3.0
  EXPECT_DOUBLE_EQ(last.front().sample.t_s, 2.0);
  EXPECT_DOUBLE_EQ(last.back().sample.t_s, 3.0);
  // A reset: t goes back to 0 while seq keeps counting.
  for (uint64_t i = 31; i <= 35; ++i) ring.Push(Sample(i, 0.1 * static_cast<double>(i - 30)), 0);
  last = ring.Last(10.0);
  ASSERT_EQ(last.size(), 5u);
  EXPECT_EQ(last.front().sample.seq, 31u);
}

TEST(HistoryRing, ResizeKeepsTheNewest) {
  HistoryRing ring(10);
  for (uint64_t i = 1; i <= 10; ++i) ring.Push(Sample(i, static_cast<double>(i)), 0);
  ring.Resize(4);
  ASSERT_EQ(ring.size(), 4u);
  EXPECT_EQ(ring.at(0).sample.seq, 7u);
  ring.Resize(20);
  EXPECT_EQ(ring.size(), 4u);
  ring.Push(Sample(11, 11), 0);
  EXPECT_EQ(ring.newest().sample.seq, 11u);
  EXPECT_EQ(ring.capacity(), 20u);
}

// Waits (bounded) until the pool's thread has `n` chunks ready.
bool ReadyWithin(const HistoryChunkPool& pool, size_t n) {
  for (int i = 0; i < 2000 && pool.ready() < n; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return pool.ready() >= n;
}

TEST(HistoryChunkPool, RingsTakeReadyChunksAndTheThreadRefills) {
  {
    HistoryChunkPool pool(4);
    EXPECT_EQ(pool.Take(), nullptr);  // not started: nothing ready
    pool.Start();
    ASSERT_TRUE(ReadyWithin(pool, 4));
    HistoryChunkPool::Install(&pool);
    EXPECT_EQ(HistoryChunkPool::Installed(), &pool);
    HistoryRing ring(3 * HistoryRing::kChunkRecords);
    const uint64_t n = 2 * HistoryRing::kChunkRecords + 1;  // three chunks
    for (uint64_t i = 1; i <= n; ++i) ring.Push(Sample(i, 0.1 * static_cast<double>(i)), 100);
    EXPECT_EQ(pool.taken(), 3u);
    EXPECT_EQ(ring.allocated_bytes(), 3 * HistoryChunkPool::ChunkBytes());
    for (uint64_t i = 1; i <= n; ++i) ASSERT_EQ(ring.at(i - 1).sample.seq, i);
    // Below half the reserve the thread fills it again.
    EXPECT_TRUE(ReadyWithin(pool, 4));
    pool.Stop();
    // A stopped pool still hands out what is ready, then nothing; the ring allocates its own.
    while (void* p = pool.Take()) ::operator delete(p);  // what a ring's chunk would do
    HistoryRing other(HistoryRing::kChunkRecords);
    other.Push(Sample(1, 0.1), 100);
    EXPECT_EQ(other.size(), 1u);
    EXPECT_EQ(other.at(0).sample.seq, 1u);
  }
  // The destroyed pool uninstalled itself.
  EXPECT_EQ(HistoryChunkPool::Installed(), nullptr);
}

TEST(HistoryChunkPool, ZeroReserveStartsNoThread) {
  HistoryChunkPool pool(0);
  pool.Start();
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(pool.ready(), 0u);
  EXPECT_EQ(pool.Take(), nullptr);
}

}  // namespace
}  // namespace shiptwin::server
