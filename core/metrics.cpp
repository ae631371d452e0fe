#include "core/metrics.h"

#include <algorithm>
#include <cmath>

namespace shiptwin::core {

void MetricsAccumulator::Add(const MetricsSample& s) {
  sum_phi2 += s.phi * s.phi;
  sum_p2 += s.p * s.p;
  sum_phi_shadow2 += s.phi_shadow * s.phi_shadow;
  sum_p_shadow2 += s.p_shadow * s.p_shadow;
  sum_delta2 += s.delta * s.delta;
  sum_fin2 += s.fin_force * s.fin_force;
  sum_heading2 += s.heading_error * s.heading_error;
  max_delta = std::max(max_delta, std::abs(s.delta));
  max_fin = std::max(max_fin, std::abs(s.fin_force));
  max_eta = std::max(max_eta, std::abs(s.eta));
  rudder_limited += s.rudder_rate_limited ? 1 : 0;
  fin_limited += s.fin_rate_limited ? 1 : 0;
  ++count;
}

void MetricsAccumulator::Merge(const MetricsAccumulator& o) {
  sum_phi2 += o.sum_phi2;
  sum_p2 += o.sum_p2;
  sum_phi_shadow2 += o.sum_phi_shadow2;
  sum_p_shadow2 += o.sum_p_shadow2;
  sum_delta2 += o.sum_delta2;
  sum_fin2 += o.sum_fin2;
  sum_heading2 += o.sum_heading2;
  max_delta = std::max(max_delta, o.max_delta);
  max_fin = std::max(max_fin, o.max_fin);
  max_eta = std::max(max_eta, o.max_eta);
  rudder_limited += o.rudder_limited;
  fin_limited += o.fin_limited;
  count += o.count;
}

double Rsr(double rms_controlled, double rms_uncontrolled) {
  return rms_uncontrolled > 0.0 ? 100.0 * (1.0 - rms_controlled / rms_uncontrolled) : 0.0;
}

MetricsBlock Summarise(const MetricsAccumulator& acc, double dt_s) {
  MetricsBlock b;
  if (acc.count == 0) return b;
  const double n = static_cast<double>(acc.count);
  b.rms_roll_rad = std::sqrt(acc.sum_phi2 / n);
  b.rms_roll_rate_rad_s = std::sqrt(acc.sum_p2 / n);
  b.rms_roll_shadow_rad = std::sqrt(acc.sum_phi_shadow2 / n);
  b.rms_roll_rate_shadow_rad_s = std::sqrt(acc.sum_p_shadow2 / n);
  b.rsr_roll_pct = Rsr(b.rms_roll_rad, b.rms_roll_shadow_rad);
  b.rsr_roll_rate_pct = Rsr(b.rms_roll_rate_rad_s, b.rms_roll_rate_shadow_rad_s);
  b.rudder_max_rad = acc.max_delta;
  b.rudder_rms_rad = std::sqrt(acc.sum_delta2 / n);
  b.fin_force_max_n = acc.max_fin;
  b.fin_force_rms_n = std::sqrt(acc.sum_fin2 / n);
  b.rudder_rate_limited_pct = 100.0 * static_cast<double>(acc.rudder_limited) / n;
  b.fin_rate_limited_pct = 100.0 * static_cast<double>(acc.fin_limited) / n;
  b.heading_error_rms_rad = std::sqrt(acc.sum_heading2 / n);
  b.eta_max = acc.max_eta;
  b.duration_s = n * dt_s;
  return b;
}

void MetricsTracker::Configure(double dt_s, double window_s) {
  dt_ = dt_s;
  // kWindowBuckets - 1 whole buckets plus the current one cover the window.
  const double ticks = std::clamp(std::round(window_s / dt_s / (kWindowBuckets - 1)), 1.0,
                                  static_cast<double>(kMaxBucketTicks));
  bucket_ticks_ = static_cast<uint64_t>(ticks);
  Reset();
}

void MetricsTracker::Reset() {
  total_ = MetricsAccumulator{};
  filling_ = MetricsAccumulator{};
  done_.fill(Bucket{});
  newest_ = 0;
  current_ = 0;
  filled_ = 0;
  ticks_in_current_ = 0;
  window_ = MetricsBlock{};
  ++window_version_;
}

// Pack and Unpack copy every member of MetricsAccumulator by name: one added there must be added
// to Bucket too (or its count derived like `count`).
static_assert(sizeof(MetricsAccumulator) == 10 * sizeof(double) + 3 * sizeof(uint64_t),
              "MetricsAccumulator changed: update MetricsTracker::Bucket, Pack and Unpack");

MetricsTracker::Bucket MetricsTracker::Pack(const MetricsAccumulator& a) {
  return {a.sum_phi2,
          a.sum_p2,
          a.sum_phi_shadow2,
          a.sum_p_shadow2,
          a.sum_delta2,
          a.sum_fin2,
          a.sum_heading2,
          a.max_delta,
          a.max_fin,
          a.max_eta,
          static_cast<uint32_t>(a.rudder_limited),
          static_cast<uint32_t>(a.fin_limited)};
}

MetricsAccumulator MetricsTracker::Unpack(const Bucket& b) const {
  MetricsAccumulator a;
  a.sum_phi2 = b.sum_phi2;
  a.sum_p2 = b.sum_p2;
  a.sum_phi_shadow2 = b.sum_phi_shadow2;
  a.sum_p_shadow2 = b.sum_p_shadow2;
  a.sum_delta2 = b.sum_delta2;
  a.sum_fin2 = b.sum_fin2;
  a.sum_heading2 = b.sum_heading2;
  a.max_delta = b.max_delta;
  a.max_fin = b.max_fin;
  a.max_eta = b.max_eta;
  a.rudder_limited = b.rudder_limited;
  a.fin_limited = b.fin_limited;
  a.count = bucket_ticks_;
  return a;
}

void MetricsTracker::Add(const MetricsSample& s) {
  total_.Add(s);
  filling_.Add(s);
  if (++ticks_in_current_ == bucket_ticks_) {
    newest_ = (newest_ + 1) % kDone;
    done_[static_cast<size_t>(newest_)] = Pack(filling_);
    current_ = (current_ + 1) % kWindowBuckets;
    filling_ = MetricsAccumulator{};
    ticks_in_current_ = 0;
    filled_ = std::min(filled_ + 1, kWindowBuckets - 1);
    window_ = ComputeWindow();
    ++window_version_;
  }
}

MetricsBlock MetricsTracker::Window() const { return filled_ == 0 ? ComputeWindow() : window_; }

namespace {
size_t Back(int current, int k) {
  return static_cast<size_t>((current - k + MetricsTracker::kWindowBuckets) %
                             MetricsTracker::kWindowBuckets);
}
}  // namespace

MetricsBlock MetricsTracker::ComputeWindow() const {
  // The window is the last (kWindowBuckets - 1) completed buckets; the bucket being filled is
  // included only until the first bucket completes, so the window is never empty.
  MetricsAccumulator acc;
  if (filled_ == 0) {
    acc = filling_;
  } else {
    for (int k = 1; k <= filled_; ++k) acc.Merge(Unpack(done_[Done(k)]));
  }
  return Summarise(acc, dt_);
}

bool MetricsTracker::Contents::CountsConsistent() const {
  for (int i = 0; i < kWindowBuckets; ++i) {
    const MetricsAccumulator& b = buckets[static_cast<size_t>(i)];
    const int back = (current - i + kWindowBuckets) % kWindowBuckets;  // 0: the one filling
    const uint64_t expected = back == 0 ? ticks_in_current : back <= filled ? bucket_ticks : 0;
    if (b.count != expected || b.rudder_limited > b.count || b.fin_limited > b.count) {
      return false;
    }
  }
  return true;
}

MetricsTracker::Contents MetricsTracker::contents() const {
  Contents c{dt_, bucket_ticks_, ticks_in_current_, current_, filled_, total_, {}};
  c.buckets[static_cast<size_t>(current_)] = filling_;
  for (int k = 1; k <= filled_; ++k) c.buckets[Back(current_, k)] = Unpack(done_[Done(k)]);
  return c;
}

MetricsTracker MetricsTracker::FromContents(const Contents& c) {
  MetricsTracker t;
  t.dt_ = c.dt;
  t.bucket_ticks_ = c.bucket_ticks;
  t.ticks_in_current_ = c.ticks_in_current;
  t.current_ = c.current;
  t.filled_ = c.filled;
  t.total_ = c.total;
  t.filling_ = c.buckets[static_cast<size_t>(c.current)];
  for (int k = 1; k <= c.filled; ++k) t.done_[t.Done(k)] = Pack(c.buckets[Back(c.current, k)]);
  t.window_ = t.ComputeWindow();
  ++t.window_version_;
  return t;
}

}  // namespace shiptwin::core
