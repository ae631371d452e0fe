#include "server/cost_model.h"

#include <algorithm>
#include <chrono>

#include "core/twin.h"

namespace shiptwin::server {

namespace {

// Until Calibrate() runs: the figures of docs/performance.md (RK4 0.32 us, CVODE 108 us a tick).
constexpr double kRk4PriorNs = 320;
constexpr double kCvodePriorNs = 108'000;
// Weight of one new observation in the running estimate.
constexpr double kAlpha = 0.02;

double MinTickNs(core::IntegratorKind kind, int ticks) {
  core::TwinConfig config;
  config.integrator = kind;
  config.sea.sea_state = 5;
  config.seed = 1;
  core::Twin twin(config);
  double best = 0;
  for (int i = 0; i < ticks; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    twin.Step();
    const double ns =
        std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    if (i == 0 || ns < best) best = ns;
  }
  return best;
}

void AtomicEwma(std::atomic<double>& value, double sample) {
  double old = value.load(std::memory_order_relaxed);
  while (
      !value.compare_exchange_weak(old, old + kAlpha * (sample - old), std::memory_order_relaxed)) {
  }
}

}  // namespace

CostModel::CostModel() {
  cost_ns_[0].store(kRk4PriorNs);
  cost_ns_[1].store(kCvodePriorNs);
}

void CostModel::Calibrate() {
  // The first ticks of a twin build its integrator (CVODE allocates): take the cheapest.
  cost_ns_[0].store(std::max(1.0, MinTickNs(core::IntegratorKind::kRk4, 400)));
  cost_ns_[1].store(std::max(1.0, MinTickNs(core::IntegratorKind::kCvode, 40)));
}

void CostModel::Observe(core::IntegratorKind kind, double tick_ns) {
  if (!(tick_ns > 0) || tick_ns > 1e10) return;
  AtomicEwma(cost_ns_[Index(kind)], tick_ns);
}

double CostModel::TickCostNs(core::IntegratorKind kind) const {
  return cost_ns_[Index(kind)].load(std::memory_order_relaxed);
}

double CostModel::Weight(core::IntegratorKind kind) const {
  if (kind == core::IntegratorKind::kRk4) return 1.0;
  return std::max(1.0, TickCostNs(kind) / TickCostNs(core::IntegratorKind::kRk4));
}

double CostModel::CpuSeconds(core::IntegratorKind kind, double ticks) const {
  return ticks * TickCostNs(kind) * 1e-9;
}

}  // namespace shiptwin::server
