#include "api/measurements.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <utility>

#include "api/json_body.h"
#include "api/nmea.h"
#include "api/units.h"

namespace shiptwin::api {

using nlohmann::json;
using Reason = MeasurementRejectReason;

namespace {

constexpr std::array<std::string_view, static_cast<size_t>(Reason::kCount)> kReasonNames = {
    "not_an_object",     "unknown_field",    "bad_type",      "non_finite",       "out_of_range",
    "missing_time",      "conflict",         "no_channel",    "malformed",        "column_count",
    "bad_checksum",      "missing_checksum", "line_too_long", "unknown_sentence", "invalid_status",
    "duplicate_channel", "bad_timestamp"};

std::vector<MeasurementField> BuildFields() {
  std::vector<MeasurementField> out;
  core::Measurement probe;
  const char* base = reinterpret_cast<const char*>(&probe);
  core::Measurement::Visit(probe, [&](double& member, const core::FieldInfo& info) {
    MeasurementField f;
    f.degrees = info.unit == "rad" || info.unit == "rad/s";
    f.name = WireFieldName(info.name, f.degrees);
    f.info = info;
    f.offset = static_cast<size_t>(reinterpret_cast<const char*>(&member) - base);
    f.wire_min = f.degrees ? WireDegrees(info.min) : info.min;  // exact: -60 deg, not -59.99...
    f.wire_max = f.degrees ? WireDegrees(info.max) : info.max;
    out.push_back(std::move(f));
  });
  return out;
}

const MeasurementField& TimeField() { return MeasurementFields().front(); }

// A problem lists at most 20 fields (docs/api.md "Conventions"): collecting stops there, so a
// header of a million commas costs no more than one of twenty.
constexpr size_t kMaxHeaderErrors = 20;

bool InRange(const core::FieldInfo& f, double si) {
  if (f.min_open ? !(si > f.min) : !(si >= f.min)) return false;
  if (f.max_open ? !(si < f.max) : !(si <= f.max)) return false;
  return true;
}

std::string Number(double x) {
  char buf[32];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, x);
  if (ec != std::errc{}) return "?";
  return std::string(buf, end);
}

std::string RangeText(const MeasurementField& f) {
  std::string unit =
      f.degrees ? (f.info.unit == "rad" ? "deg" : "deg/s") : std::string(f.info.unit);
  return "[" + Number(f.wire_min) + ", " + Number(f.wire_max) + "] " + unit;
}

// At most 40 bytes of untrusted text for a detail, control and non-ASCII bytes as '?'.
std::string Quote(std::string_view s) {
  std::string out = "\"";
  for (size_t i = 0; i < s.size() && i < 40; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    out += c >= 0x20 && c < 0x7f ? static_cast<char>(c) : '?';
  }
  if (s.size() > 40) out += "...";
  return out + "\"";
}

MeasurementRejection Reject(size_t index, std::string pointer, Reason code, std::string detail) {
  return {index, std::move(pointer), std::string(ToString(code)), std::move(detail), code};
}

// A wire value (already a finite double) into its SI member, or the rejection's reason/detail.
struct FieldError {
  Reason code;
  std::string detail;
};
std::optional<FieldError> StoreWire(const MeasurementField& f, double wire, core::Measurement& m) {
  if (!std::isfinite(wire)) {
    return FieldError{Reason::kNonFinite, f.name + " is not a finite number"};
  }
  const double si = f.degrees ? DegToRad(wire) : wire;
  if (!InRange(f.info, si)) {
    return FieldError{Reason::kOutOfRange,
                      f.name + " = " + Number(wire) + " is outside " + RangeText(f)};
  }
  f.Of(m) = si;
  return std::nullopt;
}

// The item-level rules after its fields: t_s present, fin angle xor force, some channel.
std::optional<FieldError> CheckItem(const core::Measurement& m, std::string& which) {
  if (std::isnan(m.t_s)) {
    which = "t_s";
    return FieldError{Reason::kMissingTime, "the item has no t_s"};
  }
  if (!std::isnan(m.fin_angle_rad) && !std::isnan(m.fin_force_n)) {
    which = "fin_force_n";
    return FieldError{Reason::kConflict, "fin_angle_deg and fin_force_n in one item: give one"};
  }
  bool any = false;
  for (const MeasurementField& f : MeasurementFields()) {
    if (f.offset != TimeField().offset && !std::isnan(f.Of(m))) any = true;
  }
  if (!any) {
    which = "";
    return FieldError{Reason::kNoChannel, "the item has a time and no measured channel"};
  }
  return std::nullopt;
}

// ---------------------------------------------------------------- JSON

std::string_view TypeName(const json& v) {
  switch (v.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return "a boolean";
    case json::value_t::string:
      return "a string";
    case json::value_t::array:
      return "an array";
    case json::value_t::object:
      return "an object";
    default:
      return "a number";
  }
}

void ParseJsonItem(const json& item, size_t index, const std::string& pointer,
                   ParsedMeasurements& out) {
  if (!item.is_object()) {
    out.rejected.push_back(Reject(index, pointer, Reason::kNotAnObject,
                                  "an item is an object, not " + std::string(TypeName(item))));
    return;
  }
  for (const auto& [key, value] : item.items()) {
    if (FindMeasurementField(key) == nullptr) {
      out.rejected.push_back(Reject(index, JsonPointerAppend(pointer, key), Reason::kUnknownField,
                                    "unknown field " + Quote(key)));
      return;
    }
  }
  core::Measurement m;
  for (const MeasurementField& f : MeasurementFields()) {
    const auto it = item.find(f.name);
    if (it == item.end() || it->is_null()) continue;  // null = absent, as telemetry writes it
    if (!it->is_number()) {
      out.rejected.push_back(Reject(index, JsonPointerAppend(pointer, f.name), Reason::kBadType,
                                    f.name + " is a number, not " + std::string(TypeName(*it))));
      return;
    }
    if (auto e = StoreWire(f, it->get<double>(), m)) {
      out.rejected.push_back(
          Reject(index, JsonPointerAppend(pointer, f.name), e->code, std::move(e->detail)));
      return;
    }
  }
  std::string which;
  if (auto e = CheckItem(m, which)) {
    out.rejected.push_back(Reject(index,
                                  which.empty() ? pointer : JsonPointerAppend(pointer, which),
                                  e->code, std::move(e->detail)));
    return;
  }
  out.items.push_back({m, index, pointer});
}

// ---------------------------------------------------------------- CSV / NMEA text

// The lines of a body, LF or CR LF (a CR before the LF is dropped), with the last line kept
// even without a line end.
template <class F>
void ForEachLine(std::string_view body, F&& f) {
  size_t line = 0;
  while (!body.empty()) {
    const size_t lf = body.find('\n');
    std::string_view text = body.substr(0, lf);
    body = lf == std::string_view::npos ? std::string_view{} : body.substr(lf + 1);
    if (text.ends_with('\r')) text.remove_suffix(1);
    if (!f(line++, text)) return;
  }
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// The cells of `s` between `sep`s; after `max_cells` cells the unsplit rest is one more
// element, so a line of a million commas costs max_cells + 1 cells.
std::vector<std::string_view> Split(std::string_view s, char sep, size_t max_cells) {
  std::vector<std::string_view> out;
  while (true) {
    if (out.size() == max_cells) {
      out.push_back(s);
      return out;
    }
    const size_t at = s.find(sep);
    out.push_back(s.substr(0, at));
    if (at == std::string_view::npos) return out;
    s.remove_prefix(at + 1);
  }
}

// A CSV header names each field at most once: more columns than this are wrong whatever they
// say, and are not looked at.
constexpr size_t kMaxCsvColumns = 64;

// A CSV cell: a decimal number as std::from_chars reads it (also nan / inf, which are then
// non-finite), the whole cell.
std::optional<FieldError> CsvNumber(std::string_view cell, double& value) {
  if (!cell.empty() && cell.front() == '"') {
    return FieldError{Reason::kMalformed, "quoted cells are not supported"};
  }
  auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), value);
  if (ec == std::errc::result_out_of_range && end == cell.data() + cell.size()) {
    return FieldError{Reason::kNonFinite, "the number is beyond the range of a double"};
  }
  if (ec != std::errc{} || end != cell.data() + cell.size()) {
    return FieldError{Reason::kMalformed, Quote(cell) + " is not a number"};
  }
  return std::nullopt;
}

// ---------------------------------------------------------------- NMEA

bool IsUpper(char c) { return c >= 'A' && c <= 'Z'; }

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

// An NMEA numeric field: [-]digits[.digits] (or .digits); no exponent, no sign '+'.
bool NmeaNumber(std::string_view s, double& value) {
  size_t i = s.starts_with('-') ? 1 : 0;
  size_t digits = 0;
  bool point = false;
  for (size_t k = i; k < s.size(); ++k) {
    if (s[k] >= '0' && s[k] <= '9') {
      ++digits;
    } else if (s[k] == '.' && !point) {
      point = true;
    } else {
      return false;
    }
  }
  if (digits == 0 || s.size() > 32) return false;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  return ec == std::errc{} && end == s.data() + s.size() && std::isfinite(value);
}

// Sentences read by shape but giving no estimator channel: counted in `ignored`.
constexpr std::string_view kIgnoredSentences[] = {
    "RMC", "GGA", "VTG", "GLL", "GNS", "GSA", "GSV", "GST", "GRS", "GBS", "ZDA",
    "DTM", "HDG", "HDM", "VBW", "VLW", "DBT", "DPT", "DBS", "MTW", "MWV", "MWD",
    "VWR", "VWT", "XTE", "APB", "RMB", "BOD", "BWC", "BWR", "WPL", "RTE", "AAM",
    "ALR", "TXT", "VDM", "VDO", "TLL", "TTM", "OSD", "RPM", "MDA", "HSC", "ROR"};

enum class Channel { kPsi, kR, kDelta, kPhi, kSpeed, kCount };

struct NmeaLine {
  size_t index;
  std::string_view type;
  std::vector<std::string_view> fields;  // fields[0] = the address
};

class NmeaReader {
 public:
  NmeaReader(ParsedMeasurements& out, double stamp) : out_(out) { m_.t_s = stamp; }

  void Line(size_t index, std::string_view text) {
    if (text.empty()) return;
    if (text.size() + 2 > kMaxNmeaLineChars) {
      RejectLine(index, Reason::kLineTooLong,
                 "the line has " + std::to_string(text.size() + 2) +
                     " characters with CR LF; NMEA 0183 allows 82");
      return;
    }
    if (text.front() != '$' && text.front() != '!') {
      RejectLine(index, Reason::kMalformed, "a sentence starts with $ or !");
      return;
    }
    for (const char c : text) {
      const auto u = static_cast<unsigned char>(c);
      if (u < 0x20 || u > 0x7e) {
        RejectLine(index, Reason::kMalformed, "a sentence is printable ASCII");
        return;
      }
    }
    const size_t star = text.rfind('*');
    if (star == std::string_view::npos) {
      RejectLine(index, Reason::kMissingChecksum, "no *hh checksum: it is required");
      return;
    }
    const std::string_view between = text.substr(1, star - 1);
    const std::string_view hex = text.substr(star + 1);
    if (hex.size() != 2 || HexDigit(hex[0]) < 0 || HexDigit(hex[1]) < 0 ||
        between.find('*') != std::string_view::npos) {
      RejectLine(index, Reason::kMalformed, "the checksum is * and two hex digits at the end");
      return;
    }
    const int given = HexDigit(hex[0]) * 16 + HexDigit(hex[1]);
    const int sum = NmeaChecksum(between);
    if (given != sum) {
      char want[3] = {"0123456789ABCDEF"[sum >> 4], "0123456789ABCDEF"[sum & 15], 0};
      RejectLine(index, Reason::kBadChecksum,
                 "checksum " + std::string(hex) + " does not match the sentence's " + want);
      return;
    }
    NmeaLine line{index, {}, Split(between, ',', kMaxNmeaLineChars)};
    const std::string_view address = line.fields[0];
    const bool standard =
        address.size() == 5 && std::all_of(address.begin(), address.end(), IsUpper);
    if (!standard) {
      if (!address.empty() && address.front() == 'P') {
        RejectLine(index, Reason::kUnknownSentence,
                   "proprietary sentence " + Quote(address) + " is not read");
      } else {
        RejectLine(index, Reason::kMalformed,
                   "the address " + Quote(address) + " is not a talker and a sentence type");
      }
      return;
    }
    line.type = address.substr(2);
    Dispatch(line);
  }

  void Finish() {
    if (!any_) return;
    if (!InRange(TimeField().info, m_.t_s)) {
      out_.rejected.push_back(Reject(
          0, "", Reason::kOutOfRange,
          "the arrival stamp " + Number(m_.t_s) + " s is outside " + RangeText(TimeField())));
      return;
    }
    out_.items.push_back({m_, 0, ""});
  }

 private:
  void RejectLine(size_t index, Reason code, std::string detail) {
    out_.rejected.push_back(Reject(index, JsonPointerAppend("", index), code, std::move(detail)));
  }
  void RejectField(const NmeaLine& l, size_t field, Reason code, std::string detail) {
    out_.rejected.push_back(Reject(l.index,
                                   JsonPointerAppend(JsonPointerAppend("", l.index), field), code,
                                   std::string(l.fields[0]) + ": " + std::move(detail)));
  }

  bool Need(const NmeaLine& l, size_t count) {
    if (l.fields.size() >= count + 1) return true;
    RejectLine(l.index, Reason::kMalformed,
               std::string(l.fields[0]) + " has " + std::to_string(l.fields.size() - 1) +
                   " fields; at least " + std::to_string(count) + " are read");
    return false;
  }
  bool Letter(const NmeaLine& l, size_t field, std::string_view allowed) {
    if (l.fields[field].size() == 1 && allowed.find(l.fields[field][0]) != std::string_view::npos) {
      return true;
    }
    RejectField(l, field, Reason::kMalformed,
                "field " + std::to_string(field) + " is " + Quote(l.fields[field]) +
                    "; expected one of " + std::string(allowed));
    return false;
  }
  bool Value(const NmeaLine& l, size_t field, double& value) {
    if (l.fields[field].empty()) {
      RejectField(l, field, Reason::kMalformed, "field " + std::to_string(field) + " is empty");
      return false;
    }
    if (!NmeaNumber(l.fields[field], value)) {
      RejectField(l, field, Reason::kMalformed,
                  "field " + std::to_string(field) + " " + Quote(l.fields[field]) +
                      " is not a decimal number");
      return false;
    }
    return true;
  }
  bool Status(const NmeaLine& l, size_t field) {
    if (!Letter(l, field, "AV")) return false;
    if (l.fields[field] == "V") {
      RejectField(l, field, Reason::kInvalidStatus, "status V: the data is not valid");
      return false;
    }
    return true;
  }

  // Stores `wire` (the item's wire unit) into the channel's field, once per body.
  void Set(const NmeaLine& l, size_t field, Channel ch, std::string_view wire_name, double wire) {
    const MeasurementField& f = *FindMeasurementField(wire_name);
    const auto c = static_cast<size_t>(ch);
    if (given_[c]) {
      // The heading of HDT and THS from one compass: the same value is no conflict.
      const double prev = f.Of(m_);
      const double si = f.degrees ? DegToRad(wire) : wire;
      if (l.type != given_type_[c] && prev == si) {
        ++out_.ignored;
        return;
      }
      RejectField(l, field, Reason::kDuplicateChannel,
                  f.name + " was given by line " + std::to_string(given_line_[c]) +
                      " already; one value per channel in a body");
      return;
    }
    core::Measurement probe;
    if (auto e = StoreWire(f, wire, probe)) {
      RejectField(l, field, e->code, std::move(e->detail));
      return;
    }
    f.Of(m_) = f.Of(probe);
    given_[c] = true;
    given_line_[c] = l.index;
    given_type_[c] = std::string(l.type);
    any_ = true;
  }

  void Dispatch(const NmeaLine& l) {
    const std::string_view t = l.type;
    double v = 0;
    if (t == "HDT") {  // heading, T
      if (!Need(l, 2) || !Letter(l, 2, "T") || !Value(l, 1, v)) return;
      Set(l, 1, Channel::kPsi, "psi_deg", v);
    } else if (t == "THS") {  // heading, mode A E M S V
      if (!Need(l, 2) || !Letter(l, 2, "AEMSV")) return;
      if (l.fields[2] == "V") {
        RejectField(l, 2, Reason::kInvalidStatus, "mode V: the heading is not valid");
        return;
      }
      if (!Value(l, 1, v)) return;
      Set(l, 1, Channel::kPsi, "psi_deg", v);
    } else if (t == "ROT") {  // deg/min (negative: bow to port), status
      if (!Need(l, 2) || !Status(l, 2) || !Value(l, 1, v)) return;
      Set(l, 1, Channel::kR, "r_deg_s", v / 60.0);
    } else if (t == "RSA") {  // starboard rudder, status, port rudder, status
      if (!Need(l, 2) || !Status(l, 2) || !Value(l, 1, v)) return;
      Set(l, 1, Channel::kDelta, "delta_deg", -v);  // + = rudder to starboard = -delta
    } else if (t == "XDR") {                        // quadruplets: type, value, unit, name
      if ((l.fields.size() - 1) % 4 != 0 || l.fields.size() < 5) {
        RejectLine(l.index, Reason::kMalformed,
                   "XDR fields come in fours (type, value, unit, name)");
        return;
      }
      bool roll = false;
      for (size_t q = 1; q + 3 < l.fields.size(); q += 4) {
        if (l.fields[q + 3] != "ROLL") continue;
        if (l.fields[q] != "A" || l.fields[q + 2] != "D") {
          RejectField(l, q, Reason::kMalformed,
                      "ROLL is read as transducer type A in unit D (degrees)");
          return;
        }
        if (roll) {
          RejectField(l, q + 1, Reason::kDuplicateChannel, "a second ROLL in one XDR");
          return;
        }
        roll = true;
        if (!Value(l, q + 1, v)) return;
        Set(l, q + 1, Channel::kPhi, "phi_deg", v);  // + = starboard side down
      }
      if (!roll) ++out_.ignored;
    } else if (t == "VHW") {  // heading T, T, heading M, M, knots, N, km/h, K
      if (!Need(l, 8) || !Letter(l, 6, "N") || !Letter(l, 8, "K")) return;
      if (!l.fields[5].empty()) {
        if (!Value(l, 5, v)) return;
        Set(l, 5, Channel::kSpeed, "speed_mps", v / kKnotsPerMps);
      } else if (!l.fields[7].empty()) {
        if (!Value(l, 7, v)) return;
        Set(l, 7, Channel::kSpeed, "speed_mps", v / 3.6);
      } else {
        RejectField(l, 5, Reason::kMalformed, "neither the knots nor the km/h field is given");
      }
    } else if (std::find(std::begin(kIgnoredSentences), std::end(kIgnoredSentences), t) !=
               std::end(kIgnoredSentences)) {
      ++out_.ignored;
    } else {
      RejectLine(l.index, Reason::kUnknownSentence,
                 "sentence " + Quote(l.fields[0]) + " is not read");
    }
  }

  ParsedMeasurements& out_;
  core::Measurement m_;
  bool any_ = false;
  std::array<bool, static_cast<size_t>(Channel::kCount)> given_{};
  std::array<size_t, static_cast<size_t>(Channel::kCount)> given_line_{};
  std::array<std::string, static_cast<size_t>(Channel::kCount)> given_type_{};
};

// ---------------------------------------------------------------- Signal K

constexpr SignalKMeasurementPath kSignalKPaths[] = {
    {"navigation.attitude", "phi_deg", 1},       {"navigation.headingTrue", "psi_deg", 1},
    {"navigation.rateOfTurn", "r_deg_s", 1},     {"shiptwin.rollRate", "p_deg_s", 1},
    {"steering.rudderAngle", "delta_deg", -1},   {"navigation.speedThroughWater", "speed_mps", 1},
    {"shiptwin.fins.angle", "fin_angle_deg", 1}, {"shiptwin.fins.force", "fin_force_n", 1},
};

// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's days-from-civil).
int64_t DaysFromCivil(int64_t y, int m, int d) {
  y -= m <= 2 ? 1 : 0;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t yoe = y - era * 400;
  const int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

}  // namespace

std::span<const std::string_view> MeasurementRejectReasonNames() { return kReasonNames; }

std::string_view ToString(MeasurementRejectReason reason) {
  const auto i = static_cast<size_t>(reason);
  return i < kReasonNames.size() ? kReasonNames[i] : "unknown";
}

double& MeasurementField::Of(core::Measurement& m) const {
  return *reinterpret_cast<double*>(reinterpret_cast<char*>(&m) + offset);
}
double MeasurementField::Of(const core::Measurement& m) const {
  return *reinterpret_cast<const double*>(reinterpret_cast<const char*>(&m) + offset);
}

std::span<const MeasurementField> MeasurementFields() {
  static const std::vector<MeasurementField> fields = BuildFields();
  return fields;
}

const MeasurementField* FindMeasurementField(std::string_view wire_name) {
  for (const MeasurementField& f : MeasurementFields()) {
    if (f.name == wire_name) return &f;
  }
  return nullptr;
}

std::span<const SignalKMeasurementPath> SignalKMeasurementPaths() { return kSignalKPaths; }

Result<ParsedMeasurements> ParseMeasurementItems(const json& items,
                                                 std::string_view pointer_prefix) {
  const std::string prefix(pointer_prefix);
  if (!items.is_array()) {
    return MakeProblem(400, "items is an array of measurement objects",
                       {{prefix, "items must be an array, not " + std::string(TypeName(items))}});
  }
  if (items.size() > kMaxMeasurementItems) {
    return MakeProblem(413, "at most " + std::to_string(kMaxMeasurementItems) + " items per body",
                       {{prefix, std::to_string(items.size()) + " items"}});
  }
  ParsedMeasurements out;
  out.items.reserve(items.size());
  for (size_t i = 0; i < items.size(); ++i) {
    ParseJsonItem(items[i], i, JsonPointerAppend(prefix, i), out);
  }
  return out;
}

Result<ParsedMeasurements> ParseMeasurementsJson(std::string_view body) {
  if (body.size() > kMaxMeasurementBodyBytes) {
    return MakeProblem(413, "a measurement body is at most " +
                                std::to_string(kMaxMeasurementBodyBytes) + " bytes");
  }
  if (body.empty()) return MakeProblem(400, "a JSON body is required", {{"", "missing body"}});
  JsonBodyLimits limits;
  limits.max_bytes = kMaxMeasurementBodyBytes;
  limits.max_depth = 8;
  // Arrays are bounded by the body's bytes; the items' count is checked below (413).
  limits.max_array_length = kMaxMeasurementBodyBytes;
  Result<json> parsed = ParseJsonBody(body, limits);
  if (!parsed.ok()) return std::move(parsed).problem();
  const json& doc = parsed.value();
  if (!doc.is_object()) {
    return MakeProblem(400, "the body is an object {\"items\": [...]}",
                       {{"", "the body must be an object, not " + std::string(TypeName(doc))}});
  }
  ProblemCollector problems;
  for (const auto& [key, value] : doc.items()) {
    if (problems.errors().size() >= kMaxHeaderErrors) break;
    if (key != "items") {
      problems.ValueError(JsonPointerAppend("", key), "unknown member " + Quote(key));
    }
  }
  const auto it = doc.find("items");
  if (it == doc.end()) problems.ValueError("/items", "items is required");
  if (!problems.empty()) return problems.Build("the body is {\"items\": [...]}");
  return ParseMeasurementItems(*it, "/items");
}

Result<ParsedMeasurements> ParseMeasurementsCsv(std::string_view body) {
  if (body.size() > kMaxMeasurementBodyBytes) {
    return MakeProblem(413, "a measurement body is at most " +
                                std::to_string(kMaxMeasurementBodyBytes) + " bytes");
  }
  if (body.starts_with("\xEF\xBB\xBF")) body.remove_prefix(3);  // a UTF-8 byte order mark
  std::vector<const MeasurementField*> columns;
  std::optional<Problem> problem;
  ParsedMeasurements out;
  bool header = false;
  size_t row = 0;
  ForEachLine(body, [&](size_t line, std::string_view text) {
    if (Trim(text).empty()) return true;
    const std::vector<std::string_view> cells =
        Split(text, ',', header ? columns.size() : kMaxCsvColumns);
    if (!header) {
      header = true;
      ProblemCollector p;
      if (cells.size() > kMaxCsvColumns) {
        p.ValueError("/header", "more than " + std::to_string(kMaxCsvColumns) + " columns");
      }
      for (size_t k = 0;
           k < std::min(cells.size(), kMaxCsvColumns) && p.errors().size() < kMaxHeaderErrors;
           ++k) {
        const std::string_view name = Trim(cells[k]);
        const MeasurementField* f = FindMeasurementField(name);
        const std::string pointer = JsonPointerAppend("/header", k);
        if (f == nullptr) {
          p.ValueError(pointer, "unknown column " + Quote(name));
        } else if (std::find(columns.begin(), columns.end(), f) != columns.end()) {
          p.ValueError(pointer, "column " + f->name + " is repeated");
        }
        columns.push_back(f);
      }
      if (std::find(columns.begin(), columns.end(), &TimeField()) == columns.end()) {
        p.ValueError("/header", "the header has no t_s column");
      }
      if (!p.empty()) {
        problem = p.Build("the first line is a header of measurement field names");
        return false;
      }
      return true;
    }
    if (row >= kMaxMeasurementItems) {
      problem =
          MakeProblem(413, "at most " + std::to_string(kMaxMeasurementItems) + " rows per body");
      return false;
    }
    const size_t index = row++;
    const std::string pointer = JsonPointerAppend("", index);
    if (cells.size() != columns.size()) {
      out.rejected.push_back(Reject(index, pointer, Reason::kColumnCount,
                                    "line " + std::to_string(line + 1) + " has " +
                                        (cells.size() > columns.size() ? "more" : "fewer") +
                                        " cells than the header's " +
                                        std::to_string(columns.size())));
      return true;
    }
    core::Measurement m;
    for (size_t k = 0; k < cells.size(); ++k) {
      const std::string_view cell = Trim(cells[k]);
      if (cell.empty()) continue;
      const MeasurementField& f = *columns[k];
      double value = 0;
      std::optional<FieldError> e = CsvNumber(cell, value);
      if (!e) e = StoreWire(f, value, m);
      if (e) {
        out.rejected.push_back(Reject(index, JsonPointerAppend(pointer, f.name), e->code,
                                      "line " + std::to_string(line + 1) + ": " + e->detail));
        return true;
      }
    }
    std::string which;
    if (auto e = CheckItem(m, which)) {
      out.rejected.push_back(Reject(index,
                                    which.empty() ? pointer : JsonPointerAppend(pointer, which),
                                    e->code, std::move(e->detail)));
      return true;
    }
    out.items.push_back({m, index, pointer});
    return true;
  });
  if (problem) return std::move(*problem);
  if (!header)
    return MakeProblem(400, "a CSV body with a header row is required", {{"", "empty body"}});
  return out;
}

Result<ParsedMeasurements> ParseMeasurementsNmea(std::string_view body, double stamp_t_s) {
  if (body.size() > kMaxMeasurementBodyBytes) {
    return MakeProblem(413, "a measurement body is at most " +
                                std::to_string(kMaxMeasurementBodyBytes) + " bytes");
  }
  if (body.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    return MakeProblem(400, "an NMEA 0183 body of sentences is required", {{"", "empty body"}});
  }
  ParsedMeasurements out;
  NmeaReader reader(out, stamp_t_s);
  bool too_many = false;
  ForEachLine(body, [&](size_t line, std::string_view text) {
    if (line >= kMaxNmeaLines) {
      too_many = true;
      return false;
    }
    reader.Line(line, text);
    return true;
  });
  if (too_many) {
    return MakeProblem(413, "at most " + std::to_string(kMaxNmeaLines) + " lines per NMEA body");
  }
  reader.Finish();
  return out;
}

double ParseUtcTimestamp(std::string_view s) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  // YYYY-MM-DDTHH:MM:SS = 19 characters, then (.f{1,9})? and Z.
  if (s.size() < 20 || s.back() != 'Z') return kNaN;
  auto digits = [&](size_t at, size_t n, int& v) {
    v = 0;
    for (size_t k = at; k < at + n; ++k) {
      if (s[k] < '0' || s[k] > '9') return false;
      v = v * 10 + (s[k] - '0');
    }
    return true;
  };
  int y = 0, mo = 0, d = 0, h = 0, mi = 0, se = 0;
  if (!digits(0, 4, y) || s[4] != '-' || !digits(5, 2, mo) || s[7] != '-' || !digits(8, 2, d) ||
      s[10] != 'T' || !digits(11, 2, h) || s[13] != ':' || !digits(14, 2, mi) || s[16] != ':' ||
      !digits(17, 2, se)) {
    return kNaN;
  }
  double frac = 0;
  const std::string_view rest = s.substr(19, s.size() - 20);
  if (!rest.empty()) {
    if (rest.size() < 2 || rest.size() > 10 || rest[0] != '.') return kNaN;
    double scale = 0.1;
    for (size_t k = 1; k < rest.size(); ++k) {
      if (rest[k] < '0' || rest[k] > '9') return kNaN;
      frac += (rest[k] - '0') * scale;
      scale /= 10;
    }
  }
  static constexpr int kDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (mo < 1 || mo > 12 || h > 23 || mi > 59 || se > 59 || d < 1) return kNaN;
  const bool leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
  if (d > kDays[mo - 1] + (mo == 2 && leap ? 1 : 0)) return kNaN;
  const int64_t secs = DaysFromCivil(y, mo, d) * 86400 + h * 3600 + mi * 60 + se;
  return static_cast<double>(secs) + frac;
}

Result<ParsedMeasurements> ParseSignalKMeasurements(const json& delta, double stamp_t_s) {
  if (!delta.is_object()) {
    return MakeProblem(400, "a Signal K delta is an object",
                       {{"", "the delta must be an object, not " + std::string(TypeName(delta))}});
  }
  ParsedMeasurements out;
  out.context = "vessels.self";
  if (const auto c = delta.find("context"); c != delta.end()) {
    if (!c->is_string()) {
      return MakeProblem(400, "context is a string", {{"/context", "context must be a string"}});
    }
    out.context = c->get<std::string>();
  }
  const auto updates = delta.find("updates");
  if (updates == delta.end()) {
    return MakeProblem(422, "a delta of measurements has updates", {{"/updates", "required"}});
  }
  if (!updates->is_array()) {
    return MakeProblem(400, "updates is an array", {{"/updates", "updates must be an array"}});
  }
  if (updates->size() > kMaxSignalKUpdates) {
    return MakeProblem(413, "at most " + std::to_string(kMaxSignalKUpdates) + " updates per delta",
                       {{"/updates", std::to_string(updates->size()) + " updates"}});
  }
  size_t values_total = 0;
  for (const json& u : *updates) {
    if (!u.is_object()) continue;
    const auto v = u.find("values");
    if (v != u.end() && v->is_array()) values_total += v->size();
  }
  if (values_total > kMaxSignalKValues) {
    return MakeProblem(413, "at most " + std::to_string(kMaxSignalKValues) + " values per delta",
                       {{"/updates", std::to_string(values_total) + " values"}});
  }
  for (size_t i = 0; i < updates->size(); ++i) {
    const json& u = (*updates)[i];
    const std::string up = JsonPointerAppend("/updates", i);
    if (!u.is_object()) {
      out.rejected.push_back(Reject(i, up, Reason::kNotAnObject,
                                    "an update is an object, not " + std::string(TypeName(u))));
      continue;
    }
    core::Measurement m;
    m.t_s = stamp_t_s;
    if (const auto ts = u.find("timestamp"); ts != u.end()) {
      const std::string tp = JsonPointerAppend(up, "timestamp");
      if (!ts->is_string()) {
        out.rejected.push_back(Reject(i, tp, Reason::kBadType, "timestamp is a string"));
        continue;
      }
      const double t = ParseUtcTimestamp(ts->get_ref<const std::string&>());
      if (std::isnan(t)) {
        out.rejected.push_back(Reject(i, tp, Reason::kBadTimestamp,
                                      Quote(ts->get_ref<const std::string&>()) +
                                          " is not a UTC time YYYY-MM-DDTHH:MM:SS(.fff)Z"));
        continue;
      }
      m.t_s = t;
    }
    if (!InRange(TimeField().info, m.t_s)) {
      out.rejected.push_back(
          Reject(i, JsonPointerAppend(up, "timestamp"), Reason::kOutOfRange,
                 "the time " + Number(m.t_s) + " s is outside " + RangeText(TimeField())));
      continue;
    }
    const auto values = u.find("values");
    if (values == u.end()) continue;  // e.g. a meta-only update
    const std::string vp = JsonPointerAppend(up, "values");
    if (!values->is_array()) {
      out.rejected.push_back(Reject(i, vp, Reason::kBadType, "values is an array"));
      continue;
    }
    std::array<std::optional<size_t>, std::size(kSignalKPaths)> seen{};
    bool any = false;
    for (size_t j = 0; j < values->size(); ++j) {
      const json& entry = (*values)[j];
      const std::string ep = JsonPointerAppend(vp, j);
      if (!entry.is_object()) {
        out.rejected.push_back(
            Reject(i, ep, Reason::kNotAnObject,
                   "a value is an object {path, value}, not " + std::string(TypeName(entry))));
        continue;
      }
      const auto path = entry.find("path");
      if (path == entry.end() || !path->is_string()) {
        out.rejected.push_back(
            Reject(i, JsonPointerAppend(ep, "path"), Reason::kBadType, "path is a string"));
        continue;
      }
      const std::string& p = path->get_ref<const std::string&>();
      size_t k = 0;
      while (k < std::size(kSignalKPaths) && kSignalKPaths[k].path != p) ++k;
      const auto value = entry.find("value");
      if (k == std::size(kSignalKPaths) || value == entry.end() || value->is_null()) {
        ++out.ignored;  // a path not read, or no data (null)
        continue;
      }
      const SignalKMeasurementPath& row = kSignalKPaths[k];
      const MeasurementField& f = *FindMeasurementField(row.channel);
      std::string vpath = JsonPointerAppend(ep, "value");
      const json* number = &*value;
      if (p == "navigation.attitude") {
        if (!value->is_object()) {
          out.rejected.push_back(Reject(
              i, vpath, Reason::kBadType,
              "attitude is an object {roll, pitch, yaw}, not " + std::string(TypeName(*value))));
          continue;
        }
        const auto roll = value->find("roll");
        if (roll == value->end() || roll->is_null()) {
          ++out.ignored;  // attitude without a roll reading
          continue;
        }
        number = &*roll;
        vpath = JsonPointerAppend(vpath, "roll");
      }
      if (!number->is_number()) {
        out.rejected.push_back(Reject(i, vpath, Reason::kBadType,
                                      p + " is a number, not " + std::string(TypeName(*number))));
        continue;
      }
      if (seen[k]) {
        out.rejected.push_back(Reject(
            i, vpath, Reason::kDuplicateChannel,
            p + " was given by value " + std::to_string(*seen[k]) + " of this update already"));
        continue;
      }
      const double si = row.sign * number->get<double>();
      const double wire = f.degrees ? RadToDeg(si) : si;
      if (!std::isfinite(si)) {
        out.rejected.push_back(Reject(i, vpath, Reason::kNonFinite, p + " is not finite"));
        continue;
      }
      if (!InRange(f.info, si)) {
        out.rejected.push_back(Reject(i, vpath, Reason::kOutOfRange,
                                      p + " = " + Number(number->get<double>()) + " (SI) gives " +
                                          f.name + " = " + Number(wire) + ", outside " +
                                          RangeText(f)));
        continue;
      }
      seen[k] = j;
      f.Of(m) = si;
      any = true;
    }
    if (!any) continue;
    // shiptwin's own deltas carry both fin paths, the angle derived from the force: the force
    // is the measurement and the angle is counted as ignored.
    if (!std::isnan(m.fin_angle_rad) && !std::isnan(m.fin_force_n)) {
      m.fin_angle_rad = core::kAbsent;
      ++out.ignored;
    }
    out.items.push_back({m, i, up});
  }
  return out;
}

}  // namespace shiptwin::api
