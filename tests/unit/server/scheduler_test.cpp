// server/scheduler with real worker threads: twins advance in real time scaled by time_scale on
// absolute deadlines, lateness is recorded, a twin that faults stops with its reason (event
// `faulted`) while the others carry on, and pause/resume re-anchors the schedule.
#include "server/scheduler.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "api/twin_codec.h"
#include "server/twin_registry.h"

namespace shiptwin::server {
namespace {

using namespace std::chrono_literals;

api::TwinSpec Spec(const std::string& id, double time_scale = 1.0) {
  api::TwinSpec s;
  s.id = id;
  s.name = id;
  s.id_given = s.name_given = s.seed_given = true;
  s.config.seed = 5;
  s.config.time_scale = time_scale;
  return s;
}

double TimeOf(TwinRegistry& r, const std::string& id) {
  double t = -1;
  r.WithTwin(id, [&](TwinEntry& e, Shard&) { t = e.twin.state().t_s; });
  return t;
}

// Sanitizer builds run the physics 10x slower: only orderings are asserted there.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kTimingAsserted = false;
#else
constexpr bool kTimingAsserted = true;
#endif

TEST(Scheduler, TwinsKeepRealTimeScaledByTimeScale) {
  ServerMetrics metrics;
  Scheduler scheduler(2, metrics);
  TwinRegistry registry(scheduler, metrics, {100, 10});
  scheduler.Start();
  ASSERT_TRUE(registry.Create(Spec("one"), TwinRegistry::CreateMode::kPost).ok());
  ASSERT_TRUE(registry.Create(Spec("four", 4.0), TwinRegistry::CreateMode::kPost).ok());
  const auto w0 = std::chrono::steady_clock::now();
  const double a0 = TimeOf(registry, "one"), b0 = TimeOf(registry, "four");
  std::this_thread::sleep_for(1500ms);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  const double a = TimeOf(registry, "one") - a0, b = TimeOf(registry, "four") - b0;
  scheduler.Stop();
  EXPECT_GT(a, 0);
  EXPECT_GT(b, a);
  if (kTimingAsserted) {
    EXPECT_NEAR(a / wall, 1.0, 0.05) << a << " s in " << wall << " s";
    EXPECT_NEAR(b / wall, 4.0, 0.2) << b << " s in " << wall << " s";
    EXPECT_EQ(metrics.tick_overruns_total.load(), 0u);
  }
  const auto lateness = metrics.tick_lateness.Read();
  EXPECT_GT(lateness.count, 300u);
  EXPECT_EQ(lateness.count, metrics.ticks_total.load());
  registry.WithTwin("one", [&](TwinEntry& e, Shard&) {
    if (kTimingAsserted) {
      EXPECT_NEAR(e.real_time_factor, 1.0, 0.05);
    }
    EXPECT_GT(e.history.size(), 10u);
  });
}

TEST(Scheduler, AFaultedTwinStopsWithItsReasonAndTheOthersCarryOn) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  TwinRegistry registry(scheduler, metrics, {100, 10});
  api::TwinSpec bad = Spec("bad");
  bad.config.initial_state.phi_rad = std::numeric_limits<double>::quiet_NaN();
  ASSERT_TRUE(registry.Create(bad, TwinRegistry::CreateMode::kPost).ok());
  ASSERT_TRUE(registry.Create(Spec("good"), TwinRegistry::CreateMode::kPost).ok());
  auto sink = std::make_shared<StreamSink>();
  ASSERT_TRUE(registry.Subscribe("bad", sink, 0, true, std::nullopt, nullptr).ok());
  scheduler.Start();
  std::this_thread::sleep_for(400ms);
  const double good_t = TimeOf(registry, "good");
  std::this_thread::sleep_for(300ms);
  scheduler.Stop();
  registry.WithTwin("bad", [&](TwinEntry& e, Shard&) {
    EXPECT_EQ(e.twin.state().status, core::TwinStatus::kFaulted);
    EXPECT_FALSE(e.twin.state().fault_reason.empty());
    ASSERT_EQ(e.events.size(), 1u);
    EXPECT_NE(e.events.front().json->find("\"faulted\""), std::string::npos);
  });
  EXPECT_GT(TimeOf(registry, "good"), good_t);
  EXPECT_EQ(metrics.twin_faults_total.load(), 1u);
  bool event_streamed = false;
  StreamItem item;
  while (sink->Pop(item)) {
    if (item.text && item.text->find("\"faulted\"") != std::string::npos) event_streamed = true;
  }
  EXPECT_TRUE(event_streamed);
}

TEST(Scheduler, PausedTwinsHoldStillAndResumeOnANewAnchor) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  TwinRegistry registry(scheduler, metrics, {100, 10});
  ASSERT_TRUE(registry.Create(Spec("p"), TwinRegistry::CreateMode::kPost).ok());
  scheduler.Start();
  std::this_thread::sleep_for(200ms);
  registry.WithTwin("p", [](TwinEntry& e, Shard&) { e.twin.SetPaused(true); });
  const double t_paused = TimeOf(registry, "p");
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(TimeOf(registry, "p"), t_paused);
  registry.WithTwin("p", [](TwinEntry& e, Shard& shard) {
    e.twin.SetPaused(false);
    Reanchor(e, SteadyNowNs());
    shard.WakeLocked();
  });
  std::this_thread::sleep_for(300ms);
  scheduler.Stop();
  const double resumed = TimeOf(registry, "p") - t_paused;
  EXPECT_GT(resumed, 0);
  // No catch-up burst for the paused time: the twin resumes at real time, not 0.6 s ahead.
  if (kTimingAsserted) {
    EXPECT_LT(resumed, 0.45);
  }
  EXPECT_EQ(metrics.ticks_skipped_total.load(), 0u);
}

TEST(Scheduler, DeadlinesSitOnPhaseGridsSpreadOverThePeriod) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  TwinRegistry registry(scheduler, metrics, {100, 10});
  constexpr size_t kTwins = 2 * kPacingPhases + 3;
  std::vector<std::string> ids;
  for (size_t i = 0; i < kTwins; ++i) {
    ids.push_back("t" + std::to_string(i));
    ASSERT_TRUE(registry.Create(Spec(ids.back()), TwinRegistry::CreateMode::kPost).ok());
    if (i % 7 == 0) std::this_thread::sleep_for(3ms);  // created at different moments
  }
  std::set<int64_t> phases_seen;
  for (const std::string& id : ids) {
    registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
      EXPECT_DOUBLE_EQ(e.period_ns, 2e7);
      // The anchor lies on its phase's grid: (k + (uid mod P) / P) x 20 ms.
      const double offset =
          static_cast<double>(e.uid % kPacingPhases) * 2e7 / static_cast<double>(kPacingPhases);
      const double rem = std::fmod(static_cast<double>(e.anchor_ns) - offset, 2e7);
      EXPECT_TRUE(std::abs(rem) < 2 || 2e7 - std::abs(rem) < 2) << id << " " << rem;
      EXPECT_EQ(e.next_deadline_ns, e.anchor_ns);
      phases_seen.insert(std::llround(std::fmod(static_cast<double>(e.anchor_ns), 2e7) / 1e6));
    });
  }
  // Consecutive twins take consecutive phases: all 20 (1 ms apart) are in use.
  EXPECT_EQ(phases_seen.size(), kPacingPhases);
}

TEST(Scheduler, EveryPhaseKeepsRealTimeAndTheTickCountsAddUp) {
  ServerMetrics metrics;
  Scheduler scheduler(2, metrics);
  TwinRegistry registry(scheduler, metrics, {1000, 10});
  constexpr size_t kTwins = 3 * kPacingPhases;
  for (size_t i = 0; i < kTwins; ++i) {
    ASSERT_TRUE(
        registry.Create(Spec("r" + std::to_string(i)), TwinRegistry::CreateMode::kPost).ok());
  }
  scheduler.Start();
  std::this_thread::sleep_for(600ms);
  scheduler.Stop();
  uint64_t steps = 0;
  double t_min = 1e9, t_max = 0;
  for (size_t i = 0; i < kTwins; ++i) {
    registry.WithTwin("r" + std::to_string(i), [&](TwinEntry& e, Shard&) {
      steps += e.ticks_since_anchor;
      t_min = std::min(t_min, e.twin.state().t_s);
      t_max = std::max(t_max, e.twin.state().t_s);
    });
  }
  // Every twin advanced, none ran ahead of the others by more than a couple of ticks, and the
  // per-pass counters reached the shared metrics in full.
  EXPECT_GT(t_min, 0.2);
  if (kTimingAsserted) {
    EXPECT_LT(t_max - t_min, 0.1);
  }
  if (metrics.ticks_skipped_total.load() == 0) {  // no re-anchor restarted a twin's count
    EXPECT_EQ(metrics.ticks_total.load(), steps);
    EXPECT_EQ(metrics.tick_lateness.Read().count, steps);
  }
}

}  // namespace
}  // namespace shiptwin::server
