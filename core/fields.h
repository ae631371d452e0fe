// Field declarations: every struct that crosses the wire or the disk lists its members once,
// beside its definition, as plain constexpr data (the habit of MuJoCo's X-macro tables and
// Drake's Serialize(Archive*)): a static member function
//
//   template <class Self, class V> static void Visit(Self& s, V&& v) {
//     v(s.rudder_max_rad, FieldInfo{.name = "rudder_max_rad", .description = "...",
//                                   .unit = "rad", .min = 0, .max = Deg(45), .min_open = true});
//     ...
//   }
//
// called with Self = T (to read into it) or const T (to write it out). The visitor receives
// each member by reference with its FieldInfo; a member that itself has Visit is an object of
// the wire form (the visitor recurses with T::Visit), any other member is a leaf (double,
// integer, bool or an enum with `enum_names`). v.Group(info, fn) declares an object of the wire
// form whose members live elsewhere in the struct (fn(v) visits them), and
// v(member, info, present) a leaf that is present only when `present` is true (setting it sets
// `present`).
//
// Everything is SI: names end in their unit (`_rad`, `_rad_s`, `_m`, `_s`, ...), ranges and
// defaults are SI values, and the default is the member's initialiser (a default-constructed
// struct), so it is written once. No JSON, no I/O: api/ derives the wire names, the degree
// conversions, validation, codecs, snapshots and the OpenAPI schemas from these lists by the
// rule documented in docs/api.md "Conventions".
#pragma once

#include <limits>
#include <span>
#include <string_view>

#include "core/types.h"

namespace shiptwin::core {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

// Degrees written in a declaration, stored in radians (ranges and defaults of angle fields).
constexpr double Deg(double deg) { return deg * kDegToRad; }

struct FieldInfo {
  std::string_view name = {};         // member name, SI unit suffix included
  std::string_view description = {};  // one line for the docs and the OpenAPI document
  std::string_view unit = {};         // SI unit: "rad", "rad/s", "m", "m/s", "s", "Hz", "N", "" ...
  double min = -kInf;                 // SI; min_open: the bound itself is excluded
  double max = kInf;
  bool min_open = false;
  bool max_open = false;
  bool runtime = false;  // may change while the twin runs
  // Enums: the wire names, indexed by the enumerator's value (0, 1, ...).
  std::span<const std::string_view> enum_names = {};
  // A default that is not the initialiser's value ("drawn by the server"); "" = the initialiser.
  std::string_view default_note = {};
  // State members added after the first schema-2 build: a state file of an older build lacks
  // them and the reader keeps the initialiser (which the owner then completes, e.g. from the
  // configuration).
  bool added_later = false;
};

// Whether T declares its fields (T::Visit(T&, V) compiles for a visitor that takes anything).
struct AnyFieldVisitor {
  template <class T>
  void operator()(T&, const FieldInfo&) const {}
  template <class T>
  void operator()(T&, const FieldInfo&, const bool&) const {}
  template <class F>
  void Group(const FieldInfo&, F&&) const {}
};
template <class T>
concept HasFields = requires(T& t, AnyFieldVisitor& v) {
  T::Visit(t, v);
};

}  // namespace shiptwin::core
