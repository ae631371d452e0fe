// Unit conversions of the wire (docs/api.md "Conventions"): API fields whose names say
// `_deg` / `_deg_s` are in degrees, core/ is SI. This is the only place api/ converts.
//
// DegToRad multiplies by core::kDegToRad, so a wire value maps to exactly the radians core/
// uses for its own defaults (e.g. 135 deg). WireDegrees() goes back for configuration views: it
// picks, among the doubles next to rad * 180/pi, the one with the shortest decimal form that
// converts back to exactly `rad`, so degrees -> radians -> degrees round-trips bit for bit
// (and 135 stays "135").
#pragma once

#include <string>
#include <string_view>

#include "core/types.h"

namespace shiptwin::api {

constexpr double DegToRad(double deg) { return deg * core::kDegToRad; }
// Plain conversion for telemetry and metrics (hot path, no round-trip search).
constexpr double RadToDeg(double rad) { return rad * core::kRadToDeg; }
// Round-trip-exact degrees for configuration fields: DegToRad(WireDegrees(r)) == r whenever r
// came from DegToRad of some double (all parsed or default configurations); otherwise the
// nearest conversion RadToDeg(r).
double WireDegrees(double rad);

// The wire name of an SI field (docs/api.md "Conventions"): `name` itself, or with degrees its
// `_rad` / `_rad_s` suffix as `_deg` / `_deg_s` (std::logic_error for an angle field whose name
// ends in neither: a programming error of a field list).
std::string WireFieldName(std::string_view name, bool degrees);

}  // namespace shiptwin::api
