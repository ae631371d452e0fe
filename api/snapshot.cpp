#include "api/snapshot.h"

#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <iterator>
#include <sstream>
#include <string>
#include <type_traits>
#include <unordered_set>
#include <utility>

#include "api/json_body.h"

namespace shiptwin::api {

using nlohmann::json;

// The codec lists every member of these structs by hand. A member added to one of them must be
// added to the record (and the schema version bumped): these sizes make the build say so.
#if defined(__x86_64__) || defined(__aarch64__)
static_assert(sizeof(core::VesselParams) == 54 * 8 + 8, "VesselParams changed: update snapshot");
static_assert(sizeof(core::SeaConfig) == 40, "SeaConfig changed: update the snapshot codec");
static_assert(sizeof(core::ActuatorConfig) == 5 * 8, "ActuatorConfig changed: update snapshot");
static_assert(sizeof(core::InitialState) == 5 * 8, "InitialState changed: update snapshot");
static_assert(sizeof(core::IntegratorOptions) == 3 * 8, "IntegratorOptions changed");
static_assert(sizeof(core::VscGains) == 6 * 8, "VscGains changed: update the snapshot codec");
static_assert(sizeof(core::BaselineGains) == 4 * 8, "BaselineGains changed: update snapshot");
static_assert(sizeof(core::ControllerConfig) == 88, "ControllerConfig changed: update snapshot");
static_assert(sizeof(core::TwinConfig) == 736, "TwinConfig changed: update the snapshot codec");
static_assert(sizeof(core::MetricsAccumulator) == 13 * 8, "MetricsAccumulator changed");
static_assert(sizeof(core::MetricsTracker::Contents) == 6376, "MetricsTracker changed");
static_assert(sizeof(core::ControlOutput) == 32, "ControlOutput changed: update snapshot");
static_assert(sizeof(core::BumplessState) == 32, "BumplessState changed: update snapshot");
// The tracker is stored through its Contents (above), so its private caches may change freely.
// The rest of TwinState is 2808 bytes, plus 8 of tail padding when the tracker's size is a
// multiple of 16 (TwinState is 16-byte aligned for its Eigen vectors).
static_assert(sizeof(core::TwinState) - sizeof(core::MetricsTracker) ==
                  2808 + (sizeof(core::MetricsTracker) % 16 == 0 ? 8 : 0),
              "TwinState changed: update the snapshot codec");
#endif

namespace {

// ---------------------------------------------------------------------------------------------
// CRC-32, slicing-by-8: kCrcTables[0] is the bytewise table (the byte's CRC); kCrcTables[k][i]
// is the CRC of byte i followed by k zero bytes, so eight bytes fold in with eight lookups and
// the result is the bytewise one's (a unit test compares them). Built at compile time.
constexpr std::array<std::array<uint32_t, 256>, 8> MakeCrcTables() {
  std::array<std::array<uint32_t, 256>, 8> t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[0][i] = c;
  }
  for (size_t k = 1; k < 8; ++k) {
    for (size_t i = 0; i < 256; ++i) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFu];
  }
  return t;
}
constexpr std::array<std::array<uint32_t, 256>, 8> kCrcTables = MakeCrcTables();

uint32_t LoadLe32(const unsigned char* p) {
  return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
}

// ---------------------------------------------------------------------------------------------
// Little-endian writer and bounds-checked reader.
class Writer {
 public:
  explicit Writer(std::string& out) : out_(out) {}
  void U8(uint8_t v) { out_.push_back(static_cast<char>(v)); }
  void U32(uint32_t v) {
    for (int i = 0; i < 4; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
  }
  void U64(uint64_t v) {
    for (int i = 0; i < 8; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
  }
  void I32(int32_t v) { U32(static_cast<uint32_t>(v)); }
  void I64(int64_t v) { U64(static_cast<uint64_t>(v)); }
  void F64(double v) { U64(std::bit_cast<uint64_t>(v)); }
  void Bool(bool v) { U8(v ? 1 : 0); }
  void Str(std::string_view s) {
    U32(static_cast<uint32_t>(s.size()));
    out_.append(s);
  }

 private:
  std::string& out_;
};

class Reader {
 public:
  explicit Reader(std::string_view in) : in_(in) {}

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  size_t remaining() const { return in_.size() - pos_; }
  size_t position() const { return pos_; }
  // Records the first error only.
  void Fail(std::string what) {
    if (error_.empty()) error_ = std::move(what);
  }

  uint8_t U8(const char* what) {
    if (!Need(1, what)) return 0;
    return static_cast<uint8_t>(in_[pos_++]);
  }
  // The bytes are read through a local pointer and pos_ moved once: a char read may alias pos_,
  // which kept the compiler from merging the byte loads.
  uint32_t U32(const char* what) {
    if (!Need(4, what)) return 0;
    const auto* p = reinterpret_cast<const unsigned char*>(in_.data() + pos_);
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= uint32_t{p[i]} << (8 * i);
    pos_ += 4;
    return v;
  }
  uint64_t U64(const char* what) {
    if (!Need(8, what)) return 0;
    const auto* p = reinterpret_cast<const unsigned char*>(in_.data() + pos_);
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= uint64_t{p[i]} << (8 * i);
    pos_ += 8;
    return v;
  }
  int32_t I32(const char* what) { return static_cast<int32_t>(U32(what)); }
  int64_t I64(const char* what) { return static_cast<int64_t>(U64(what)); }
  double F64(const char* what) { return std::bit_cast<double>(U64(what)); }
  bool Bool(const char* what) {
    const uint8_t v = U8(what);
    if (v > 1) Fail(std::string(what) + ": not a boolean (" + std::to_string(v) + ")");
    return v == 1;
  }
  std::string Str(const char* what, size_t max_bytes) {
    const uint32_t n = U32(what);
    if (!ok()) return {};
    if (n > max_bytes) {
      Fail(std::string(what) + ": " + std::to_string(n) + " bytes, at most " +
           std::to_string(max_bytes));
      return {};
    }
    if (!Need(n, what)) return {};
    std::string s(in_.substr(pos_, n));
    pos_ += n;
    return s;
  }
  // An enum stored as u8 with values [0, count).
  template <class E>
  E Enum(const char* what, uint8_t count) {
    const uint8_t v = U8(what);
    if (v >= count) Fail(std::string(what) + ": unknown value " + std::to_string(v));
    return static_cast<E>(v < count ? v : 0);
  }

 private:
  // The check every read makes, small enough to inline; the message is built out of line.
  bool Need(size_t n, const char* what) {
    if (error_.empty() && remaining() >= n) [[likely]] {
      return true;
    }
    return NeedFailed(n, what);
  }
  [[gnu::noinline, gnu::cold]] bool NeedFailed(size_t n, const char* what) {
    if (!ok()) return false;
    if (remaining() < n) {
      Fail(std::string("the record ends early (reading ") + what + " at byte " +
           std::to_string(pos_) + ")");
    }
    return false;
  }

  std::string_view in_;
  size_t pos_ = 0;
  std::string error_;
};

uint32_t LoadU32(std::string_view bytes, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) {
    v |= uint32_t{static_cast<uint8_t>(bytes[at + static_cast<size_t>(i)])} << (8 * i);
  }
  return v;
}

// ---------------------------------------------------------------------------------------------
// The members, listed once for both directions.
// Every double of core::VesselParams, in record order (54 of them, see the static_assert).
using core::VesselParams;
constexpr double VesselParams::*kVesselDoubles[] = {
    &VesselParams::rho_kg_m3,
    &VesselParams::g_m_s2,
    &VesselParams::volume_m3,
    &VesselParams::ix_kg_m2,
    &VesselParams::iz_kg_m2,
    &VesselParams::gm_m,
    &VesselParams::x_g_m,
    &VesselParams::z_g_m,
    &VesselParams::lcg_m,
    &VesselParams::vcg_m,
    &VesselParams::y_vdot,
    &VesselParams::y_pdot,
    &VesselParams::y_rdot,
    &VesselParams::k_vdot,
    &VesselParams::k_pdot,
    &VesselParams::n_vdot,
    &VesselParams::n_rdot,
    &VesselParams::y_uv,
    &VesselParams::y_ur,
    &VesselParams::y_vv,
    &VesselParams::y_vr,
    &VesselParams::y_rv,
    &VesselParams::y_phiuv,
    &VesselParams::y_phiur,
    &VesselParams::y_phiuu,
    &VesselParams::k_uv,
    &VesselParams::k_ur,
    &VesselParams::k_vv,
    &VesselParams::k_vr,
    &VesselParams::k_rv,
    &VesselParams::k_phiuv,
    &VesselParams::k_phiur,
    &VesselParams::k_phiuu,
    &VesselParams::k_up,
    &VesselParams::k_pp,
    &VesselParams::k_p,
    &VesselParams::k_phiphiphi,
    &VesselParams::n_uv,
    &VesselParams::n_ur,
    &VesselParams::n_rr,
    &VesselParams::n_rv,
    &VesselParams::n_vv,
    &VesselParams::n_phiuv,
    &VesselParams::n_phiur,
    &VesselParams::n_phiuu,
    &VesselParams::rudder_rho_kg_m3,
    &VesselParams::rudder_area_m2,
    &VesselParams::rudder_dcl_dalpha_per_rad,
    &VesselParams::rudder_roll_arm_m,
    &VesselParams::fin_roll_arm_m,
    &VesselParams::fin_yaw_arm_m,
    &VesselParams::fin_tilt_rad,
    &VesselParams::fin_lift_slope_n_per_rad_ref,
    &VesselParams::fin_reference_speed_mps,
};
static_assert(std::size(kVesselDoubles) == 54);

void WriteAccumulator(Writer& w, const core::MetricsAccumulator& a) {
  w.F64(a.sum_phi2);
  w.F64(a.sum_p2);
  w.F64(a.sum_phi_shadow2);
  w.F64(a.sum_p_shadow2);
  w.F64(a.sum_delta2);
  w.F64(a.sum_fin2);
  w.F64(a.sum_heading2);
  w.F64(a.max_delta);
  w.F64(a.max_fin);
  w.F64(a.max_eta);
  w.U64(a.rudder_limited);
  w.U64(a.fin_limited);
  w.U64(a.count);
}

core::MetricsAccumulator ReadAccumulator(Reader& r) {
  core::MetricsAccumulator a;
  a.sum_phi2 = r.F64("metrics");
  a.sum_p2 = r.F64("metrics");
  a.sum_phi_shadow2 = r.F64("metrics");
  a.sum_p_shadow2 = r.F64("metrics");
  a.sum_delta2 = r.F64("metrics");
  a.sum_fin2 = r.F64("metrics");
  a.sum_heading2 = r.F64("metrics");
  a.max_delta = r.F64("metrics");
  a.max_fin = r.F64("metrics");
  a.max_eta = r.F64("metrics");
  a.rudder_limited = r.U64("metrics");
  a.fin_limited = r.U64("metrics");
  a.count = r.U64("metrics");
  return a;
}

void WriteConfig(Writer& w, const core::TwinConfig& c) {
  w.F64(c.speed_mps);
  for (double VesselParams::*m : kVesselDoubles) w.F64(c.vessel.*m);
  w.U8(static_cast<uint8_t>(c.vessel.variant));
  w.I32(c.sea.sea_state);
  w.Bool(c.sea.custom);
  w.F64(c.sea.hs_m);
  w.F64(c.sea.t1_s);
  w.F64(c.sea.encounter_angle_rad);
  w.U8(static_cast<uint8_t>(c.sea.encounter_mode));
  w.F64(c.heading_setpoint_rad);
  w.U8(static_cast<uint8_t>(c.controller.mode));
  const core::VscGains& v = c.controller.vsc;
  for (double g : {v.lambda_roll_per_s, v.k_roll_rad_s2, v.eps_roll_s_per_rad, v.lambda_yaw_per_s,
                   v.k_yaw_rad_s2, v.eps_yaw_s_per_rad}) {
    w.F64(g);
  }
  const core::BaselineGains& b = c.controller.baseline;
  for (double g : {b.k_psi, b.k_r_s, b.k_phi_n_per_rad, b.k_p_n_s_per_rad}) w.F64(g);
  const core::ActuatorConfig& a = c.actuators;
  for (double x : {a.rudder_max_rad, a.rudder_rate_rad_s, a.fin_max_rad, a.fin_rate_rad_s,
                   a.time_constant_s}) {
    w.F64(x);
  }
  w.U8(static_cast<uint8_t>(c.integrator));
  w.F64(c.integrator_options.rk4_max_step_s);
  w.F64(c.integrator_options.cvode_rtol);
  w.F64(c.integrator_options.cvode_atol);
  w.F64(c.control_hz);
  w.F64(c.telemetry_hz);
  w.F64(c.time_scale);
  w.U64(c.seed);
  const core::InitialState& s = c.initial_state;
  for (double x : {s.v_mps, s.p_rad_s, s.r_rad_s, s.phi_rad, s.psi_rad}) w.F64(x);
  w.F64(c.metrics_window_s);
}

core::TwinConfig ReadConfig(Reader& r) {
  core::TwinConfig c;
  c.speed_mps = r.F64("speed_mps");
  for (double VesselParams::*m : kVesselDoubles) c.vessel.*m = r.F64("vessel parameters");
  c.vessel.variant = r.Enum<core::ModelVariant>("model_variant", 2);
  c.sea.sea_state = r.I32("sea_state");
  c.sea.custom = r.Bool("sea.custom");
  c.sea.hs_m = r.F64("hs_m");
  c.sea.t1_s = r.F64("t1_s");
  c.sea.encounter_angle_rad = r.F64("encounter_angle");
  c.sea.encounter_mode = r.Enum<core::EncounterMode>("encounter_mode", 2);
  c.heading_setpoint_rad = r.F64("heading setpoint");
  c.controller.mode = r.Enum<core::ControllerMode>("controller mode", 3);
  core::VscGains& v = c.controller.vsc;
  for (double* g : {&v.lambda_roll_per_s, &v.k_roll_rad_s2, &v.eps_roll_s_per_rad,
                    &v.lambda_yaw_per_s, &v.k_yaw_rad_s2, &v.eps_yaw_s_per_rad}) {
    *g = r.F64("vsc gains");
  }
  core::BaselineGains& b = c.controller.baseline;
  for (double* g : {&b.k_psi, &b.k_r_s, &b.k_phi_n_per_rad, &b.k_p_n_s_per_rad}) {
    *g = r.F64("baseline gains");
  }
  core::ActuatorConfig& a = c.actuators;
  for (double* x : {&a.rudder_max_rad, &a.rudder_rate_rad_s, &a.fin_max_rad, &a.fin_rate_rad_s,
                    &a.time_constant_s}) {
    *x = r.F64("actuators");
  }
  c.integrator = r.Enum<core::IntegratorKind>("integrator", 2);
  c.integrator_options.rk4_max_step_s = r.F64("rk4_max_step_s");
  c.integrator_options.cvode_rtol = r.F64("cvode_rtol");
  c.integrator_options.cvode_atol = r.F64("cvode_atol");
  c.control_hz = r.F64("control_hz");
  c.telemetry_hz = r.F64("telemetry_hz");
  c.time_scale = r.F64("time_scale");
  c.seed = r.U64("seed");
  core::InitialState& s = c.initial_state;
  for (double* x : {&s.v_mps, &s.p_rad_s, &s.r_rad_s, &s.phi_rad, &s.psi_rad}) {
    *x = r.F64("initial_state");
  }
  c.metrics_window_s = r.F64("metrics_window_s");
  return c;
}

// The engine's standard text form as its whitespace-separated words, through operator<<.
std::vector<uint64_t> StreamEngineWords(const std::mt19937_64& rng) {
  std::ostringstream os;
  os << rng;
  const std::string text = os.str();
  std::vector<uint64_t> words;
  words.reserve(320);
  const char* p = text.data();
  const char* end = p + text.size();
  while (p < end) {
    if (*p == ' ') {
      ++p;
      continue;
    }
    uint64_t w = 0;
    const auto [next, ec] = std::from_chars(p, end, w);
    if (ec != std::errc()) break;
    words.push_back(w);
    p = next;
  }
  return words;
}

// The words read back through operator>> (the standard's way of setting an engine's state).
bool StreamEngineFromWords(std::span<const uint64_t> words, std::mt19937_64& rng) {
  std::string text;
  text.reserve(words.size() * 21);
  for (uint64_t x : words) {
    char buf[24];
    const auto res = std::to_chars(buf, buf + sizeof buf, x);
    if (!text.empty()) text.push_back(' ');
    text.append(buf, res.ptr);
  }
  std::istringstream is(text);
  is >> rng;
  return !is.fail();
}

// Whether this build's engine object is exactly the words of its text form (libstdc++: the 312
// state words, then the index), checked once on engines at several positions of their state:
// then the words are copied instead of printed and parsed through the locale's num_put/num_get
// (~0.6 M instructions per restored twin). Otherwise the stream path above is used.
bool EngineIsItsTextForm() {
  static const bool same = [] {
    if constexpr (!std::is_trivially_copyable_v<std::mt19937_64> ||
                  sizeof(std::mt19937_64) % sizeof(uint64_t) != 0) {
      return false;
    } else {
      constexpr size_t kWords = sizeof(std::mt19937_64) / sizeof(uint64_t);
      for (unsigned long long discard : {0ull, 1ull, 155ull, 311ull, 312ull, 313ull, 1000ull}) {
        std::mt19937_64 e(20240601u + discard);
        e.discard(discard);
        const std::vector<uint64_t> text = StreamEngineWords(e);
        std::array<uint64_t, kWords> raw{};
        std::memcpy(raw.data(), &e, sizeof e);
        if (text.size() != kWords || !std::equal(text.begin(), text.end(), raw.begin())) {
          return false;
        }
        std::mt19937_64 copied, streamed;
        std::memcpy(static_cast<void*>(&copied), raw.data(), sizeof copied);
        if (!StreamEngineFromWords(text, streamed) || !(copied == e) || !(streamed == e) ||
            copied() != streamed()) {
          return false;
        }
      }
      return true;
    }
  }();
  return same;
}

}  // namespace

std::vector<uint64_t> EngineStateWords(const std::mt19937_64& rng) {
  if (!EngineIsItsTextForm()) return StreamEngineWords(rng);
  std::vector<uint64_t> words(sizeof rng / sizeof(uint64_t));
  std::memcpy(words.data(), &rng, sizeof rng);
  return words;
}

bool EngineFromStateWords(std::span<const uint64_t> words, std::mt19937_64& rng) {
  if (!EngineIsItsTextForm()) {
    std::mt19937_64 read;
    if (!StreamEngineFromWords(words, read) ||
        StreamEngineWords(read) != std::vector<uint64_t>(words.begin(), words.end())) {
      return false;
    }
    rng = read;
    return true;
  }
  // operator>> reads every sequence of this many words (and prints it back the same).
  if (words.size() != sizeof rng / sizeof(uint64_t)) return false;
  std::memcpy(static_cast<void*>(&rng), words.data(), sizeof rng);
  return true;
}

namespace {

size_t EngineWordCount() {
  static const size_t n = EngineStateWords(std::mt19937_64{}).size();
  return n;
}

void WriteState(Writer& w, const core::TwinState& s) {
  w.F64(s.t_s);
  w.U64(s.tick);
  w.U64(s.seq);
  for (int i = 0; i < core::kTwinStates; ++i) w.F64(s.x[i]);
  w.F64(s.command[0]);
  w.F64(s.command[1]);
  w.F64(s.noise[0]);
  w.F64(s.noise[1]);
  w.F64(s.last_control.u[0]);
  w.F64(s.last_control.u[1]);
  w.F64(s.last_control.s1);
  w.F64(s.last_control.s2);
  w.Bool(s.bumpless.active);
  w.F64(s.bumpless.last_command[0]);
  w.F64(s.bumpless.last_command[1]);
  const std::vector<uint64_t> words = EngineStateWords(s.rng);
  w.U32(static_cast<uint32_t>(words.size()));
  for (uint64_t x : words) w.U64(x);
  const core::MetricsTracker::Contents m = s.metrics.contents();
  w.F64(m.dt);
  w.U64(m.bucket_ticks);
  w.U64(m.ticks_in_current);
  w.I32(m.current);
  w.I32(m.filled);
  WriteAccumulator(w, m.total);
  w.U32(static_cast<uint32_t>(m.buckets.size()));
  for (const core::MetricsAccumulator& a : m.buckets) WriteAccumulator(w, a);
  w.F64(s.wave_direction_rad);
  w.U8(static_cast<uint8_t>(s.status));
  w.Str(s.fault_reason);
}

constexpr size_t kMaxFaultReasonBytes = 4096;

void ReadState(Reader& r, core::TwinState& s) {
  s.t_s = r.F64("t_s");
  s.tick = r.U64("tick");
  s.seq = r.U64("seq");
  for (int i = 0; i < core::kTwinStates; ++i) s.x[i] = r.F64("state vector");
  s.command[0] = r.F64("command");
  s.command[1] = r.F64("command");
  s.noise[0] = r.F64("noise");
  s.noise[1] = r.F64("noise");
  s.last_control.u[0] = r.F64("last_control");
  s.last_control.u[1] = r.F64("last_control");
  s.last_control.s1 = r.F64("last_control");
  s.last_control.s2 = r.F64("last_control");
  s.bumpless.active = r.Bool("bumpless.active");
  s.bumpless.last_command[0] = r.F64("bumpless.last_command");
  s.bumpless.last_command[1] = r.F64("bumpless.last_command");
  const uint32_t n_words = r.U32("rng");
  if (r.ok() && n_words != EngineWordCount()) {
    r.Fail("rng: " + std::to_string(n_words) + " words, this build's mt19937_64 has " +
           std::to_string(EngineWordCount()));
  }
  if (r.ok()) {
    std::vector<uint64_t> words(n_words);
    for (uint64_t& x : words) x = r.U64("rng");
    // The standard text form is exact: what was read must print back the same words.
    if (r.ok() && !EngineFromStateWords(words, s.rng)) r.Fail("rng: not a valid engine state");
  }
  core::MetricsTracker::Contents m;
  m.dt = r.F64("metrics.dt");
  m.bucket_ticks = r.U64("metrics.bucket_ticks");
  m.ticks_in_current = r.U64("metrics.ticks_in_current");
  m.current = r.I32("metrics.current");
  m.filled = r.I32("metrics.filled");
  m.total = ReadAccumulator(r);
  const uint32_t n_buckets = r.U32("metrics buckets");
  if (r.ok() && n_buckets != m.buckets.size()) {
    r.Fail("metrics: " + std::to_string(n_buckets) + " buckets, this build has " +
           std::to_string(m.buckets.size()));
  }
  for (size_t i = 0; i < m.buckets.size() && r.ok(); ++i) m.buckets[i] = ReadAccumulator(r);
  if (r.ok()) {
    constexpr int kBuckets = core::MetricsTracker::kWindowBuckets;
    if (m.current < 0 || m.current >= kBuckets || m.filled < 0 || m.filled > kBuckets - 1 ||
        m.bucket_ticks < 1 || m.ticks_in_current >= m.bucket_ticks) {
      r.Fail("metrics: bucket indices out of range");
    }
  }
  // Only contents known to be in range reach the tracker (it indexes its buckets with them).
  if (r.ok()) s.metrics = core::MetricsTracker::FromContents(m);
  s.wave_direction_rad = r.F64("wave_direction_rad");
  s.status = r.Enum<core::TwinStatus>("status", 3);
  s.fault_reason = r.Str("fault_reason", kMaxFaultReasonBytes);
}

bool AllFinite(std::initializer_list<double> values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

// What the engine assumes of a restored record, beyond the format itself. Returns "" when fine.
std::string CheckRecord(const DecodedRecord& rec) {
  const TwinSpec& spec = rec.spec;
  const core::TwinConfig& c = spec.config;
  if (!IsValidTwinId(spec.id)) return "id '" + spec.id + "' is not a valid twin id";
  if (!IsValidUtf8(spec.name) || !IsValidUtf8(rec.state.fault_reason)) {
    return "name or fault reason is not UTF-8";
  }
  // The wire-visible configuration must pass the same validation as a POST body.
  Result<TwinSpec> wire = ParseTwinSpec(TwinConfigJson(spec));
  if (!wire.ok()) return "configuration: " + wire.problem().detail;
  if (!SameConfiguration(*wire, spec)) return "configuration does not round-trip";
  // The rest of the configuration is not settable on the wire; it must at least be usable.
  const core::VesselParams& v = c.vessel;
  for (double VesselParams::*m : kVesselDoubles) {
    if (!std::isfinite(v.*m)) return "vessel parameters are not finite";
  }
  if (!(v.rho_kg_m3 > 0 && v.volume_m3 > 0 && v.ix_kg_m2 > 0 && v.iz_kg_m2 > 0 && v.g_m_s2 > 0 &&
        v.fin_reference_speed_mps > 0)) {
    return "vessel parameters out of range";
  }
  const core::IntegratorOptions& o = c.integrator_options;
  const double period = 1.0 / c.control_hz;
  if (!(o.rk4_max_step_s > 0 && o.rk4_max_step_s <= 1 && period / o.rk4_max_step_s <= 1000) ||
      !(o.cvode_rtol > 0 && o.cvode_rtol < 1) || !(o.cvode_atol > 0 && o.cvode_atol < 1)) {
    return "integrator options out of range";
  }
  if (!AllFinite({c.sea.hs_m, c.sea.t1_s})) return "sea: hs_m / t1_s not finite";

  const core::TwinState& s = rec.state;
  // The metrics tracker must be the one this configuration makes (same tick and bucket size).
  core::MetricsTracker fresh;
  fresh.Configure(period, c.metrics_window_s);
  const core::MetricsTracker::Contents have = s.metrics.contents(), want = fresh.contents();
  if (have.dt != want.dt || have.bucket_ticks != want.bucket_ticks) {
    return "metrics window does not match the configuration";
  }
  if (!AllFinite({s.t_s}) || s.t_s < 0) return "t_s is not a finite time >= 0";
  // A faulted twin may hold the non-finite values that faulted it; a live one may not.
  if (s.status != core::TwinStatus::kFaulted) {
    if (!s.x.allFinite() || !s.command.allFinite() || !s.noise.allFinite() ||
        !s.last_control.u.allFinite() || !s.bumpless.last_command.allFinite() ||
        !AllFinite({s.last_control.s1, s.last_control.s2, s.wave_direction_rad})) {
      return "state is not finite but the twin is not faulted";
    }
  }
  return {};
}

// The twin id at the start of a payload, when it reads as one (for problem reports).
std::string PeekTwinId(std::string_view payload) {
  Reader r(payload);
  std::string id = r.Str("id", 36);
  return r.ok() && IsValidTwinId(id) ? id : std::string();
}

std::string HexU32(uint32_t v) {
  static const char* kDigits = "0123456789abcdef";
  std::string s = "0x";
  for (int i = 7; i >= 0; --i) s.push_back(kDigits[(v >> (4 * i)) & 0xFu]);
  return s;
}

}  // namespace

uint32_t Crc32(std::string_view bytes, uint32_t crc) {
  const auto& t = kCrcTables;
  crc = ~crc;
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  size_t n = bytes.size();
  for (; n >= 8; n -= 8, p += 8) {
    const uint32_t lo = LoadLe32(p) ^ crc, hi = LoadLe32(p + 4);
    crc = t[7][lo & 0xFFu] ^ t[6][(lo >> 8) & 0xFFu] ^ t[5][(lo >> 16) & 0xFFu] ^ t[4][lo >> 24] ^
          t[3][hi & 0xFFu] ^ t[2][(hi >> 8) & 0xFFu] ^ t[1][(hi >> 16) & 0xFFu] ^ t[0][hi >> 24];
  }
  for (; n > 0; --n, ++p) crc = t[0][(crc ^ *p) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

std::string EncodeSnapshotRecord(const TwinSpec& identity, const core::TwinConfig& config,
                                 const core::TwinState& state, const json& extras) {
  std::string payload;
  payload.reserve(10 * 1024);
  Writer w(payload);
  w.Str(identity.id);
  w.Str(identity.name);
  w.U8(static_cast<uint8_t>((identity.id_given ? 1 : 0) | (identity.name_given ? 2 : 0) |
                            (identity.seed_given ? 4 : 0)));
  WriteConfig(w, config);
  WriteState(w, state);
  std::string extras_text;
  if (!extras.is_null()) {
    try {
      extras_text = extras.dump(-1, ' ', false, json::error_handler_t::replace);
    } catch (...) {
      extras_text.clear();
    }
  }
  w.Str(extras_text);

  std::string out;
  out.reserve(kSnapshotRecordHeaderBytes + payload.size());
  Writer frame(out);
  frame.U32(kSnapshotRecordMarker);
  frame.U32(static_cast<uint32_t>(payload.size()));
  frame.U32(Crc32(payload));
  out += payload;
  return out;
}

std::string EncodeSnapshotRecord(const TwinSpec& identity, const core::Twin& twin,
                                 const json& extras) {
  return EncodeSnapshotRecord(identity, twin.config(), twin.state(), extras);
}

std::string EncodeSnapshot(std::span<const std::string> records, int64_t created_unix_ns) {
  size_t total = kSnapshotHeaderBytes;
  for (const std::string& r : records) total += r.size();
  std::string out;
  out.reserve(total);
  out.append(kSnapshotMagic);
  Writer w(out);
  w.U32(kSnapshotSchemaVersion);
  w.U32(static_cast<uint32_t>(records.size()));
  w.I64(created_unix_ns);
  w.U32(Crc32(out));
  for (const std::string& r : records) out += r;
  return out;
}

core::Twin DecodedRecord::Restore() const { return core::Twin::FromState(spec.config, state); }

std::string SnapshotProblem::Text() const {
  std::string s = "byte " + std::to_string(offset);
  if (!twin_id.empty()) s += " (twin '" + twin_id + "')";
  return s + ": " + reason;
}

Result<DecodedRecord> DecodeSnapshotPayload(std::string_view payload) {
  try {
    DecodedRecord rec;
    Reader r(payload);
    rec.spec.id = r.Str("id", 36);
    rec.spec.name = r.Str("name", 4 * kMaxNameLength);
    const uint8_t flags = r.U8("identity flags");
    if (r.ok() && flags > 7) r.Fail("identity flags: unknown bits");
    rec.spec.id_given = (flags & 1) != 0;
    rec.spec.name_given = (flags & 2) != 0;
    rec.spec.seed_given = (flags & 4) != 0;
    rec.spec.config = ReadConfig(r);
    if (r.ok()) ReadState(r, rec.state);
    const std::string extras = r.Str("extras", kMaxSnapshotExtrasBytes);
    if (r.ok() && r.remaining() != 0) {
      r.Fail(std::to_string(r.remaining()) + " bytes after the end of the record");
    }
    if (!r.ok()) return MakeProblem(422, r.error());
    if (!extras.empty()) {
      JsonBodyLimits limits;
      limits.max_bytes = kMaxSnapshotExtrasBytes;
      limits.max_array_length = 100000;
      Result<json> parsed = ParseJsonBody(extras, limits);
      if (!parsed.ok()) return MakeProblem(422, "extras: " + parsed.problem().detail);
      rec.extras = std::move(parsed).value();
    }
    if (const std::string bad = CheckRecord(rec); !bad.empty()) return MakeProblem(422, bad);
    return rec;
  } catch (const std::exception& e) {
    return MakeProblem(422, std::string("unreadable record: ") + e.what());
  }
}

SnapshotReadResult DecodeSnapshot(std::string_view file) {
  SnapshotReadResult out;
  auto problem = [&](uint64_t at, std::string id, std::string reason) {
    out.problems.push_back({at, std::move(id), std::move(reason)});
  };
  try {
    if (file.empty()) {
      problem(0, "", "empty file");
      return out;
    }
    if (file.size() < kSnapshotHeaderBytes) {
      problem(0, "", "truncated header (" + std::to_string(file.size()) + " bytes)");
      return out;
    }
    if (file.substr(0, kSnapshotMagic.size()) != kSnapshotMagic) {
      problem(0, "", "not a shiptwin snapshot (bad magic)");
      return out;
    }
    out.schema_version = LoadU32(file, 8);
    if (out.schema_version != kSnapshotSchemaVersion) {
      problem(8, "",
              "schema version " + std::to_string(out.schema_version) + " (this build reads " +
                  std::to_string(kSnapshotSchemaVersion) + ")");
      return out;
    }
    out.records_declared = LoadU32(file, 12);
    out.created_unix_ns =
        static_cast<int64_t>(uint64_t{LoadU32(file, 16)} | (uint64_t{LoadU32(file, 20)} << 32));
    const uint32_t header_crc = LoadU32(file, 24);
    out.header_ok = Crc32(file.substr(0, 24)) == header_crc;
    if (!out.header_ok) {
      // The records carry their own checksums: read them anyway, without trusting the count.
      problem(24, "", "header checksum mismatch (record count not trusted)");
    }

    std::string marker;
    Writer(marker).U32(kSnapshotRecordMarker);
    // A record frame at `at` whose length fits and whose checksum verifies.
    auto valid_frame = [&](size_t at) {
      if (file.size() - at < kSnapshotRecordHeaderBytes) return false;
      if (LoadU32(file, at) != kSnapshotRecordMarker) return false;
      const uint32_t len = LoadU32(file, at + 4);
      if (len > kMaxSnapshotPayloadBytes || len > file.size() - at - kSnapshotRecordHeaderBytes) {
        return false;
      }
      return Crc32(file.substr(at + kSnapshotRecordHeaderBytes, len)) == LoadU32(file, at + 8);
    };
    // Skips a bad record: the next marker after `at` that starts a valid frame, or the end.
    auto resync = [&](size_t at) {
      size_t p = at + 1;
      while (true) {
        p = file.find(marker, p);
        if (p == std::string_view::npos) return file.size();
        if (valid_frame(p)) return p;
        ++p;
      }
    };

    std::unordered_set<std::string> ids;  // of the twins kept so far
    size_t records_seen = 0;
    size_t at = kSnapshotHeaderBytes;
    while (at < file.size()) {
      ++records_seen;
      const size_t left = file.size() - at;
      if (left < kSnapshotRecordHeaderBytes) {
        problem(at, "", "truncated record header (" + std::to_string(left) + " bytes left)");
        break;
      }
      if (LoadU32(file, at) != kSnapshotRecordMarker) {
        problem(at, "", "no record marker");
        at = resync(at);
        continue;
      }
      const uint32_t len = LoadU32(file, at + 4);
      const size_t body = at + kSnapshotRecordHeaderBytes;
      if (len > kMaxSnapshotPayloadBytes || len > file.size() - body) {
        const std::string_view partial = file.substr(body);
        problem(at, PeekTwinId(partial),
                len > kMaxSnapshotPayloadBytes
                    ? "record length " + std::to_string(len) + " over the limit"
                    : "truncated record (" + std::to_string(len) + " bytes announced, " +
                          std::to_string(file.size() - body) + " present)");
        at = resync(at);
        continue;
      }
      const std::string_view payload = file.substr(body, len);
      const uint32_t crc = Crc32(payload);
      if (crc != LoadU32(file, at + 8)) {
        problem(at, PeekTwinId(payload),
                "checksum mismatch (stored " + HexU32(LoadU32(file, at + 8)) + ", computed " +
                    HexU32(crc) + ")");
        at = resync(at);
        continue;
      }
      Result<DecodedRecord> rec = DecodeSnapshotPayload(payload);
      if (!rec.ok()) {
        problem(at, PeekTwinId(payload), rec.problem().detail);
      } else {
        if (!ids.insert(rec->spec.id).second) {
          problem(at, rec->spec.id, "duplicate twin id (the first record is kept)");
        } else {
          rec->offset = at;
          out.twins.push_back(std::move(rec).value());
        }
      }
      at = body + len;
    }
    if (out.header_ok && records_seen != out.records_declared) {
      problem(file.size(), "",
              "the header announces " + std::to_string(out.records_declared) + " records, " +
                  std::to_string(records_seen) + " found (file truncated?)");
    }
  } catch (const std::exception& e) {
    problem(0, "", std::string("unreadable snapshot: ") + e.what());
  }
  return out;
}

}  // namespace shiptwin::api
