// server/wake.h: waking a connection from a simulation thread allocates nothing. A global
// operator new counter watches a producer thread post 1000 wakes to an io_context run by another
// thread, exactly as StreamSink's waker does (one outstanding wake at a time); then a fan-out of
// one shared frame to many sinks, also allocation-free.
#include "server/wake.h"

#include <atomic>
#include <thread>

#include <gtest/gtest.h>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>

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

}  // namespace
}  // namespace shiptwin::server
