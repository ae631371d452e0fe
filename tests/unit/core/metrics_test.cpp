#include "core/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <random>

namespace shiptwin::core {
namespace {

MetricsSample Sample(double phi, double phi_shadow) {
  return {phi, 2 * phi, phi_shadow, 2 * phi_shadow, 0.01, 100.0, 0.0, 0.0, false, true};
}

TEST(Metrics, RsrIsOneMinusRmsRatio) {
  EXPECT_DOUBLE_EQ(Rsr(1.0, 10.0), 90.0);
  EXPECT_DOUBLE_EQ(Rsr(0.0, 0.0), 0.0);
  MetricsTracker t;
  t.Configure(0.02, 60.0);
  for (int i = 0; i < 100; ++i) t.Add(Sample(i % 2 ? 0.1 : -0.1, i % 2 ? 1.0 : -1.0));
  const MetricsBlock b = t.SinceReset();
  EXPECT_NEAR(b.rms_roll_rad, 0.1, 1e-15);
  EXPECT_NEAR(b.rsr_roll_pct, 90.0, 1e-12);
  EXPECT_NEAR(b.rsr_roll_rate_pct, 90.0, 1e-12);
  EXPECT_NEAR(b.fin_rate_limited_pct, 100.0, 1e-12);
  EXPECT_NEAR(b.rudder_rate_limited_pct, 0.0, 1e-12);
  EXPECT_NEAR(b.duration_s, 2.0, 1e-12);
}

// GIVEN 120 s of large roll then 120 s of small roll, THEN the 60 s window sees only the small
// roll while the since-reset block sees both.
TEST(Metrics, WindowForgetsOldSamples) {
  MetricsTracker t;
  t.Configure(0.02, 60.0);
  for (int i = 0; i < 6000; ++i) t.Add(Sample(1.0, 1.0));
  for (int i = 0; i < 6000; ++i) t.Add(Sample(0.1, 1.0));
  EXPECT_NEAR(t.Window().rms_roll_rad, 0.1, 1e-12);
  EXPECT_NEAR(t.Window().duration_s, 60.0, 1.5);
  EXPECT_NEAR(t.SinceReset().rms_roll_rad, std::sqrt((1.0 + 0.01) / 2), 1e-12);
  t.Reset();
  EXPECT_EQ(t.SinceReset().duration_s, 0.0);
}

TEST(Metrics, WindowIsNeverEmptyAfterTheFirstTick) {
  MetricsTracker t;
  t.Configure(0.02, 60.0);
  t.Add(Sample(0.5, 1.0));
  EXPECT_NEAR(t.Window().rsr_roll_pct, 50.0, 1e-12);
}

TEST(Metrics, ContentsRoundTrip) {
  MetricsTracker t;
  t.Configure(0.02, 30.0);
  for (int i = 0; i < 4000; ++i) t.Add(Sample(0.01 * (i % 7), 0.1));
  const MetricsTracker copy = MetricsTracker::FromContents(t.contents());
  EXPECT_EQ(copy.Window().rms_roll_rad, t.Window().rms_roll_rad);
  EXPECT_EQ(copy.SinceReset().rms_roll_rad, t.SinceReset().rms_roll_rad);
  EXPECT_EQ(copy.contents().current, t.contents().current);
}

// The tracker keeps completed buckets without their tick count (docs/performance.md). Oracle: a
// deque of plain accumulators, one per whole bucket, merged newest first like the tracker. The
// window must be the same bit for bit at every tick, over several laps of the ring, with
// rate-limited ticks, and through a contents() -> FromContents round trip at any tick.
TEST(Metrics, WindowEqualsPlainAccumulatorsOverTheLastBuckets) {
  constexpr int kBucketTicks = 7;
  MetricsTracker t;
  t.Configure(0.02, 0.02 * kBucketTicks * (MetricsTracker::kWindowBuckets - 1));
  ASSERT_EQ(t.contents().bucket_ticks, uint64_t{kBucketTicks});
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  std::deque<MetricsAccumulator> done;
  MetricsAccumulator filling;
  for (int i = 0; i < kBucketTicks * MetricsTracker::kWindowBuckets * 3 + 3; ++i) {
    const MetricsSample s{n(rng), n(rng), n(rng), n(rng),       n(rng),
                          n(rng), n(rng), n(rng), n(rng) > 0.5, n(rng) > -0.5};
    t.Add(s);
    filling.Add(s);
    if (filling.count == kBucketTicks) {
      done.push_front(filling);
      if (done.size() > MetricsTracker::kWindowBuckets - 1) done.pop_back();
      filling = MetricsAccumulator{};
    }
    MetricsAccumulator acc = filling;
    if (!done.empty()) {
      acc = MetricsAccumulator{};
      for (const MetricsAccumulator& b : done) acc.Merge(b);
    }
    const MetricsBlock want = Summarise(acc, 0.02);
    const MetricsTracker copy = MetricsTracker::FromContents(t.contents());
    ASSERT_TRUE(t.contents().InRange());
    ASSERT_TRUE(t.contents().CountsConsistent()) << i;
    for (const MetricsBlock& got : {t.Window(), copy.Window()}) {
      ASSERT_EQ(got.rms_roll_rad, want.rms_roll_rad) << i;
      ASSERT_EQ(got.rms_roll_rate_shadow_rad_s, want.rms_roll_rate_shadow_rad_s) << i;
      ASSERT_EQ(got.rudder_max_rad, want.rudder_max_rad) << i;
      ASSERT_EQ(got.fin_force_rms_n, want.fin_force_rms_n) << i;
      ASSERT_EQ(got.heading_error_rms_rad, want.heading_error_rms_rad) << i;
      ASSERT_EQ(got.eta_max, want.eta_max) << i;
      ASSERT_EQ(got.rudder_rate_limited_pct, want.rudder_rate_limited_pct) << i;
      ASSERT_EQ(got.fin_rate_limited_pct, want.fin_rate_limited_pct) << i;
      ASSERT_EQ(got.duration_s, want.duration_s) << i;
    }
    const MetricsTracker::Contents a = t.contents(), b = copy.contents();
    for (size_t k = 0; k < a.buckets.size(); ++k) {
      ASSERT_EQ(a.buckets[k].count, b.buckets[k].count) << i << " " << k;
      ASSERT_EQ(a.buckets[k].sum_p2, b.buckets[k].sum_p2) << i << " " << k;
      ASSERT_EQ(a.buckets[k].fin_limited, b.buckets[k].fin_limited) << i << " " << k;
    }
  }
}

}  // namespace
}  // namespace shiptwin::core
