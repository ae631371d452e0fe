// Faults: with the test-only fault injector (server/fault_injection.h, compiled in by
// SHIPTWIN_FAULT_INJECTION on this target only), three twins go wrong in three ways while they
// share one simulation worker with 30 healthy twins: one diverges numerically (roll rate 1e300,
// caught by the engine's finiteness checks), one gets NaN into its state, one throws from its
// tick. Each is faulted alone, with its reason in its status (twin view) and in its stream (a
// `faulted` event carrying the reason); the healthy twins keep running, keep real time, keep
// their tick lateness small and their telemetry seq continuous.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <map>
#include <thread>

#include <nlohmann/json.hpp>

#include "server/fault_injection.h"
#include "server/scheduler.h"
#include "server/twin_registry.h"
#include "tests/unit/server/twin_view_oracle.h"

namespace shiptwin::server {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using test_oracle::TwinView;

bool Sanitized() {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  return true;
#else
  return std::getenv("SHIPTWIN_SANITIZED") != nullptr;
#endif
}

api::TwinSpec Spec(const std::string& id) {
  api::TwinSpec s;
  s.id = id;
  s.id_given = s.seed_given = true;
  api::ResolveDefaults(s, id, 11);
  return s;
}

struct Seen {
  std::vector<uint64_t> seqs;
  std::vector<json> events;
};

// Drains a sink as a WebSocket session would.
void Drain(StreamSink& sink, Seen& seen) {
  StreamItem item;
  while (sink.Pop(item)) {
    if (item.kind == StreamItem::Kind::kTelemetry) {
      seen.seqs.push_back(item.seq);
    } else if (item.kind == StreamItem::Kind::kControl) {
      json m = json::parse(*item.text);
      if (m.value("type", "") == "event") seen.events.push_back(std::move(m));
    }
  }
}

TEST(FaultInjection, ADivergingTwinIsFaultedAloneAndTheOthersKeepTheirTiming) {
  faults::ClearFaults();
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);  // one worker: the faulty twins share it with the others
  TwinRegistry registry(scheduler, metrics, {100, 10});
  std::vector<std::string> healthy;
  for (int i = 0; i < 30; ++i) {
    healthy.push_back("good-" + std::to_string(i));
    ASSERT_TRUE(registry.Create(Spec(healthy.back()), TwinRegistry::CreateMode::kPost).ok());
  }
  const std::map<std::string, faults::FaultKind> faulty = {
      {"diverges", faults::FaultKind::kDiverge},
      {"nan", faults::FaultKind::kNan},
      {"throws", faults::FaultKind::kThrow}};
  std::map<std::string, std::shared_ptr<StreamSink>> sinks;
  std::map<std::string, Seen> seen;
  for (const auto& [id, kind] : faulty) {
    ASSERT_TRUE(registry.Create(Spec(id), TwinRegistry::CreateMode::kPost).ok());
    faults::InjectFault(id, kind, 50);  // at 1 s of simulated time (50 Hz control)
  }
  for (const std::string& id : {std::string("diverges"), std::string("nan"), std::string("throws"),
                                healthy[0], healthy[29]}) {
    sinks[id] = std::make_shared<StreamSink>();
    ASSERT_TRUE(registry.Subscribe(id, sinks[id], 0, true, std::nullopt, nullptr).ok());
  }
  scheduler.Start();
  const auto w0 = std::chrono::steady_clock::now();
  std::map<std::string, double> t0;
  for (const std::string& id : healthy) {
    registry.WithTwin(id, [&](TwinEntry& e, Shard&) { t0[id] = e.twin.state().t_s; });
  }
  const auto until = w0 + (Sanitized() ? 6s : 3s);
  while (std::chrono::steady_clock::now() < until) {
    for (auto& [id, sink] : sinks) Drain(*sink, seen[id]);
    std::this_thread::sleep_for(50ms);
  }
  // The lateness of the last completed 1 s window, after the faults (at ~1 s).
  std::map<std::string, double> late_max, rtf;
  for (const std::string& id : healthy) {
    registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
      late_max[id] = e.tick_lateness_max_s;
      rtf[id] = e.real_time_factor;
    });
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  std::map<std::string, json> views;
  for (const std::string& id : healthy) {
    registry.WithTwin(id, [&](TwinEntry& e, Shard&) { views[id] = TwinView(e, false); });
  }
  for (const auto& [id, kind] : faulty) {
    registry.WithTwin(id, [&](TwinEntry& e, Shard&) { views[id] = TwinView(e, false); });
  }
  scheduler.Stop();
  for (auto& [id, sink] : sinks) Drain(*sink, seen[id]);

  EXPECT_EQ(faults::FaultsFired(), 3);
  EXPECT_EQ(metrics.twin_faults_total.load(), 3u);
  for (const auto& [id, kind] : faulty) {
    const json& v = views[id];
    EXPECT_EQ(v["status"], "faulted") << id;
    ASSERT_TRUE(v["fault_reason"].is_string()) << id;
    const std::string reason = v["fault_reason"];
    EXPECT_FALSE(reason.empty()) << id;
    if (kind == faults::FaultKind::kThrow) {
      EXPECT_EQ(reason, "engine error: injected exception");
    }
    EXPECT_NEAR(v["t_s"].get<double>(), 1.0, 0.02) << id << ": it stopped where it faulted";
    // Its stream says so, with the same reason.
    ASSERT_FALSE(seen[id].events.empty()) << id;
    const json& ev = seen[id].events.back();
    EXPECT_EQ(ev["kind"], "faulted") << id;
    EXPECT_EQ(ev["details"]["reason"], reason) << id;
    EXPECT_EQ(ev["twin"], id);
    std::cout << id << ": faulted at t " << v["t_s"] << " s: " << reason << "\n";
  }
  for (const std::string& id : healthy) {
    const json& v = views[id];
    EXPECT_EQ(v["status"], "running") << id;
    EXPECT_TRUE(v["fault_reason"].is_null()) << id;
    EXPECT_GT(v["t_s"].get<double>(), t0[id] + 1.0) << id;
    if (!Sanitized()) {
      EXPECT_NEAR((v["t_s"].get<double>() - t0[id]) / wall, 1.0, 0.05) << id;
      EXPECT_NEAR(rtf[id], 1.0, 0.05) << id;
      EXPECT_LT(late_max[id], 0.02) << id;
    }
  }
  for (const std::string& id : {healthy[0], healthy[29]}) {
    const std::vector<uint64_t>& s = seen[id].seqs;
    ASSERT_GT(s.size(), 10u) << id;
    for (size_t i = 1; i < s.size(); ++i) ASSERT_EQ(s[i], s[i - 1] + 1) << id << " at " << i;
    EXPECT_TRUE(seen[id].events.empty()) << id << ": " << seen[id].events.front().dump();
  }
  if (!Sanitized()) {
    EXPECT_EQ(metrics.tick_overruns_total.load(), 0u);
  }
  faults::ClearFaults();
}

}  // namespace
}  // namespace shiptwin::server
