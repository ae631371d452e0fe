// Scenario files (scenario.h).
#include "api/scenario.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>

#include "api/units.h"

namespace shiptwin::api {
namespace {

bool Names(const Problem& p, const std::string& pointer) {
  return std::any_of(p.errors.begin(), p.errors.end(),
                     [&](const FieldProblem& e) { return e.pointer == pointer; });
}

TEST(Scenario, ParsesTheDeterminismCheckScenario) {
  auto s = ParseScenarioText(
      R"({"speed_mps":7,"sea":{"sea_state":5,"encounter_angle_deg":90},"controller":{"mode":"vsc"},"duration_s":120,"output_interval_s":0.5,"seed":7})");
  ASSERT_TRUE(s.ok()) << ProblemJson(s.problem());
  EXPECT_EQ(s->twin.config.seed, 7u);
  EXPECT_EQ(s->twin.config.sea.encounter_angle_rad, DegToRad(90));
  EXPECT_EQ(s->duration_ticks, 6000u);
  EXPECT_EQ(s->output_stride_ticks, 25u);
  EXPECT_TRUE(s->events.empty());
}

TEST(Scenario, EventsAreSortedStablyWithTicks) {
  auto s = ParseScenarioText(R"({"duration_s": 1000, "events": [
      {"t_s": 600, "heading": {"setpoint_deg": 10}},
      {"t_s": 300, "controller": {"mode": "vsc"}},
      {"t_s": 300, "sea": {"sea_state": 3}},
      {"t_s": 0.011, "speed_mps": 6}]})");
  ASSERT_TRUE(s.ok()) << ProblemJson(s.problem());
  ASSERT_EQ(s->events.size(), 4u);
  EXPECT_EQ(s->events[0].t_s, 0.011);
  EXPECT_EQ(s->events[0].tick, 1u);             // first tick starting at or after 0.011 s
  EXPECT_TRUE(s->events[1].change.controller);  // file order kept at equal times
  EXPECT_TRUE(s->events[2].change.sea);
  EXPECT_EQ(s->events[2].tick, 15000u);
  EXPECT_EQ(s->events[3].tick, 30000u);
  ASSERT_TRUE(s->events[3].change.heading);
  EXPECT_EQ(MergeChange(s->twin.config, s->events[3].change).heading_setpoint_rad, DegToRad(10));
  EXPECT_FALSE(s->twin.seed_given);
  EXPECT_EQ(s->twin.config.seed, 0u);     // no seed: 0, deterministic
  EXPECT_EQ(s->output_stride_ticks, 5u);  // default: the telemetry period
  EXPECT_EQ(s->output_interval_s, 0.1);
}

TEST(Scenario, ErrorsNameTheirPointers) {
  struct Bad {
    const char* text;
    int status;
    const char* pointer;
  } bad[] = {
      {R"({})", 422, "/duration_s"},
      {R"({"duration_s": 0})", 422, "/duration_s"},
      {R"({"duration_s": 86401})", 422, "/duration_s"},
      {R"({"duration_s": "1h"})", 400, "/duration_s"},
      {R"({"duration_s": 10, "output_interval_s": 0.03})", 422, "/output_interval_s"},
      {R"({"duration_s": 10, "events": {}})", 400, "/events"},
      {R"({"duration_s": 10, "events": [3]})", 400, "/events/0"},
      {R"({"duration_s": 10, "events": [{"heading": {"setpoint_deg": 1}}]})", 422, "/events/0/t_s"},
      {R"({"duration_s": 10, "events": [{"t_s": 11, "speed_mps": 5}]})", 422, "/events/0/t_s"},
      {R"({"duration_s": 10, "events": [{"t_s": -1, "speed_mps": 5}]})", 422, "/events/0/t_s"},
      {R"({"duration_s": 10, "events": [{"t_s": 1}]})", 422, "/events/0"},
      {R"({"duration_s": 10, "events": [{"t_s": 1, "speed_mps": 5},
                                        {"t_s": 2, "sea": {"hs_m": 99, "t1_s": 5}}]})",
       422, "/events/1/sea/hs_m"},
      {R"({"duration_s": 10, "events": [{"t_s": 1, "integrator": "cvode"}]})", 422,
       "/events/0/integrator"},
      {R"({"duration_s": 10, "speed_mps": 11})", 422, "/speed_mps"},
      {R"({"duration_s": 10, "durration_s": 10})", 422, "/durration_s"},
      {R"({"duration_s": 10, "sea": {"hs_m": 1}})", 422, "/sea/t1_s"},
      {R"([])", 400, ""},
      {R"({"duration_s": 10,})", 400, ""},
  };
  for (const Bad& b : bad) {
    auto s = ParseScenarioText(b.text);
    ASSERT_FALSE(s.ok()) << b.text;
    EXPECT_EQ(s.problem().status, b.status) << b.text << " " << ProblemJson(s.problem());
    EXPECT_TRUE(Names(s.problem(), b.pointer)) << b.text << " " << ProblemJson(s.problem());
  }
}

TEST(Scenario, ShippedPaperScenariosParse) {
  for (const char* path : {"scenarios/paper-fig3.json", "scenarios/paper-fig4.json"}) {
    std::ifstream in(path);
    ASSERT_TRUE(in) << path << " (tests run from the project root)";
    std::stringstream ss;
    ss << in.rdbuf();
    auto s = ParseScenarioText(ss.str());
    ASSERT_TRUE(s.ok()) << path << ": " << ProblemJson(s.problem());
    EXPECT_EQ(s->duration_s, 1000);
    EXPECT_EQ(s->twin.config.seed, 1u);
    EXPECT_EQ(s->twin.config.sea.sea_state, 5);
    EXPECT_EQ(s->twin.config.controller.mode, core::ControllerMode::kOff);
    ASSERT_EQ(s->events.size(), 2u);
    EXPECT_EQ(s->events[0].t_s, 300);
    ASSERT_TRUE(s->events[0].change.controller);
    EXPECT_EQ(MergeChange(s->twin.config, s->events[0].change).controller.mode,
              core::ControllerMode::kVsc);
    EXPECT_EQ(s->events[1].t_s, 600);
    ASSERT_TRUE(s->events[1].change.heading);
    EXPECT_EQ(MergeChange(s->twin.config, s->events[1].change).heading_setpoint_rad, DegToRad(10));
  }
}

}  // namespace
}  // namespace shiptwin::api
