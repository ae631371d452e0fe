// The frozen schema-1 record reader (snapshot.h): the binary payload the first release wrote,
// read into today's structs. It reads exactly that layout and nothing else; never change it to
// follow a struct (members added since keep their defaults). Integers little-endian, doubles
// their IEEE-754 bits, strings a u32 byte length + bytes, enums one byte.
#include <bit>
#include <string>
#include <vector>

#include "api/json_body.h"
#include "api/snapshot.h"

namespace shiptwin::api {

namespace {

constexpr size_t kMaxExtrasBytes = 8u << 20;

// Bounds-checked reading; the first error is kept and every later read returns zero.
class Reader {
 public:
  explicit Reader(std::string_view in) : in_(in) {}
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  size_t remaining() const { return in_.size() - pos_; }
  void Fail(std::string what) {
    if (error_.empty()) error_ = std::move(what);
  }
  uint64_t Uint(size_t bytes, const char* what) {
    if (ok() && remaining() < bytes)
      Fail(std::string("the record ends early (reading ") + what + ")");
    if (!ok()) return 0;
    uint64_t v = 0;
    for (size_t i = 0; i < bytes; ++i)
      v |= uint64_t{static_cast<uint8_t>(in_[pos_ + i])} << (8 * i);
    pos_ += bytes;
    return v;
  }
  uint32_t U32(const char* what) { return static_cast<uint32_t>(Uint(4, what)); }
  uint64_t U64(const char* what) { return Uint(8, what); }
  int32_t I32(const char* what) { return static_cast<int32_t>(U32(what)); }
  double F64(const char* what) { return std::bit_cast<double>(U64(what)); }
  bool Bool(const char* what) { return Enum<int>(what, 2) == 1; }
  // An enum stored as one byte with values [0, count).
  template <class E>
  E Enum(const char* what, uint8_t count) {
    const auto v = static_cast<uint8_t>(Uint(1, what));
    if (v >= count) Fail(std::string(what) + ": unknown value " + std::to_string(v));
    return static_cast<E>(v < count ? v : 0);
  }
  std::string Str(const char* what, size_t max_bytes) {
    const uint32_t n = U32(what);
    if (ok() && n > max_bytes) Fail(std::string(what) + ": " + std::to_string(n) + " bytes");
    if (ok() && remaining() < n) Fail(std::string("the record ends early (reading ") + what + ")");
    if (!ok()) return {};
    pos_ += n;
    return std::string(in_.substr(pos_ - n, n));
  }

 private:
  std::string_view in_;
  size_t pos_ = 0;
  std::string error_;
};

void ReadDoubles(Reader& r, std::initializer_list<double*> to, const char* what) {
  for (double* d : to) *d = r.F64(what);
}

core::MetricsAccumulator ReadAccumulator(Reader& r) {
  core::MetricsAccumulator a;
  ReadDoubles(r,
              {&a.sum_phi2, &a.sum_p2, &a.sum_phi_shadow2, &a.sum_p_shadow2, &a.sum_delta2,
               &a.sum_fin2, &a.sum_heading2, &a.max_delta, &a.max_fin, &a.max_eta},
              "metrics");
  for (uint64_t* n : {&a.rudder_limited, &a.fin_limited, &a.count}) *n = r.U64("metrics");
  return a;
}

core::TwinConfig ReadConfig(Reader& r) {
  core::TwinConfig c;
  c.speed_mps = r.F64("speed_mps");
  for (int i = 0; i < 54; ++i) r.F64("vessel parameters");  // the build's model: skipped
  c.vessel.variant = r.Enum<core::ModelVariant>("model_variant", 2);
  c.sea.sea_state = r.I32("sea_state");
  c.sea.custom = r.Bool("sea.custom");
  ReadDoubles(r, {&c.sea.hs_m, &c.sea.t1_s, &c.sea.encounter_angle_rad}, "sea");
  c.sea.encounter_mode = r.Enum<core::EncounterMode>("encounter_mode", 2);
  c.heading_setpoint_rad = r.F64("heading setpoint");
  c.controller.mode = r.Enum<core::ControllerMode>("controller mode", 3);
  core::VscGains& v = c.controller.vsc;
  ReadDoubles(r,
              {&v.lambda_roll_per_s, &v.k_roll_rad_s2, &v.eps_roll_s_per_rad, &v.lambda_yaw_per_s,
               &v.k_yaw_rad_s2, &v.eps_yaw_s_per_rad},
              "vsc gains");
  core::BaselineGains& b = c.controller.baseline;
  ReadDoubles(r, {&b.k_psi, &b.k_r_s, &b.k_phi_n_per_rad, &b.k_p_n_s_per_rad}, "baseline gains");
  core::ActuatorConfig& a = c.actuators;
  ReadDoubles(r,
              {&a.rudder_max_rad, &a.rudder_rate_rad_s, &a.fin_max_rad, &a.fin_rate_rad_s,
               &a.time_constant_s},
              "actuators");
  c.integrator = r.Enum<core::IntegratorKind>("integrator", 2);
  for (int i = 0; i < 3; ++i) r.F64("integrator options");  // the build's model: skipped
  ReadDoubles(r, {&c.control_hz, &c.telemetry_hz, &c.time_scale}, "rates");
  c.seed = r.U64("seed");
  core::InitialState& s = c.initial_state;
  ReadDoubles(r, {&s.v_mps, &s.p_rad_s, &s.r_rad_s, &s.phi_rad, &s.psi_rad}, "initial_state");
  c.metrics_window_s = r.F64("metrics_window_s");
  return c;
}

void ReadState(Reader& r, core::TwinState& s) {
  s.t_s = r.F64("t_s");
  for (uint64_t* n : {&s.tick, &s.seq}) *n = r.U64("tick, seq");
  for (int i = 0; i < core::kTwinStates; ++i) s.x[i] = r.F64("state vector");
  ReadDoubles(r,
              {&s.command[0], &s.command[1], &s.noise[0], &s.noise[1], &s.last_control.u[0],
               &s.last_control.u[1], &s.last_control.s1, &s.last_control.s2},
              "held inputs");
  s.bumpless.active = r.Bool("bumpless.active");
  ReadDoubles(r, {&s.bumpless.last_command[0], &s.bumpless.last_command[1]}, "bumpless");
  const uint32_t n_words = r.U32("rng");
  if (n_words > 4096) r.Fail("rng: " + std::to_string(n_words) + " words");
  std::vector<uint64_t> words(r.ok() ? n_words : 0);
  for (size_t i = 0; i < words.size() && r.ok(); ++i) words[i] = r.U64("rng");
  if (r.ok() && !EngineFromStateWords(words, s.rng)) r.Fail("rng: not this build's engine state");
  core::MetricsTracker::Contents m;
  m.dt = r.F64("metrics");
  for (uint64_t* n : {&m.bucket_ticks, &m.ticks_in_current}) *n = r.U64("metrics");
  for (int* n : {&m.current, &m.filled}) *n = r.I32("metrics");
  m.total = ReadAccumulator(r);
  if (r.U32("metrics buckets") != m.buckets.size()) r.Fail("metrics: not 60 buckets");
  for (size_t i = 0; i < m.buckets.size() && r.ok(); ++i) m.buckets[i] = ReadAccumulator(r);
  if (r.ok() && !m.InRange()) r.Fail("metrics: bucket indices out of range");
  if (r.ok() && !m.CountsConsistent()) r.Fail("metrics: bucket tick counts inconsistent");
  if (r.ok()) s.metrics = core::MetricsTracker::FromContents(m);
  s.wave_direction_rad = r.F64("wave_direction_rad");
  // Not recorded: the heading at the end of the last tick (what the first release restored).
  s.wave_filter_psi_rad = s.x[core::kPlant + core::kPsi];
  s.status = r.Enum<core::TwinStatus>("status", 3);
  s.fault_reason = r.Str("fault_reason", 4096);
}

}  // namespace

Result<DecodedRecord> ReadSnapshotPayloadV1(std::string_view payload, std::string* id) {
  DecodedRecord rec;
  Reader r(payload);
  rec.spec.id = r.Str("id", 36);
  if (r.ok() && IsValidTwinId(rec.spec.id)) *id = rec.spec.id;
  rec.spec.name = r.Str("name", 4 * kMaxNameLength);
  const uint8_t flags = r.Enum<uint8_t>("identity flags", 8);
  rec.spec.id_given = (flags & 1) != 0;
  rec.spec.name_given = (flags & 2) != 0;
  rec.spec.seed_given = (flags & 4) != 0;
  rec.spec.config = ReadConfig(r);
  if (r.ok()) ReadState(r, rec.state);
  const std::string extras = r.Str("extras", kMaxExtrasBytes);
  if (r.remaining() != 0) r.Fail(std::to_string(r.remaining()) + " bytes after the record");
  if (!r.ok()) return MakeProblem(422, r.error());
  if (!extras.empty()) {
    Result<nlohmann::json> parsed = ParseJsonBody(
        extras, JsonBodyLimits{.max_bytes = kMaxExtrasBytes, .max_array_length = 100000});
    if (!parsed.ok()) return MakeProblem(422, "extras: " + parsed.problem().detail);
    rec.extras = std::move(parsed).value();
  }
  return rec;
}

}  // namespace shiptwin::api
