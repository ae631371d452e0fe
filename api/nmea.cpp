#include "api/nmea.h"

#include <cassert>
#include <charconv>
#include <cmath>
#include <numbers>

namespace shiptwin::api {

namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

void AppendInt(std::string& out, int64_t value, int width) {
  char buf[24];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, value);
  (void)ec;  // 24 characters hold every int64
  for (auto n = static_cast<int>(end - buf); n < width; ++n) out += '0';
  out.append(buf, end);
}

// [0, 360) from any finite angle in degrees.
double Wrap360(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w < 0) w += 360.0;
  return w >= 360.0 ? 0.0 : w;
}

// Civil date of a day count since 1970-01-01 (H. Hinnant's days-to-civil algorithm, proleptic
// Gregorian).
void CivilFromDays(int64_t z, int64_t& y, int& m, int& d) {
  z += 719468;
  const int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const int64_t doe = z - era * 146097;
  const int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const int64_t mp = (5 * doy + 2) / 153;
  d = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  m = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  y = yoe + era * 400 + (m <= 2 ? 1 : 0);
}

int64_t FloorDiv(int64_t a, int64_t b) { return a / b - ((a % b != 0) && ((a < 0) != (b < 0))); }

// hhmmss.ss of the UTC time (centiseconds truncated).
void AppendUtcTime(std::string& out, int64_t unix_ns) {
  const int64_t cs = FloorDiv(unix_ns, 10'000'000);
  const int64_t day_cs = cs - FloorDiv(cs, 8'640'000) * 8'640'000;
  AppendInt(out, day_cs / 360'000, 2);
  AppendInt(out, day_cs / 6'000 % 60, 2);
  AppendInt(out, day_cs / 100 % 60, 2);
  out += '.';
  AppendInt(out, day_cs % 100, 2);
}

// ddmmyy of the UTC date.
void AppendUtcDate(std::string& out, int64_t unix_ns) {
  int64_t y = 0;
  int m = 0, d = 0;
  CivilFromDays(FloorDiv(unix_ns, int64_t{86'400'000'000'000}), y, m, d);
  AppendInt(out, d, 2);
  AppendInt(out, m, 2);
  AppendInt(out, ((y % 100) + 100) % 100, 2);
}

// ddmm.mmmm / dddmm.mmmm and the hemisphere letter. Rounded in whole 1e-4 minutes, so the
// minutes never read 60. `deg_width` 2 for latitude, 3 for longitude.
void AppendCoordinate(std::string& out, double deg, int deg_width, char positive, char negative) {
  const int64_t units = std::llround(std::fabs(deg) * 60.0 * 10000.0);
  AppendInt(out, units / 600000, deg_width);
  AppendInt(out, units / 10000 % 60, 2);
  out += '.';
  AppendInt(out, units % 10000, 4);
  out += ',';
  out += deg < 0 && units != 0 ? negative : positive;
}

bool PositionValid(const NmeaValues& v) {
  return v.valid && std::isfinite(v.lat_deg) && std::isfinite(v.lon_deg) &&
         std::fabs(v.lat_deg) <= 90.0 && std::fabs(v.lon_deg) <= 180.0;
}

bool Holds(double value, double max_abs) {
  return std::isfinite(value) && std::fabs(value) <= max_abs;
}

}  // namespace

uint8_t NmeaChecksum(std::string_view between) {
  uint8_t sum = 0;
  for (const char c : between) sum ^= static_cast<uint8_t>(c);
  return sum;
}

void AppendNmeaSentence(std::string& out, std::string_view between) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  const size_t start = out.size();
  const uint8_t sum = NmeaChecksum(between);
  out += '$';
  out += between;
  out += '*';
  out += kHex[sum >> 4];
  out += kHex[sum & 0xf];
  out += "\r\n";
  assert(out.size() - start <= kNmeaMaxSentenceChars);
  (void)start;
}

void AppendNmeaFixed(std::string& out, double value, int decimals, double max_abs) {
  if (!Holds(value, max_abs)) return;
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, value, std::chars_format::fixed, decimals);
  if (ec != std::errc{}) return;
  std::string_view text(buf, static_cast<size_t>(end - buf));
  // A negative value that rounds to zero prints as zero.
  if (text.front() == '-' && text.find_first_not_of("-0.") == std::string_view::npos) {
    text.remove_prefix(1);
  }
  out += text;
}

void AppendNmeaBearing(std::string& out, double deg) {
  if (!std::isfinite(deg)) return;
  int64_t tenths = std::llround(Wrap360(deg) * 10.0);
  if (tenths >= 3600) tenths -= 3600;
  AppendInt(out, tenths / 10, 1);
  out += '.';
  AppendInt(out, tenths % 10, 1);
}

NmeaValues NmeaValuesOf(const core::TelemetrySample& s, int64_t wall_unix_ns) {
  NmeaValues v;
  v.valid = s.status != core::TwinStatus::kFaulted;
  v.heading_deg = std::isfinite(s.psi_rad) ? Wrap360(s.psi_rad * kDegPerRad) : s.psi_rad;
  v.rot_deg_min = s.rot_rad_s * kDegPerRad * 60.0;
  v.rudder_deg = -s.delta_rad * kDegPerRad;
  v.roll_deg = s.phi_rad * kDegPerRad;
  v.stw_kn = s.u_mps * kKnotsPerMps;
  v.lat_deg = s.lat_rad * kDegPerRad;
  v.lon_deg = s.lon_rad * kDegPerRad;
  v.sog_kn = s.sog_mps * kKnotsPerMps;
  v.cog_deg = std::isfinite(s.cog_rad) ? Wrap360(s.cog_rad * kDegPerRad) : s.cog_rad;
  v.wall_unix_ns = wall_unix_ns;
  return v;
}

void AppendHdt(std::string& out, const NmeaValues& v) {
  std::string b = "HEHDT,";
  if (v.valid) AppendNmeaBearing(b, v.heading_deg);
  b += ",T";
  AppendNmeaSentence(out, b);
}

void AppendThs(std::string& out, const NmeaValues& v) {
  std::string b = "HETHS,";
  const size_t before = b.size();
  if (v.valid) AppendNmeaBearing(b, v.heading_deg);
  b += b.size() > before ? ",S" : ",V";
  AppendNmeaSentence(out, b);
}

void AppendRot(std::string& out, const NmeaValues& v) {
  std::string b = "TIROT,";
  const size_t before = b.size();
  if (v.valid) AppendNmeaFixed(b, v.rot_deg_min, 1, kNmeaMaxRateOfTurnDegMin);
  b += b.size() > before ? ",A" : ",V";
  AppendNmeaSentence(out, b);
}

void AppendRsa(std::string& out, const NmeaValues& v) {
  std::string b = "IIRSA,";
  const size_t before = b.size();
  if (v.valid) AppendNmeaFixed(b, v.rudder_deg, 1, kNmeaMaxAngleDeg);
  b += b.size() > before ? ",A,,V" : ",V,,V";
  AppendNmeaSentence(out, b);
}

void AppendXdrRoll(std::string& out, const NmeaValues& v) {
  std::string b = "IIXDR,A,";
  if (v.valid) AppendNmeaFixed(b, v.roll_deg, 1, kNmeaMaxAngleDeg);
  b += ",D,ROLL";
  AppendNmeaSentence(out, b);
}

void AppendVhw(std::string& out, const NmeaValues& v) {
  std::string b = "IIVHW,,T,,M,";
  if (v.valid) AppendNmeaFixed(b, v.stw_kn, 2, kNmeaMaxSpeedKn);
  b += ",N,";
  if (v.valid) AppendNmeaFixed(b, v.stw_kn * 1.852, 2, kNmeaMaxSpeedKn);
  b += ",K";
  AppendNmeaSentence(out, b);
}

void AppendRmc(std::string& out, const NmeaValues& v) {
  const bool fix = PositionValid(v);
  std::string b = "GPRMC,";
  AppendUtcTime(b, v.wall_unix_ns);
  b += fix ? ",A," : ",V,";
  if (fix) {
    AppendCoordinate(b, v.lat_deg, 2, 'N', 'S');
    b += ',';
    AppendCoordinate(b, v.lon_deg, 3, 'E', 'W');
  } else {
    b += ",,,";
  }
  b += ',';
  if (fix) AppendNmeaFixed(b, v.sog_kn, 2, kNmeaMaxSpeedKn);
  b += ',';
  if (fix) AppendNmeaBearing(b, v.cog_deg);
  b += ',';
  AppendUtcDate(b, v.wall_unix_ns);
  b += fix ? ",,,S" : ",,,N";
  AppendNmeaSentence(out, b);
}

void AppendGga(std::string& out, const NmeaValues& v) {
  const bool fix = PositionValid(v);
  std::string b = "GPGGA,";
  AppendUtcTime(b, v.wall_unix_ns);
  b += ',';
  if (fix) {
    AppendCoordinate(b, v.lat_deg, 2, 'N', 'S');
    b += ',';
    AppendCoordinate(b, v.lon_deg, 3, 'E', 'W');
  } else {
    b += ",,,";
  }
  b += fix ? ",8,00,,0.0,M,0.0,M,," : ",0,00,,,M,,M,,";
  AppendNmeaSentence(out, b);
}

void AppendVtg(std::string& out, const NmeaValues& v) {
  const bool fix = PositionValid(v);
  std::string b = "GPVTG,";
  if (fix) AppendNmeaBearing(b, v.cog_deg);
  b += ",T,,M,";
  if (fix) AppendNmeaFixed(b, v.sog_kn, 2, kNmeaMaxSpeedKn);
  b += ",N,";
  if (fix) AppendNmeaFixed(b, v.sog_kn * 1.852, 2, kNmeaMaxSpeedKn);
  b += fix ? ",K,S" : ",K,N";
  AppendNmeaSentence(out, b);
}

std::string NmeaSentenceSet(const NmeaValues& v) {
  std::string out;
  out.reserve(560);
  AppendRmc(out, v);
  AppendGga(out, v);
  AppendVtg(out, v);
  AppendHdt(out, v);
  AppendThs(out, v);
  AppendRot(out, v);
  AppendRsa(out, v);
  AppendXdrRoll(out, v);
  AppendVhw(out, v);
  return out;
}

std::string NmeaSentenceSet(const core::TelemetrySample& sample, int64_t wall_unix_ns) {
  return NmeaSentenceSet(NmeaValuesOf(sample, wall_unix_ns));
}

}  // namespace shiptwin::api
