// The roll polar (api/polar.h): the body's rules, the settling rule, a cell equal to a forecast
// with its changes bit for bit, the answer's statistics, and physics a reader can check against
// docs/wave-calibration/ (uncontrolled roll, encounter frequency, fin authority).
#include "api/polar.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "api/units.h"
#include "core/types.h"
#include "core/waves.h"

namespace shiptwin::api {
namespace {

using nlohmann::json;

double ToDeg(double rad) { return rad / core::kDegToRad; }

bool Names(const Problem& p, const std::string& pointer) {
  return std::any_of(p.errors.begin(), p.errors.end(),
                     [&](const FieldProblem& e) { return e.pointer == pointer; });
}

TEST(Polar, Defaults) {
  const core::TwinConfig cfg;
  auto r = ParsePolarBody(json::parse(R"({"criteria": {"roll_rms_deg": 4}})"), cfg);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->courses_rad.size(), 36u);
  EXPECT_EQ(r->speeds_mps, (std::vector<double>{3, 4, 5, 6, 7, 8, 9, 10}));
  EXPECT_EQ(r->cells(), 288u);
  EXPECT_EQ(r->horizon_s, 600);
  EXPECT_EQ(r->horizon_ticks, 30000u);
  EXPECT_EQ(r->seeds, 4);
  EXPECT_EQ(r->controller, PolarController::kVsc);
  ASSERT_TRUE(r->criteria.roll_rms_rad);
  EXPECT_DOUBLE_EQ(*r->criteria.roll_rms_rad, DegToRad(4.0));
  EXPECT_FALSE(r->criteria.roll_max_rad || r->criteria.fin_force_max_n ||
               r->criteria.rudder_rms_rad);
  // No criteria, no default: the request names its limits (docs/api.md says why).
  for (const char* text : {"{}", R"({"criteria": {}})", "null"}) {
    auto none = ParsePolarBody(json::parse(text), cfg);
    ASSERT_FALSE(none.ok()) << text;
    EXPECT_TRUE(Names(none.problem(), "/criteria")) << text;
  }
  EXPECT_DOUBLE_EQ(r->courses_rad[9], DegToRad(90));
  const json echoed = PolarRequestJson(*r);
  EXPECT_EQ(echoed["headings_deg"][9], 90.0);
  EXPECT_EQ(echoed["criteria"]["roll_rms_deg"], 4.0);
  EXPECT_FALSE(echoed["criteria"].contains("roll_max_deg"));
  // The echo parses back as the same request.
  auto back = ParsePolarBody(echoed, cfg);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->courses_rad, r->courses_rad);
  EXPECT_EQ(PolarRequestJson(*back), echoed);
}

TEST(Polar, BodyErrorsNameTheirMembers) {
  const core::TwinConfig cfg;
  auto bad = [&](const char* text, const std::string& pointer, int status = 422) {
    auto r = ParsePolarBody(json::parse(text), cfg);
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_EQ(r.problem().status, status) << text;
    EXPECT_TRUE(Names(r.problem(), pointer)) << text << " -> " << r.problem().detail;
  };
  bad(R"({"headings_deg": [0, 90], "heading_step_deg": 30})", "/heading_step_deg");
  bad(R"({"heading_step_deg": 7})", "/heading_step_deg");
  bad(R"({"heading_step_deg": 2})", "/heading_step_deg");
  bad(R"({"headings_deg": [0, 360]})", "/headings_deg/1");
  bad(R"({"headings_deg": [10, 10]})", "/headings_deg/1");
  bad(R"({"headings_deg": []})", "/headings_deg");
  bad(R"({"headings_deg": [0, "north"]})", "/headings_deg/1", 400);
  bad(R"({"speeds_mps": [11]})", "/speeds_mps/0");
  bad(R"({"seeds": 0})", "/seeds");
  bad(R"({"seeds": 33})", "/seeds");
  bad(R"({"horizon_s": 0})", "/horizon_s");
  bad(R"({"controller": "off"})", "/controller");
  bad(R"({"criteria": {"roll_rms_deg": 0}})", "/criteria/roll_rms_deg");
  bad(R"({"criteria": {"pitch_deg": 2}})", "/criteria/pitch_deg");
  bad(R"({"colour": "red"})", "/colour");
  bad(R"([1])", "", 400);
  auto ok = ParsePolarBody(json::parse(R"({"headings_deg": [350, 0, 45.5], "speeds_mps": [7],
      "horizon_s": 30, "seeds": 2, "controller": "rudder_only",
      "criteria": {"roll_max_deg": 6, "fin_force_max_n": 1e5}})"),
                           cfg);
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok->cells(), 3u);
  EXPECT_DOUBLE_EQ(ok->courses_rad[2], DegToRad(45.5));
  EXPECT_EQ(ok->controller, PolarController::kRudderOnly);
  EXPECT_FALSE(ok->criteria.roll_rms_rad);
  EXPECT_DOUBLE_EQ(*ok->criteria.fin_force_max_n, 1e5);
}

core::TwinConfig Ss5At(double chi_deg, double speed) {
  core::TwinConfig cfg;
  cfg.seed = 21;
  cfg.sea.sea_state = 5;
  cfg.sea.encounter_angle_rad = DegToRad(chi_deg);
  cfg.speed_mps = speed;
  return cfg;
}

// The polar holds the waves in space: beta = chi + psi now; a course then meets beta - course.
TEST(Polar, OriginHoldsTheWavesInSpace) {
  core::Twin twin(Ss5At(135, 7));
  for (int i = 0; i < 500; ++i) twin.Step();
  const PolarOrigin o = OriginOf(twin);
  const double psi = twin.state().x[core::kPlant + core::kPsi];
  EXPECT_NEAR(core::WrapPi(o.wave_direction_rad - (DegToRad(135) + psi)), 0, 1e-12);
  EXPECT_EQ(o.speed_mps, 7);
  EXPECT_EQ(o.from_seq, twin.state().seq);
  auto req = ParsePolarBody(
      json::parse(R"({"criteria": {"roll_rms_deg": 4}, "headings_deg": [90], "speeds_mps": [5]})"),
      twin.config());
  ASSERT_TRUE(req.ok());
  const json ch = PolarCellChangesJson(twin, *req, 0, 3);
  EXPECT_EQ(ch["heading"]["setpoint_deg"], 90.0);
  EXPECT_EQ(ch["speed_mps"], 5.0);
  EXPECT_EQ(ch["sea"]["encounter_mode"], "follows_heading");
  EXPECT_EQ(ch["seed"], core::DeriveSeed(21, 3));
  EXPECT_EQ(ch["controller"]["mode"], "vsc");
  // 270 deg is the setpoint -90 (the wire's range is [-180, 180)).
  auto west = ParsePolarBody(
      json::parse(R"({"criteria": {"roll_rms_deg": 4}, "headings_deg": [270], "speeds_mps": [5]})"),
      twin.config());
  EXPECT_EQ(PolarCellChangesJson(twin, *west, 0, 1)["heading"]["setpoint_deg"], -90.0);
}

// Closed form of the settling rule: in a calm sea, on the course and speed it already has, the
// heading error is zero from the first tick, so the twin settles at the first check (30 s).
TEST(Polar, SettlesAtTheFirstCheckWhenNothingChanges) {
  core::TwinConfig cfg;
  cfg.sea.sea_state = 0;
  const core::Twin twin(cfg);
  auto req = ParsePolarBody(
      json::parse(R"({"criteria": {"roll_rms_deg": 4}, "headings_deg": [0], "speeds_mps": [7],
      "horizon_s": 10, "seeds": 1})"),
      cfg);
  ASSERT_TRUE(req.ok());
  const PolarRun run = RunPolarRealisation(twin, *req, 0, 1);
  EXPECT_TRUE(run.settled);
  EXPECT_EQ(run.settle_ticks, 1500u);
  EXPECT_EQ(run.stats.count, 500u);
  EXPECT_EQ(run.simulated_s, 40);
}

// A 90-degree turn in sea state 5 takes its time, then holds the new course.
TEST(Polar, ATurnSettlesOnTheNewCourse) {
  core::Twin twin(Ss5At(135, 7));
  for (int i = 0; i < 500; ++i) twin.Step();
  auto req = ParsePolarBody(
      json::parse(R"({"criteria": {"roll_rms_deg": 4}, "headings_deg": [90], "speeds_mps": [7],
      "horizon_s": 60, "seeds": 1})"),
      twin.config());
  ASSERT_TRUE(req.ok());
  const PolarRun run = RunPolarRealisation(twin, *req, 0, 1);
  EXPECT_TRUE(run.settled);
  const double settle_s = static_cast<double>(run.settle_ticks) * twin.control_period_s();
  EXPECT_GT(settle_s, 40);
  EXPECT_LT(settle_s, 300);
  const core::MetricsBlock b = core::Summarise(run.stats, twin.control_period_s());
  EXPECT_LT(b.heading_error_rms_rad, DegToRad(2));
  // beta = 135 + psi0 (about 0), course 90: chi about 45 deg.
  EXPECT_NEAR(ToDeg(run.encounter_angle_rad), 45, 5);
}

// A cell is a forecast: the same changes from the same state give the same twin, bit for bit,
// and its statistics are those of the forecast's last horizon_ticks.
TEST(Polar, ACellIsAForecastWithItsChangesBitForBit) {
  core::Twin twin(Ss5At(90, 7));
  for (int i = 0; i < 700; ++i) twin.Step();
  auto req = ParsePolarBody(
      json::parse(
          R"({"criteria": {"roll_rms_deg": 4}, "headings_deg": [0, 200], "speeds_mps": [4, 9],
      "horizon_s": 20, "seeds": 2, "controller": "baseline"})"),
      twin.config());
  ASSERT_TRUE(req.ok());
  for (size_t cell : {size_t{1}, size_t{2}}) {
    const PolarRun run = RunPolarRealisation(twin, *req, cell, 2);
    const uint64_t ticks = run.settle_ticks + req->horizon_ticks;
    json body = {{"horizon_s", static_cast<double>(ticks) / twin.config().control_hz},
                 {"changes", PolarCellChangesJson(twin, *req, cell, 2)}};
    auto forecast = ParseForecastBody(body, twin.config());
    ASSERT_TRUE(forecast.ok());
    ASSERT_EQ(forecast->horizon_ticks, ticks);
    const ForecastOutcome out = RunForecast(twin, *forecast);
    // The same statistics, gathered by hand over the forecast's last horizon_ticks.
    core::Twin copy = twin;
    ApplyChange(copy, forecast->changes);
    core::MetricsAccumulator acc;
    for (uint64_t i = 0; i < ticks; ++i) {
      const core::StepResult s = copy.Step();
      if (i >= run.settle_ticks) acc.Add(s.sample);
    }
    EXPECT_TRUE(copy.state().x == out.twin.state().x);
    EXPECT_EQ(acc.sum_phi2, run.stats.sum_phi2);
    EXPECT_EQ(acc.sum_fin2, run.stats.sum_fin2);
    EXPECT_EQ(acc.sum_heading2, run.stats.sum_heading2);
    EXPECT_EQ(acc.max_delta, run.stats.max_delta);
    EXPECT_EQ(acc.rudder_limited, run.stats.rudder_limited);
    EXPECT_EQ(acc.count, req->horizon_ticks);
    // The forecast's config took the cell's changes.
    EXPECT_EQ(out.twin.config().seed, core::DeriveSeed(21, 2));
    EXPECT_EQ(out.twin.config().controller.mode, core::ControllerMode::kBaseline);
  }
  // The live twin is untouched, and the same realisation twice is the same.
  const PolarRun a = RunPolarRealisation(twin, *req, 3, 1);
  const PolarRun b = RunPolarRealisation(twin, *req, 3, 1);
  EXPECT_EQ(a.stats.sum_phi2, b.stats.sum_phi2);
  EXPECT_EQ(a.settle_ticks, b.settle_ticks);
  const PolarRun c = RunPolarRealisation(twin, *req, 3, 2);
  EXPECT_NE(a.stats.sum_phi2, c.stats.sum_phi2);
}

TEST(Polar, NearestFeasible) {
  const double d = core::kDegToRad;
  std::vector<CellSummary> cells = {
      {0 * d, 7, false}, {20 * d, 7, true}, {350 * d, 5, true}, {180 * d, 7, true}};
  // From 0 deg at 7 m/s: 20 deg away (2) beats 10 deg and 2 m/s away (3).
  EXPECT_EQ(NearestFeasible(cells, 0, 7), 1u);
  // From 340 deg at 5 m/s: 10 deg (1) across north beats 40 deg (4 + 2).
  EXPECT_EQ(NearestFeasible(cells, 340 * d, 5), 2u);
  for (auto& c : cells) c.feasible = false;
  EXPECT_FALSE(NearestFeasible(cells, 0, 7));
}

TEST(Polar, AnswerSummarisesTheSeeds) {
  core::Twin twin(Ss5At(90, 7));
  auto req = ParsePolarBody(json::parse(R"({"headings_deg": [0, 90], "speeds_mps": [7],
      "horizon_s": 30, "seeds": 2, "criteria": {"roll_rms_deg": 3}})"),
                            twin.config());
  ASSERT_TRUE(req.ok());
  std::vector<PolarCellResult> cells(2);
  for (size_t i = 0; i < 2; ++i) {
    for (uint64_t k = 1; k <= 2; ++k)
      cells[i].runs.push_back(RunPolarRealisation(twin, *req, i, k));
  }
  std::string text;
  AppendPolarResultJson(text, *req, OriginOf(twin), twin, cells);
  const json r = json::parse(text);
  ASSERT_EQ(r["cells"].size(), 2u);
  EXPECT_EQ(r["seeds"], json({core::DeriveSeed(21, 1), core::DeriveSeed(21, 2)}));
  EXPECT_EQ(r["wave_direction_deg"], 90.0);
  const double dt = twin.control_period_s();
  for (size_t i = 0; i < 2; ++i) {
    const json& c = r["cells"][i];
    const double a = ToDeg(core::Summarise(cells[i].runs[0].stats, dt).rms_roll_rad);
    const double b = ToDeg(core::Summarise(cells[i].runs[1].stats, dt).rms_roll_rad);
    EXPECT_DOUBLE_EQ(c["roll_rms_deg"]["mean"].get<double>(), (a + b) / 2);
    EXPECT_NEAR(c["roll_rms_deg"]["se"].get<double>(), std::abs(a - b) / 2, 1e-12);
    EXPECT_EQ(c["settle_s"].size(), 2u);
    const bool over = (a + b) / 2 > 3;
    EXPECT_EQ(c["feasible"], !over);
    EXPECT_EQ(c["violates"].size(), over ? 1u : 0u);
  }
  // Course 0 meets the waves abeam (chi 90), course 90 following (chi 0): the beam cell rolls
  // more, and the recommended cell is a feasible one.
  EXPECT_EQ(r["cells"][0]["encounter_angle_deg"], 90.0);
  EXPECT_EQ(r["cells"][1]["encounter_angle_deg"], 0.0);
  EXPECT_GT(r["cells"][0]["roll_rms_uncontrolled_deg"]["mean"].get<double>(),
            r["cells"][1]["roll_rms_uncontrolled_deg"]["mean"].get<double>());
  if (!r["recommended"].is_null()) {
    EXPECT_TRUE(r["cells"][r["recommended"]["cell"].get<size_t>()]["feasible"].get<bool>());
  }
  EXPECT_FALSE(r["changes"].contains("heading"));
  EXPECT_EQ(r["changes"]["sea"]["encounter_mode"], "follows_heading");
}

// docs/wave-calibration/wave_calibration_dense.csv: the open-loop roll RMS target at (preset,
// speed, angle).
std::map<std::tuple<int, int, int>, double> RollTargets() {
  std::map<std::tuple<int, int, int>, double> out;
  std::ifstream in("docs/wave-calibration/wave_calibration_dense.csv");
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::vector<double> v;
    std::string cell;
    while (std::getline(ss, cell, ',')) v.push_back(std::stod(cell));
    if (v.size() < 8) continue;
    out[{static_cast<int>(v[0]), static_cast<int>(std::lround(v[3] * 10)),
         static_cast<int>(std::lround(v[4]))}] = v[7];
  }
  return out;
}

// Physics a polar must show: each cell's uncontrolled roll (the shadow plant under the cell's
// waves) within 10 % of the calibration's open-loop target for its angle and speed, with its peak
// at 75 deg rather than abeam at 7 m/s; head seas met
// at a higher encounter frequency than following seas; the VSC's roll reduction lower at 3 m/s,
// where the fins' lift (U^2) is a fifth of what it is at 7 m/s.
TEST(PolarPhysics, CellsAgreeWithTheCalibration) {
  const auto targets = RollTargets();
  ASSERT_GT(targets.size(), 3000u) << "run from the project root";
  core::TwinConfig cfg = Ss5At(0, 7);  // beta = 0 at psi = 0: chi = -course
  const core::Twin twin(cfg);
  // chi 45, 75, 90, 135, 180 (head), 0 (following) at 3 and 7 m/s.
  auto req = ParsePolarBody(
      json::parse(R"({"criteria": {"roll_rms_deg": 4}, "headings_deg": [315, 285, 270, 225, 180, 0],
      "speeds_mps": [3, 7], "horizon_s": 900, "seeds": 2})"),
      cfg);
  ASSERT_TRUE(req.ok());
  std::vector<PolarCellResult> cells(req->cells());
  for (size_t i = 0; i < cells.size(); ++i) {
    for (uint64_t k = 1; k <= 2; ++k)
      cells[i].runs.push_back(RunPolarRealisation(twin, *req, i, k));
  }
  std::string text;
  AppendPolarResultJson(text, *req, OriginOf(twin), twin, cells);
  const json r = json::parse(text);
  std::map<std::pair<int, int>, json> by;  // (chi, speed) -> cell
  for (const json& c : r["cells"]) {
    const int chi = static_cast<int>(std::lround(std::abs(c["encounter_angle_deg"].get<double>())));
    by[{chi, static_cast<int>(c["speed_mps"].get<double>())}] = c;
  }
  std::printf("chi  U  roll_unc(deg) target  ratio  omega_e  rsr_vsc(%%) settle_s\n");
  for (const auto& [key, c] : by) {
    const auto t = targets.find({5, key.second * 10, key.first});
    const double got = c["roll_rms_uncontrolled_deg"]["mean"].get<double>();
    std::printf("%3d %2d  %6.3f       %6.3f  %5.3f  %6.3f   %6.1f    %.0f/%.0f\n", key.first,
                key.second, got, t->second, t->second > 0 ? got / t->second : 0.0,
                c["encounter_frequency_rad_s"].get<double>(),
                c["rsr_roll_pct"]["mean"].get<double>(), c["settle_s"][0].get<double>(),
                c["settle_s"][1].get<double>());
  }
  for (int chi : {45, 75, 90, 135}) {
    for (int u : {3, 7}) {
      const json& c = by.at({chi, u});
      const double target = targets.at({5, u * 10, chi});
      const double got = c["roll_rms_uncontrolled_deg"]["mean"].get<double>();
      EXPECT_NEAR(got / target, 1.0, 0.10)
          << "chi " << chi << " U " << u << ": " << got << " vs " << target;
      EXPECT_TRUE(c["settled"].get<bool>()) << chi << " " << u;
    }
  }
  // At 7 m/s the uncontrolled roll peaks in stern-quartering seas, not abeam
  // (docs/wave-calibration/README.md: 8.97 deg at 75 deg against 8.20 at 90 deg in SS5).
  EXPECT_GT(by.at({75, 7})["roll_rms_uncontrolled_deg"]["mean"].get<double>(),
            by.at({90, 7})["roll_rms_uncontrolled_deg"]["mean"].get<double>());
  for (int u : {3, 7}) {
    EXPECT_GT(by.at({180, u})["encounter_frequency_rad_s"].get<double>(),
              by.at({0, u})["encounter_frequency_rad_s"].get<double>())
        << u;
    EXPECT_GT(by.at({135, u})["encounter_frequency_rad_s"].get<double>(),
              by.at({45, u})["encounter_frequency_rad_s"].get<double>())
        << u;
  }
  for (int chi : {45, 90, 135}) {
    EXPECT_LT(by.at({chi, 3})["rsr_roll_pct"]["mean"].get<double>(),
              by.at({chi, 7})["rsr_roll_pct"]["mean"].get<double>())
        << chi;
  }
}

}  // namespace
}  // namespace shiptwin::api
