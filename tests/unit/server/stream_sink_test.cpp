// server/stream_sink: the per-connection queue policy — order kept across kinds, newest
// telemetry wins when full (drops counted locally and globally), events kept, one wake per
// idle -> busy transition, close after the queued items, resume discards, capacity growth, and
// frames shared (not copied) between subscribers.
#include "server/stream_sink.h"

#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace shiptwin::server {
namespace {

SharedText T(const std::string& s) { return std::make_shared<const std::string>(s); }

std::vector<std::string> Drain(StreamSink& sink) {
  std::vector<std::string> out;
  StreamItem item;
  while (sink.Pop(item)) {
    if (item.kind == StreamItem::Kind::kClose) {
      out.push_back("close:" + std::to_string(item.close_code));
    } else if (item.kind == StreamItem::Kind::kReplay) {
      out.push_back("replay:" + std::to_string(item.twin_uid));
    } else {
      out.push_back(*item.text);
    }
  }
  return out;
}

TEST(StreamSink, KeepsPushOrderAcrossKinds) {
  StreamSink sink;
  sink.PushControl(T("hello"));
  sink.PushTelemetry(T("f1"), 1, 1);
  sink.PushControl(T("event"));
  sink.PushTelemetry(T("f2"), 1, 2);
  sink.PushReplayMarker(7);
  EXPECT_EQ(Drain(sink), (std::vector<std::string>{"hello", "f1", "event", "f2", "replay:7"}));
}

TEST(StreamSink, NewestTelemetryWinsAndEventsAreKept) {
  std::atomic<uint64_t> global{0};
  StreamSink sink(&global);
  sink.PushControl(T("event-a"));
  for (int i = 0; i < 100; ++i) sink.PushTelemetry(T("f" + std::to_string(i)), 1, i);
  sink.PushControl(T("event-b"));
  EXPECT_EQ(sink.dropped(), 100u - StreamSink::kCapacity);
  EXPECT_EQ(global.load(), 100u - StreamSink::kCapacity);
  auto got = Drain(sink);
  ASSERT_EQ(got.size(), StreamSink::kCapacity + 2);
  EXPECT_EQ(got.front(), "event-a");
  EXPECT_EQ(got[1], "f" + std::to_string(100 - StreamSink::kCapacity));  // oldest kept
  EXPECT_EQ(got[got.size() - 2], "f99");                                 // newest
  EXPECT_EQ(got.back(), "event-b");
}

TEST(StreamSink, WakesOncePerIdleToBusyTransition) {
  StreamSink sink;
  int wakes = 0;
  sink.SetWaker([&] { ++wakes; });
  sink.PushTelemetry(T("a"), 1, 1);
  sink.PushTelemetry(T("b"), 1, 2);
  sink.PushControl(T("c"));
  EXPECT_EQ(wakes, 1);  // the consumer has not popped yet: still busy
  StreamItem item;
  while (sink.Pop(item)) {
  }
  EXPECT_EQ(wakes, 1);
  sink.PushTelemetry(T("d"), 1, 3);  // idle again -> one wake
  EXPECT_EQ(wakes, 2);
  sink.Detach();
  sink.PushTelemetry(T("e"), 1, 4);
  EXPECT_EQ(wakes, 2);
  EXPECT_EQ(sink.queued(), 0u);
}

TEST(StreamSink, CloseComesAfterQueuedItemsAndEndsTheStream) {
  StreamSink sink;
  sink.PushControl(T("deleted"));
  sink.PushClose(1000);
  sink.PushTelemetry(T("late"), 1, 9);  // ignored after close
  EXPECT_EQ(Drain(sink), (std::vector<std::string>{"deleted", "close:1000"}));
  StreamItem item;
  EXPECT_FALSE(sink.Pop(item));  // the close is handed out once
  EXPECT_TRUE(sink.closing());
}

TEST(StreamSink, ShutdownCloseDiscardsTelemetryButKeepsEvents) {
  StreamSink sink;
  sink.PushTelemetry(T("f1"), 1, 1);
  sink.PushControl(T("event"));
  sink.PushTelemetry(T("f2"), 1, 2);
  sink.PushClose(1001, true);
  EXPECT_EQ(Drain(sink), (std::vector<std::string>{"event", "close:1001"}));
}

TEST(StreamSink, DiscardTelemetryRemovesOnlyThatTwinUpToSeq) {
  StreamSink sink;
  sink.PushTelemetry(T("a1"), 1, 1);
  sink.PushTelemetry(T("b1"), 2, 1);
  sink.PushTelemetry(T("a2"), 1, 2);
  sink.PushTelemetry(T("a3"), 1, 3);
  sink.DiscardTelemetry(1, 2);
  EXPECT_EQ(Drain(sink), (std::vector<std::string>{"b1", "a3"}));
}

TEST(StreamSink, CapacityGrowsForFleetStreams) {
  StreamSink sink;
  sink.PushTelemetry(T("first"), 1, 1);
  sink.SetCapacity(300, 300);
  for (int i = 0; i < 250; ++i) sink.PushTelemetry(T("x"), 2, i);
  EXPECT_EQ(sink.dropped(), 0u);
  EXPECT_EQ(Drain(sink).front(), "first");
}

TEST(StreamSink, FramesAreSharedNotCopied) {
  StreamSink a, b;
  SharedText frame = T("one serialisation");
  a.PushTelemetry(frame, 1, 1);
  b.PushTelemetry(frame, 1, 1);
  EXPECT_EQ(frame.use_count(), 3);
  StreamItem item;
  ASSERT_TRUE(a.Pop(item));
  EXPECT_EQ(item.text.get(), frame.get());
}

TEST(StreamSink, ProducersOnManyThreadsLoseNothingBelowCapacity) {
  StreamSink sink;
  sink.SetCapacity(4000, 64);
  std::vector<std::thread> producers;
  for (int t = 0; t < 4; ++t) {
    producers.emplace_back([&sink, t] {
      for (int i = 0; i < 1000; ++i) sink.PushTelemetry(T("x"), static_cast<uint64_t>(t), i);
    });
  }
  for (auto& p : producers) p.join();
  EXPECT_EQ(Drain(sink).size(), 4000u);
  EXPECT_EQ(sink.dropped(), 0u);
}

}  // namespace
}  // namespace shiptwin::server
