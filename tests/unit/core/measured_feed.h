// A ship for measured-twin tests: a simulated twin (the truth, its controller on) sampled at a
// fixed rate with white sensor noise of the configured sigmas (core::DrawNormalPair, so the
// noise is the same with every standard library).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include "core/measurement.h"
#include "core/twin.h"

namespace shiptwin::core::testing {

// Which channels a feed measures (the rest stay absent).
struct FeedChannels {
  bool phi = true, p = false, r = true, psi = true, delta = true, fin_force = true, speed = true;
};

class ShipFeed {
 public:
  // `truth` is stepped control_hz / sample_hz ticks per sample; ship time = t0_s + truth t_s.
  ShipFeed(const TwinConfig& truth, double sample_hz, uint64_t noise_seed,
           const SensorConfig& sensors = {}, FeedChannels channels = {}, double t0_s = 1000.0)
      : truth_(truth),
        noise_(noise_seed),
        sensors_(sensors),
        channels_(channels),
        t0_s_(t0_s),
        stride_(static_cast<int>(std::lround(truth.control_hz / sample_hz))) {}

  // The current truth as one noisy sample (no stepping).
  Measurement Sample() {
    const TwinVector& x = truth_.state().x;
    Measurement m;
    m.t_s = t0_s_ + truth_.state().t_s;
    auto noisy = [&](bool on, double value, double sigma) {
      if (!on) return kAbsent;
      if (!have_spare_) {
        const NormalPair n = DrawNormalPair(noise_);
        spare_ = n.fin;
        have_spare_ = true;
        return value + sigma * n.rudder;
      }
      have_spare_ = false;
      return value + sigma * spare_;
    };
    m.phi_rad = noisy(channels_.phi, x[kPlant + kPhi], sensors_.phi_sigma_rad);
    m.p_rad_s = noisy(channels_.p, x[kPlant + kP], sensors_.p_sigma_rad_s);
    m.r_rad_s = noisy(channels_.r, x[kPlant + kR], sensors_.r_sigma_rad_s);
    m.psi_rad = noisy(channels_.psi, x[kPlant + kPsi], sensors_.psi_sigma_rad);
    m.delta_rad = noisy(channels_.delta, x[kActRudder], sensors_.delta_sigma_rad);
    m.fin_force_n = noisy(channels_.fin_force, x[kActFin], sensors_.fin_force_sigma_n);
    m.speed_mps = noisy(channels_.speed, truth_.config().speed_mps, sensors_.speed_sigma_mps);
    return m;
  }
  // Steps the truth to the next sample time and samples it.
  Measurement Next() {
    for (int i = 0; i < stride_; ++i) truth_.Step();
    return Sample();
  }
  const Twin& truth() const { return truth_; }

 private:
  Twin truth_;
  std::mt19937_64 noise_;
  SensorConfig sensors_;
  FeedChannels channels_;
  double t0_s_;
  int stride_;
  bool have_spare_ = false;
  double spare_ = 0;
};

}  // namespace shiptwin::core::testing
