// The server's side of measured twins without sockets: the clock offset's window minimum, the
// feed's noise and ship clock, and the bounded label set of the measurement counters.
#include "server/measured.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "server/prometheus.h"

namespace shiptwin::server {
namespace {

TEST(ClockOffset, IsZeroUntilATimedItemThenTheWindowMinimum) {
  ClockOffset c;
  EXPECT_FALSE(c.known());
  EXPECT_EQ(c.offset_s(), 0.0);
  // Items sampled at ship time t arrive 0.2-0.5 s later on a server clock 1000 s ahead.
  const double delays[] = {0.5, 0.2, 0.4, 0.3};
  for (int k = 0; k < 4; ++k) c.Observe(1000.0 + 10.0 * k + delays[k], 10.0 * k);
  EXPECT_TRUE(c.known());
  EXPECT_DOUBLE_EQ(c.offset_s(), 1000.2);
}

TEST(ClockOffset, ForgetsWhatIsOlderThanTheWindow) {
  for (double shift : {-3.0, 0.0, 7.5}) {  // the ship's clock steps (a GPS fix, a restart)
    ClockOffset c;
    c.Observe(5000.0, 100.0);  // offset 4900
    for (int k = 1; k <= 100; ++k) {
      const double arrival = 5000.0 + k;
      c.Observe(arrival, 100.0 + k - shift + 0.25);
    }
    // 100 s later the first item's offset has left the window: the new one is seen.
    EXPECT_NEAR(c.offset_s(), 4900.0 + shift - 0.25, 1e-9) << shift;
  }
}

TEST(ClockOffset, IgnoresNonFiniteTimes) {
  ClockOffset c;
  c.Observe(std::nan(""), 1.0);
  c.Observe(10.0, std::numeric_limits<double>::infinity());
  EXPECT_FALSE(c.known());
}

TEST(StampShipTime, SubtractsTheOffsetAndTheLatency) {
  MeasuredLink link;
  core::SensorConfig sensors;
  sensors.nmea_latency_s = 0.3;
  const int64_t arrival_ns = 1'700'000'000'000'000'000;
  // No timed item yet: Unix time minus the latency.
  EXPECT_NEAR(StampShipTime(link, sensors, arrival_ns), 1.7e9 - 0.3, 1e-6);
  link.clock.Observe(1.7e9 - 1.0, 500.0);
  EXPECT_NEAR(StampShipTime(link, sensors, arrival_ns), 501.0 - 0.3, 1e-6);
}

core::TelemetrySample Sample(double t) {
  core::TelemetrySample s;
  s.t_s = t;
  s.phi_rad = 0.05;
  s.psi_rad = 1.0;
  s.u_mps = 7.0;
  return s;
}

TEST(FeedHub, SameSeedSameNoiseAndTheSigmasAreTheFollowers) {
  core::SensorConfig sensors;
  auto run = [&](uint64_t seed) {
    FeedHub hub;
    hub.Follow("f", "src", sensors, seed);
    for (int k = 0; k < 200; ++k) hub.Offer("src", Sample(0.1 * k));
    FeedHub::Inbox inbox;
    EXPECT_TRUE(hub.Drain("f", inbox));
    return inbox.items;
  };
  const auto a = run(9), b = run(9), c = run(10);
  ASSERT_EQ(a.size(), 200u);
  double sum2 = 0;
  bool differs = false;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].phi_rad, b[i].phi_rad);
    EXPECT_EQ(a[i].t_s, 0.1 * static_cast<double>(i));
    differs |= a[i].phi_rad != c[i].phi_rad;
    sum2 += (a[i].phi_rad - 0.05) * (a[i].phi_rad - 0.05);
  }
  EXPECT_TRUE(differs);
  const double sd = std::sqrt(sum2 / static_cast<double>(a.size()));
  EXPECT_GT(sd, 0.7 * sensors.phi_sigma_rad);
  EXPECT_LT(sd, 1.3 * sensors.phi_sigma_rad);
}

TEST(FeedHub, AResetSourceKeepsTheFollowersClockGoing) {
  FeedHub hub;
  hub.Follow("f", "src", core::SensorConfig{}, 1);
  for (int k = 0; k < 10; ++k) hub.Offer("src", Sample(5.0 + 0.1 * k));
  for (int k = 0; k < 10; ++k) hub.Offer("src", Sample(0.1 * k));  // reset: t_s from 0 again
  FeedHub::Inbox inbox;
  ASSERT_TRUE(hub.Drain("f", inbox));
  ASSERT_EQ(inbox.items.size(), 20u);
  for (size_t i = 1; i < inbox.items.size(); ++i) {
    EXPECT_GT(inbox.items[i].t_s, inbox.items[i - 1].t_s) << i;
  }
  EXPECT_NEAR(inbox.items[10].t_s - inbox.items[9].t_s, 0.1, 1e-9);
}

TEST(FeedHub, BoundsTheInboxAndReportsAStoppedSource) {
  FeedHub hub;
  hub.Follow("f", "src", core::SensorConfig{}, 1);
  EXPECT_TRUE(hub.any());
  const size_t sent = FeedHub::kInboxCapacity + 37;
  for (size_t k = 0; k < sent; ++k) hub.Offer("src", Sample(0.1 * static_cast<double>(k)));
  hub.Forget("src");  // the source deleted
  FeedHub::Inbox inbox;
  ASSERT_TRUE(hub.Drain("f", inbox));
  EXPECT_EQ(inbox.items.size(), FeedHub::kInboxCapacity);
  EXPECT_EQ(inbox.dropped, 37u);
  EXPECT_TRUE(inbox.source_stopped);
  hub.Forget("f");
  EXPECT_FALSE(hub.any());
  EXPECT_FALSE(hub.Drain("f", inbox));
}

TEST(MeasurementCounters, EveryReasonIsRegisteredAndUnknownOnesCountAsOther) {
  MeasurementCounters c;
  for (const char* r : {"out_of_order", "duplicate", "not_measured", "paused", "other"}) {
    EXPECT_NE(std::find(c.reasons().begin(), c.reasons().end(), r), c.reasons().end()) << r;
  }
  const size_t n = c.reasons().size();
  c.Rejected("a reason nobody registered", 3);
  c.Rejected("duplicate");
  EXPECT_EQ(c.reasons().size(), n);
  EXPECT_EQ(c.rejected("other"), 3u);
  EXPECT_EQ(c.rejected("duplicate"), 1u);
  ServerMetrics m;
  m.measurements.Accepted(static_cast<size_t>(MeasurePath::kFeed), 5);
  const std::string text = m.Render({}, true, "test");
  EXPECT_NE(text.find("shiptwin_measurements_accepted_total{path=\"feed\"} 5"), std::string::npos);
  EXPECT_NE(text.find("shiptwin_measurements_rejected_total{reason=\"duplicate\"} 0"),
            std::string::npos);
  EXPECT_NE(text.find("shiptwin_measured_twins{tracking=\"stale\"} 0"), std::string::npos);
}

}  // namespace
}  // namespace shiptwin::server
