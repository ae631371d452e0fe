#include "api/snapshot.h"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <type_traits>
#include <unordered_set>
#include <utility>

#include "api/json_body.h"

namespace shiptwin::api {

using core::FieldInfo;
using nlohmann::json;

namespace {

// CRC-32, slicing-by-8: kCrcTables[k][i] is the CRC of byte i followed by k zero bytes, so eight
// bytes fold in with eight lookups (a unit test compares with the bytewise definition).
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

uint32_t LoadU32(std::string_view bytes, size_t at) {
  return LoadLe32(reinterpret_cast<const unsigned char*>(bytes.data() + at));
}
void PutU32(std::string& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}

// The engine's standard text form as its words, and back, through operator<< / operator>>.
std::vector<uint64_t> StreamEngineWords(const std::mt19937_64& rng) {
  std::ostringstream os;
  os << rng;
  std::istringstream is(os.str());
  std::vector<uint64_t> words;
  for (uint64_t w = 0; is >> w;) words.push_back(w);
  return words;
}
bool StreamEngineFromWords(std::span<const uint64_t> words, std::mt19937_64& rng) {
  std::ostringstream os;
  for (uint64_t w : words) os << w << ' ';
  std::istringstream is(os.str());
  is >> rng;
  return !is.fail();
}

// Whether the engine object is exactly the words of its text form (libstdc++), checked once at
// several positions: then they are copied, not printed and parsed (~0.6 M instructions a twin).
bool EngineIsItsTextForm() {
  static const bool same = [] {
    if constexpr (!std::is_trivially_copyable_v<std::mt19937_64>) return false;
    for (unsigned long long discard : {0ull, 1ull, 155ull, 311ull, 312ull, 313ull, 1000ull}) {
      std::mt19937_64 e(20240601u + discard), copied, streamed;
      e.discard(discard);
      const std::vector<uint64_t> text = StreamEngineWords(e);
      if (text.size() * sizeof(uint64_t) != sizeof e || std::memcmp(text.data(), &e, sizeof e)) {
        return false;
      }
      std::memcpy(static_cast<void*>(&copied), text.data(), sizeof copied);
      if (!StreamEngineFromWords(text, streamed) || !(copied == e) || !(streamed == e) ||
          copied() != streamed()) {
        return false;
      }
    }
    return true;
  }();
  return same;
}

// Schema 2: the state by the names its Visit declares.
constexpr uint64_t kQuietNanBits = 0x7ff8000000000000u;

json DoubleJson(double v) {
  if (std::isfinite(v)) return v;
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  const auto bits = std::bit_cast<uint64_t>(v);
  if (bits == kQuietNanBits) return "nan";
  char hex[24];
  std::snprintf(hex, sizeof hex, "nan:%016" PRIx64, bits);
  return hex;
}

bool ReadDouble(const json& j, double& out) {
  const std::string* s = j.get_ptr<const std::string*>();
  uint64_t bits = kQuietNanBits;
  if (j.is_number() || (s && (*s == "inf" || *s == "-inf"))) {
    out = j.is_number() ? j.get<double>() : (*s)[0] == '-' ? -core::kInf : core::kInf;
    return true;
  }
  if (!s || (*s != "nan" &&
             (s->size() != 20 || s->compare(0, 4, "nan:") != 0 ||
              std::from_chars(s->data() + 4, s->data() + 20, bits, 16).ptr != s->data() + 20))) {
    return false;
  }
  out = std::bit_cast<double>(bits);
  return std::isnan(out);
}

template <class T>
inline constexpr bool kIsStdArray = false;
template <class T, size_t N>
inline constexpr bool kIsStdArray<std::array<T, N>> = true;

// Writes the members a Visit declares into an object.
struct StateWriter {
  json& out;

  template <class T>
  static json Value(const T& m, const FieldInfo& f) {
    if constexpr (core::kIsLazyBox<T>) {
      return Value(m.get(), f);
    } else if constexpr (std::is_same_v<T, double>) {
      return DoubleJson(m);
    } else if constexpr (std::is_enum_v<T>) {
      const auto i = static_cast<size_t>(m);
      return i < f.enum_names.size() ? json(std::string(f.enum_names[i])) : json(i);
    } else if constexpr (std::is_same_v<T, core::TwinVector>) {
      json o = json::object();
      for (int i = 0; i < core::kTwinStates; ++i) {
        o[std::string(core::kTwinStateNames[i])] = DoubleJson(m[i]);
      }
      return o;
    } else if constexpr (std::is_same_v<T, core::Vec2>) {
      return json::array({DoubleJson(m[0]), DoubleJson(m[1])});
    } else if constexpr (std::is_same_v<T, core::EstVector> || std::is_same_v<T, core::EstMatrix> ||
                         std::is_same_v<T, core::SeaVector> || std::is_same_v<T, core::SeaMatrix> ||
                         std::is_same_v<T, core::SeaCross>) {
      // A vector by index, a matrix row by row (row-major).
      json a = json::array();
      for (Eigen::Index r = 0; r < m.rows(); ++r) {
        for (Eigen::Index c = 0; c < m.cols(); ++c) a.push_back(DoubleJson(m(r, c)));
      }
      return a;
    } else if constexpr (std::is_same_v<T, core::Measurement>) {
      // An absent channel (NaN) is null.
      json o = json::object();
      core::Measurement::Visit(m, [&o](const double& d, const FieldInfo& fi) {
        o[std::string(fi.name)] = std::isnan(d) ? json(nullptr) : DoubleJson(d);
      });
      return o;
    } else if constexpr (std::is_same_v<T, std::mt19937_64>) {
      return EngineStateWords(m);
    } else if constexpr (std::is_same_v<T, core::MetricsTracker>) {
      return Value(m.contents(), f);
    } else if constexpr (core::HasFields<T>) {
      json o = json::object();
      T::Visit(m, StateWriter{o});
      return o;
    } else if constexpr (kIsStdArray<T>) {
      json a = json::array();
      for (const auto& e : m) a.push_back(Value(e, f));
      return a;
    } else {
      return m;  // bool, integers, strings, JSON
    }
  }
  template <class T>
  void operator()(const T& m, const FieldInfo& f) {
    out[std::string(f.name)] = Value(m, f);
  }
  template <class Fn>
  void Group(const FieldInfo& f, Fn&& fn) {
    json o = json::object();
    StateWriter w{o};
    fn(w);
    out[std::string(f.name)] = std::move(o);
  }
};

// Reads the members a Visit declares: all of them and nothing else; the first problem is kept.
struct StateReader {
  const json& in;
  std::string at;  // "state/metrics/"
  std::string* error;
  std::vector<std::string> seen = {};

  bool Fail(const std::string& where, const std::string& what) {
    if (error->empty()) *error = where + ": " + what;
    return false;
  }
  template <class T>
  bool Read(const json& j, T& m, const FieldInfo& f, const std::string& where) {
    if constexpr (core::kIsLazyBox<T>) {
      return Read(j, m.mut(), f, where);
    } else if constexpr (std::is_same_v<T, double>) {
      return ReadDouble(j, m) || Fail(where, "not a number");
    } else if constexpr (std::is_same_v<T, bool>) {
      if (!j.is_boolean()) return Fail(where, "not a boolean");
      m = j.get<bool>();
    } else if constexpr (std::is_integral_v<T>) {
      if (j.is_number_unsigned() && std::in_range<T>(j.get<uint64_t>())) {
        m = static_cast<T>(j.get<uint64_t>());
      } else if (j.is_number_integer() && std::in_range<T>(j.get<int64_t>())) {
        m = static_cast<T>(j.get<int64_t>());
      } else {
        return Fail(where, "not an integer in range");
      }
    } else if constexpr (std::is_enum_v<T>) {
      for (size_t i = 0; i < f.enum_names.size(); ++i) {
        if (j.is_string() && j.get_ref<const std::string&>() == f.enum_names[i]) {
          m = static_cast<T>(i);
          return true;
        }
      }
      return Fail(where, "unknown value " + j.dump());
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (!j.is_string()) return Fail(where, "not a string");
      m = j.get<std::string>();
    } else if constexpr (std::is_same_v<T, json>) {
      m = j;
    } else if constexpr (std::is_same_v<T, core::Vec2>) {
      if (!j.is_array() || j.size() != 2) return Fail(where, "not an array of 2 numbers");
      return Read(j[0], m[0], f, where + "/0") && Read(j[1], m[1], f, where + "/1");
    } else if constexpr (std::is_same_v<T, core::EstVector> || std::is_same_v<T, core::EstMatrix> ||
                         std::is_same_v<T, core::SeaVector> || std::is_same_v<T, core::SeaMatrix> ||
                         std::is_same_v<T, core::SeaCross>) {
      // The sea parameters' arrays of a state written before the steady offsets
      // (core::kSeaParamsBeforeOffsets): the leading block, the rest 0 (the estimator gives
      // a parameter of variance 0 its prior). Each dimension of kSeaParams had that many; the
      // states' own arrays (11) are not touched.
      Eigen::Index rows = m.rows(), cols = m.cols();
      const auto before = [](Eigen::Index d) {
        return d == core::kSeaParams ? Eigen::Index{core::kSeaParamsBeforeOffsets} : d;
      };
      if (j.is_array() && j.size() == static_cast<size_t>(before(rows) * before(cols))) {
        rows = before(rows);
        cols = before(cols);
      }
      const size_t n = static_cast<size_t>(rows * cols);
      if (!j.is_array() || j.size() != n) {
        return Fail(where, "not an array of " + std::to_string(m.rows() * m.cols()) + " numbers");
      }
      m.setZero();
      for (Eigen::Index r = 0; r < rows; ++r) {
        for (Eigen::Index c = 0; c < cols; ++c) {
          const size_t i = static_cast<size_t>(r * cols + c);
          if (!Read(j[i], m(r, c), f, where + "/" + std::to_string(i))) return false;
        }
      }
    } else if constexpr (std::is_same_v<T, core::Measurement>) {
      if (!j.is_object()) return Fail(where, "not an object");
      StateReader sub{j, where + "/", error};
      core::Measurement::Visit(m, [&](double& d, const FieldInfo& fi) {
        if (const json* e = sub.Member(fi)) {
          if (e->is_null()) {
            d = core::kAbsent;
          } else {
            sub.Read(*e, d, fi, where + "/" + std::string(fi.name));
          }
        }
      });
      return sub.Finish();
    } else if constexpr (std::is_same_v<T, core::TwinVector>) {
      if (!j.is_object()) return Fail(where, "not an object");
      StateReader x{j, where + "/", error};
      for (int i = 0; i < core::kTwinStates; ++i) {
        x(m[i], {.name = core::kTwinStateNames[i]});
      }
      return x.Finish();
    } else if constexpr (std::is_same_v<T, std::mt19937_64>) {
      std::vector<uint64_t> words;
      if (!Read(j, words, f, where)) return false;
      if (!EngineFromStateWords(words, m)) {
        return Fail(where,
                    std::to_string(words.size()) + " words: not a state of this build's engine");
      }
    } else if constexpr (std::is_same_v<T, core::MetricsTracker>) {
      core::MetricsTracker::Contents c;
      if (!Read(j, c, f, where)) return false;
      if (!c.InRange()) return Fail(where, "bucket indices out of range");
      if (!c.CountsConsistent()) return Fail(where, "bucket tick counts inconsistent");
      m = core::MetricsTracker::FromContents(c);
    } else if constexpr (core::HasFields<T>) {
      if (!j.is_object()) return Fail(where, "not an object");
      StateReader sub{j, where + "/", error};
      T::Visit(m, sub);
      return sub.Finish();
    } else if constexpr (kIsStdArray<T> || std::is_same_v<T, std::vector<uint64_t>>) {
      if constexpr (!kIsStdArray<T>) m.resize(j.is_array() ? j.size() : 0);
      if (!j.is_array() || j.size() != m.size()) {
        return Fail(where, "not an array of " + std::to_string(m.size()));
      }
      for (size_t i = 0; i < m.size(); ++i) {
        if (!Read(j[i], m[i], f, where + "/" + std::to_string(i))) return false;
      }
    } else {
      static_assert(sizeof(T) == 0, "a member type the snapshot codec does not store");
    }
    return true;
  }
  // The member `f` of `in`; null when it is missing (a problem unless it was added later).
  const json* Member(const FieldInfo& f) {
    seen.emplace_back(f.name);
    const auto it = in.find(seen.back());
    if (it == in.end() && !f.added_later) Fail(at + seen.back(), "missing");
    return error->empty() && it != in.end() ? &*it : nullptr;
  }
  template <class T>
  void operator()(T& m, const FieldInfo& f) {
    if (const json* j = Member(f)) Read(*j, m, f, at + seen.back());
  }
  template <class Fn>
  void Group(const FieldInfo& f, Fn&& fn) {
    const json* j = Member(f);
    if (!j || (!j->is_object() && !Fail(at + seen.back(), "not an object"))) return;
    StateReader sub{*j, at + seen.back() + "/", error};
    fn(sub);
    sub.Finish();
  }
  bool Finish() {
    for (const auto& [key, value] : in.items()) {
      if (std::find(seen.begin(), seen.end(), key) == seen.end()) {
        return Fail(at + key, "unknown member (written by a newer build?)");
      }
    }
    return error->empty();
  }
};

std::string FirstProblem(const Problem& p) {
  return p.errors.empty() ? p.detail : p.errors[0].pointer + ": " + p.errors[0].detail;
}

constexpr std::string_view kIdPrefix = "{\"id\":\"";

Result<DecodedRecord> ReadSnapshotPayloadV2(std::string_view payload) {
  Result<json> parsed = ParseJsonBody(
      payload, JsonBodyLimits{.max_bytes = kMaxSnapshotPayloadBytes, .max_array_length = 100000});
  if (!parsed.ok()) return MakeProblem(422, "not a JSON record: " + parsed.problem().detail);
  if (!parsed->is_object()) return MakeProblem(422, "not a JSON object");
  DecodedRecord rec;
  std::string error, id, name;
  json config;
  StateReader r{*parsed, "", &error};
  r(id, {.name = "id"});
  r(name, {.name = "name"});
  r(rec.spec.id_given, {.name = "id_given"});
  r(rec.spec.name_given, {.name = "name_given"});
  r(rec.spec.seed_given, {.name = "seed_given"});
  r(config, {.name = "config"});
  r(rec.state, {.name = "state"});
  r(rec.extras, {.name = "extras"});
  if (!r.Finish()) return MakeProblem(422, error);
  if (!config.is_object() || !config.contains("seed") || config.contains("id") ||
      config.contains("name")) {
    return MakeProblem(422, "config: not an object with a seed and without id or name");
  }
  config["id"] = id;
  config["name"] = name;
  Result<TwinSpec> spec = ParseTwinSpec(config);
  if (!spec.ok()) return MakeProblem(422, "configuration: " + FirstProblem(spec.problem()));
  rec.spec = {{spec->id, spec->name, rec.spec.id_given, rec.spec.name_given, rec.spec.seed_given},
              spec->config};
  return rec;
}

bool AllFinite(std::initializer_list<double> v) {
  return std::all_of(v.begin(), v.end(), [](double d) { return std::isfinite(d); });
}

// What the engine assumes of a restored record, beyond the format itself. Returns "" when fine.
std::string CheckRecord(const DecodedRecord& rec) {
  const TwinSpec& spec = rec.spec;
  const core::TwinConfig& c = spec.config;
  if (!IsValidTwinId(spec.id)) return "id '" + spec.id + "' is not a valid twin id";
  if (!IsValidUtf8(spec.name) || !IsValidUtf8(rec.state.fault_reason)) {
    return "name or fault reason is not UTF-8";
  }
  // The configuration must pass the same validation as a POST body.
  Result<TwinSpec> wire = ParseTwinSpec(TwinConfigJson(spec));
  if (!wire.ok()) return "configuration: " + FirstProblem(wire.problem());
  if (!SameConfiguration(*wire, spec)) return "configuration does not round-trip";
  if (!AllFinite({c.sea.hs_m, c.sea.t1_s})) return "sea: hs_m / t1_s not finite";

  const core::TwinState& s = rec.state;
  // The metrics tracker must be the one this configuration makes (same tick and bucket size).
  core::MetricsTracker fresh;
  fresh.Configure(1.0 / c.control_hz, c.metrics_window_s);
  const core::MetricsTracker::Contents have = s.metrics.contents(), want = fresh.contents();
  if (have.dt != want.dt || have.bucket_ticks != want.bucket_ticks) {
    return "metrics window does not match the configuration";
  }
  if (!AllFinite({s.t_s}) || s.t_s < 0) return "t_s is not a finite time >= 0";
  // A faulted twin may hold the non-finite values that faulted it; a live one may not.
  if (s.status != core::TwinStatus::kFaulted) {
    if (!s.x.allFinite() || !s.command.allFinite() || !s.noise.allFinite() ||
        !s.last_control.u.allFinite() || !s.bumpless.last_command.allFinite() ||
        !AllFinite(
            {s.last_control.s1, s.last_control.s2, s.wave_direction_rad, s.wave_filter_psi_rad})) {
      return "state is not finite but the twin is not faulted";
    }
    // NaN, NaN: a state without a position (restored at the configured start).
    const core::GeoPosition& pos = s.position;
    if (!(std::isnan(pos.lat_rad) && std::isnan(pos.lon_rad)) &&
        !(AllFinite({pos.lat_rad, pos.lon_rad}) && std::abs(pos.lat_rad) <= core::kPi / 2 &&
          std::abs(pos.lon_rad) <= core::kPi)) {
      return "position is not a latitude and a longitude";
    }
    // A measured twin's estimator and times (NaN times: before its first item).
    const core::EstimatorState& e = s.estimator;
    if (!s.advice.allFinite() || !e.x.allFinite() || !e.P.allFinite() || !e.command.allFinite() ||
        !AllFinite({e.t_s, e.nis, e.nis_inside}) || e.nis_dof < 0) {
      return "estimator state is not finite but the twin is not faulted";
    }
    if (std::isnan(s.time_origin_s) != std::isnan(s.last_ship_t_s) || std::isinf(s.time_origin_s) ||
        std::isinf(s.last_ship_t_s)) {
      return "time_origin_s and last_ship_t_s are not both ship times or both null";
    }
  }
  return {};
}

// The twin id of a payload, when it reads as one (for problem reports).
std::string PeekTwinId(std::string_view payload, uint32_t version) {
  std::string id;
  if (version == 1) {
    ReadSnapshotPayloadV1(payload, &id);
  } else if (const json j = json::parse(payload, nullptr, false); j.is_object()) {
    id = j.value("id", json()).is_string() ? j["id"].get<std::string>() : "";
  } else if (payload.substr(0, kIdPrefix.size()) == kIdPrefix) {  // written first: a prefix
    const std::string_view rest = payload.substr(kIdPrefix.size());
    id = std::string(rest.substr(0, std::min(rest.find('"'), size_t{37})));
  }
  return IsValidTwinId(id) ? id : std::string();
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

std::string EncodeSnapshotRecord(const TwinIdentity& identity, const core::TwinConfig& config,
                                 const core::TwinState& state, const json& extras) {
  const json rest = {{"name", identity.name},
                     {"id_given", identity.id_given},
                     {"name_given", identity.name_given},
                     {"seed_given", identity.seed_given},
                     {"config", ConfigJson(config)},
                     {"state", StateWriter::Value(state, {})},
                     {"extras", extras}};
  // The id first, so that a damaged record still names its twin (PeekTwinId).
  const auto dump = [](const json& j) {
    return j.dump(-1, ' ', false, json::error_handler_t::replace);
  };
  const std::string payload = "{\"id\":" + dump(identity.id) + "," + dump(rest).substr(1);
  std::string out;
  out.reserve(kSnapshotRecordHeaderBytes + payload.size());
  PutU32(out, kSnapshotRecordMarker);
  PutU32(out, static_cast<uint32_t>(payload.size()));
  PutU32(out, Crc32(payload));
  return out += payload;
}

std::string EncodeSnapshotRecord(const TwinIdentity& identity, const core::Twin& twin,
                                 const json& extras) {
  return EncodeSnapshotRecord(identity, twin.config(), twin.state(), extras);
}

std::string EncodeSnapshot(std::span<const std::string> records, int64_t created_unix_ns) {
  size_t total = kSnapshotHeaderBytes;
  for (const std::string& r : records) total += r.size();
  std::string out;
  out.reserve(total);
  out.append(kSnapshotMagic);
  PutU32(out, kSnapshotSchemaVersion);
  PutU32(out, static_cast<uint32_t>(records.size()));
  PutU32(out, static_cast<uint32_t>(static_cast<uint64_t>(created_unix_ns)));
  PutU32(out, static_cast<uint32_t>(static_cast<uint64_t>(created_unix_ns) >> 32));
  PutU32(out, Crc32(out));
  for (const std::string& r : records) out += r;
  return out;
}

core::Twin DecodedRecord::Restore() const { return core::Twin::FromState(spec.config, state); }

std::string SnapshotProblem::Text() const {
  std::string s = "byte " + std::to_string(offset);
  if (!twin_id.empty()) s += " (twin '" + twin_id + "')";
  return s + ": " + reason;
}

Result<DecodedRecord> DecodeSnapshotPayload(std::string_view payload, uint32_t version) {
  try {
    std::string id;
    Result<DecodedRecord> rec = version == 1 ? ReadSnapshotPayloadV1(payload, &id)
                                : version == 2
                                    ? ReadSnapshotPayloadV2(payload)
                                    : MakeProblem(422, "schema version " + std::to_string(version));
    if (!rec.ok()) return rec;
    if (const std::string bad = CheckRecord(*rec); !bad.empty()) return MakeProblem(422, bad);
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
    const uint32_t version = out.schema_version =
        file.size() < kSnapshotHeaderBytes ? 0 : LoadU32(file, 8);
    if (file.size() < kSnapshotHeaderBytes) {
      problem(0, "",
              file.empty() ? "empty file"
                           : "truncated header (" + std::to_string(file.size()) + " bytes)");
      return out;
    } else if (file.substr(0, kSnapshotMagic.size()) != kSnapshotMagic) {
      problem(0, "", "not a shiptwin snapshot (bad magic)");
      return out;
    } else if (version != 1 && version != kSnapshotSchemaVersion) {
      problem(8, "", "schema version " + std::to_string(version) + " (this build reads 1 and 2)");
      return out;
    }
    out.records_declared = LoadU32(file, 12);
    out.created_unix_ns =
        static_cast<int64_t>(uint64_t{LoadU32(file, 16)} | (uint64_t{LoadU32(file, 20)} << 32));
    out.header_ok = Crc32(file.substr(0, 24)) == LoadU32(file, 24);
    if (!out.header_ok) {
      // The records carry their own checksums: read them anyway, without trusting the count.
      problem(24, "", "header checksum mismatch (record count not trusted)");
    }

    std::string marker;
    PutU32(marker, kSnapshotRecordMarker);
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
      for (size_t p = file.find(marker, at + 1);; p = file.find(marker, p + 1)) {
        if (p == std::string_view::npos || valid_frame(p)) return std::min(p, file.size());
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
        problem(at, PeekTwinId(partial, version),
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
        char detail[64];
        std::snprintf(detail, sizeof detail,
                      "checksum mismatch (stored 0x%08" PRIx32 ", computed 0x%08" PRIx32 ")",
                      LoadU32(file, at + 8), crc);
        problem(at, PeekTwinId(payload, version), detail);
        at = resync(at);
        continue;
      }
      Result<DecodedRecord> rec = DecodeSnapshotPayload(payload, version);
      if (!rec.ok()) {
        problem(at, PeekTwinId(payload, version), rec.problem().detail);
      } else if (!ids.insert(rec->spec.id).second) {
        problem(at, rec->spec.id, "duplicate twin id (the first record is kept)");
      } else {
        rec->offset = at;
        out.twins.push_back(std::move(rec).value());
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
