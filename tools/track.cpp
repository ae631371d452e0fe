#include "tools/track.h"

#include <charconv>
#include <cmath>

#include "api/json_text.h"
#include "api/measurements.h"
#include "api/units.h"
#include "core/twin.h"

namespace shiptwin::tools {

namespace {

constexpr size_t kMaxProblems = 20;
// A CSV log goes to the parser in bodies of at most this many rows (the API's limits).
constexpr size_t kCsvChunkRows = 5000;
constexpr size_t kCsvChunkBytes = api::kMaxMeasurementBodyBytes / 2;

void Problem(TrackResult& r, const std::string& text) {
  if (r.problems.size() < kMaxProblems) r.problems.push_back(text);
}

// Whether `b` measures a channel `a` has (fin angle and fin force are one channel), other than
// the heading given again with the same value (HDT and THS of one sentence set).
bool RepeatsChannel(const core::Measurement& a, const core::Measurement& b) {
  auto both = [](double x, double y) { return !std::isnan(x) && !std::isnan(y); };
  if (both(a.psi_rad, b.psi_rad) && a.psi_rad != b.psi_rad) return true;
  const bool fin_a = !std::isnan(a.fin_angle_rad) || !std::isnan(a.fin_force_n);
  const bool fin_b = !std::isnan(b.fin_angle_rad) || !std::isnan(b.fin_force_n);
  return both(a.phi_rad, b.phi_rad) || both(a.p_rad_s, b.p_rad_s) || both(a.r_rad_s, b.r_rad_s) ||
         both(a.delta_rad, b.delta_rad) || both(a.speed_mps, b.speed_mps) || (fin_a && fin_b);
}

void Merge(core::Measurement& into, const core::Measurement& m) {
  for (auto [to, from] : {std::pair{&into.phi_rad, m.phi_rad},
                          {&into.p_rad_s, m.p_rad_s},
                          {&into.r_rad_s, m.r_rad_s},
                          {&into.psi_rad, m.psi_rad},
                          {&into.delta_rad, m.delta_rad},
                          {&into.fin_angle_rad, m.fin_angle_rad},
                          {&into.fin_force_n, m.fin_force_n},
                          {&into.speed_mps, m.speed_mps}}) {
    if (!std::isnan(from)) *to = from;
  }
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::vector<std::string_view> Lines(std::string_view text) {
  std::vector<std::string_view> lines;
  while (!text.empty()) {
    const size_t end = text.find('\n');
    lines.push_back(text.substr(0, end));
    if (end == std::string_view::npos) break;
    text.remove_prefix(end + 1);
  }
  return lines;
}

struct Tracker {
  const TrackOptions& options;
  TrackResult& result;
  core::Twin twin{options.config};

  void Row(const core::Measurement& m) {
    const core::TelemetrySample t = twin.Telemetry();
    std::string& o = result.csv;
    const double values[] = {t.t_s,
                             m.t_s,
                             api::RadToDeg(t.phi_rad),
                             api::RadToDeg(t.p_rad_s),
                             api::RadToDeg(t.r_rad_s),
                             api::RadToDeg(t.psi_rad),
                             t.v_mps,
                             api::RadToDeg(t.delta_rad),
                             t.fin_force_n,
                             api::RadToDeg(t.sd_phi_rad),
                             api::RadToDeg(t.sd_p_rad_s),
                             api::RadToDeg(t.sd_r_rad_s),
                             api::RadToDeg(t.sd_psi_rad),
                             t.sd_v_mps,
                             api::RadToDeg(t.w_rudder_rad),
                             t.w_fin_n,
                             api::RadToDeg(t.phi_meas_rad),
                             t.nis};
    bool first = true;
    for (double v : values) {
      if (!first) o.push_back(',');
      first = false;
      if (!std::isnan(v)) api::AppendShortestDouble(o, v);  // NaN: an empty cell
    }
    o += ',' + std::to_string(t.nis_dof) + ',';
    o += core::kTrackingStatusNames[static_cast<size_t>(t.tracking)];
    o.push_back('\n');
  }

  void Apply(const core::Measurement& m) {
    ++result.items;
    const core::MeasureResult r = twin.Measure(m);
    if (r.reject != core::MeasureReject::kNone) {
      ++result.out_of_order;
      char t[64];
      std::snprintf(t, sizeof t, "%.17g", m.t_s);
      Problem(result, std::string("item at t_s ") + t + ": " +
                          std::string(core::kMeasureRejectNames[static_cast<size_t>(r.reject)]));
      return;
    }
    if (!r.applied) return;
    ++result.applied;
    Row(m);
  }

  void Rejections(const api::ParsedMeasurements& p, const std::string& where, size_t base) {
    result.rejected += p.rejected.size();
    result.ignored += p.ignored;
    for (const api::MeasurementRejection& j : p.rejected) {
      Problem(result,
              where + " " + std::to_string(base + j.index + 1) + ": " + j.reason + ": " + j.detail);
    }
  }

  void Csv(std::string_view log) {
    std::vector<std::string_view> lines = Lines(log);
    size_t at = 0;
    while (at < lines.size() && Trim(lines[at]).empty()) ++at;
    if (at == lines.size()) {
      result.error = "the log is empty";
      return;
    }
    const std::string header = std::string(Trim(lines[at])) + "\n";
    size_t row = 0;  // data rows (blank lines included, as the parser counts them)
    for (size_t i = at + 1; i < lines.size();) {
      std::string body = header;
      const size_t base = row;
      for (size_t n = 0; i < lines.size() && n < kCsvChunkRows && body.size() < kCsvChunkBytes;
           ++i, ++n, ++row) {
        body += lines[i];
        body.push_back('\n');
      }
      const auto parsed = api::ParseMeasurementsCsv(body);
      if (!parsed.ok()) {
        result.error = "the CSV log: " + parsed.problem().detail;
        for (const auto& e : parsed.problem().errors) result.error += "; " + e.detail;
        return;
      }
      Rejections(*parsed, "row", base);
      for (const api::MeasurementItem& item : parsed->items) Apply(item.m);
    }
  }

  void Nmea(std::string_view log) {
    core::Measurement pending;
    bool any = false;
    bool stamped = false;
    double last_stamp = core::kAbsent;
    uint64_t samples = 0;
    auto flush = [&] {
      if (!any) return true;
      if (std::isnan(pending.t_s)) {
        if (options.nmea_hz <= 0) {
          result.error = "the NMEA log has lines without a time stamp: give --hz";
          return false;
        }
        pending.t_s = static_cast<double>(samples) / options.nmea_hz;
      }
      ++samples;
      Apply(pending);
      pending = core::Measurement{};
      any = false;
      return true;
    };
    const std::vector<std::string_view> lines = Lines(log);
    for (size_t n = 0; n < lines.size(); ++n) {
      std::string_view line = Trim(lines[n]);
      if (line.empty()) continue;
      double stamp = core::kAbsent;
      if (line.front() != '$' && line.front() != '!') {
        const size_t space = line.find_first_of(" \t");
        const std::string_view token = line.substr(0, space);
        double v = 0;
        const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
        if (ec != std::errc() || ptr != token.data() + token.size() || !std::isfinite(v) ||
            space == std::string_view::npos) {
          ++result.rejected;
          Problem(result, "line " + std::to_string(n + 1) + ": not a time stamp and a sentence");
          continue;
        }
        stamp = v;
        stamped = true;
        last_stamp = v;
        line = Trim(line.substr(space));
      } else if (stamped) {
        stamp = last_stamp;  // a stamped log's un-stamped line: the time of the one before
      }
      const auto parsed = api::ParseMeasurementsNmea(line, std::isnan(stamp) ? 0.0 : stamp);
      if (!parsed.ok()) {
        ++result.rejected;
        Problem(result, "line " + std::to_string(n + 1) + ": " + parsed.problem().detail);
        continue;
      }
      Rejections(*parsed, "line", n);
      if (parsed->items.empty()) continue;
      const core::Measurement& m = parsed->items.front().m;
      // A new sample starts when a channel repeats, and in a stamped log when the stamp moves.
      const bool moved = any && stamped && stamp != pending.t_s;
      if ((moved || (any && RepeatsChannel(pending, m))) && !flush()) return;
      if (!any) pending.t_s = stamp;
      Merge(pending, m);
      any = true;
    }
    flush();
  }
};

}  // namespace

std::vector<std::string_view> TrackCsvColumns() {
  return {"t_s",        "ship_t_s",     "phi_deg",    "p_deg_s",     "r_deg_s",
          "psi_deg",    "v_mps",        "delta_deg",  "fin_force_n", "sd_phi_deg",
          "sd_p_deg_s", "sd_r_deg_s",   "sd_psi_deg", "sd_v_mps",    "w_rudder_deg",
          "w_fin_n",    "phi_meas_deg", "nis",        "nis_dof",     "tracking"};
}

TrackResult TrackLog(std::string_view log, const TrackOptions& options) {
  TrackResult result;
  for (std::string_view c : TrackCsvColumns()) {
    if (!result.csv.empty()) result.csv.push_back(',');
    result.csv += c;
  }
  result.csv.push_back('\n');
  TrackOptions measured = options;
  measured.config.source = core::TwinSource::kMeasured;
  Tracker tracker{measured, result};
  if (options.format == LogFormat::kCsv) {
    tracker.Csv(log);
  } else {
    tracker.Nmea(log);
  }
  return result;
}

}  // namespace shiptwin::tools
