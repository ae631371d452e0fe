// NMEA 0183 sentences from a twin's telemetry (docs/api.md "NMEA 0183"): pure builders, no I/O.
//
// A sentence is `$` + talker + type + `,` fields + `*` + two upper-case hex digits of the XOR of
// every byte between `$` and `*` + CR LF, at most 82 characters in all (NMEA 0183 §5.3). Field
// layouts as gpsd's "NMEA Revealed" (https://gpsd.gitlab.io/gpsd/NMEA.html) documents them:
//   $HEHDT,x.x,T                      heading true
//   $HETHS,x.x,S                      true heading and mode (S = simulator)
//   $TIROT,x.x,A                      rate of turn, deg/min, negative = bow to port
//   $IIRSA,x.x,A,,V                   starboard (single) rudder, negative = turn to port
//   $IIXDR,A,x.x,D,ROLL               roll (angular displacement, degrees), + = starboard down
//   $IIVHW,,T,,M,x.x,N,x.x,K          speed through the water, knots and km/h
//   $GPRMC,hhmmss.ss,A,ddmm.mmmm,N,dddmm.mmmm,E,x.xx,x.x,ddmmyy,,,S   (NMEA 2.3 mode S)
//   $GPGGA,hhmmss.ss,ddmm.mmmm,N,dddmm.mmmm,E,8,00,,0.0,M,0.0,M,,     (quality 8 = simulation)
//   $GPVTG,x.x,T,,M,x.xx,N,x.xx,K,S
// A value that is not finite, or beyond what its field is documented to hold, is sent as an
// empty field, with status V (not valid) where the sentence has a status; a faulted twin's
// sentences are all marked not valid.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/twin.h"

namespace shiptwin::api {

// GET /api/v1/twins/{id}/nmea?hz= and --nmea-hz: sentence sets per second.
inline constexpr double kNmeaDefaultHz = 10;
inline constexpr double kNmeaMinHz = 0.1;
inline constexpr double kNmeaMaxHz = 50;
inline constexpr std::string_view kNmeaContentType = "text/plain; charset=us-ascii";

inline constexpr size_t kNmeaMaxSentenceChars = 82;  // '$' to LF inclusive
// The largest magnitude a field holds (beyond it the field is empty / not valid).
inline constexpr double kNmeaMaxRateOfTurnDegMin = 99999.9;
inline constexpr double kNmeaMaxAngleDeg = 180.0;  // rudder, roll
inline constexpr double kNmeaMaxSpeedKn = 9999.99;

// The XOR of the bytes of `between` (the text between '$' and '*').
uint8_t NmeaChecksum(std::string_view between);
// Appends "$" + between + "*HH\r\n" to `out`; the sentence must fit kNmeaMaxSentenceChars
// (asserted: the builders' field widths guarantee it).
void AppendNmeaSentence(std::string& out, std::string_view between);

// What the sentences say, in their units, computed once from a sample.
struct NmeaValues {
  bool valid = true;         // false for a faulted twin: every status V
  double heading_deg = 0;    // [0, 360)
  double rot_deg_min = 0;    // psi_dot, + = bow to starboard
  double rudder_deg = 0;     // -delta: + = rudder to starboard (turns to starboard)
  double roll_deg = 0;       // phi, + = starboard side down
  double stw_kn = 0;         // U
  double lat_deg = 0;        // WGS84
  double lon_deg = 0;        // [-180, 180)
  double sog_kn = 0;         // speed over ground
  double cog_deg = 0;        // [0, 360)
  int64_t wall_unix_ns = 0;  // UTC of the sample (the tick's wall time)
};

// knots per m/s: 3600 / 1852.
inline constexpr double kKnotsPerMps = 3600.0 / 1852.0;

// ROT is the sample's rot_rad_s: psi_dot, r cos(phi) with the paper's kinematics, r with MSS's.
NmeaValues NmeaValuesOf(const core::TelemetrySample& sample, int64_t wall_unix_ns);

// One sentence each (appended, CR LF included).
void AppendHdt(std::string& out, const NmeaValues& v);
void AppendThs(std::string& out, const NmeaValues& v);
void AppendRot(std::string& out, const NmeaValues& v);
void AppendRsa(std::string& out, const NmeaValues& v);
void AppendXdrRoll(std::string& out, const NmeaValues& v);
void AppendVhw(std::string& out, const NmeaValues& v);
void AppendRmc(std::string& out, const NmeaValues& v);
void AppendGga(std::string& out, const NmeaValues& v);
void AppendVtg(std::string& out, const NmeaValues& v);

// The sentence set of one period, in this order: RMC, GGA, VTG, HDT, THS, ROT, RSA, XDR, VHW.
std::string NmeaSentenceSet(const NmeaValues& v);
std::string NmeaSentenceSet(const core::TelemetrySample& sample, int64_t wall_unix_ns);

// Formatting helpers (exposed for tests): `decimals` fixed digits, never "-0.0", "" when the
// value is not finite or |value| > max_abs.
void AppendNmeaFixed(std::string& out, double value, int decimals, double max_abs);
// An angle in [0, 360) with one decimal: 359.96 is "0.0", never "360.0"; "" when not finite.
void AppendNmeaBearing(std::string& out, double deg);

}  // namespace shiptwin::api
