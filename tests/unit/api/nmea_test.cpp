// NMEA 0183 sentences (api/nmea.h, docs/api.md "NMEA 0183"): checksums against an oracle written
// here (and two published sentences), the framing ($ ... *HH CR LF, printable ASCII, at most 82
// characters) for every sentence over a grid of extreme values, each sentence's field layout,
// the formatting (bearings never 360.0, no -0.0, minutes never 60, UTC time and date), the
// invalid cases (empty fields, status V), and the signs against a twin turned to starboard.
#include "api/nmea.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "core/twin.h"

namespace shiptwin::api {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRad = kPi / 180.0;
// 2026-12-17 08:23:05.678 UTC
constexpr int64_t kWall = 1797495785678000000;

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = text.find("\r\n", start);
    if (end == std::string::npos) {
      out.push_back(text.substr(start) + "<no CRLF>");
      break;
    }
    out.push_back(text.substr(start, end - start + 2));
    start = end + 2;
  }
  return out;
}

// The checksum oracle: XOR of the bytes between '$' and '*', as two upper-case hex digits.
std::string OracleChecksum(std::string_view between) {
  unsigned x = 0;
  for (unsigned char c : between) x ^= c;
  char buf[3];
  std::snprintf(buf, sizeof buf, "%02X", x);
  return buf;
}

// Checks one sentence's framing; returns its fields (talker+type first) without the checksum.
std::vector<std::string> Fields(const std::string& line) {
  EXPECT_LE(line.size(), kNmeaMaxSentenceChars) << line;
  EXPECT_GE(line.size(), 11u) << line;
  EXPECT_EQ(line.front(), '$') << line;
  EXPECT_EQ(line.substr(line.size() - 2), "\r\n") << line;
  const size_t star = line.rfind('*');
  EXPECT_EQ(star, line.size() - 5) << line;
  const std::string between = line.substr(1, star - 1);
  EXPECT_EQ(line.substr(star + 1, 2), OracleChecksum(between)) << line;
  for (char c : between) {
    EXPECT_TRUE(c >= 0x20 && c <= 0x7e && c != '$' && c != '*' && c != '!' && c != '\\' &&
                c != '^' && c != '~')
        << "reserved or unprintable character in " << line;
  }
  std::vector<std::string> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = between.find(',', start);
    fields.push_back(between.substr(start, comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return fields;
}

NmeaValues Typical() {
  NmeaValues v;
  v.heading_deg = 123.46;
  v.rot_deg_min = 12.34;
  v.rudder_deg = -5.26;
  v.roll_deg = 3.21;
  v.stw_kn = 10.0;
  v.lat_deg = 59.5;
  v.lon_deg = -10.25;
  v.sog_kn = 12.0;
  v.cog_deg = 124.0;
  v.wall_unix_ns = kWall;
  return v;
}

std::string One(void (*append)(std::string&, const NmeaValues&), const NmeaValues& v) {
  std::string out;
  append(out, v);
  EXPECT_EQ(Lines(out).size(), 1u) << out;
  return out;
}

TEST(Nmea, ChecksumMatchesPublishedSentences) {
  // gpsd's "NMEA Revealed" RMC example and the VHW example of Signal K's parser.
  EXPECT_EQ(NmeaChecksum("GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W"), 0x6A);
  EXPECT_EQ(NmeaChecksum("IIVHW,,T,,M,06.14,N,11.37,K"), 0x52);
  std::string out;
  AppendNmeaSentence(out, "IIVHW,,T,,M,06.14,N,11.37,K");
  EXPECT_EQ(out, "$IIVHW,,T,,M,06.14,N,11.37,K*52\r\n");
  out.clear();
  AppendNmeaSentence(out, "GPGGA,1,2");  // upper-case hex digits, two of them always
  EXPECT_EQ(out.substr(out.size() - 5), "*" + OracleChecksum("GPGGA,1,2") + "\r\n");
}

TEST(Nmea, FieldLayouts) {
  const NmeaValues v = Typical();
  EXPECT_EQ(Fields(One(AppendHdt, v)), (std::vector<std::string>{"HEHDT", "123.5", "T"}));
  EXPECT_EQ(Fields(One(AppendThs, v)), (std::vector<std::string>{"HETHS", "123.5", "S"}));
  EXPECT_EQ(Fields(One(AppendRot, v)), (std::vector<std::string>{"TIROT", "12.3", "A"}));
  EXPECT_EQ(Fields(One(AppendRsa, v)), (std::vector<std::string>{"IIRSA", "-5.3", "A", "", "V"}));
  EXPECT_EQ(Fields(One(AppendXdrRoll, v)),
            (std::vector<std::string>{"IIXDR", "A", "3.2", "D", "ROLL"}));
  EXPECT_EQ(Fields(One(AppendVhw, v)),
            (std::vector<std::string>{"IIVHW", "", "T", "", "M", "10.00", "N", "18.52", "K"}));
  EXPECT_EQ(Fields(One(AppendRmc, v)),
            (std::vector<std::string>{"GPRMC", "082305.67", "A", "5930.0000", "N", "01015.0000",
                                      "W", "12.00", "124.0", "171226", "", "", "S"}));
  EXPECT_EQ(Fields(One(AppendGga, v)),
            (std::vector<std::string>{"GPGGA", "082305.67", "5930.0000", "N", "01015.0000", "W",
                                      "8", "00", "", "0.0", "M", "0.0", "M", "", ""}));
  EXPECT_EQ(Fields(One(AppendVtg, v)), (std::vector<std::string>{"GPVTG", "124.0", "T", "", "M",
                                                                 "12.00", "N", "22.22", "K", "S"}));
}

TEST(Nmea, TheSetHoldsEverySentenceInOrder) {
  const std::vector<std::string> lines = Lines(NmeaSentenceSet(Typical()));
  const std::vector<std::string> expected = {"GPRMC", "GPGGA", "GPVTG", "HEHDT", "HETHS",
                                             "TIROT", "IIRSA", "IIXDR", "IIVHW"};
  ASSERT_EQ(lines.size(), expected.size());
  for (size_t i = 0; i < lines.size(); ++i) EXPECT_EQ(Fields(lines[i])[0], expected[i]);
}

TEST(Nmea, BearingsStayBelow360AndNeverPrintMinusZero) {
  struct Case {
    double deg;
    const char* text;
  } cases[] = {{0, "0.0"},        {359.94, "359.9"}, {359.95, "0.0"},   {359.96, "0.0"},
               {359.9999, "0.0"}, {360, "0.0"},      {-0.04, "0.0"},    {-0.06, "359.9"},
               {-359.96, "0.0"},  {720.25, "0.3"},   {-720.5, "359.5"}, {1e6 + 0.1, "280.1"},
               {180.05, "180.1"}, {90, "90.0"},      {-1e-300, "0.0"}};
  for (const Case& c : cases) {
    std::string out;
    AppendNmeaBearing(out, c.deg);
    EXPECT_EQ(out, c.text) << c.deg;
  }
  for (double d = -1000; d <= 1000; d += 0.01) {
    std::string out;
    AppendNmeaBearing(out, d);
    const double back = std::stod(out);
    EXPECT_TRUE(back >= 0 && back < 360) << d << " -> " << out;
  }
  std::string nan;
  AppendNmeaBearing(nan, std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(nan, "");
  for (double v : {-0.0, -0.04, -1e-9}) {
    std::string out;
    AppendNmeaFixed(out, v, 1, 10);
    EXPECT_EQ(out, "0.0") << v;
  }
  std::string beyond;
  AppendNmeaFixed(beyond, 10.01, 1, 10);
  EXPECT_EQ(beyond, "");
}

TEST(Nmea, CoordinatesRoundInWholeTenThousandthsOfAMinute) {
  struct Case {
    double lat, lon;
    const char *lat_text, *ns, *lon_text, *ew;
  } cases[] = {
      {0, 0, "0000.0000", "N", "00000.0000", "E"},
      {-89.99, -179.99, "8959.4000", "S", "17959.4000", "W"},
      {90, 180, "9000.0000", "N", "18000.0000", "E"},
      {10.999999999, -0.999999999, "1100.0000", "N", "00100.0000", "W"},  // never 60 minutes
      {-1e-12, -1e-12, "0000.0000", "N", "00000.0000", "E"},              // no "S" for zero
      {1.0 / 60 / 10000 * 0.6, 0.5, "0000.0001", "N", "00030.0000", "E"},
  };
  for (const Case& c : cases) {
    NmeaValues v = Typical();
    v.lat_deg = c.lat;
    v.lon_deg = c.lon;
    const std::vector<std::string> f = Fields(One(AppendRmc, v));
    EXPECT_EQ(f[3], c.lat_text) << c.lat;
    EXPECT_EQ(f[4], c.ns) << c.lat;
    EXPECT_EQ(f[5], c.lon_text) << c.lon;
    EXPECT_EQ(f[6], c.ew) << c.lon;
  }
}

TEST(Nmea, UtcTimeAndDate) {
  struct Case {
    int64_t ns;
    const char *time, *date;
  } cases[] = {
      {0, "000000.00", "010170"},
      {kWall, "082305.67", "171226"},
      {951782400LL * 1000000000 - 1, "235959.99", "280200"},  // 2000-02-28, then the leap day
      {951782400LL * 1000000000, "000000.00", "290200"},
      {4102444799LL * 1000000000 + 999999999, "235959.99", "311299"},  // 2099-12-31
      {-1, "235959.99", "311269"},  // before 1970 still a valid UTC clock
  };
  for (const Case& c : cases) {
    NmeaValues v = Typical();
    v.wall_unix_ns = c.ns;
    const std::vector<std::string> f = Fields(One(AppendRmc, v));
    EXPECT_EQ(f[1], c.time) << c.ns;
    EXPECT_EQ(f[9], c.date) << c.ns;
    EXPECT_EQ(Fields(One(AppendGga, v))[1], c.time) << c.ns;
  }
}

// Every sentence fits 82 characters whatever the values: a grid of extremes, negatives, values
// at and beyond each field's limit, non-finite values and a faulted twin.
TEST(Nmea, EverySentenceFitsEightyTwoCharactersAtTheExtremes) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> angles = {0,    -0.0,   1e-9,    -89.99, 89.99,  -179.99, 179.99, 180,
                                      -180, 359.96, -359.96, 1e300,  -1e300, inf,     nan};
  const std::vector<double> rates = {
      0, -kNmeaMaxRateOfTurnDegMin, kNmeaMaxRateOfTurnDegMin, 34377.47, -34377.47, 1e12, nan};
  const std::vector<double> speeds = {0, -0.001, 9999.99, -9999.99, 1e9, nan};
  const std::vector<int64_t> times = {0, kWall, std::numeric_limits<int64_t>::max(),
                                      std::numeric_limits<int64_t>::min()};
  size_t checked = 0;
  for (bool valid : {true, false}) {
    for (double a : angles) {
      for (double r : rates) {
        for (double s : speeds) {
          NmeaValues v;
          v.valid = valid;
          v.heading_deg = a;
          v.cog_deg = -a;
          v.rot_deg_min = r;
          v.rudder_deg = a;
          v.roll_deg = -a;
          v.stw_kn = s;
          v.sog_kn = -s;
          v.lat_deg = std::fmod(a, 91.0);
          v.lon_deg = a;
          v.wall_unix_ns = times[checked % times.size()];
          for (const std::string& line : Lines(NmeaSentenceSet(v))) {
            Fields(line);
            ++checked;
          }
        }
      }
    }
  }
  EXPECT_EQ(checked, 2u * 15 * 7 * 6 * 9);
}

TEST(Nmea, ValuesBeyondTheirFieldsAreEmptyAndNotValid) {
  NmeaValues v = Typical();
  v.rot_deg_min = 1e6;
  v.rudder_deg = std::numeric_limits<double>::quiet_NaN();
  v.roll_deg = -200;
  v.stw_kn = 1e5;
  v.heading_deg = std::numeric_limits<double>::infinity();
  EXPECT_EQ(Fields(One(AppendRot, v)), (std::vector<std::string>{"TIROT", "", "V"}));
  EXPECT_EQ(Fields(One(AppendRsa, v)), (std::vector<std::string>{"IIRSA", "", "V", "", "V"}));
  EXPECT_EQ(Fields(One(AppendXdrRoll, v)),
            (std::vector<std::string>{"IIXDR", "A", "", "D", "ROLL"}));
  EXPECT_EQ(Fields(One(AppendVhw, v))[5], "");
  EXPECT_EQ(Fields(One(AppendHdt, v))[1], "");
  EXPECT_EQ(Fields(One(AppendThs, v)), (std::vector<std::string>{"HETHS", "", "V"}));
  v = Typical();
  v.lat_deg = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::string> rmc = Fields(One(AppendRmc, v));
  EXPECT_EQ(rmc[2], "V");
  EXPECT_EQ(rmc[3], "");
  EXPECT_EQ(rmc[12], "N");
  const std::vector<std::string> gga = Fields(One(AppendGga, v));
  EXPECT_EQ(gga[6], "0");
  EXPECT_EQ(gga[2], "");
  EXPECT_EQ(Fields(One(AppendVtg, v)).back(), "N");
  // A faulted twin: every status says not valid.
  v = Typical();
  v.valid = false;
  EXPECT_EQ(Fields(One(AppendThs, v))[2], "V");
  EXPECT_EQ(Fields(One(AppendRot, v))[2], "V");
  EXPECT_EQ(Fields(One(AppendRsa, v))[2], "V");
  EXPECT_EQ(Fields(One(AppendRmc, v))[2], "V");
  EXPECT_EQ(Fields(One(AppendHdt, v))[1], "");
}

// The values from a sample: units, ROT from psi_dot (rot_rad_s, not r), -delta.
TEST(Nmea, ValuesFromASample) {
  core::TelemetrySample s;
  s.psi_rad = -0.5 * kRad;  // unwrapped, to port of north
  s.r_rad_s = 0.02;         // r differs from psi_dot when the ship is heeled
  s.rot_rad_s = 0.01;
  s.phi_rad = 0.5;
  s.delta_rad = 0.1;
  s.u_mps = 7.0;
  s.sog_mps = 7.2;
  s.cog_rad = 2 * kPi + 0.25 * kRad;
  s.lat_rad = 59.5 * kRad;
  s.lon_rad = -10.25 * kRad;
  const NmeaValues v = NmeaValuesOf(s, kWall);
  EXPECT_NEAR(v.heading_deg, 359.5, 1e-9);
  EXPECT_NEAR(v.rot_deg_min, 0.01 / kRad * 60, 1e-9);
  EXPECT_NEAR(v.rudder_deg, -0.1 / kRad, 1e-9);
  EXPECT_NEAR(v.roll_deg, 0.5 / kRad, 1e-9);
  EXPECT_NEAR(v.stw_kn, 7.0 * 3600 / 1852, 1e-9);
  EXPECT_NEAR(v.sog_kn, 7.2 * 3600 / 1852, 1e-9);
  EXPECT_NEAR(v.cog_deg, 0.25, 1e-9);
  EXPECT_NEAR(v.lat_deg, 59.5, 1e-9);
  EXPECT_NEAR(v.lon_deg, -10.25, 1e-9);
  EXPECT_TRUE(v.valid);
  s.status = core::TwinStatus::kFaulted;
  EXPECT_FALSE(NmeaValuesOf(s, kWall).valid);
  s.status = core::TwinStatus::kPaused;
  EXPECT_TRUE(NmeaValuesOf(s, kWall).valid);
}

double FieldOf(const std::string& set, std::string_view type, size_t index) {
  for (const std::string& line : Lines(set)) {
    const std::vector<std::string> f = Fields(line);
    if (f[0].substr(2) == type) return std::stod(f[index]);
  }
  ADD_FAILURE() << "no " << type;
  return std::nan("");
}

// A twin ordered 40 degrees to starboard in calm water: while it turns, the rudder is to
// starboard (delta < 0), r > 0 and psi grows; the sentences say ROT > 0, RSA > 0 and HDT/THS
// growing; the roll it takes has the sign of phi in XDR.
TEST(Nmea, SignsOfATwinTurningToStarboard) {
  for (auto variant : {core::ModelVariant::kPaper, core::ModelVariant::kMss}) {
    core::TwinConfig config;
    config.sea.sea_state = 0;
    config.vessel.variant = variant;
    core::Twin twin(config);
    twin.SetHeadingSetpoint(40 * kRad);
    std::string before;
    for (int tick = 1; tick <= 5 * 50; ++tick) {
      twin.Step();
      const core::TelemetrySample s = twin.Telemetry();
      const std::string set = NmeaSentenceSet(s, kWall);
      if (tick == 3 * 50) before = set;
      if (tick % 25 != 0 || tick < 50) continue;
      ASSERT_GT(s.r_rad_s, 0) << tick;
      ASSERT_LT(s.delta_rad, 0) << tick;
      EXPECT_GT(FieldOf(set, "ROT", 1), 0) << tick;
      // ROT is psi_dot in degrees per minute: r cos(phi) with the paper's kinematics, r with MSS's.
      const double psi_dot =
          variant == core::ModelVariant::kMss ? s.r_rad_s : s.r_rad_s * std::cos(s.phi_rad);
      EXPECT_NEAR(FieldOf(set, "ROT", 1), psi_dot / kRad * 60, 0.05 + 1e-9) << tick;
      EXPECT_GT(FieldOf(set, "RSA", 1), 0) << tick;
      const double roll = FieldOf(set, "XDR", 2);
      EXPECT_NEAR(roll, s.phi_rad / kRad, 0.05 + 1e-12) << tick;
    }
    const core::TelemetrySample last = twin.Telemetry();
    const std::string after = NmeaSentenceSet(last, kWall);
    EXPECT_GT(FieldOf(after, "HDT", 1), FieldOf(before, "HDT", 1));
    EXPECT_GT(FieldOf(after, "THS", 1), FieldOf(before, "THS", 1));
    EXPECT_NEAR(FieldOf(after, "HDT", 1), last.psi_rad / kRad, 0.05 + 1e-12);
  }
}

}  // namespace
}  // namespace shiptwin::api
