// Roll-reduction metrics (docs/api.md "Twin view"; paper eq. 45):
//   RSR = 100 (1 - S_c / S_u), S = RMS of phi (or phi_dot), controlled vs the shadow
//   (uncontrolled) plant on the same wave realisation.
// Two blocks: since the last reset, and over a sliding window of simulated time kept as a ring
// of kWindowBuckets sub-interval accumulators (fixed memory, no allocation).
#pragma once

#include <array>
#include <cstdint>

#include "core/fields.h"

namespace shiptwin::core {

struct MetricsSample {  // one control tick, SI
  double phi, p, phi_shadow, p_shadow;
  double delta, fin_force;
  double heading_error;
  double eta;
  bool rudder_rate_limited, fin_rate_limited;
};

struct MetricsAccumulator {
  double sum_phi2 = 0, sum_p2 = 0, sum_phi_shadow2 = 0, sum_p_shadow2 = 0;
  double sum_delta2 = 0, sum_fin2 = 0, sum_heading2 = 0;
  double max_delta = 0, max_fin = 0, max_eta = 0;
  uint64_t rudder_limited = 0, fin_limited = 0, count = 0;
  void Add(const MetricsSample& s);
  void Merge(const MetricsAccumulator& o);

  template <class Self, class V>
  static void Visit(Self& s, V&& v) {
    v(s.sum_phi2, {.name = "sum_phi2", .unit = "rad^2"});
    v(s.sum_p2, {.name = "sum_p2", .unit = "rad^2/s^2"});
    v(s.sum_phi_shadow2, {.name = "sum_phi_shadow2", .unit = "rad^2"});
    v(s.sum_p_shadow2, {.name = "sum_p_shadow2", .unit = "rad^2/s^2"});
    v(s.sum_delta2, {.name = "sum_delta2", .unit = "rad^2"});
    v(s.sum_fin2, {.name = "sum_fin2", .unit = "N^2"});
    v(s.sum_heading2, {.name = "sum_heading2", .unit = "rad^2"});
    v(s.max_delta, {.name = "max_delta", .unit = "rad"});
    v(s.max_fin, {.name = "max_fin", .unit = "N"});
    v(s.max_eta, {.name = "max_eta"});
    v(s.rudder_limited, {.name = "rudder_limited", .description = "ticks"});
    v(s.fin_limited, {.name = "fin_limited", .description = "ticks"});
    v(s.count, {.name = "count", .description = "ticks"});
  }
};

struct MetricsBlock {  // SI; api/ converts to the wire's degrees by the unit rule
  double rms_roll_rad = 0, rms_roll_rate_rad_s = 0, rms_roll_shadow_rad = 0,
         rms_roll_rate_shadow_rad_s = 0;
  double rsr_roll_pct = 0, rsr_roll_rate_pct = 0;
  double rudder_max_rad = 0, rudder_rms_rad = 0, fin_force_max_n = 0, fin_force_rms_n = 0;
  double rudder_rate_limited_pct = 0, fin_rate_limited_pct = 0;
  double heading_error_rms_rad = 0, eta_max = 0, duration_s = 0;

  // The metric names of the contract, in order (core/fields.h; docs/api.md "Twin view").
  template <class Self, class V>
  static constexpr void Visit(Self& s, V&& v) {
    v(s.rms_roll_rad, {.name = "rms_roll_rad", .description = "RMS roll angle", .unit = "rad"});
    v(s.rms_roll_rate_rad_s,
      {.name = "rms_roll_rate_rad_s", .description = "RMS roll rate", .unit = "rad/s"});
    v(s.rms_roll_shadow_rad, {.name = "rms_roll_shadow_rad",
                              .description = "RMS roll angle of the uncontrolled shadow plant",
                              .unit = "rad"});
    v(s.rms_roll_rate_shadow_rad_s, {.name = "rms_roll_rate_shadow_rad_s",
                                     .description = "RMS roll rate of the shadow plant",
                                     .unit = "rad/s"});
    v(s.rsr_roll_pct, {.name = "rsr_roll_pct",
                       .description = "Roll reduction 100 (1 - RMS roll / shadow RMS roll)",
                       .unit = "%"});
    v(s.rsr_roll_rate_pct, {.name = "rsr_roll_rate_pct",
                            .description = "Roll-rate reduction, the same for the roll rate",
                            .unit = "%"});
    v(s.rudder_max_rad,
      {.name = "rudder_max_rad", .description = "Largest |rudder angle|", .unit = "rad"});
    v(s.rudder_rms_rad,
      {.name = "rudder_rms_rad", .description = "RMS rudder angle", .unit = "rad"});
    v(s.fin_force_max_n,
      {.name = "fin_force_max_n", .description = "Largest |fin force|", .unit = "N"});
    v(s.fin_force_rms_n, {.name = "fin_force_rms_n", .description = "RMS fin force", .unit = "N"});
    v(s.rudder_rate_limited_pct, {.name = "rudder_rate_limited_pct",
                                  .description = "Time the rudder was rate-limited",
                                  .unit = "%"});
    v(s.fin_rate_limited_pct, {.name = "fin_rate_limited_pct",
                               .description = "Time the fin was rate-limited",
                               .unit = "%"});
    v(s.heading_error_rms_rad, {.name = "heading_error_rms_rad",
                                .description = "RMS heading error psi - psi_d",
                                .unit = "rad"});
    v(s.eta_max, {.name = "eta_max", .description = "Largest |eta| (zero dynamics)"});
    v(s.duration_s, {.name = "duration_s", .description = "Simulated time covered", .unit = "s"});
  }
};
MetricsBlock Summarise(const MetricsAccumulator& acc, double dt_s);
// 100 (1 - controlled/uncontrolled); 0 when the uncontrolled RMS is zero.
double Rsr(double rms_controlled, double rms_uncontrolled);

class MetricsTracker {
 public:
  static constexpr int kWindowBuckets = 60;
  // A bucket's tick counts are kept in 32 bits (the API's longest window, 3600 s, at its
  // fastest control rate, 100 Hz, is ~6,100 ticks a bucket).
  static constexpr uint64_t kMaxBucketTicks = 0xffffffffu;

  // The tracker's whole content as plain data (for snapshots; api/ serialises it).
  struct Contents {
    double dt = 0.02;
    uint64_t bucket_ticks = 50;
    uint64_t ticks_in_current = 0;
    int current = 0;
    int filled = 0;
    MetricsAccumulator total;
    std::array<MetricsAccumulator, kWindowBuckets> buckets{};

    // The indices a tracker may be built from (FromContents indexes its buckets with them).
    bool InRange() const {
      return current >= 0 && current < kWindowBuckets && filled >= 0 &&
             filled <= kWindowBuckets - 1 && bucket_ticks >= 1 && bucket_ticks <= kMaxBucketTicks &&
             ticks_in_current < bucket_ticks;
    }
    // Whether the buckets' tick counts are the ones a tracker leaves (InRange first): the one
    // being filled holds ticks_in_current ticks, each completed one bucket_ticks, and no count
    // of rate-limited ticks exceeds its bucket's. A tracker keeps completed buckets without
    // their count, so FromContents needs this.
    bool CountsConsistent() const;
    template <class Self, class V>
    static void Visit(Self& s, V&& v) {
      v(s.dt, {.name = "dt_s", .unit = "s"});
      v(s.bucket_ticks, {.name = "bucket_ticks"});
      v(s.ticks_in_current, {.name = "ticks_in_current"});
      v(s.current, {.name = "current", .description = "bucket being filled"});
      v(s.filled, {.name = "filled", .description = "completed buckets held"});
      v(s.total, {.name = "total", .description = "since the last reset"});
      v(s.buckets, {.name = "buckets", .description = "the sliding window's ring"});
    }
  };

  MetricsTracker() = default;
  // The window (window_s of simulated time) is split into kWindowBuckets - 1 whole buckets.
  void Configure(double dt_s, double window_s);
  void Add(const MetricsSample& s);
  void Reset();
  MetricsBlock SinceReset() const { return Summarise(total_, dt_); }
  // Changes only when a bucket completes (once filled): kept from then, so a telemetry frame
  // does not merge kWindowBuckets accumulators (the same merge, the same result).
  MetricsBlock Window() const;
  // +1 each time the kept window is recomputed (a bucket completed, or a reset / restore): a
  // reader can tell whether Window() changed since it last looked.
  uint64_t window_version() const { return window_version_; }

  Contents contents() const;
  // c must be InRange() and CountsConsistent().
  static MetricsTracker FromContents(const Contents& c);

 private:
  double dt_ = 0.02;
  uint64_t bucket_ticks_ = 50;
  uint64_t ticks_in_current_ = 0;
  int current_ = 0;
  int filled_ = 0;  // completed buckets held (<= kWindowBuckets - 1)
  // A completed bucket: an accumulator without its tick count, which is bucket_ticks_ (88
  // instead of 104 bytes: the 60-bucket ring is most of a twin's tracker).
  struct Bucket {
    double sum_phi2, sum_p2, sum_phi_shadow2, sum_p_shadow2, sum_delta2, sum_fin2, sum_heading2;
    double max_delta, max_fin, max_eta;
    uint32_t rudder_limited, fin_limited;
  };
  static Bucket Pack(const MetricsAccumulator& a);
  MetricsAccumulator Unpack(const Bucket& b) const;

  static constexpr int kDone = kWindowBuckets - 1;
  // The k-th newest completed bucket's slot in done_ (k = 1 the newest).
  size_t Done(int k) const { return static_cast<size_t>((newest_ - k + 1 + kDone) % kDone); }

  MetricsAccumulator total_;
  MetricsAccumulator filling_;  // the bucket being filled (index current_ of the ring)
  // The completed buckets (filled_ of them), a ring of their own whose newest is done_[newest_]
  // (Contents lays them out at the window ring's indices current_ - 1, current_ - 2, ...).
  std::array<Bucket, kDone> done_{};
  int newest_ = 0;
  MetricsBlock window_;  // Window() over the completed buckets, valid when filled_ > 0
  uint64_t window_version_ = 0;

  MetricsBlock ComputeWindow() const;
};

}  // namespace shiptwin::core
