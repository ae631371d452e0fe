// libFuzzer target: measurement bodies -> the four parsers of api/measurements.h. Every input
// goes through all of them: as a JSON body (api::ParseMeasurementsJson), as the stream op's
// items (the parsed document's "items", api::ParseMeasurementItems), as a Signal K delta
// (api::ParseSignalKMeasurements of the parsed document), as CSV and as NMEA 0183 text.
//
// Checks, each a crash when broken: every accepted item has a t_s and at least one channel,
// each in its field's range (or absent), never both fin angle and fin force; items and
// rejections carry pointers that are JSON Pointers and reasons from the fixed list; each JSON
// item and CSV row is either taken or rejected exactly once, in order; NMEA gives at most one
// item; a refused body is a 400 / 413 / 422 whose problem document is valid JSON.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "api/json_body.h"
#include "api/measurements.h"
#include "api/problem.h"

namespace {

using shiptwin::api::MeasurementField;
using shiptwin::api::ParsedMeasurements;
using shiptwin::api::Problem;
using shiptwin::api::Result;

std::string_view g_input;

[[noreturn]] void Fail(const char* parser, const char* what) {
  std::fprintf(stderr, "fuzz_measurements (%s): %s\ninput: %.*s\n", parser, what,
               static_cast<int>(std::min<size_t>(g_input.size(), 500)), g_input.data());
  std::abort();
}

bool InRange(const MeasurementField& f, double si) {
  const bool lo = f.info.min_open ? si > f.info.min : si >= f.info.min;
  const bool hi = f.info.max_open ? si < f.info.max : si <= f.info.max;
  return lo && hi;
}

void CheckProblem(const char* parser, const Problem& p) {
  if (p.status != 400 && p.status != 413 && p.status != 422) Fail(parser, "unexpected status");
  for (const auto& e : p.errors) {
    if (!e.pointer.empty() && e.pointer[0] != '/') Fail(parser, "pointer is not a JSON Pointer");
  }
  if (!nlohmann::json::accept(shiptwin::api::ProblemJson(p))) Fail(parser, "problem not JSON");
}

// The rules every parser keeps; JSON items and CSV rows also: each index exactly once.
void CheckParsed(const char* parser, const ParsedMeasurements& p, bool one_per_index,
                 size_t expected_count) {
  static const std::set<std::string_view> kReasons = [] {
    std::set<std::string_view> s;
    for (std::string_view r : shiptwin::api::MeasurementRejectReasonNames()) s.insert(r);
    return s;
  }();
  const auto fields = shiptwin::api::MeasurementFields();
  for (const auto& item : p.items) {
    const auto& m = item.m;
    if (!std::isfinite(m.t_s) || !InRange(fields.front(), m.t_s)) Fail(parser, "bad t_s");
    size_t channels = 0;
    for (size_t k = 1; k < fields.size(); ++k) {
      const double v = fields[k].Of(m);
      if (std::isnan(v)) continue;
      if (!std::isfinite(v) || !InRange(fields[k], v)) Fail(parser, "channel out of range");
      ++channels;
    }
    if (channels == 0) Fail(parser, "item without a channel");
    if (!std::isnan(m.fin_angle_rad) && !std::isnan(m.fin_force_n)) Fail(parser, "fin conflict");
    if (!item.pointer.empty() && item.pointer[0] != '/') Fail(parser, "item pointer");
  }
  for (const auto& r : p.rejected) {
    if (!kReasons.count(r.reason)) Fail(parser, "reason not in the list");
    if (shiptwin::api::ToString(r.code) != r.reason) Fail(parser, "reason and code differ");
    if (!r.pointer.empty() && r.pointer[0] != '/') Fail(parser, "rejection pointer");
    if (r.detail.empty()) Fail(parser, "rejection without a detail");
    if (!nlohmann::json::accept(nlohmann::json(r.detail).dump(
            -1, ' ', false, nlohmann::json::error_handler_t::replace))) {
      Fail(parser, "detail not writable");
    }
  }
  if (!one_per_index) return;
  // JSON items and CSV rows: each index exactly once, taken or rejected, in order.
  if (p.items.size() + p.rejected.size() != expected_count) Fail(parser, "items lost or doubled");
  std::set<size_t> seen;
  size_t last = 0;
  bool first = true;
  for (const auto& item : p.items) {
    if (!first && item.index <= last) Fail(parser, "items out of order");
    last = item.index;
    first = false;
    seen.insert(item.index);
  }
  for (const auto& r : p.rejected) {
    if (!seen.insert(r.index).second) Fail(parser, "an index taken and rejected");
    if (r.index >= expected_count) Fail(parser, "rejection index beyond the body");
  }
}

template <class F>
void Run(const char* parser, const Result<ParsedMeasurements>& r, F&& check) {
  if (r.ok()) {
    check(r.value());
  } else {
    CheckProblem(parser, r.problem());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  g_input = in;
  namespace api = shiptwin::api;

  // JSON body, and the same document as the stream op's items and as a Signal K delta.
  const Result<nlohmann::json> doc =
      api::ParseJsonBody(in, {api::kMaxMeasurementBodyBytes, 8, api::kMaxMeasurementBodyBytes});
  Run("json", api::ParseMeasurementsJson(in), [&](const ParsedMeasurements& p) {
    if (!doc.ok() || !doc.value().contains("items")) Fail("json", "accepted a bad document");
    CheckParsed("json", p, true, doc.value()["items"].size());
  });
  if (doc.ok()) {
    const nlohmann::json& d = doc.value();
    if (d.is_object() && d.contains("items")) {
      Run("items", api::ParseMeasurementItems(d["items"], "/items"),
          [&](const ParsedMeasurements& p) { CheckParsed("items", p, true, d["items"].size()); });
    }
    Run("signalk", api::ParseSignalKMeasurements(d, 1.7e9), [&](const ParsedMeasurements& p) {
      CheckParsed("signalk", p, false, 0);
      if (p.items.size() > d["updates"].size()) Fail("signalk", "more items than updates");
    });
  }

  Run("csv", api::ParseMeasurementsCsv(in), [&](const ParsedMeasurements& p) {
    // Data rows: the non-blank lines after the header.
    size_t rows = 0;
    bool header = false;
    std::string_view rest = in.starts_with("\xEF\xBB\xBF") ? in.substr(3) : in;
    while (!rest.empty()) {
      const size_t lf = rest.find('\n');
      std::string_view line = rest.substr(0, lf);
      rest = lf == std::string_view::npos ? std::string_view{} : rest.substr(lf + 1);
      if (line.ends_with('\r')) line.remove_suffix(1);
      if (line.find_first_not_of(" \t") == std::string_view::npos) continue;
      if (header) ++rows;
      header = true;
    }
    CheckParsed("csv", p, true, rows);
  });

  Run("nmea", api::ParseMeasurementsNmea(in, 1.7e9), [&](const ParsedMeasurements& p) {
    CheckParsed("nmea", p, false, 0);
    if (p.items.size() > 1) Fail("nmea", "more than one sample from one body");
  });
  return 0;
}
