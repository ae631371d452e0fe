// core_fingerprint: a hash of everything the engine computes, for performance work on core/ that
// must keep results bit-identical for the same seed. It runs a set of twins covering
// both integrators, both model variants, both encounter modes, the three controller modes, other
// speeds and rates, and runtime events (heading, sea, controller, speed, telemetry rate, reset),
// and folds every tick's state vector, telemetry sample (the dead-reckoned position too), metrics
// report (since reset and window) and step result into one FNV-1a hash per twin, byte for byte.
//   core_fingerprint [TICKS]   (default 6000 = 120 s at 50 Hz) -> one "name hash" line per twin
// Compare the output before and after a change: any difference is a change of results.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "core/twin.h"

namespace shiptwin::core {
namespace {

class Fnv {
 public:
  void Bytes(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) {
      h_ ^= b[i];
      h_ *= 1099511628211ull;
    }
  }
  void Double(double v) { Bytes(&v, sizeof v); }
  void U64(uint64_t v) { Bytes(&v, sizeof v); }
  uint64_t value() const { return h_; }

 private:
  uint64_t h_ = 14695981039346656037ull;
};

void HashBlock(Fnv& f, const MetricsBlock& b) {
  for (double v :
       {b.rms_roll_rad, b.rms_roll_rate_rad_s, b.rms_roll_shadow_rad, b.rms_roll_rate_shadow_rad_s,
        b.rsr_roll_pct, b.rsr_roll_rate_pct, b.rudder_max_rad, b.rudder_rms_rad, b.fin_force_max_n,
        b.fin_force_rms_n, b.rudder_rate_limited_pct, b.fin_rate_limited_pct,
        b.heading_error_rms_rad, b.eta_max, b.duration_s}) {
    f.Double(v);
  }
}

void HashTick(Fnv& f, const Twin& twin, const StepResult& r) {
  f.U64((r.advanced ? 1u : 0u) | (r.telemetry_due ? 2u : 0u) | (r.faulted ? 4u : 0u));
  const TwinState& s = twin.state();
  f.Double(s.t_s);
  f.U64(s.tick);
  f.U64(s.seq);
  for (int i = 0; i < kTwinStates; ++i) f.Double(s.x[i]);
  f.Double(s.command[0]);
  f.Double(s.command[1]);
  f.Double(s.noise[0]);
  f.Double(s.noise[1]);
  const TelemetrySample t = twin.Telemetry();
  for (double v :
       {t.t_s,         t.v_mps,         t.p_rad_s,        t.r_rad_s,      t.phi_rad,
        t.psi_rad,     t.psi_d_rad,     t.delta_cmd_rad,  t.delta_rad,    t.fin_force_cmd_n,
        t.fin_force_n, t.fin_angle_rad, t.w_rudder_rad,   t.w_fin_n,      t.s1,
        t.s2,          t.eta,           t.phi_shadow_rad, t.rsr_roll_pct, t.rsr_roll_rate_pct,
        t.rot_rad_s,   t.u_mps,         t.lat_rad,        t.lon_rad,      t.cog_rad,
        t.sog_mps}) {
    f.Double(v);
  }
  f.U64(t.seq);
  f.U64(static_cast<uint64_t>(t.status));
  const MetricsReport m = twin.Metrics();
  HashBlock(f, m.since_reset);
  HashBlock(f, m.window);
}

struct Case {
  std::string name;
  TwinConfig config;
  // Runtime changes at given ticks.
  std::function<void(Twin&, uint64_t)> events = [](Twin&, uint64_t) {};
};

std::vector<Case> Cases() {
  std::vector<Case> cases;
  auto add = [&](std::string name, auto mutate, std::function<void(Twin&, uint64_t)> ev = {}) {
    Case c;
    c.name = std::move(name);
    c.config.seed = 42;
    mutate(c.config);
    if (ev) c.events = std::move(ev);
    cases.push_back(std::move(c));
  };
  add("rk4-ss5-135-vsc", [](TwinConfig&) {});
  add("rk4-ss3-45-vsc", [](TwinConfig& c) {
    c.sea.sea_state = 3;
    c.sea.encounter_angle_rad = 45.0 * kDegToRad;
  });
  add("rk4-ss5-90-off", [](TwinConfig& c) {
    c.sea.encounter_angle_rad = 90.0 * kDegToRad;
    c.controller.mode = ControllerMode::kOff;
  });
  add("rk4-ss6-baseline", [](TwinConfig& c) {
    c.sea.sea_state = 6;
    c.controller.mode = ControllerMode::kBaseline;
  });
  add("rk4-mss-variant", [](TwinConfig& c) { c.vessel.variant = ModelVariant::kMss; });
  add("rk4-follows-heading", [](TwinConfig& c) {
    c.sea.encounter_mode = EncounterMode::kFollowsHeading;
    c.heading_setpoint_rad = 30.0 * kDegToRad;
  });
  add("rk4-custom-sea-speed4-hz100", [](TwinConfig& c) {
    c.sea.custom = true;
    c.sea.hs_m = 3.1;
    c.sea.t1_s = 9.0;
    c.speed_mps = 4.0;
    c.control_hz = 100;
    c.telemetry_hz = 20;
  });
  add("rk4-calm-initial", [](TwinConfig& c) {
    c.sea.sea_state = 0;
    c.initial_state.phi_rad = 10.0 * kDegToRad;
    c.initial_state.r_rad_s = 0.01;
  });
  add("rk4-hz10-step", [](TwinConfig& c) {
    c.control_hz = 10;
    c.telemetry_hz = 5;
  });
  add(
      "rk4-events", [](TwinConfig&) {},
      [](Twin& t, uint64_t tick) {
        if (tick == 500) t.SetHeadingSetpoint(10.0 * kDegToRad);
        if (tick == 1200) {
          SeaConfig s = t.config().sea;
          s.sea_state = 6;
          s.encounter_angle_rad = 60.0 * kDegToRad;
          t.SetSea(s);
        }
        if (tick == 2000) {
          ControllerConfig c = t.config().controller;
          c.mode = ControllerMode::kBaseline;
          t.SetController(c);
        }
        if (tick == 2600) t.SetSpeed(5.0);
        if (tick == 3100) t.SetTelemetryHz(25);
        if (tick == 3500) t.Reset();
        if (tick == 4000) {
          ControllerConfig c = t.config().controller;
          c.mode = ControllerMode::kVsc;
          t.SetController(c);
        }
      });
  add("cvode-ss5-135-vsc", [](TwinConfig& c) { c.integrator = IntegratorKind::kCvode; });
  add("cvode-ss5-90-baseline", [](TwinConfig& c) {
    c.integrator = IntegratorKind::kCvode;
    c.sea.encounter_angle_rad = 90.0 * kDegToRad;
    c.controller.mode = ControllerMode::kBaseline;
  });
  return cases;
}

}  // namespace
}  // namespace shiptwin::core

int main(int argc, char** argv) {
  using namespace shiptwin::core;
  const uint64_t ticks = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 6000;
  Fnv all;
  for (const Case& c : Cases()) {
    Fnv f;
    Twin twin(c.config);
    const uint64_t n = c.config.integrator == IntegratorKind::kCvode ? ticks / 4 : ticks;
    for (uint64_t k = 0; k < n; ++k) {
      c.events(twin, k);
      const StepResult r = twin.Step();
      HashTick(f, twin, r);
    }
    // A copy and a restore from state continue identically.
    Twin copy = Twin::FromState(twin.config(), twin.state());
    for (int k = 0; k < 200; ++k) {
      HashTick(f, twin, twin.Step());
      HashTick(f, copy, copy.Step());
    }
    std::printf("%-30s %016llx\n", c.name.c_str(), static_cast<unsigned long long>(f.value()));
    all.U64(f.value());
  }
  std::printf("%-30s %016llx\n", "ALL", static_cast<unsigned long long>(all.value()));
  return 0;
}
