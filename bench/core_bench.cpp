// Core engine and wire costs (Google Benchmark; scripts/bench.sh reads --benchmark_format=json):
//   - one right-hand-side evaluation of the vessel (5 states) and of the 16-state closed loop;
//   - one control tick of a twin (plant + shadow + waves + actuators + VSC) with RK4 and with
//     CVODE, as one twin stepped alone and as a fleet of N twins stepped round robin the way a
//     scheduler shard does (the fleet figure includes cache misses on each twin's state);
//     counter sim_s_per_s = simulated seconds per CPU second, rhs_per_tick = evaluations a tick;
//   - the per-frame and per-request work of the server that lives in api/: one telemetry frame
//     serialised (shared by all subscribers of the frame; JSON, and the binary frame of
//     shiptwin.bin.v1), one twin view (GET /twins/{id}), one
//     POST body parsed and validated, one snapshot record encoded and decoded (restore).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "api/json_body.h"
#include "api/json_text.h"
#include "api/snapshot.h"
#include "api/telemetry_binary.h"
#include "api/twin_codec.h"
#include "api/views.h"
#include "core/twin.h"

namespace shiptwin::core {
namespace {

void BM_ShipModelDerivative(benchmark::State& state) {
  const ShipModel model(VesselParams{}, 7.0);
  Vec5 x;
  x << 0.5, 0.05, 0.02, 0.1, 0.2;
  const Vec2 u(0.1, 2e4);
  for (auto _ : state) {
    benchmark::DoNotOptimize(x);
    Vec5 dx = model.Derivative(x, u);
    benchmark::DoNotOptimize(dx);
  }
}
BENCHMARK(BM_ShipModelDerivative);

void BM_ClosedLoopDerivative(benchmark::State& state) {
  Twin twin(TwinConfig{});
  for (int i = 0; i < 100; ++i) twin.Step();
  ClosedLoopSystem sys;
  sys.model = &twin.model();
  sys.waves = twin.wave_filter();
  sys.rudder = {0.7, 0.35, 0.1};
  sys.fin = {1.88e5, 1.5e5, 0.1};
  TwinVector x = twin.state().x;
  for (auto _ : state) {
    benchmark::DoNotOptimize(x);
    TwinVector dx = sys.Derivative(x);
    benchmark::DoNotOptimize(dx);
  }
}
BENCHMARK(BM_ClosedLoopDerivative);

TwinConfig BenchConfig(IntegratorKind kind, uint64_t seed) {
  TwinConfig cfg;
  cfg.seed = seed;
  cfg.integrator = kind;
  cfg.sea.sea_state = 5;
  return cfg;
}

void SetTickCounters(benchmark::State& state, double period_s, int rk4_steps, IntegratorKind k) {
  state.counters["sim_s_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * period_s, benchmark::Counter::kIsRate);
  if (k == IntegratorKind::kRk4) state.counters["rhs_per_tick"] = 4.0 * rk4_steps;
}

void TickBenchmark(benchmark::State& state, IntegratorKind kind) {
  Twin twin(BenchConfig(kind, 1));
  for (int i = 0; i < 50; ++i) twin.Step();  // past the first tick's set-up (CVODE creation)
  for (auto _ : state) {
    StepResult r = twin.Step();
    benchmark::DoNotOptimize(r);
  }
  const int steps = static_cast<int>(
      std::ceil(twin.control_period_s() / twin.config().integrator_options.rk4_max_step_s - 1e-9));
  SetTickCounters(state, twin.control_period_s(), std::max(1, steps), kind);
}
void BM_TwinTickRk4(benchmark::State& state) { TickBenchmark(state, IntegratorKind::kRk4); }
void BM_TwinTickCvode(benchmark::State& state) { TickBenchmark(state, IntegratorKind::kCvode); }
BENCHMARK(BM_TwinTickRk4);
BENCHMARK(BM_TwinTickCvode);

// N twins in one vector stepped round robin (one tick each per pass), as a shard does; the
// time is per tick. With 10,000 twins the working set (~9 KB a twin) is far beyond the caches.
void BM_FleetTickRk4(benchmark::State& state) {
  const auto n = static_cast<size_t>(state.range(0));
  std::vector<Twin> fleet;
  fleet.reserve(n);
  for (size_t i = 0; i < n; ++i) fleet.emplace_back(BenchConfig(IntegratorKind::kRk4, i + 1));
  size_t i = 0;
  for (auto _ : state) {
    StepResult r = fleet[i].Step();
    benchmark::DoNotOptimize(r);
    if (++i == n) i = 0;
  }
  state.counters["sim_s_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * fleet[0].control_period_s(),
                         benchmark::Counter::kIsRate);
  state.counters["twin_bytes"] = static_cast<double>(sizeof(Twin));
}
BENCHMARK(BM_FleetTickRk4)->Arg(1)->Arg(100)->Arg(10000);

void BM_TwinTelemetry(benchmark::State& state) {
  Twin twin(TwinConfig{});
  for (int i = 0; i < 100; ++i) twin.Step();
  for (auto _ : state) {
    TelemetrySample s = twin.Telemetry();
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_TwinTelemetry);

void BM_TwinCopy(benchmark::State& state) {  // fork / forecast / snapshot copy under the lock
  Twin twin(TwinConfig{});
  for (int i = 0; i < 100; ++i) twin.Step();
  for (auto _ : state) {
    Twin copy(twin);
    benchmark::DoNotOptimize(copy);
  }
}
BENCHMARK(BM_TwinCopy);

// ---------------------------------------------------------------------------------------------
// api/: the server's per-frame and per-request work.

api::TwinSpec BenchSpec() {
  api::TwinSpec spec;
  spec.id = "b-1234";
  spec.name = "b-1234";
  spec.id_given = true;
  spec.config = BenchConfig(IntegratorKind::kRk4, 1234);
  return spec;
}

// One telemetry frame of a twin 10 s in, encoded by `encode` (the JSON or the binary frame).
void TelemetryFrameBench(benchmark::State& state,
                         std::string (*encode)(std::string_view, const TelemetrySample&, int64_t)) {
  Twin twin(TwinConfig{});
  for (int i = 0; i < 500; ++i) twin.Step();
  const TelemetrySample s = twin.Telemetry();
  size_t bytes = 0;
  for (auto _ : state) {
    std::string frame = encode("b-1234", s, 1'700'000'000'000'000'000);
    bytes = frame.size();
    benchmark::DoNotOptimize(frame);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}

void BM_TelemetryFrameJson(benchmark::State& state) {
  TelemetryFrameBench(state, api::TelemetryFrameJson);
}
BENCHMARK(BM_TelemetryFrameJson);

void BM_TelemetryFrameBinary(benchmark::State& state) {
  TelemetryFrameBench(state, api::TelemetryFrameBinary);
}
BENCHMARK(BM_TelemetryFrameBinary);

// The twin view as served (api::TwinViewText), with the two members the server adds.
[[gnu::noinline]] std::string DirectViewText(const api::TwinSpec& spec, const Twin& twin) {
  std::string rtf, lateness;
  api::AppendJsonNumber(rtf, 0.9991);
  api::AppendJsonNumber(lateness, 0.0012);
  const api::JsonMember extra[] = {{"real_time_factor", rtf}, {"tick_lateness_max_s", lateness}};
  return api::TwinViewText(spec, twin, true, extra);
}

void BM_TwinViewText(benchmark::State& state) {
  const api::TwinSpec spec = BenchSpec();
  Twin twin(spec.config);
  for (int i = 0; i < 500; ++i) twin.Step();
  size_t bytes = 0;
  for (auto _ : state) {
    std::string text = DirectViewText(spec, twin);
    bytes = text.size();
    benchmark::DoNotOptimize(text);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_TwinViewText);

void BM_ParseTwinBody(benchmark::State& state) {
  const std::string body =
      R"({"name":"b-7","seed":7,"sea":{"sea_state":5,"encounter_angle_deg":90}})";
  for (auto _ : state) {
    auto json = api::ParseJsonBody(body);
    auto spec = api::ParseTwinSpec(*json);
    benchmark::DoNotOptimize(spec);
  }
}
BENCHMARK(BM_ParseTwinBody);

void BM_SnapshotEncodeRecord(benchmark::State& state) {
  const api::TwinSpec spec = BenchSpec();
  Twin twin(spec.config);
  for (int i = 0; i < 500; ++i) twin.Step();
  size_t bytes = 0;
  for (auto _ : state) {
    std::string rec = api::EncodeSnapshotRecord(spec, twin);
    bytes = rec.size();
    benchmark::DoNotOptimize(rec);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_SnapshotEncodeRecord);

// Decoding and restoring one twin of a 1,000-twin file (time per twin).
void BM_SnapshotDecodeRestore(benchmark::State& state) {
  std::vector<std::string> records;
  for (int i = 0; i < 1000; ++i) {
    api::TwinSpec spec = BenchSpec();
    spec.id = spec.name = "b-" + std::to_string(i);
    spec.config.seed = static_cast<uint64_t>(i);
    Twin twin(spec.config);
    for (int k = 0; k < 50; ++k) twin.Step();
    records.push_back(api::EncodeSnapshotRecord(spec, twin));
  }
  const std::string file = api::EncodeSnapshot(records, 0);
  for (auto _ : state) {
    api::SnapshotReadResult r = api::DecodeSnapshot(file);
    for (const api::DecodedRecord& d : r.twins) {
      Twin t = d.Restore();
      benchmark::DoNotOptimize(t);
    }
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * 1000);
  state.counters["s_per_twin"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * 1000,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_SnapshotDecodeRestore)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace shiptwin::core

BENCHMARK_MAIN();
