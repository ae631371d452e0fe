// server/twin_entry PublishTelemetry: one serialisation per format per frame, shared by every
// subscriber in that format (JSON sinks get the JSON text, byte for byte the api's frame; binary
// sinks the binary frame of the same sample), strides and resume points applied per subscriber
// whatever the format, and a JSON-only twin never sees a binary frame. The event log's ring.
#include "server/twin_entry.h"

#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "api/telemetry_binary.h"
#include "api/views.h"

namespace shiptwin::server {
namespace {

api::TwinSpec Spec(const std::string& id) {
  api::TwinSpec s;
  s.id = id;
  s.name = id;
  s.id_given = s.name_given = s.seed_given = true;
  s.config.seed = 3;
  return s;
}

std::shared_ptr<StreamSink> Sink(api::StreamFormat format) {
  return std::make_shared<StreamSink>(nullptr, format);
}

// Steps the twin to its next telemetry frame and publishes it; returns the published sample.
core::TelemetrySample PublishNext(TwinEntry& e, int64_t wall, ServerMetrics& metrics) {
  while (!e.twin.Step().telemetry_due) {
  }
  PublishTelemetry(e, wall, metrics);
  return e.twin.Telemetry();
}

std::vector<StreamItem> Drain(StreamSink& sink) {
  std::vector<StreamItem> out;
  StreamItem item;
  while (sink.Pop(item)) out.push_back(item);
  return out;
}

TEST(PublishTelemetry, OneSerialisationPerFormatSharedByItsSubscribers) {
  const api::TwinSpec spec = Spec("twin-a");
  TwinEntry e(7, spec, core::Twin(spec.config), 100);
  auto json1 = Sink(api::StreamFormat::kJson), json2 = Sink(api::StreamFormat::kJson);
  auto bin1 = Sink(api::StreamFormat::kBinary), bin2 = Sink(api::StreamFormat::kBinary);
  auto bin_half = Sink(api::StreamFormat::kBinary);  // 5 Hz of a 10 Hz twin: even seqs
  auto bin_late = Sink(api::StreamFormat::kBinary);  // resumed: nothing below seq 3
  e.subscribers.push_back({json1, 0, 0, false});
  e.subscribers.push_back({bin1, 0, 0, false});
  e.subscribers.push_back({json2, 0, 0, false});
  e.subscribers.push_back({bin2, 0, 0, false});
  e.subscribers.push_back({bin_half, 5, 0, false});
  e.subscribers.push_back({bin_late, 0, 3, false});
  ServerMetrics metrics;
  std::map<uint64_t, core::TelemetrySample> samples;
  for (int i = 0; i < 4; ++i) {
    const int64_t wall = 1'700'000'000'000'000'000 + i * 100'000'000;
    const core::TelemetrySample s = PublishNext(e, wall, metrics);
    samples[s.seq] = s;
  }
  ASSERT_EQ(samples.size(), 4u);
  EXPECT_EQ(metrics.telemetry_frames_total.load(), 4u);

  const auto j1 = Drain(*json1), j2 = Drain(*json2), b1 = Drain(*bin1), b2 = Drain(*bin2);
  ASSERT_EQ(j1.size(), 4u);
  ASSERT_EQ(j2.size(), 4u);
  ASSERT_EQ(b1.size(), 4u);
  ASSERT_EQ(b2.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(j1[i].kind, StreamItem::Kind::kTelemetry);
    EXPECT_EQ(j1[i].text.get(), j2[i].text.get()) << "JSON frame not shared";
    EXPECT_EQ(b1[i].text.get(), b2[i].text.get()) << "binary frame not shared";
    EXPECT_NE(j1[i].text.get(), b1[i].text.get());
    EXPECT_EQ(j1[i].seq, b1[i].seq);
    const core::TelemetrySample& s = samples.at(j1[i].seq);
    const int64_t wall = 1'700'000'000'000'000'000 + static_cast<int64_t>(i) * 100'000'000;
    // JSON subscribers get exactly the api's JSON frame, binary ones the binary frame.
    EXPECT_EQ(*j1[i].text, api::TelemetryFrameJson("twin-a", s, wall));
    EXPECT_EQ(*b1[i].text, api::TelemetryFrameBinary("twin-a", s, wall));
    const auto d = api::DecodeTelemetryFrameBinary(*b1[i].text);
    ASSERT_TRUE(d);
    EXPECT_EQ(d->twin, "twin-a");
    EXPECT_EQ(d->seq, s.seq);
    EXPECT_EQ(d->tick_wall_unix_ns, wall);
  }
  for (const StreamItem& item : Drain(*bin_half)) {
    EXPECT_EQ(item.seq % 2, 0u);
    EXPECT_EQ(item.text.get(), b1[item.seq - b1[0].seq].text.get());
  }
  const auto late = Drain(*bin_late);
  ASSERT_FALSE(late.empty());
  for (const StreamItem& item : late) EXPECT_GE(item.seq, 3u);
  EXPECT_EQ(late.size(), static_cast<size_t>(samples.rbegin()->first - 3 + 1));
}

TEST(PublishTelemetry, AJsonOnlyTwinSendsOnlyJson) {
  const api::TwinSpec spec = Spec("twin-b");
  TwinEntry e(8, spec, core::Twin(spec.config), 100);
  auto a = Sink(api::StreamFormat::kJson), b = Sink(api::StreamFormat::kJson);
  e.subscribers.push_back({a, 0, 0, false});
  e.subscribers.push_back({b, 0, 0, false});
  ServerMetrics metrics;
  for (int i = 0; i < 3; ++i) PublishNext(e, 1, metrics);
  for (auto* sink : {a.get(), b.get()}) {
    const auto items = Drain(*sink);
    ASSERT_EQ(items.size(), 3u);
    for (const StreamItem& item : items) {
      ASSERT_FALSE(item.text->empty());
      EXPECT_EQ(item.text->front(), '{');
      EXPECT_FALSE(api::DecodeTelemetryFrameBinary(*item.text));
    }
  }
}

TEST(PublishTelemetry, ABinaryOnlyTwinSendsOnlyBinary) {
  const api::TwinSpec spec = Spec("twin-c");
  TwinEntry e(9, spec, core::Twin(spec.config), 100);
  auto a = Sink(api::StreamFormat::kBinary);
  e.subscribers.push_back({a, 0, 0, false});
  ServerMetrics metrics;
  for (int i = 0; i < 3; ++i) PublishNext(e, 1, metrics);
  const auto items = Drain(*a);
  ASSERT_EQ(items.size(), 3u);
  for (const StreamItem& item : items) {
    const auto d = api::DecodeTelemetryFrameBinary(*item.text);
    ASSERT_TRUE(d);
    EXPECT_EQ(d->seq, item.seq);
  }
}

// The event log keeps the newest kEventLogCapacity events oldest first, like the deque it
// replaced: checked against a std::deque oracle at every push, through growth and many laps.
TEST(EventLog, KeepsTheNewestEventsOldestFirst) {
  EventLog log;
  EXPECT_TRUE(log.empty());
  std::deque<uint64_t> oracle;
  for (uint64_t id = 1; id <= 3 * kEventLogCapacity + 7; ++id) {
    log.push_back({id, std::make_shared<const std::string>(std::to_string(id))});
    oracle.push_back(id);
    if (oracle.size() > kEventLogCapacity) oracle.pop_front();
    ASSERT_EQ(log.size(), oracle.size());
    ASSERT_EQ(log.front().event_id, oracle.front());
    ASSERT_EQ(log.back().event_id, id);
    if (id % 97 == 0 || id < 40) {
      size_t i = 0;
      for (const EventRecord& r : log) {
        ASSERT_EQ(r.event_id, oracle[i]) << id;
        ASSERT_EQ(*r.json, std::to_string(oracle[i]));
        ASSERT_EQ(log[i].event_id, oracle[i]);
        ++i;
      }
      ASSERT_EQ(i, oracle.size());
    }
  }
}

}  // namespace
}  // namespace shiptwin::server
