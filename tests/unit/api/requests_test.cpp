// Runtime-change, patch, fork and forecast bodies (requests.h), applied to a real core::Twin.
#include "api/requests.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "api/json_body.h"
#include "api/units.h"
#include "api/views.h"
#include "core/ensemble.h"
#include "tests/unit/core/measured_feed.h"

namespace shiptwin::api {
namespace {

using nlohmann::json;

json J(const char* text) { return json::parse(text); }

bool Names(const Problem& p, const std::string& pointer) {
  return std::any_of(p.errors.begin(), p.errors.end(),
                     [&](const FieldProblem& e) { return e.pointer == pointer; });
}

TEST(Requests, Heading) {
  core::TwinConfig cfg;
  auto r = ParseHeadingBody(J(R"({"setpoint_deg": 10})"), cfg);
  ASSERT_TRUE(r.ok());
  ASSERT_TRUE(r->heading);
  EXPECT_EQ(MergeChange(cfg, *r).heading_setpoint_rad, DegToRad(10));
  EXPECT_FALSE(r->sea || r->controller || r->speed);
  ASSERT_EQ(r->values.size(), 1u);

  struct Bad {
    const char* body;
    int status;
    const char* pointer;
  } bad[] = {{R"({"setpoint_deg": "north"})", 400, "/setpoint_deg"},
             {R"({"setpoint_deg": 180})", 422, "/setpoint_deg"},
             {R"({})", 422, "/setpoint_deg"},
             {R"({"setpoint_deg": 1, "rate": 2})", 422, "/rate"},
             {R"([1])", 400, ""}};
  for (const Bad& b : bad) {
    auto e = ParseHeadingBody(J(b.body), cfg);
    ASSERT_FALSE(e.ok()) << b.body;
    EXPECT_EQ(e.problem().status, b.status) << b.body;
    EXPECT_TRUE(Names(e.problem(), b.pointer)) << b.body << " " << ProblemJson(e.problem());
  }
}

TEST(Requests, SeaStateMergesOntoTheCurrentSea) {
  core::TwinConfig cfg;
  cfg.sea.sea_state = 5;
  cfg.sea.encounter_angle_rad = DegToRad(135);
  auto angle_only = ParseSeaBody(J(R"({"encounter_angle_deg": 45})"), cfg);
  ASSERT_TRUE(angle_only.ok());
  ASSERT_TRUE(angle_only->sea);
  core::SeaConfig merged = MergeChange(cfg, *angle_only).sea;
  EXPECT_EQ(merged.sea_state, 5);
  EXPECT_EQ(merged.encounter_angle_rad, DegToRad(45));

  auto custom = ParseSeaBody(J(R"({"hs_m": 3.5, "t1_s": 9})"), cfg);
  ASSERT_TRUE(custom.ok());
  merged = MergeChange(cfg, *custom).sea;
  EXPECT_TRUE(merged.custom);
  EXPECT_EQ(merged.hs_m, 3.5);
  EXPECT_EQ(merged.encounter_angle_rad, cfg.sea.encounter_angle_rad);

  // A preset clears a custom sea.
  auto preset = ParseSeaBody(J(R"({"sea_state": 3, "encounter_mode": "follows_heading"})"), cfg);
  ASSERT_TRUE(preset.ok());
  merged = MergeChange(MergeChange(cfg, *custom), *preset).sea;
  EXPECT_FALSE(merged.custom);
  EXPECT_EQ(merged.sea_state, 3);
  EXPECT_EQ(merged.encounter_mode, core::EncounterMode::kFollowsHeading);

  struct Bad {
    const char* body;
    int status;
    const char* pointer;
  } bad[] = {{R"({"sea_state": 8})", 422, "/sea_state"},
             {R"({"hs_m": 2})", 422, "/t1_s"},
             {R"({"t1_s": 2})", 422, "/hs_m"},
             {R"({"hs_m": "big", "t1_s": 5})", 400, "/hs_m"},
             {R"({"encounter_angle_deg": 200})", 422, "/encounter_angle_deg"},
             {R"({})", 422, ""},
             {R"({"swell": 1})", 422, "/swell"}};
  for (const Bad& b : bad) {
    auto e = ParseSeaBody(J(b.body), cfg);
    ASSERT_FALSE(e.ok()) << b.body;
    EXPECT_EQ(e.problem().status, b.status) << b.body;
    EXPECT_TRUE(Names(e.problem(), b.pointer)) << b.body << " " << ProblemJson(e.problem());
  }
}

TEST(Requests, ControllerGainsMergeOntoCurrent) {
  core::TwinConfig cfg;
  cfg.controller.mode = core::ControllerMode::kOff;
  cfg.controller.vsc.k_roll_rad_s2 = 0.5;
  auto r = ParseControllerBody(J(R"({"mode": "vsc", "vsc": {"lambda_roll_per_s": 2}})"), cfg);
  ASSERT_TRUE(r.ok()) << ProblemJson(r.problem());
  ASSERT_TRUE(r->controller);
  core::ControllerConfig merged = MergeChange(cfg, *r).controller;
  EXPECT_EQ(merged.mode, core::ControllerMode::kVsc);
  EXPECT_EQ(merged.vsc.lambda_roll_per_s, 2);
  EXPECT_EQ(merged.vsc.k_roll_rad_s2, 0.5);  // kept
  EXPECT_EQ(merged.baseline.k_psi, cfg.controller.baseline.k_psi);

  auto gains = ParseControllerBody(J(R"({"baseline": {"k_phi_n_per_rad": 1e5}})"), cfg);
  ASSERT_TRUE(gains.ok());
  merged = MergeChange(cfg, *gains).controller;
  EXPECT_EQ(merged.mode, core::ControllerMode::kOff);
  EXPECT_EQ(merged.baseline.k_phi_n_per_rad, 1e5);

  for (const auto& [body, pointer] :
       {std::pair{R"({"mode": "lqr"})", "/mode"},
        std::pair{R"({"vsc": {"k_roll_rad_s2": -1}})", "/vsc/k_roll_rad_s2"},
        std::pair{R"({"vsc": {"k_roll": 1}})", "/vsc/k_roll"}, std::pair{R"({})", ""}}) {
    auto e = ParseControllerBody(J(body), cfg);
    ASSERT_FALSE(e.ok()) << body;
    EXPECT_EQ(e.problem().status, 422);
    EXPECT_TRUE(Names(e.problem(), pointer)) << body << " " << ProblemJson(e.problem());
  }
}

TEST(Requests, ApplyChangeCallsTheTwinSetters) {
  core::TwinConfig cfg;
  cfg.seed = 3;
  core::Twin twin(cfg);
  for (int i = 0; i < 50; ++i) twin.Step();
  auto change = ParseRuntimeChange(J(R"({"heading": {"setpoint_deg": 20}, "sea": {"sea_state": 3},
            "controller": {"mode": "baseline"}, "speed_mps": 5})"),
                                   twin.config());
  ASSERT_TRUE(change.ok()) << ProblemJson(change.problem());
  ApplyChange(twin, change.value());
  EXPECT_EQ(twin.config().heading_setpoint_rad, DegToRad(20));
  EXPECT_EQ(twin.config().sea.sea_state, 3);
  EXPECT_EQ(twin.config().sea.encounter_angle_rad, cfg.sea.encounter_angle_rad);
  EXPECT_EQ(twin.config().controller.mode, core::ControllerMode::kBaseline);
  EXPECT_EQ(twin.config().speed_mps, 5);
  EXPECT_EQ(twin.model().speed_mps(), 5);
  const core::TwinConfig expect = MergeChange(cfg, change.value());
  EXPECT_EQ(expect.sea.sea_state, 3);
  EXPECT_EQ(expect.speed_mps, 5);
}

TEST(Requests, RuntimeChangeErrorsCarryThePrefix) {
  core::TwinConfig cfg;
  auto e = ParseRuntimeChange(
      J(R"({"heading": {}, "sea": {"hs_m": 1}, "speed_mps": 2, "colour": 1})"), cfg, "/changes");
  ASSERT_FALSE(e.ok());
  for (const char* p : {"/changes/heading/setpoint_deg", "/changes/sea/t1_s", "/changes/speed_mps",
                        "/changes/colour"}) {
    EXPECT_TRUE(Names(e.problem(), p)) << p << " " << ProblemJson(e.problem());
  }
}

TEST(Requests, MergePatch) {
  core::TwinConfig cfg;  // control 50 Hz
  auto p = ParseTwinPatch(J(R"({"name": "renamed", "time_scale": 4, "telemetry_hz": 25})"), cfg);
  ASSERT_TRUE(p.ok()) << ProblemJson(p.problem());
  EXPECT_EQ(*p->name, "renamed");
  EXPECT_EQ(*p->time_scale, 4);
  EXPECT_EQ(*p->telemetry_hz, 25);
  EXPECT_FALSE(p->speed_mps);
  EXPECT_TRUE(ParseTwinPatch(J("{}"), cfg)->empty());

  core::Twin twin(cfg);
  TwinSpec identity;
  identity.id = "a";
  identity.name = "a";
  ApplyPatch(identity, twin, p.value());
  EXPECT_EQ(identity.name, "renamed");
  EXPECT_EQ(twin.config().time_scale, 4);
  EXPECT_EQ(twin.telemetry_stride(), 2u);

  struct Bad {
    const char* body;
    int status;
    const char* pointer;
  } bad[] = {{R"({"name": null})", 422, "/name"},
             {R"({"speed_mps": null})", 422, "/speed_mps"},
             {R"({"telemetry_hz": 20})", 422, "/telemetry_hz"},   // does not divide 50
             {R"({"telemetry_hz": 100})", 422, "/telemetry_hz"},  // above control_hz
             {R"({"speed_mps": 2})", 422, "/speed_mps"},
             {R"({"time_scale": "x"})", 400, "/time_scale"},
             {R"({"seed": 3})", 422, "/seed"},  // not patchable
             {R"({"control_hz": 20})", 422, "/control_hz"}};
  for (const Bad& b : bad) {
    auto e = ParseTwinPatch(J(b.body), cfg);
    ASSERT_FALSE(e.ok()) << b.body;
    EXPECT_EQ(e.problem().status, b.status) << b.body;
    EXPECT_TRUE(Names(e.problem(), b.pointer)) << b.body << " " << ProblemJson(e.problem());
  }
}

// A measured twin's sensors change through PATCH (merged onto the current ones); on a
// simulated twin they are refused naming the source; the creation-only fields say so.
TEST(Requests, MergePatchOfSensorsAndCreationOnlyFields) {
  core::TwinConfig measured;
  measured.source = core::TwinSource::kMeasured;
  measured.sensors.psi_sigma_rad = DegToRad(0.3);
  auto p = ParseTwinPatch(J(R"({"sensors": {"phi_sigma_deg": 0.2, "gate_sigma": 4}})"), measured);
  ASSERT_TRUE(p.ok()) << ProblemJson(p.problem());
  EXPECT_FALSE(p->empty());
  ASSERT_EQ(p->sensors.size(), 2u);
  core::Twin twin(measured);
  TwinIdentity identity;
  identity.id = "m";
  identity.name = "m";
  ApplyPatch(identity, twin, p.value());
  EXPECT_EQ(twin.config().sensors.phi_sigma_rad, DegToRad(0.2));
  EXPECT_EQ(twin.config().sensors.gate_sigma, 4);
  EXPECT_EQ(twin.config().sensors.psi_sigma_rad, DegToRad(0.3));  // kept
  EXPECT_EQ(TwinConfigJson(TwinSpec{identity, twin.config()})["sensors"]["phi_sigma_deg"], 0.2);

  const core::TwinConfig simulated;
  struct Bad {
    const char* body;
    const core::TwinConfig* config;
    int status;
    const char* pointer;
    const char* detail;
  } bad[] = {
      {R"({"sensors": {"phi_sigma_deg": 0.2}})", &simulated, 422, "/sensors",
       "only on a measured twin (this twin's source is simulated)"},
      {R"({"sensors": {}})", &simulated, 422, "/sensors", "only on a measured twin"},
      {R"({"sensors": null})", &measured, 422, "/sensors", "cannot be removed"},
      {R"({"sensors": {"phi_sigma_deg": 0}})", &measured, 422, "/sensors/phi_sigma_deg", "(0, 10]"},
      {R"({"sensors": {"colour": 1}})", &measured, 422, "/sensors/colour", "unknown field"},
      {R"({"sensors": {"gate_sigma": "4"}})", &measured, 400, "/sensors/gate_sigma", "number"},
      {R"({"source": "simulated"})", &measured, 422, "/source", "set at creation only"},
      {R"({"source": "measured"})", &simulated, 422, "/source", "set at creation only"},
      {R"({"feed_from": "demo"})", &measured, 422, "/feed_from", "set at creation only"},
      {R"({"vessel": {"scale": {"roll_damping": 1.1}}})", &simulated, 422, "/vessel",
       "set at creation only"},
      {R"({"heading": {"setpoint_deg": 5}})", &simulated, 422, "/heading",
       "changed through PUT /api/v1/twins/{id}/heading"},
      {R"({"sea": {"sea_state": 3}})", &measured, 422, "/sea",
       "changed through PUT /api/v1/twins/{id}/sea-state"},
  };
  for (const Bad& b : bad) {
    auto e = ParseTwinPatch(J(b.body), *b.config);
    ASSERT_FALSE(e.ok()) << b.body;
    EXPECT_EQ(e.problem().status, b.status) << b.body;
    ASSERT_TRUE(Names(e.problem(), b.pointer)) << b.body << " " << ProblemJson(e.problem());
    bool said = false;
    for (const FieldProblem& f : e.problem().errors) {
      said = said || (f.pointer == b.pointer && f.detail.find(b.detail) != std::string::npos);
    }
    EXPECT_TRUE(said) << b.body << " " << ProblemJson(e.problem());
  }
}

TEST(Requests, Fork) {
  core::TwinConfig cfg;
  auto f = ParseForkBody(J(R"({"id": "child", "name": "Child",
                               "changes": {"sea": {"sea_state": 6}}})"),
                         cfg);
  ASSERT_TRUE(f.ok()) << ProblemJson(f.problem());
  EXPECT_EQ(*f->id, "child");
  EXPECT_EQ(*f->name, "Child");
  ASSERT_TRUE(f->changes.sea);
  EXPECT_EQ(MergeChange(cfg, f->changes).sea.sea_state, 6);
  auto plain = ParseForkBody(json(nullptr), cfg);
  ASSERT_TRUE(plain.ok());
  EXPECT_TRUE(plain->changes.empty());
  EXPECT_FALSE(plain->id);

  auto e = ParseForkBody(J(R"({"id": "Bad", "changes": {"speed_mps": 11}, "x": 1})"), cfg);
  ASSERT_FALSE(e.ok());
  EXPECT_TRUE(Names(e.problem(), "/id"));
  EXPECT_TRUE(Names(e.problem(), "/changes/speed_mps"));
  EXPECT_TRUE(Names(e.problem(), "/x"));
}

TEST(Requests, ForecastBody) {
  core::TwinConfig cfg;  // 50 Hz control, 10 Hz telemetry
  auto f = ParseForecastBody(J(R"({"horizon_s": 600, "include_trajectory": true,
                                   "output_interval_s": 1, "changes": {"sea": {"sea_state": 6}}})"),
                             cfg);
  ASSERT_TRUE(f.ok()) << ProblemJson(f.problem());
  EXPECT_EQ(f->horizon_ticks, 30000u);
  EXPECT_EQ(f->output_stride_ticks, 50u);
  EXPECT_EQ(f->output_interval_s, 1.0);
  EXPECT_TRUE(f->include_trajectory);
  auto defaults = ParseForecastBody(J(R"({"horizon_s": 0.03})"), cfg);
  ASSERT_TRUE(defaults.ok());
  EXPECT_EQ(defaults->horizon_ticks, 2u);        // rounded up to whole ticks
  EXPECT_EQ(defaults->output_stride_ticks, 5u);  // the telemetry period
  EXPECT_FALSE(defaults->include_trajectory);

  struct Bad {
    const char* body;
    int status;
    const char* pointer;
  } bad[] = {{R"({})", 422, "/horizon_s"},
             {R"({"horizon_s": 0})", 422, "/horizon_s"},
             {R"({"horizon_s": 3600.5})", 422, "/horizon_s"},
             {R"({"horizon_s": "1h"})", 400, "/horizon_s"},
             {R"({"horizon_s": 10, "output_interval_s": 0.03})", 422, "/output_interval_s"},
             {R"({"horizon_s": 3600, "include_trajectory": true, "output_interval_s": 0.02})", 422,
              "/output_interval_s"},
             {R"({"horizon_s": 10, "include_trajectory": 1})", 400, "/include_trajectory"},
             {R"({"horizon_s": 10, "changes": {"heading": {"setpoint_deg": 999}}})", 422,
              "/changes/heading/setpoint_deg"}};
  for (const Bad& b : bad) {
    auto e = ParseForecastBody(J(b.body), cfg);
    ASSERT_FALSE(e.ok()) << b.body;
    EXPECT_EQ(e.problem().status, b.status) << b.body;
    EXPECT_TRUE(Names(e.problem(), b.pointer)) << b.body << " " << ProblemJson(e.problem());
  }
}

TEST(Requests, ForecastWithoutChangesEqualsTheLiveTwinBitForBit) {
  core::TwinConfig cfg;
  cfg.seed = 11;
  core::Twin live(cfg);
  for (int i = 0; i < 100; ++i) live.Step();
  const core::TwinState before = live.state();
  auto req =
      ParseForecastBody(J(R"({"horizon_s": 20, "include_trajectory": true})"), live.config());
  ASSERT_TRUE(req.ok());
  ForecastOutcome out = RunForecast(live, req.value());
  // The live twin is untouched.
  EXPECT_EQ(live.state().tick, before.tick);
  EXPECT_TRUE(live.state().x == before.x);
  // Stepping the live twin the same number of ticks gives the same state, bit for bit.
  for (uint64_t i = 0; i < req->horizon_ticks; ++i) live.Step();
  EXPECT_EQ(out.twin.state().tick, live.state().tick);
  EXPECT_EQ(out.twin.state().t_s, live.state().t_s);
  for (int k = 0; k < core::kTwinStates; ++k) {
    EXPECT_EQ(out.twin.state().x[k], live.state().x[k]) << k;
  }
  EXPECT_EQ(out.twin.Metrics().since_reset.rms_roll_rad, live.Metrics().since_reset.rms_roll_rad);
  // Trajectory: the start plus one point per telemetry period.
  EXPECT_EQ(out.trajectory.size(), req->horizon_ticks / req->output_stride_ticks + 1);
  EXPECT_EQ(out.trajectory.front().t_s, before.t_s);
  EXPECT_EQ(out.trajectory.back().t_s, live.state().t_s);
}

TEST(Requests, ForecastWithChangesDiffers) {
  core::TwinConfig cfg;
  cfg.seed = 2;
  cfg.controller.mode = core::ControllerMode::kOff;
  core::Twin live(cfg);
  for (int i = 0; i < 500; ++i) live.Step();
  auto calm = ParseForecastBody(J(R"({"horizon_s": 30, "changes": {"sea": {"sea_state": 0}}})"),
                                live.config());
  auto same = ParseForecastBody(J(R"({"horizon_s": 30})"), live.config());
  ASSERT_TRUE(calm.ok() && same.ok());
  const ForecastOutcome a = RunForecast(live, calm.value());
  const ForecastOutcome b = RunForecast(live, same.value());
  EXPECT_EQ(a.twin.config().sea.sea_state, 0);
  EXPECT_EQ(live.config().sea.sea_state, 5);
  EXPECT_NE(a.twin.state().x[core::kPlant + core::kPhi],
            b.twin.state().x[core::kPlant + core::kPhi]);
}

// A `seed` change restarts the wave noise: from a fresh twin (nothing drawn yet) the twin's own
// seed gives the plain forecast exactly; another seed another realisation, the same seed twice
// the same one; the state at the fork is kept (only the noise from then on differs).
TEST(Requests, ForecastSeedChangeRestartsTheWaveNoise) {
  core::TwinConfig cfg;
  cfg.seed = 7;
  const core::Twin fresh(cfg);
  auto plain = ParseForecastBody(J(R"({"horizon_s": 20})"), cfg);
  auto own = ParseForecastBody(J(R"({"horizon_s": 20, "changes": {"seed": 7}})"), cfg);
  auto other = ParseForecastBody(J(R"({"horizon_s": 20, "changes": {"seed": 8}})"), cfg);
  ASSERT_TRUE(plain.ok() && own.ok() && other.ok());
  EXPECT_TRUE(own->changes.seed);
  EXPECT_FALSE(own->changes.empty());
  const ForecastOutcome a = RunForecast(fresh, plain.value());
  const ForecastOutcome b = RunForecast(fresh, own.value());
  EXPECT_TRUE(a.twin.state().x == b.twin.state().x);

  core::Twin live(cfg);
  for (int i = 0; i < 300; ++i) live.Step();
  const ForecastOutcome c = RunForecast(live, other.value());
  const ForecastOutcome d = RunForecast(live, other.value());
  const ForecastOutcome e = RunForecast(live, plain.value());
  EXPECT_TRUE(c.twin.state().x == d.twin.state().x);
  EXPECT_NE(c.twin.state().x[core::kPlant + core::kPhi],
            e.twin.state().x[core::kPlant + core::kPhi]);
  EXPECT_EQ(c.twin.config().seed, 8u);
  EXPECT_EQ(live.config().seed, 7u);
  // Out of range and wrong type are the seed row's problems.
  auto bad = ParseForecastBody(J(R"({"horizon_s": 1, "changes": {"seed": -1}})"), cfg);
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(Names(bad.problem(), "/changes/seed"));
}

TEST(Requests, ForecastOfAPausedTwinRuns) {
  core::Twin live{core::TwinConfig{}};
  live.SetPaused(true);
  auto req = ParseForecastBody(J(R"({"horizon_s": 1})"), live.config());
  ASSERT_TRUE(req.ok());
  const ForecastOutcome out = RunForecast(live, req.value());
  EXPECT_EQ(out.twin.state().tick, 50u);
  EXPECT_EQ(live.state().status, core::TwinStatus::kPaused);
}

// Every metric of a block by its bits: equal vectors are equal blocks.
std::vector<uint64_t> Bits(const core::MetricsBlock& b) {
  std::vector<uint64_t> out;
  core::MetricsBlock::Visit(b, [&](const double& v, const core::FieldInfo&) {
    out.push_back(std::bit_cast<uint64_t>(v));
  });
  return out;
}

// The answer text of a forecast outcome as the router writes it (without the route's members).
std::string AnswerText(const ForecastRequest& req, const ForecastOutcome& out) {
  std::string text;
  AppendForecastJson(text, req.horizon_s, out.twin, out.trajectory, req.include_trajectory);
  return text;
}

core::TwinConfig EnsembleConfig(uint64_t seed) {
  core::TwinConfig cfg;
  cfg.seed = seed;
  cfg.sea.sea_state = 5;
  return cfg;
}

TEST(Requests, ForecastEnsembleMember) {
  core::TwinConfig cfg;
  auto plain = ParseForecastBody(J(R"({"horizon_s": 10})"), cfg);
  auto one = ParseForecastBody(J(R"({"horizon_s": 10, "ensemble": 1})"), cfg);
  auto many = ParseForecastBody(J(R"({"horizon_s": 10, "ensemble": 100})"), cfg);
  ASSERT_TRUE(plain.ok() && one.ok() && many.ok());
  EXPECT_EQ(plain->ensemble, 1u);
  EXPECT_FALSE(plain->ensemble_answer);  // a simulated twin's answer as before
  EXPECT_EQ(one->ensemble, 1u);
  EXPECT_TRUE(one->ensemble_answer);
  EXPECT_EQ(many->ensemble, 100u);
  core::TwinConfig measured = cfg;
  measured.source = core::TwinSource::kMeasured;
  auto m = ParseForecastBody(J(R"({"horizon_s": 10})"), measured);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->ensemble, 20u);
  EXPECT_TRUE(m->ensemble_answer);
  for (const char* body :
       {R"({"horizon_s": 10, "ensemble": 0})", R"({"horizon_s": 10, "ensemble": 101})",
        R"({"horizon_s": 10, "ensemble": 2.5})"}) {
    auto e = ParseForecastBody(J(body), cfg);
    ASSERT_FALSE(e.ok()) << body;
    EXPECT_EQ(e.problem().status, 422) << body;
    EXPECT_TRUE(Names(e.problem(), "/ensemble")) << body;
  }
  auto e = ParseForecastBody(J(R"({"horizon_s": 10, "ensemble": "20"})"), cfg);
  ASSERT_FALSE(e.ok());
  EXPECT_EQ(e.problem().status, 400);
}

// Issue 15: an ensemble of a simulated twin with N = 1 is the plain forecast bit for bit (its
// answer text, trajectory included), and its statistics are member 0's horizon metrics.
TEST(Requests, EnsembleOfOneEqualsThePlainForecastBitForBit) {
  core::Twin live(EnsembleConfig(31));
  for (int i = 0; i < 400; ++i) live.Step();
  auto plain =
      ParseForecastBody(J(R"({"horizon_s": 20, "include_trajectory": true})"), live.config());
  auto one = ParseForecastBody(J(R"({"horizon_s": 20, "include_trajectory": true, "ensemble": 1})"),
                               live.config());
  ASSERT_TRUE(plain.ok() && one.ok());
  const ForecastOutcome a = RunForecast(live, plain.value());
  const EnsembleOutcome b = RunEnsemble(live, one.value());
  EXPECT_FALSE(b.stopped);
  EXPECT_TRUE(a.twin.state().x == b.plain.twin.state().x);
  EXPECT_EQ(AnswerText(plain.value(), a), AnswerText(one.value(), b.plain));
  ASSERT_EQ(b.members.size(), 1u);
  ASSERT_EQ(b.seeds, std::vector<uint64_t>{31});
  // Member 0's metrics cover the horizon only: they are the samples of its ticks, not the
  // twin's since-reset block (which holds the 400 ticks before the forecast too).
  core::Twin stepped = live;
  core::MetricsAccumulator acc;
  for (uint64_t i = 0; i < plain->horizon_ticks; ++i) acc.Add(stepped.Step().sample);
  EXPECT_EQ(acc.count, plain->horizon_ticks);
  EXPECT_EQ(Bits(b.members[0]), Bits(core::Summarise(acc, live.control_period_s())));
  EXPECT_NE(b.members[0].rms_roll_rad, b.plain.twin.Metrics().since_reset.rms_roll_rad);
  EXPECT_EQ(b.members[0].duration_s, 20.0);
  std::string ens;
  AppendEnsembleJson(ens, b.seeds, b.members);
  const json e = json::parse(ens);
  EXPECT_EQ(e["n"], 1);
  const json& roll = e["metrics"]["rms_roll_deg"];
  EXPECT_EQ(roll["mean"].get<double>(), RadToDeg(b.members[0].rms_roll_rad));
  EXPECT_EQ(roll["p10"].get<double>(), roll["mean"].get<double>());
  EXPECT_EQ(roll["p90"].get<double>(), roll["mean"].get<double>());
  EXPECT_EQ(roll["sd"].get<double>(), 0.0);
}

// The same request twice gives the same ensemble, bit for bit; member k >= 1 is the plain
// forecast with the change {"seed": DeriveSeed(seed, k)} after the request's own changes.
TEST(Requests, EnsembleMembersAreReseededPlainForecasts) {
  core::Twin live(EnsembleConfig(32));
  for (int i = 0; i < 300; ++i) live.Step();
  auto req = ParseForecastBody(
      J(R"({"horizon_s": 15, "ensemble": 4, "changes": {"sea": {"sea_state": 6}}})"),
      live.config());
  ASSERT_TRUE(req.ok());
  const EnsembleOutcome a = RunEnsemble(live, req.value());
  const EnsembleOutcome b = RunEnsemble(live, req.value());
  ASSERT_EQ(a.members.size(), 4u);
  ASSERT_EQ(a.seeds, b.seeds);
  std::string ta, tb;
  AppendEnsembleJson(ta, a.seeds, a.members);
  AppendEnsembleJson(tb, b.seeds, b.members);
  EXPECT_EQ(ta, tb);
  EXPECT_EQ(a.seeds[0], 32u);
  for (uint64_t k = 1; k < 4; ++k) {
    const uint64_t seed = core::DeriveSeed(32, k);
    EXPECT_EQ(a.seeds[k], seed);
    auto reseeded = ParseForecastBody(
        J(("{\"horizon_s\": 15, \"changes\": {\"sea\": {\"sea_state\": 6}, \"seed\": " +
           std::to_string(seed) + "}}")
              .c_str()),
        live.config());
    ASSERT_TRUE(reseeded.ok()) << ProblemJson(reseeded.problem());
    const ForecastOutcome plain = RunForecast(live, reseeded.value());
    EXPECT_EQ(Bits(a.members[k]), Bits(core::Summarise(plain.horizon, live.control_period_s())))
        << k;
    // The member's own run ends in the same state as that forecast.
    EnsembleMember member = PrepareEnsembleMember(live, req->changes, k);
    EXPECT_EQ(member.seed, seed);
    ForecastRequest alone = req.value();
    alone.changes = member.changes;
    const ForecastOutcome run = RunForecast(member.start, alone);
    EXPECT_TRUE(run.twin.state().x == plain.twin.state().x) << k;
    EXPECT_EQ(AnswerText(alone, run), AnswerText(reseeded.value(), plain)) << k;
    // Another seed, another realisation.
    EXPECT_NE(a.members[k].rms_roll_rad, a.members[0].rms_roll_rad) << k;
  }
  EXPECT_EQ(live.config().seed, 32u);  // the live twin untouched
}

// The answer's statistics against a direct computation over the members' wire values: the
// mean, the standard deviation with divisor N - 1 and numpy's linear percentiles.
TEST(Requests, EnsembleStatisticsAgainstADirectComputation) {
  core::Twin live(EnsembleConfig(33));
  for (int i = 0; i < 200; ++i) live.Step();
  auto req = ParseForecastBody(J(R"({"horizon_s": 10, "ensemble": 7})"), live.config());
  ASSERT_TRUE(req.ok());
  const EnsembleOutcome out = RunEnsemble(live, req.value());
  ASSERT_EQ(out.members.size(), 7u);
  std::string text;
  AppendEnsembleJson(text, out.seeds, out.members);
  const json e = json::parse(text);
  EXPECT_EQ(e["n"], 7);
  EXPECT_EQ(e["seeds"].size(), 7u);
  ASSERT_EQ(e["metrics"].size(), MetricNames().size());
  auto wire = [](const core::MetricsBlock& b, std::string_view name) {
    double value = 0;
    size_t i = 0;
    core::MetricsBlock::Visit(b, [&](const double& v, const core::FieldInfo&) {
      if (MetricFields()[i].name == name) value = MetricFields()[i].degrees ? RadToDeg(v) : v;
      ++i;
    });
    return value;
  };
  for (std::string_view name : {"rms_roll_deg", "rsr_roll_pct", "fin_force_max_n"}) {
    std::vector<double> v;
    for (const core::MetricsBlock& b : out.members) v.push_back(wire(b, name));
    double mean = 0;
    for (double x : v) mean += x;
    mean /= 7;
    double ss = 0;
    for (double x : v) ss += (x - mean) * (x - mean);
    std::sort(v.begin(), v.end());
    // h = 6 q: p10 between x[0] and x[1] at 0.6, p90 between x[5] and x[6] at 0.4.
    const double p10 = v[0] + 0.6 * (v[1] - v[0]);
    const double p90 = v[5] + 0.4 * (v[6] - v[5]);
    const json& s = e["metrics"][std::string(name)];
    EXPECT_NEAR(s["mean"].get<double>(), mean, 1e-12 * std::abs(mean)) << name;
    EXPECT_NEAR(s["sd"].get<double>(), std::sqrt(ss / 6), 1e-9 * std::sqrt(ss / 6)) << name;
    EXPECT_NEAR(s["p10"].get<double>(), p10, 1e-12 * std::abs(p10)) << name;
    EXPECT_NEAR(s["p90"].get<double>(), p90, 1e-12 * std::abs(p90)) << name;
    EXPECT_GT(s["sd"].get<double>(), 0) << name;
    EXPECT_LT(s["p10"].get<double>(), s["p90"].get<double>()) << name;
  }
}

// A measured twin (seed 9) after n samples at 10 Hz of a ship with its VSC on in SS5 beam seas
// (EnsembleConfig(5) at 90 deg, sensor noise seed 8); every sample must be applied.
core::Twin FollowBeamSeaShip(int n) {
  core::TwinConfig truth = EnsembleConfig(5);
  truth.sea.encounter_angle_rad = 90 * core::kDegToRad;
  core::TwinConfig cfg = truth;
  cfg.source = core::TwinSource::kMeasured;
  cfg.seed = 9;
  core::Twin live(cfg);
  core::testing::ShipFeed feed(truth, 10, 8);
  int applied = 0;
  for (int i = 0; i < n; ++i) applied += live.Measure(feed.Next()).applied ? 1 : 0;
  EXPECT_EQ(applied, n);
  return live;
}

// A measured twin's members start from draws of its posterior: member 0 from the estimate's
// mean (the plain forecast of today), the others from distinct states whose sample covariance
// over N = 100 matches P: each variance within [0.5, 1.6] of P's (a sample variance of 99
// degrees of freedom is within [0.56, 1.52] of the truth with probability 0.998) and each
// correlation within 0.35 of P's (its standard error is at most 0.1).
TEST(Requests, MeasuredEnsembleStartsSampleThePosterior) {
  const core::Twin live = FollowBeamSeaShip(300);
  const core::EstVector mean = live.state().x.head<core::kEstStates>();
  const core::EstMatrix& p = live.state().estimator->P;
  const core::EstimatorModel limits = live.estimator_model();
  ASSERT_LT(std::abs(mean[core::kActRudder]) + 5 * std::sqrt(p(5, 5)), limits.rudder.max);
  ASSERT_LT(std::abs(mean[core::kActFin]) + 5 * std::sqrt(p(6, 6)), limits.fin.max);

  const EnsembleMember zero = PrepareEnsembleMember(live, {}, 0);
  EXPECT_FALSE(zero.start.measured());
  EXPECT_TRUE(zero.start.state().x.head<core::kEstStates>() == mean);
  EXPECT_TRUE(zero.start.state().x == live.ForkSimulated(9).state().x);
  const int n = 100;
  std::vector<core::EstVector> starts;
  for (int k = 1; k <= n; ++k) {
    const EnsembleMember m = PrepareEnsembleMember(live, {}, static_cast<uint64_t>(k));
    EXPECT_EQ(m.seed, core::DeriveSeed(9, static_cast<uint64_t>(k)));
    EXPECT_EQ(m.start.state().t_s, live.state().t_s);
    // The shadow starts where the drawn plant does.
    EXPECT_TRUE(m.start.state().x.segment<5>(core::kShadow) ==
                m.start.state().x.segment<5>(core::kPlant));
    starts.push_back(m.start.state().x.head<core::kEstStates>());
    EXPECT_FALSE(starts.back() == mean) << k;
    for (size_t j = 0; j + 1 < starts.size(); ++j) ASSERT_FALSE(starts[j] == starts.back());
  }
  // The same member twice is the same draw.
  EXPECT_TRUE(PrepareEnsembleMember(live, {}, 3).start.state().x.head<core::kEstStates>() ==
              starts[2]);
  core::EstMatrix c = core::EstMatrix::Zero();
  for (const core::EstVector& x : starts) c += (x - mean) * (x - mean).transpose() / n;
  for (int i = 0; i < core::kEstStates; ++i) {
    ASSERT_GT(p(i, i), 0) << i;
    EXPECT_GT(c(i, i) / p(i, i), 0.5) << i;
    EXPECT_LT(c(i, i) / p(i, i), 1.6) << i;
    for (int j = 0; j < i; ++j) {
      const double want = p(i, j) / std::sqrt(p(i, i) * p(j, j));
      const double got = c(i, j) / std::sqrt(c(i, i) * c(j, j));
      EXPECT_NEAR(got, want, 0.35) << i << "," << j;
    }
  }
  // The members run from there: member 0 is today's forecast of the estimate, the others
  // spread around it.
  auto req = ParseForecastBody(J(R"({"horizon_s": 10, "ensemble": 5})"), live.config());
  ASSERT_TRUE(req.ok());
  const EnsembleOutcome out = RunEnsemble(live, req.value());
  ASSERT_EQ(out.members.size(), 5u);
  const ForecastOutcome today = RunForecast(live.ForkSimulated(9), req.value());
  EXPECT_TRUE(out.plain.twin.state().x == today.twin.state().x);
  EXPECT_EQ(Bits(out.members[0]), Bits(core::Summarise(today.horizon, live.control_period_s())));
  EXPECT_EQ(out.members[0].duration_s, 10.0);
  for (size_t k = 1; k < 5; ++k)
    EXPECT_NE(out.members[k].rms_roll_rad, out.members[0].rms_roll_rad);
}

// With the sea estimated, each member's sea is drawn with its state: over 100 members the
// spread of ln K_w,fin and ln omega0 of the members' wave filters is the estimate's (sample sd
// within [0.75, 1.3] of the reported one: a sample sd of 99 degrees of freedom is within
// [0.83, 1.17] with probability 0.99), around the mean's sea, which member 0 has.
TEST(Requests, MeasuredEnsembleDrawsTheSea) {
  const core::Twin live = FollowBeamSeaShip(600);
  const core::SeaReading sea = core::ReadSea(live.estimator_model(), live.state().estimator);
  const EnsembleMember zero = PrepareEnsembleMember(live, {}, 0);
  EXPECT_NEAR(zero.start.wave_filter().kw_fin, sea.waves.kw_fin, 1e-9 * sea.waves.kw_fin);
  EXPECT_NEAR(zero.start.wave_filter().omega0_rad_s, sea.waves.omega0_rad_s, 1e-12);
  double sk = 0, sw = 0, mk = 0;
  const int n = 100;
  for (int k = 1; k <= n; ++k) {
    const core::Twin& m = PrepareEnsembleMember(live, {}, static_cast<uint64_t>(k)).start;
    const double lk = std::log(m.wave_filter().kw_fin / sea.waves.kw_fin);
    const double lw = std::log(m.wave_filter().omega0_rad_s / sea.waves.omega0_rad_s);
    sk += lk * lk / n;
    sw += lw * lw / n;
    mk += lk / n;
  }
  std::printf("members' sd of ln K_w,fin %.4f (estimate %.4f), of ln omega0 %.4f (%.4f)\n",
              std::sqrt(sk), sea.sd[core::kSeaLnKwFin], std::sqrt(sw), sea.sd[core::kSeaLnOmega0]);
  EXPECT_GT(std::sqrt(sk) / sea.sd[core::kSeaLnKwFin], 0.75);
  EXPECT_LT(std::sqrt(sk) / sea.sd[core::kSeaLnKwFin], 1.3);
  EXPECT_GT(std::sqrt(sw) / sea.sd[core::kSeaLnOmega0], 0.75);
  EXPECT_LT(std::sqrt(sw) / sea.sd[core::kSeaLnOmega0], 1.3);
  EXPECT_LT(std::abs(mk), 4 * sea.sd[core::kSeaLnKwFin] / std::sqrt(n));
}

// A measured twin's ensemble is calibrated against the ship it follows when the model is the
// ship's: over 30 trials (a truth ship with its VSC on, SS5 beam seas, its own seed, measured at
// 10 Hz for 60 s), the truth's realised RMS roll over the next 30 s lies inside the 20 members'
// p10-p90 band in 15 to 29 of them. The truth is then exchangeable with the members (its state
// is a draw of the posterior, its waves another realisation), so its rank among the 21 values
// is uniform and it falls inside the interpolated band with probability about 16/21 = 0.76; 15
// to 29 of 30 is that binomial's 99.9 % interval (an ensemble of seeds only that ignored the
// state, or one that collapsed, would still pass at this horizon: the starts are checked above).
TEST(Requests, MeasuredEnsembleBandCoversTheTruth) {
  int inside = 0;
  double abs_error = 0, spread = 0;
  const int trials = 30;
  for (int trial = 0; trial < trials; ++trial) {
    core::TwinConfig truth = EnsembleConfig(100 + static_cast<uint64_t>(trial));
    truth.sea.encounter_angle_rad = 90 * core::kDegToRad;
    core::TwinConfig cfg = truth;
    cfg.source = core::TwinSource::kMeasured;
    cfg.seed = 1000 + static_cast<uint64_t>(trial);
    core::Twin live(cfg);
    core::testing::ShipFeed feed(truth, 10, 500 + static_cast<uint64_t>(trial));
    for (int i = 0; i < 600; ++i) ASSERT_TRUE(live.Measure(feed.Next()).applied);
    auto req = ParseForecastBody(J(R"({"horizon_s": 30})"), live.config());
    ASSERT_TRUE(req.ok());
    ASSERT_EQ(req->ensemble, 20u);
    const EnsembleOutcome out = RunEnsemble(live, req.value());
    ASSERT_EQ(out.members.size(), 20u);
    std::vector<double> rms;
    for (const core::MetricsBlock& b : out.members) rms.push_back(b.rms_roll_rad);
    const core::Spread band = core::Describe(rms);
    core::Twin ship = feed.truth();
    core::MetricsAccumulator acc;
    for (uint64_t i = 0; i < req->horizon_ticks; ++i) acc.Add(ship.Step().sample);
    const double realised = core::Summarise(acc, ship.control_period_s()).rms_roll_rad;
    inside += realised >= band.p10 && realised <= band.p90;
    abs_error += std::abs(band.mean - realised) / realised / trials;
    spread += band.sd / band.mean / trials;
  }
  std::printf(
      "measured ensemble, 30 s ahead: truth inside p10-p90 in %d of %d trials, mean |mean - "
      "truth| / truth %.1f %%, members' sd / mean %.1f %%\n",
      inside, trials, 100 * abs_error, 100 * spread);
  EXPECT_GE(inside, 15);
  EXPECT_LE(inside, 29);
}

TEST(Requests, TicksInInterval) {
  EXPECT_EQ(TicksInInterval(0.02, 50), 1u);
  EXPECT_EQ(TicksInInterval(0.5, 50), 25u);
  EXPECT_EQ(TicksInInterval(0.1, 10), 1u);
  EXPECT_EQ(TicksInInterval(0.3, 10), 3u);  // 0.3 * 10 is 3.0000000000000004
  EXPECT_EQ(TicksInInterval(0.03, 50), 0u);
  EXPECT_EQ(TicksInInterval(0.01, 50), 0u);
  EXPECT_EQ(TicksInInterval(0, 50), 0u);
  EXPECT_EQ(TicksInInterval(-1, 50), 0u);
}

}  // namespace
}  // namespace shiptwin::api
