#include "core/metrics.h"

#include <gtest/gtest.h>

#include <cmath>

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

}  // namespace
}  // namespace shiptwin::core
