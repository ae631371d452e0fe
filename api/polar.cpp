#include "api/polar.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>

#include "api/config_schema.h"
#include "api/json_text.h"
#include "api/units.h"
#include "core/types.h"
#include "core/waves.h"

namespace shiptwin::api {

using nlohmann::json;

namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;

double Wrap2Pi(double a) {
  a = std::fmod(a, kTwoPi);
  if (a < 0) a += kTwoPi;
  return a >= kTwoPi ? 0.0 : a;
}

double RadToDegrees(double rad) { return rad / core::kDegToRad; }

// A course in [0, 360) deg as the heading setpoint's wire range [-180, 180) takes it.
double SetpointDeg(double course_rad) {
  double d = WireDegrees(course_rad);
  if (d >= 180) d -= 360;
  return d;
}

// Items of an array member: each a finite number in [lo, hi] (hi_open: [lo, hi)), distinct,
// 1..max_items of them; problems at "/name/i".
std::vector<double> NumberItems(const json& array, const std::string& at, double lo, double hi,
                                bool hi_open, size_t max_items, double scale,
                                ProblemCollector& problems) {
  std::vector<double> out;
  if (array.empty() || array.size() > max_items) {
    problems.ValueError(at, "must hold 1 to " + std::to_string(max_items) + " values, got " +
                                std::to_string(array.size()));
    return out;
  }
  for (size_t i = 0; i < array.size(); ++i) {
    const json& v = array[i];
    const std::string item = at + "/" + std::to_string(i);
    if (!v.is_number()) {
      problems.TypeError(item, std::string("must be a number, got ") + v.type_name());
      continue;
    }
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || (hi_open ? x >= hi : x > hi)) {
      problems.ValueError(
          item, "must be in [" + json(lo).dump() + ", " + json(hi).dump() + (hi_open ? ")" : "]"));
      continue;
    }
    if (std::find(out.begin(), out.end(), x * scale) != out.end()) {
      problems.ValueError(item, "repeats an earlier value");
      continue;
    }
    out.push_back(x * scale);
  }
  return out;
}

}  // namespace

Result<PolarRequest> ParsePolarBody(const json& body, const core::TwinConfig& current) {
  try {
    const json b = body.is_null() ? json::object() : body;  // no body: every default
    ProblemCollector problems;
    if (!b.is_object()) {
      problems.TypeError("",
                         std::string("a polar body must be a JSON object, got ") + b.type_name());
      return problems.Build();
    }
    PolarRequest req;
    const json* headings = nullptr;
    const json* speeds = nullptr;
    std::optional<double> step;
    ValidateObject(PolarFields(), "", b, "", problems,
                   [&](const FieldSpec& row, const json& v, const std::string&) {
                     const std::string_view p = row.pointer;
                     if (p == "/headings_deg") headings = &v;
                     if (p == "/heading_step_deg") step = v.get<double>();
                     if (p == "/speeds_mps") speeds = &v;
                     if (p == "/horizon_s") req.horizon_s = v.get<double>();
                     if (p == "/seeds") req.seeds = static_cast<int>(v.get<double>());
                     if (p == "/controller") {
                       const std::string& name = v.get_ref<const std::string&>();
                       for (size_t i = 0; i < std::size(kPolarControllerNames); ++i) {
                         if (name == kPolarControllerNames[i]) {
                           req.controller = static_cast<PolarController>(i);
                         }
                       }
                     }
                     if (p == "/criteria/roll_rms_deg") {
                       req.criteria.roll_rms_rad = DegToRad(v.get<double>());
                     }
                     if (p == "/criteria/roll_max_deg") {
                       req.criteria.roll_max_rad = DegToRad(v.get<double>());
                     }
                     if (p == "/criteria/fin_force_max_n") {
                       req.criteria.fin_force_max_n = v.get<double>();
                     }
                     if (p == "/criteria/rudder_rms_deg") {
                       req.criteria.rudder_rms_rad = DegToRad(v.get<double>());
                     }
                   });
    if (const auto it = b.find("criteria"); it != b.end() && it->is_object() && it->empty()) {
      problems.ValueError("/criteria",
                          "name at least one limit: roll_rms_deg, roll_max_deg, "
                          "fin_force_max_n or rudder_rms_deg");
    }
    if (b.contains("controller") && b["controller"] == "off") {
      problems.ValueError("/controller",
                          "off cannot hold a course: choose vsc, baseline or rudder_only");
    }
    if (headings && step) {
      problems.ValueError("/heading_step_deg", "give headings_deg or heading_step_deg, not both");
    } else if (headings) {
      req.courses_rad = NumberItems(*headings, "/headings_deg", 0, 360, true, kMaxPolarCourses,
                                    core::kDegToRad, problems);
    } else {
      const double s = step.value_or(10);
      const double n = 360 / s;
      if (std::abs(n - std::round(n)) > 1e-9 * n) {
        problems.ValueError("/heading_step_deg", "must divide 360");
      } else {
        for (long i = 0; i < std::lround(n); ++i) {
          req.courses_rad.push_back(DegToRad(static_cast<double>(i) * s));
        }
      }
    }
    if (speeds) {
      req.speeds_mps =
          NumberItems(*speeds, "/speeds_mps", 3, 10, false, kMaxPolarSpeeds, 1.0, problems);
    } else {
      req.speeds_mps = {3, 4, 5, 6, 7, 8, 9, 10};
    }
    req.horizon_ticks =
        static_cast<uint64_t>(std::max(1.0, std::ceil(req.horizon_s * current.control_hz - 1e-9)));
    if (!problems.empty()) return problems.Build();
    return req;
  } catch (const std::exception& e) {
    return MakeProblem(400, std::string("invalid polar body: ") + e.what());
  }
}

json PolarRequestJson(const PolarRequest& request) {
  json headings = json::array(), speeds = json::array();
  for (double c : request.courses_rad) headings.push_back(WireDegrees(c));
  for (double u : request.speeds_mps) speeds.push_back(u);
  // Absent criteria are left out, so the echo parses back as the same request.
  json criteria = json::object();
  const PolarCriteria& c = request.criteria;
  if (c.roll_rms_rad) criteria["roll_rms_deg"] = WireDegrees(*c.roll_rms_rad);
  if (c.roll_max_rad) criteria["roll_max_deg"] = WireDegrees(*c.roll_max_rad);
  if (c.fin_force_max_n) criteria["fin_force_max_n"] = *c.fin_force_max_n;
  if (c.rudder_rms_rad) criteria["rudder_rms_deg"] = WireDegrees(*c.rudder_rms_rad);
  return {{"headings_deg", headings},
          {"speeds_mps", speeds},
          {"horizon_s", request.horizon_s},
          {"seeds", request.seeds},
          {"controller", kPolarControllerNames[static_cast<size_t>(request.controller)]},
          {"criteria", criteria}};
}

PolarOrigin OriginOf(const core::Twin& twin) {
  const core::TwinConfig& cfg = twin.config();
  const core::TwinState& s = twin.state();
  PolarOrigin o;
  // The waves keep their direction in space: in fixed mode the sea turns with the ship, so the
  // direction it has now (chi + psi) is the one held; in follows_heading it is the twin's own.
  o.wave_direction_rad =
      Wrap2Pi(cfg.sea.encounter_mode == core::EncounterMode::kFollowsHeading
                  ? s.wave_direction_rad
                  : cfg.sea.encounter_angle_rad + s.x[core::kPlant + core::kPsi]);
  o.course_rad = Wrap2Pi(cfg.heading_setpoint_rad);
  o.speed_mps = cfg.speed_mps;
  o.from_t_s = s.t_s;
  o.from_seq = s.seq;
  o.base_seed = cfg.seed;
  return o;
}

json PolarCellChangesJson(const core::Twin& start, const PolarRequest& request, size_t cell,
                          uint64_t k) {
  const size_t n_speeds = request.speeds_mps.size();
  const double course = request.courses_rad[cell / n_speeds];
  const double speed = request.speeds_mps[cell % n_speeds];
  const core::TwinConfig& cfg = start.config();
  json sea = {{"encounter_mode", "follows_heading"}};
  if (cfg.sea.encounter_mode != core::EncounterMode::kFollowsHeading) {
    // Switching to follows_heading at the angle of now holds the waves where they are.
    sea["encounter_angle_deg"] = WireDegrees(cfg.sea.encounter_angle_rad);
  }
  json controller;
  switch (request.controller) {
    case PolarController::kVsc:
      controller = {{"mode", "vsc"}};
      break;
    case PolarController::kBaseline:
      controller = {{"mode", "baseline"}};
      break;
    case PolarController::kRudderOnly:
      controller = {{"mode", "baseline"},
                    {"baseline", {{"k_phi_n_per_rad", 0}, {"k_p_n_s_per_rad", 0}}}};
      break;
  }
  return {{"heading", {{"setpoint_deg", SetpointDeg(course)}}},
          {"speed_mps", speed},
          {"sea", sea},
          {"controller", controller},
          {"seed", core::DeriveSeed(cfg.seed, k)}};
}

PolarRun RunPolarRealisation(const core::Twin& start, const PolarRequest& request, size_t cell,
                             uint64_t k, const std::function<bool()>& keep_going) {
  PolarRun run;
  core::Twin twin = start;
  if (twin.state().status == core::TwinStatus::kPaused) twin.SetPaused(false);
  const Result<RuntimeChange> change =
      ParseRuntimeChange(PolarCellChangesJson(start, request, cell, k), twin.config());
  if (!change) {  // the grid passed ParsePolarBody: its changes are valid by construction
    run.faulted = true;
    return run;
  }
  ApplyChange(twin, *change);
  const double hz = twin.config().control_hz;
  const double dt = twin.control_period_s();
  const uint64_t per_second = std::max<uint64_t>(1, static_cast<uint64_t>(std::llround(hz)));
  const auto window = static_cast<size_t>(kSettleWindowS);
  const uint64_t limit_ticks = static_cast<uint64_t>(std::ceil(kSettleLimitS * hz - 1e-9));
  const double max_error = DegToRad(kSettleMaxErrorDeg);
  const double mean_error = DegToRad(kSettleMeanErrorDeg);
  struct Second {
    double sum = 0, max_abs = 0;
    uint64_t n = 0;
  };
  std::vector<Second> ring(window);
  size_t filled = 0, next = 0;
  Second current;
  uint64_t ticks = 0;
  auto go_on = [&] {
    ++ticks;
    if (keep_going && ticks % kForecastCheckTicks == 0 && !keep_going()) {
      run.stopped = true;
      return false;
    }
    return true;
  };
  // Settle.
  while (run.settle_ticks < limit_ticks) {
    if (!go_on()) return run;
    const core::StepResult step = twin.Step();
    if (!step.advanced) {
      run.faulted = true;
      return run;
    }
    ++run.settle_ticks;
    const double e = step.sample.heading_error;
    current.sum += e;
    current.max_abs = std::max(current.max_abs, std::abs(e));
    ++current.n;
    if (run.settle_ticks % per_second != 0) continue;
    ring[next] = current;
    next = (next + 1) % window;
    filled = std::min(filled + 1, window);
    current = Second{};
    if (filled < window) continue;
    double sum = 0, worst = 0;
    uint64_t n = 0;
    for (const Second& s : ring) {
      sum += s.sum;
      worst = std::max(worst, s.max_abs);
      n += s.n;
    }
    if (worst <= max_error && std::abs(sum / static_cast<double>(n)) <= mean_error) {
      run.settled = true;
      break;
    }
  }
  run.encounter_angle_rad = twin.wave_filter().encounter_angle_rad;
  run.omega0_rad_s = twin.wave_filter().omega0_rad_s;
  // Statistics.
  for (uint64_t i = 0; i < request.horizon_ticks; ++i) {
    if (!go_on()) return run;
    const core::StepResult step = twin.Step();
    if (!step.advanced) {
      run.faulted = true;
      break;
    }
    run.stats.Add(step.sample);
    run.max_abs_phi_rad = std::max(run.max_abs_phi_rad, std::abs(step.sample.phi));
  }
  run.simulated_s = static_cast<double>(run.settle_ticks + run.stats.count) * dt;
  return run;
}

std::optional<size_t> NearestFeasible(std::span<const CellSummary> cells, double course_rad,
                                      double speed_mps) {
  std::optional<size_t> best;
  double best_d = 0;
  for (size_t i = 0; i < cells.size(); ++i) {
    if (!cells[i].feasible) continue;
    const double dc = std::abs(core::WrapPi(cells[i].course_rad - course_rad));
    const double d = dc / DegToRad(10) + std::abs(cells[i].speed_mps - speed_mps);
    if (!best || d < best_d) {
      best = i;
      best_d = d;
    }
  }
  return best;
}

namespace {

// A metric over the realisations: mean and the standard error of the mean (null with one).
void AppendMeanSe(std::string& out, std::string_view name, std::span<const double> values) {
  double sum = 0;
  for (double v : values) sum += v;
  const auto n = static_cast<double>(values.size());
  const double mean = values.empty() ? 0 : sum / n;
  double ss = 0;
  for (double v : values) ss += (v - mean) * (v - mean);
  out += ",\"";
  out += name;
  out += "\":{\"mean\":";
  AppendJsonNumber(out, mean);
  out += ",\"se\":";
  if (values.size() > 1) {
    AppendJsonNumber(out, std::sqrt(ss / (n - 1) / n));
  } else {
    out += "null";
  }
  out += '}';
}

double Mean(std::span<const double> v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

}  // namespace

void AppendPolarResultJson(std::string& out, const PolarRequest& request, const PolarOrigin& origin,
                           const core::Twin& start, std::span<const PolarCellResult> cells) {
  const double dt = start.control_period_s();
  const size_t n_speeds = request.speeds_mps.size();
  const PolarCriteria& c = request.criteria;
  std::vector<CellSummary> summaries(cells.size());
  out += "{\"wave_direction_deg\":";
  AppendJsonNumber(out, RadToDegrees(origin.wave_direction_rad));
  out += ",\"current\":{\"course_deg\":";
  AppendJsonNumber(out, WireDegrees(origin.course_rad));
  out += ",\"speed_mps\":";
  AppendJsonNumber(out, origin.speed_mps);
  out += "},\"controller\":";
  AppendJsonString(out, kPolarControllerNames[static_cast<size_t>(request.controller)]);
  out += ",\"horizon_s\":";
  AppendJsonNumber(out, request.horizon_s);
  out += ",\"seeds\":[";
  for (int k = 1; k <= request.seeds; ++k) {
    if (k > 1) out += ',';
    AppendJsonInteger(out, core::DeriveSeed(origin.base_seed, static_cast<uint64_t>(k)));
  }
  const json req = PolarRequestJson(request);
  json criteria = {{"roll_rms_deg", nullptr},
                   {"roll_max_deg", nullptr},
                   {"fin_force_max_n", nullptr},
                   {"rudder_rms_deg", nullptr}};
  for (const auto& [k, v] : req["criteria"].items()) criteria[k] = v;
  out += "],\"criteria\":" + criteria.dump();
  out += ",\"headings_deg\":" + req["headings_deg"].dump();
  out += ",\"speeds_mps\":" + req["speeds_mps"].dump();
  // What every cell's forecast shares (docs/api.md: a cell is reproduced by a forecast with
  // these changes plus the cell's heading setpoint, speed and seed).
  json shared = PolarCellChangesJson(start, request, 0, 1);
  shared.erase("heading");
  shared.erase("speed_mps");
  shared.erase("seed");
  out += ",\"changes\":" + shared.dump();
  out += ",\"cells\":[";
  std::vector<double> v;
  for (size_t i = 0; i < cells.size(); ++i) {
    const std::vector<PolarRun>& runs = cells[i].runs;
    const double course = request.courses_rad[i / n_speeds];
    const double speed = request.speeds_mps[i % n_speeds];
    std::vector<core::MetricsBlock> blocks;
    bool settled = true;
    for (const PolarRun& r : runs) {
      blocks.push_back(core::Summarise(r.stats, dt));
      settled = settled && r.settled;
    }
    auto values = [&](auto get) {
      v.clear();
      for (size_t j = 0; j < runs.size(); ++j) v.push_back(get(runs[j], blocks[j]));
      return std::span<const double>(v);
    };
    if (i) out += ',';
    out += "{\"course_deg\":";
    AppendJsonNumber(out, WireDegrees(course));
    out += ",\"speed_mps\":";
    AppendJsonNumber(out, speed);
    out += ",\"encounter_angle_deg\":";
    AppendJsonNumber(out, RadToDegrees(core::WrapPi(origin.wave_direction_rad - course)));
    out += ",\"encounter_frequency_rad_s\":";
    AppendJsonNumber(out, Mean(values([](const PolarRun& r, auto&) { return r.omega0_rad_s; })));
    out += ",\"settle_s\":[";
    for (size_t j = 0; j < runs.size(); ++j) {
      if (j) out += ',';
      AppendJsonNumber(out, static_cast<double>(runs[j].settle_ticks) * dt);
    }
    out += "],\"settled\":";
    out += settled ? "true" : "false";
    const double roll_rms =
        Mean(values([](auto&, const core::MetricsBlock& b) { return b.rms_roll_rad; }));
    const double roll_max =
        Mean(values([](const PolarRun& r, auto&) { return r.max_abs_phi_rad; }));
    const double fin_max =
        Mean(values([](auto&, const core::MetricsBlock& b) { return b.fin_force_max_n; }));
    const double rudder_rms =
        Mean(values([](auto&, const core::MetricsBlock& b) { return b.rudder_rms_rad; }));
    AppendMeanSe(out, "roll_rms_deg", values([](auto&, const core::MetricsBlock& b) {
                   return RadToDegrees(b.rms_roll_rad);
                 }));
    AppendMeanSe(out, "roll_max_deg",
                 values([](const PolarRun& r, auto&) { return RadToDegrees(r.max_abs_phi_rad); }));
    AppendMeanSe(out, "roll_rms_uncontrolled_deg", values([](auto&, const core::MetricsBlock& b) {
                   return RadToDegrees(b.rms_roll_shadow_rad);
                 }));
    AppendMeanSe(out, "rsr_roll_pct",
                 values([](auto&, const core::MetricsBlock& b) { return b.rsr_roll_pct; }));
    AppendMeanSe(out, "rudder_rms_deg", values([](auto&, const core::MetricsBlock& b) {
                   return RadToDegrees(b.rudder_rms_rad);
                 }));
    AppendMeanSe(out, "rudder_max_deg", values([](auto&, const core::MetricsBlock& b) {
                   return RadToDegrees(b.rudder_max_rad);
                 }));
    AppendMeanSe(out, "fin_force_rms_n",
                 values([](auto&, const core::MetricsBlock& b) { return b.fin_force_rms_n; }));
    AppendMeanSe(out, "fin_force_max_n",
                 values([](auto&, const core::MetricsBlock& b) { return b.fin_force_max_n; }));
    AppendMeanSe(out, "rudder_rate_limited_pct", values([](auto&, const core::MetricsBlock& b) {
                   return b.rudder_rate_limited_pct;
                 }));
    AppendMeanSe(out, "fin_rate_limited_pct",
                 values([](auto&, const core::MetricsBlock& b) { return b.fin_rate_limited_pct; }));
    AppendMeanSe(out, "heading_error_rms_deg", values([](auto&, const core::MetricsBlock& b) {
                   return RadToDegrees(b.heading_error_rms_rad);
                 }));
    std::vector<std::string_view> violates;
    bool complete = !runs.empty();
    for (const PolarRun& r : runs) complete = complete && !r.faulted && !r.stopped;
    if (c.roll_rms_rad && roll_rms > *c.roll_rms_rad) violates.push_back("roll_rms_deg");
    if (c.roll_max_rad && roll_max > *c.roll_max_rad) violates.push_back("roll_max_deg");
    if (c.fin_force_max_n && fin_max > *c.fin_force_max_n) violates.push_back("fin_force_max_n");
    if (c.rudder_rms_rad && rudder_rms > *c.rudder_rms_rad) violates.push_back("rudder_rms_deg");
    summaries[i] = {course, speed, complete && violates.empty()};
    out += ",\"faulted\":";
    out += complete ? "false" : "true";
    out += ",\"feasible\":";
    out += summaries[i].feasible ? "true" : "false";
    out += ",\"violates\":[";
    for (size_t j = 0; j < violates.size(); ++j) {
      if (j) out += ',';
      AppendJsonString(out, violates[j]);
    }
    out += "]}";
  }
  out += "],\"recommended\":";
  const std::optional<size_t> best =
      NearestFeasible(summaries, origin.course_rad, origin.speed_mps);
  if (best) {
    out += "{\"course_deg\":";
    AppendJsonNumber(out, WireDegrees(summaries[*best].course_rad));
    out += ",\"speed_mps\":";
    AppendJsonNumber(out, summaries[*best].speed_mps);
    out += ",\"cell\":";
    AppendJsonInteger(out, *best);
    out += '}';
  } else {
    out += "null";
  }
  out += '}';
}

}  // namespace shiptwin::api
