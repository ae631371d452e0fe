// server/wake.h: waking a connection from a simulation thread allocates nothing. A global
// operator new counter watches a producer thread post 1000 wakes to an io_context run by another
// thread, exactly as StreamSink's waker does (one outstanding wake at a time); then a fan-out of
// one shared frame to many sinks, also allocation-free; and frames made in the frame pool's
// recycled buffers, released on another thread, cost no allocation once the pool is warm.
#include "server/wake.h"

#include <atomic>
#include <thread>

#include <gtest/gtest.h>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>

#include "server/frame_pool.h"
#include "server/stream_sink.h"

// Defined in alloc_counter.cpp (its own translation unit, so the compiler sees no mismatch
// between the replaced operators and their callers here).
extern std::atomic<bool> g_counting;
extern std::atomic<uint64_t> g_allocations;
extern thread_local bool t_watched;

namespace shiptwin::server {
namespace {

namespace net = boost::asio;

TEST(Wake, PostingFromAWorkerThreadDoesNotAllocate) {
  net::io_context ioc;
  auto guard = net::make_work_guard(ioc);
  std::thread io([&] { ioc.run(); });
  WakeSlot slot;
  std::atomic<int> handled{0};
  auto post_one = [&] {
    net::post(ioc.get_executor(), SlotHandler(&slot, [&handled] { handled.fetch_add(1); }));
  };
  std::thread producer([&] {
    t_watched = true;
    post_one();  // warm-up
    while (handled.load() < 1) std::this_thread::yield();
    g_counting = true;
    for (int i = 0; i < 1000; ++i) {
      const int before = handled.load();
      post_one();
      while (handled.load() == before) std::this_thread::yield();  // one wake outstanding
    }
    g_counting = false;
  });
  producer.join();
  guard.reset();
  io.join();
  EXPECT_EQ(handled.load(), 1001);
  EXPECT_EQ(g_allocations.load(), 0u);
  EXPECT_FALSE(slot.in_use());
}

// The control experiment: the counter does see the allocations of a plain post from a thread
// that is not running the io_context.
TEST(Wake, APlainPostFromAWorkerThreadAllocates) {
  net::io_context ioc;
  auto guard = net::make_work_guard(ioc);
  std::thread io([&] { ioc.run(); });
  std::atomic<int> handled{0};
  g_allocations = 0;
  std::thread producer([&] {
    t_watched = true;
    g_counting = true;
    for (int i = 0; i < 10; ++i) {
      const int before = handled.load();
      net::post(ioc.get_executor(), [&handled] { handled.fetch_add(1); });
      while (handled.load() == before) std::this_thread::yield();
    }
    g_counting = false;
  });
  producer.join();
  guard.reset();
  io.join();
  EXPECT_GE(g_allocations.load(), 10u);
}

TEST(Wake, FallsBackToTheHeapWhenTheSlotIsBusy) {
  net::io_context ioc;
  WakeSlot slot;
  int handled = 0;
  // Two outstanding posts: the second cannot use the slot and must still work.
  net::post(ioc.get_executor(), SlotHandler(&slot, [&] { ++handled; }));
  EXPECT_TRUE(slot.in_use());
  net::post(ioc.get_executor(), SlotHandler(&slot, [&] { ++handled; }));
  ioc.run();
  EXPECT_EQ(handled, 2);
  EXPECT_FALSE(slot.in_use());
}

TEST(Wake, FanOutOfOneFrameToManySinksDoesNotAllocate) {
  std::vector<std::shared_ptr<StreamSink>> sinks;
  for (int i = 0; i < 50; ++i) sinks.push_back(std::make_shared<StreamSink>());
  auto frame = std::make_shared<const std::string>("{\"type\":\"telemetry\"}");
  g_allocations = 0;
  t_watched = true;
  g_counting = true;
  for (int k = 0; k < 200; ++k) {
    for (auto& s : sinks) s->PushTelemetry(frame, 1, static_cast<uint64_t>(k));
  }
  g_counting = false;
  t_watched = false;
  EXPECT_EQ(g_allocations.load(), 0u);
  EXPECT_EQ(sinks[0]->dropped(), 200u - StreamSink::kCapacity);
}

// A per-twin stream in miniature: a producer thread makes each frame (writing ~1.1 KB into it)
// and hands it to a sink; a consumer thread pops and releases it, as the I/O thread does after
// the write. After a warm-up the producer allocates nothing, and every frame has its own text.
TEST(FramePool, FramesReleasedOnAnotherThreadAreRecycled) {
  FramePool& pool = FramePool::Shared();
  auto sink = std::make_shared<StreamSink>();
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> popped{0}, wrong{0};
  std::thread consumer([&] {
    StreamItem item;
    while (!stop.load() || sink->queued() > 0) {
      if (!sink->Pop(item)) {
        std::this_thread::yield();
        continue;
      }
      const std::string expected = "frame " + std::to_string(item.seq);
      if (item.text->compare(0, expected.size(), expected) != 0 || item.text->size() != 1100) {
        wrong.fetch_add(1);
      }
      item.text.reset();  // the last reference: back to the pool, on this thread
      popped.fetch_add(1);
    }
  });
  auto make = [&](uint64_t seq) {
    return pool.Make([seq](std::string& out) {
      out += "frame " + std::to_string(seq);
      out.resize(1100, 'x');
    });
  };
  // Up to 8 frames in flight; the warm-up leaves that many strings and blocks in the pool.
  auto run = [&](uint64_t from, uint64_t to) {
    for (uint64_t seq = from; seq < to; ++seq) {
      while (popped.load() + 8 <= seq) std::this_thread::yield();
      sink->PushTelemetry(make(seq), 1, seq);  // (the label fits the small-string buffer)
    }
    while (popped.load() < to) std::this_thread::yield();
  };
  run(0, 200);
  g_allocations = 0;
  t_watched = true;
  g_counting = true;
  run(200, 2200);
  g_counting = false;
  t_watched = false;
  stop = true;
  consumer.join();
  EXPECT_EQ(g_allocations.load(), 0u);
  EXPECT_EQ(wrong.load(), 0u);
  EXPECT_EQ(popped.load(), 2200u);
  EXPECT_GT(pool.free_strings(), 0u);
  EXPECT_GT(pool.free_blocks(), 0u);
}

}  // namespace
}  // namespace shiptwin::server
