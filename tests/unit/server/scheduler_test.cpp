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

// Deadline arithmetic saturates: a period beyond the clock's range never wraps into the past.
TEST(Scheduler, DeadlinesSaturateInsteadOfOverflowing) {
  EXPECT_EQ(DeadlineNs(1000, 3, 10), 1030);
  EXPECT_EQ(DeadlineNs(0, 1, 2e20), kNeverNs);  // time_scale 1e-13 at 50 Hz: 2e20 ns a tick
  EXPECT_EQ(DeadlineNs(5, 1, std::numeric_limits<double>::infinity()), kNeverNs);
  EXPECT_EQ(DeadlineNs(5, 1, std::numeric_limits<double>::quiet_NaN()), kNeverNs);
  EXPECT_EQ(DeadlineNs(9'000'000'000'000'000'000, 1e9, 1e9), kNeverNs);
  EXPECT_EQ(DeadlineNs(10, -1, 100), 0);
  for (double scale : {1e-13, 1e-20, 5e-324}) {
    api::TwinSpec spec = Spec("slow", 1.0);
    api::ResolveDefaults(spec, "slow", 5);
    spec.config.time_scale = scale;  // below the API's range: only the arithmetic is tested
    TwinEntry e(1, spec, core::Twin(spec.config), 4);
    Reanchor(e, 1'000'000'000);
    EXPECT_GE(e.next_deadline_ns, 1'000'000'000) << scale;  // never due in the past
  }
}

// A shard whose worker is always behind (three CVODE twins asking for a core each) still lets
// other threads in within about one chunk, and sheds the load by faulting the twins that ask for
// more than a twin may use, with the figures in their reason. Before the hand-off the worker
// re-took its lock at once and a REST handler waited forever.
TEST(Scheduler, ABusyWorkerHandsItsLockOverAndFaultsOverloadedTwins) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  TwinRegistry registry(scheduler, metrics, {100, 10});  // no --max-sim-load: admission is off
  for (int i = 0; i < 3; ++i) {
    api::TwinSpec s = Spec("cvode" + std::to_string(i), 100.0);
    s.config.integrator = core::IntegratorKind::kCvode;
    s.config.control_hz = 100;
    s.config.telemetry_hz = 10;
    ASSERT_TRUE(registry.Create(s, TwinRegistry::CreateMode::kPost).ok());
  }
  ASSERT_TRUE(registry.Create(Spec("rk4", 1.0), TwinRegistry::CreateMode::kPost).ok());
  scheduler.Start();
  double worst_wait_s = 0;
  int faulted = 0;
  std::string reason;
  const auto until = std::chrono::steady_clock::now() + 8s;
  while (std::chrono::steady_clock::now() < until && faulted < 3) {
    faulted = 0;
    for (int i = 0; i < 3; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      registry.WithTwin("cvode" + std::to_string(i), [&](TwinEntry& e, Shard&) {
        if (e.twin.state().status == core::TwinStatus::kFaulted) {
          ++faulted;
          reason = e.twin.state().fault_reason;
        }
      });
      worst_wait_s =
          std::max(worst_wait_s,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    std::this_thread::sleep_for(5ms);
  }
  core::TwinStatus rk4_status = core::TwinStatus::kFaulted;
  double rk4_t = 0;
  registry.WithTwin("rk4", [&](TwinEntry& e, Shard&) {
    rk4_status = e.twin.state().status;
    rk4_t = e.twin.state().t_s;
  });
  scheduler.Stop();
  EXPECT_EQ(faulted, 3);
  EXPECT_NE(reason.find("overloaded"), std::string::npos) << reason;
  EXPECT_NE(reason.find("of a core"), std::string::npos) << reason;
  EXPECT_EQ(metrics.twin_overloads_total.load(), 3u);
  EXPECT_EQ(rk4_status, core::TwinStatus::kRunning);  // the cheap twin was never touched
  EXPECT_GT(rk4_t, 0);
  if (kTimingAsserted) {
    EXPECT_LT(worst_wait_s, 0.1) << "a lock wait of " << worst_wait_s << " s";
  }
}

TEST(CostModel, CalibratesWeighsAndFollowsMeasurements) {
  CostModel costs;
  costs.Calibrate();
  EXPECT_EQ(costs.Weight(core::IntegratorKind::kRk4), 1.0);
  // A CVODE tick (BDF with Newton iterations, tight tolerances) costs far more than an RK4 one.
  EXPECT_GT(costs.Weight(core::IntegratorKind::kCvode), 10);
  const double rk4 = costs.TickCostNs(core::IntegratorKind::kRk4);
  EXPECT_GT(rk4, 0);
  EXPECT_NEAR(costs.CpuSeconds(core::IntegratorKind::kRk4, 1e6), rk4 * 1e-3, 1e-12);
  // Measurements pull the estimate; nonsense is ignored.
  for (int i = 0; i < 500; ++i) costs.Observe(core::IntegratorKind::kRk4, 10 * rk4);
  EXPECT_GT(costs.TickCostNs(core::IntegratorKind::kRk4), 5 * rk4);
  const double before = costs.TickCostNs(core::IntegratorKind::kCvode);
  costs.Observe(core::IntegratorKind::kCvode, std::numeric_limits<double>::quiet_NaN());
  costs.Observe(core::IntegratorKind::kCvode, -1);
  costs.Observe(core::IntegratorKind::kCvode, 1e300);
  EXPECT_EQ(costs.TickCostNs(core::IntegratorKind::kCvode), before);
}

// A cheap twin at the top of the API's rates (100 Hz x time_scale 100) is not overloaded.
TEST(Scheduler, AFastRk4TwinIsNotOverloaded) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  TwinRegistry registry(scheduler, metrics, {100, 10});
  api::TwinSpec s = Spec("fast", 100.0);
  s.config.control_hz = 100;
  s.config.telemetry_hz = 10;
  ASSERT_TRUE(registry.Create(s, TwinRegistry::CreateMode::kPost).ok());
  scheduler.Start();
  std::this_thread::sleep_for(2500ms);
  scheduler.Stop();
  if (!kTimingAsserted) return;  // a sanitized tick costs 10-30x: the quarter core may be reached
  registry.WithTwin("fast", [&](TwinEntry& e, Shard&) {
    EXPECT_EQ(e.twin.state().status, core::TwinStatus::kRunning) << e.twin.state().fault_reason;
    EXPECT_GT(e.twin.state().t_s, 50);
  });
  EXPECT_EQ(metrics.twin_overloads_total.load(), 0u);
}

}  // namespace
}  // namespace shiptwin::server
