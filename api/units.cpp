#include "api/units.h"

#include <charconv>
#include <cmath>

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

}  // namespace shiptwin::api
