#include "api/units.h"

#include <charconv>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace shiptwin::api {

namespace {
size_t ShortestLength(double v) {
  char buf[40];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  return static_cast<size_t>(res.ptr - buf);
}
}  // namespace

double WireDegrees(double rad) {
  if (rad == 0) return 0.0;  // +0 for either zero: "-0" on the wire only confuses
  const double guess = RadToDeg(rad);
  if (!std::isfinite(guess)) return guess;
  // deg -> rad rounds once; the degrees that map back to `rad` lie within a few ulps of guess.
  double best = guess;
  size_t best_len = 0;
  bool found = false;
  double lo = guess;
  for (int i = 0; i < 4; ++i) lo = std::nextafter(lo, -INFINITY);
  double d = lo;
  for (int i = 0; i < 9; ++i, d = std::nextafter(d, INFINITY)) {
    if (DegToRad(d) != rad) continue;
    size_t len = ShortestLength(d);
    if (!found || len < best_len) {
      best = d;
      best_len = len;
      found = true;
    }
  }
  return best;
}

std::string WireFieldName(std::string_view name, bool degrees) {
  if (!degrees) return std::string(name);
  for (auto [si, wire] : {std::pair{"_rad_s", "_deg_s"}, std::pair{"_rad", "_deg"}}) {
    const std::string_view suffix = si;
    if (name.ends_with(suffix)) {
      return std::string(name.substr(0, name.size() - suffix.size())) + wire;
    }
  }
  throw std::logic_error("an angle field's name must end in _rad or _rad_s: " + std::string(name));
}

}  // namespace shiptwin::api
