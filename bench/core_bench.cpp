// Core engine costs: one right-hand-side evaluation of the vessel and of the 16-state closed
// loop, and one control tick of a twin (plant + shadow + waves + actuators + VSC) with RK4 and
// with CVODE. Simulated seconds per CPU second follow from the tick cost (counter sim_s_per_s).
#include <benchmark/benchmark.h>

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

void TickBenchmark(benchmark::State& state, IntegratorKind kind) {
  TwinConfig cfg;
  cfg.seed = 1;
  cfg.integrator = kind;
  Twin twin(cfg);
  for (auto _ : state) {
    StepResult r = twin.Step();
    benchmark::DoNotOptimize(r);
  }
  state.counters["sim_s_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * twin.control_period_s(),
                         benchmark::Counter::kIsRate);
}
void BM_TwinTickRk4(benchmark::State& state) { TickBenchmark(state, IntegratorKind::kRk4); }
void BM_TwinTickCvode(benchmark::State& state) { TickBenchmark(state, IntegratorKind::kCvode); }
BENCHMARK(BM_TwinTickRk4);
BENCHMARK(BM_TwinTickCvode);

void BM_TwinTelemetry(benchmark::State& state) {
  Twin twin(TwinConfig{});
  for (int i = 0; i < 100; ++i) twin.Step();
  for (auto _ : state) {
    TelemetrySample s = twin.Telemetry();
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_TwinTelemetry);

}  // namespace
}  // namespace shiptwin::core

BENCHMARK_MAIN();
