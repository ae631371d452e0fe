// The measurement parsers (api/measurements.h): JSON items, CSV, NMEA 0183 and Signal K deltas
// into core::Measurement, every rejection reason on every path with its pointer, the limits, the
// degree conversions and signs, and round trips of what api/nmea.cpp and api/signalk.cpp send.
#include "api/measurements.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/nmea.h"
#include "api/signalk.h"
#include "api/units.h"
#include "core/twin_config.h"

namespace shiptwin::api {
namespace {

using nlohmann::json;

constexpr double kDeg = core::kDegToRad;

const ParsedMeasurements& Ok(const Result<ParsedMeasurements>& r) {
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : ProblemJson(r.problem()));
  static const ParsedMeasurements kEmpty;
  return r.ok() ? r.value() : kEmpty;
}

ParsedMeasurements Json(const std::string& body) { return Ok(ParseMeasurementsJson(body)); }
ParsedMeasurements Csv(const std::string& body) { return Ok(ParseMeasurementsCsv(body)); }

// The single rejection of `p`, checked.
void ExpectOneRejection(const ParsedMeasurements& p, const std::string& reason,
                        const std::string& pointer, size_t index, const std::string& what) {
  ASSERT_EQ(p.rejected.size(), 1u) << what;
  EXPECT_EQ(p.rejected[0].reason, reason) << what << ": " << p.rejected[0].detail;
  EXPECT_EQ(p.rejected[0].pointer, pointer) << what << ": " << p.rejected[0].detail;
  EXPECT_EQ(p.rejected[0].index, index) << what;
  EXPECT_EQ(ToString(p.rejected[0].code), p.rejected[0].reason) << what;
  EXPECT_FALSE(p.rejected[0].detail.empty()) << what;
}

void ExpectProblem(const Result<ParsedMeasurements>& r, int status, const std::string& pointer,
                   const std::string& what) {
  ASSERT_FALSE(r.ok()) << what;
  EXPECT_EQ(r.problem().status, status) << what << ": " << ProblemJson(r.problem());
  bool named = pointer.empty() && r.problem().errors.empty();
  for (const FieldProblem& e : r.problem().errors) named = named || e.pointer == pointer;
  EXPECT_TRUE(named) << what << ": should name '" << pointer << "' in " << ProblemJson(r.problem());
}

std::string Items(size_t n) {
  std::string s = R"({"items": [)";
  for (size_t i = 0; i < n; ++i)
    s += (i ? "," : "") + std::string(R"({"t_s":)") + std::to_string(i) + R"(,"phi_deg":1})";
  return s + "]}";
}

TEST(MeasurementFields, DerivedFromVisitByTheWireRule) {
  std::vector<std::string> names;
  for (const MeasurementField& f : MeasurementFields()) names.push_back(f.name);
  EXPECT_EQ(names,
            (std::vector<std::string>{"t_s", "phi_deg", "p_deg_s", "r_deg_s", "psi_deg",
                                      "delta_deg", "fin_angle_deg", "fin_force_n", "speed_mps"}));
  // Every member of core::Measurement is reached through its field's offset.
  core::Measurement m;
  double x = 1;
  for (const MeasurementField& f : MeasurementFields()) f.Of(m) = x++;
  EXPECT_EQ(m.t_s, 1);
  EXPECT_EQ(m.phi_rad, 2);
  EXPECT_EQ(m.p_rad_s, 3);
  EXPECT_EQ(m.r_rad_s, 4);
  EXPECT_EQ(m.psi_rad, 5);
  EXPECT_EQ(m.delta_rad, 6);
  EXPECT_EQ(m.fin_angle_rad, 7);
  EXPECT_EQ(m.fin_force_n, 8);
  EXPECT_EQ(m.speed_mps, 9);
  EXPECT_NEAR(FindMeasurementField("phi_deg")->wire_max, 60, 1e-12);
  EXPECT_NEAR(FindMeasurementField("r_deg_s")->wire_min, -30, 1e-12);
  EXPECT_EQ(FindMeasurementField("phi_rad"), nullptr);
}

TEST(MeasurementReasons, NamesArePrometheusLabelValuesAndUnique) {
  std::set<std::string_view> seen;
  ASSERT_EQ(MeasurementRejectReasonNames().size(),
            static_cast<size_t>(MeasurementRejectReason::kCount));
  for (std::string_view n : MeasurementRejectReasonNames()) {
    EXPECT_TRUE(seen.insert(n).second) << n;
    ASSERT_FALSE(n.empty());
    for (char c : n) EXPECT_TRUE((c >= 'a' && c <= 'z') || c == '_') << n;
  }
  EXPECT_EQ(ToString(MeasurementRejectReason::kMissingTime), "missing_time");
  EXPECT_EQ(ToString(MeasurementRejectReason::kBadTimestamp), "bad_timestamp");
}

// ---------------------------------------------------------------- JSON

TEST(MeasurementsJson, ConvertsDegreesToSiWithTheModelsSigns) {
  const ParsedMeasurements p = Json(
      R"({"items": [{"t_s": 12.5, "phi_deg": -3.5, "p_deg_s": 2, "r_deg_s": -0.25,
          "psi_deg": 359.5, "delta_deg": 10, "fin_angle_deg": -20, "speed_mps": 7.5},
         {"t_s": 13, "fin_force_n": -12000, "psi_deg": -90}, {"t_s": 0, "phi_deg": 60}]})");
  ASSERT_EQ(p.items.size(), 3u);
  EXPECT_TRUE(p.rejected.empty());
  const core::Measurement& a = p.items[0].m;
  EXPECT_EQ(a.t_s, 12.5);
  EXPECT_EQ(a.phi_rad, DegToRad(-3.5));
  EXPECT_EQ(a.p_rad_s, DegToRad(2));
  EXPECT_EQ(a.r_rad_s, DegToRad(-0.25));
  EXPECT_EQ(a.psi_rad, DegToRad(359.5));
  EXPECT_EQ(a.delta_rad, DegToRad(10));  // the model's sign, as given
  EXPECT_EQ(a.fin_angle_rad, DegToRad(-20));
  EXPECT_TRUE(std::isnan(a.fin_force_n));
  EXPECT_EQ(a.speed_mps, 7.5);
  const core::Measurement& b = p.items[1].m;
  EXPECT_EQ(b.fin_force_n, -12000);
  EXPECT_EQ(b.psi_rad, DegToRad(-90));
  EXPECT_TRUE(std::isnan(b.phi_rad) && std::isnan(b.speed_mps) && std::isnan(b.fin_angle_rad));
  EXPECT_EQ(p.items[2].m.phi_rad, 60 * kDeg);  // the bound itself is in range
  EXPECT_EQ(p.items[1].index, 1u);
  EXPECT_EQ(p.items[1].pointer, "/items/1");
}

TEST(MeasurementsJson, NullIsAbsent) {
  const ParsedMeasurements p = Json(R"({"items": [{"t_s": 1, "phi_deg": 2, "psi_deg": null}]})");
  ASSERT_EQ(p.items.size(), 1u);
  EXPECT_TRUE(std::isnan(p.items[0].m.psi_rad));
}

TEST(MeasurementsJson, EveryItemReasonWithItsPointer) {
  struct Case {
    std::string item, reason, pointer;
  };
  const std::vector<Case> cases = {
      {"5", "not_an_object", "/items/1"},
      {"[1]", "not_an_object", "/items/1"},
      {"null", "not_an_object", "/items/1"},
      {R"("t_s")", "not_an_object", "/items/1"},
      {R"({"phi_deg": 1})", "missing_time", "/items/1/t_s"},
      {R"({"t_s": null, "phi_deg": 1})", "missing_time", "/items/1/t_s"},
      {R"({"t_s": 1, "roll_deg": 1})", "unknown_field", "/items/1/roll_deg"},
      {R"({"t_s": 1, "phi_rad": 0.1})", "unknown_field", "/items/1/phi_rad"},
      {R"({"t_s": 1, "a/b~c": 0.1})", "unknown_field", "/items/1/a~1b~0c"},
      {R"({"t_s": "1", "phi_deg": 1})", "bad_type", "/items/1/t_s"},
      {R"({"t_s": 1, "phi_deg": true})", "bad_type", "/items/1/phi_deg"},
      {R"({"t_s": 1, "psi_deg": [1]})", "bad_type", "/items/1/psi_deg"},
      {R"({"t_s": 1, "speed_mps": {"v": 1}})", "bad_type", "/items/1/speed_mps"},
      {R"({"t_s": -0.001, "phi_deg": 1})", "out_of_range", "/items/1/t_s"},
      {R"({"t_s": 1e11, "phi_deg": 1})", "out_of_range", "/items/1/t_s"},
      {R"({"t_s": 1, "phi_deg": 60.0001})", "out_of_range", "/items/1/phi_deg"},
      {R"({"t_s": 1, "phi_deg": -61})", "out_of_range", "/items/1/phi_deg"},
      {R"({"t_s": 1, "p_deg_s": 90.5})", "out_of_range", "/items/1/p_deg_s"},
      {R"({"t_s": 1, "r_deg_s": -30.5})", "out_of_range", "/items/1/r_deg_s"},
      {R"({"t_s": 1, "psi_deg": 720.5})", "out_of_range", "/items/1/psi_deg"},
      {R"({"t_s": 1, "psi_deg": -361})", "out_of_range", "/items/1/psi_deg"},
      {R"({"t_s": 1, "delta_deg": 45.01})", "out_of_range", "/items/1/delta_deg"},
      {R"({"t_s": 1, "fin_angle_deg": -35.5})", "out_of_range", "/items/1/fin_angle_deg"},
      {R"({"t_s": 1, "fin_force_n": 1e8})", "out_of_range", "/items/1/fin_force_n"},
      {R"({"t_s": 1, "speed_mps": -0.1})", "out_of_range", "/items/1/speed_mps"},
      {R"({"t_s": 1, "speed_mps": 15.5})", "out_of_range", "/items/1/speed_mps"},
      {R"({"t_s": 1, "fin_angle_deg": 1, "fin_force_n": 10})", "conflict", "/items/1/fin_force_n"},
      {R"({"t_s": 1})", "no_channel", "/items/1"},
      {R"({"t_s": 1, "phi_deg": null})", "no_channel", "/items/1"},
      {R"({})", "missing_time", "/items/1/t_s"},
  };
  for (const Case& c : cases) {
    const std::string body =
        R"({"items": [{"t_s": 1, "phi_deg": 1}, )" + c.item + R"(, {"t_s": 2, "phi_deg": 2}]})";
    const ParsedMeasurements p = Json(body);
    ExpectOneRejection(p, c.reason, c.pointer, 1, c.item);
    // The neighbours are kept: one bad item does not spoil the batch.
    ASSERT_EQ(p.items.size(), 2u) << c.item;
    EXPECT_EQ(p.items[0].index, 0u);
    EXPECT_EQ(p.items[1].index, 2u);
    EXPECT_EQ(p.items[1].m.t_s, 2);
  }
}

TEST(MeasurementsJson, NonFiniteValuesOfADocumentAreRejected) {
  // JSON text cannot hold NaN or infinity; a document built in code (the stream op) can.
  for (double bad : {std::nan(""), HUGE_VAL, -HUGE_VAL}) {
    json items = json::array({{{"t_s", 1}, {"phi_deg", bad}}, {{"t_s", bad}, {"phi_deg", 1}}});
    const ParsedMeasurements p = Ok(ParseMeasurementItems(items, "/items"));
    ASSERT_EQ(p.rejected.size(), 2u);
    EXPECT_EQ(p.rejected[0].reason, "non_finite");
    EXPECT_EQ(p.rejected[0].pointer, "/items/0/phi_deg");
    EXPECT_EQ(p.rejected[1].reason, "non_finite");
    EXPECT_EQ(p.rejected[1].pointer, "/items/1/t_s");
  }
}

TEST(MeasurementsJson, AnItemWithSeveralProblemsIsRejectedOnceForItsFirst) {
  const ParsedMeasurements p =
      Json(R"({"items": [{"t_s": "x", "phi_deg": 99, "bogus": 1}, {"phi_deg": 99}]})");
  ASSERT_EQ(p.rejected.size(), 2u);
  EXPECT_EQ(p.rejected[0].reason, "unknown_field");  // unknown members first
  EXPECT_EQ(p.rejected[1].reason, "out_of_range");   // then fields in Visit order, then t_s
  EXPECT_EQ(p.rejected[1].pointer, "/items/1/phi_deg");
  EXPECT_TRUE(p.items.empty());
}

TEST(MeasurementsJson, WholeBodyProblems) {
  ExpectProblem(ParseMeasurementsJson(""), 400, "", "empty");
  ExpectProblem(ParseMeasurementsJson("t_s,phi_deg\n1,2\n"), 400, "", "CSV as JSON");
  ExpectProblem(ParseMeasurementsJson(R"({"items": [)"), 400, "/items", "unterminated");
  ExpectProblem(ParseMeasurementsJson("[]"), 400, "", "array");
  ExpectProblem(ParseMeasurementsJson("7"), 400, "", "number");
  ExpectProblem(ParseMeasurementsJson("{}"), 422, "/items", "no items");
  ExpectProblem(ParseMeasurementsJson(R"({"item": []})"), 422, "/item", "misspelt");
  ExpectProblem(ParseMeasurementsJson(R"({"items": [], "t_s": 1})"), 422, "/t_s", "extra");
  ExpectProblem(ParseMeasurementsJson(R"({"items": {}})"), 400, "/items", "items object");
  ExpectProblem(ParseMeasurementsJson(R"({"items": null})"), 400, "/items", "items null");
  ExpectProblem(ParseMeasurementsJson(R"({"items": "a"})"), 400, "/items", "items string");
  ExpectProblem(ParseMeasurementsJson(R"({"items": [{"t_s": 1, "t_s": 2}]})"), 400, "/items/0/t_s",
                "duplicate key");
  ExpectProblem(ParseMeasurementsJson(R"({"items": [{"t_s": 1e400}]})"), 422, "/items/0/t_s",
                "beyond double");
  ExpectProblem(ParseMeasurementsJson(R"({"items": [{"t_s": NaN}]})"), 400, "/items/0/t_s",
                "NaN literal");
  ExpectProblem(ParseMeasurementsJson("{\"items\": [{\"t_s\": 1, \"\xff\": 1}]}"), 400, "",
                "invalid UTF-8");
  std::string deep = R"({"items": [{"t_s": )";
  for (int i = 0; i < 20; ++i) deep += "[";
  ExpectProblem(ParseMeasurementsJson(deep), 400, "/items/0/t_s/0/0/0/0/0", "deep");
  ExpectProblem(ParseMeasurementsJson(std::string(kMaxMeasurementBodyBytes + 1, ' ')), 413, "",
                "over the byte limit");
}

TEST(MeasurementsJson, ItemLimit) {
  const ParsedMeasurements p = Json(Items(kMaxMeasurementItems));
  EXPECT_EQ(p.items.size(), kMaxMeasurementItems);
  EXPECT_TRUE(p.rejected.empty());
  EXPECT_EQ(p.items.back().m.t_s, static_cast<double>(kMaxMeasurementItems - 1));
  for (size_t n : {kMaxMeasurementItems + 1, kMaxMeasurementItems + 2, 2 * kMaxMeasurementItems}) {
    ExpectProblem(ParseMeasurementsJson(Items(n)), 413, "/items", std::to_string(n) + " items");
  }
  json many = json::array();
  for (size_t i = 0; i <= kMaxMeasurementItems; ++i) many.push_back({{"t_s", i}, {"phi_deg", 0}});
  ExpectProblem(ParseMeasurementItems(many, "/items"), 413, "/items", "the op's items");
}

TEST(MeasurementsJson, StreamOpItemsUseThePrefix) {
  const json op = json::parse(R"({"op": "measure", "items": [{"t_s": 1, "psi_deg": 10},
                                 {"t_s": 2, "psi_deg": 800}, 3]})");
  const ParsedMeasurements p = Ok(ParseMeasurementItems(op["items"], "/items"));
  ASSERT_EQ(p.items.size(), 1u);
  EXPECT_EQ(p.items[0].pointer, "/items/0");
  ASSERT_EQ(p.rejected.size(), 2u);
  EXPECT_EQ(p.rejected[0].pointer, "/items/1/psi_deg");
  EXPECT_EQ(p.rejected[1].pointer, "/items/2");
  const ParsedMeasurements q = Ok(ParseMeasurementItems(json::array({{{"t_s", 1}}}), "/m/x"));
  ASSERT_EQ(q.rejected.size(), 1u);
  EXPECT_EQ(q.rejected[0].pointer, "/m/x/0");
  ExpectProblem(ParseMeasurementItems(json::object(), "/items"), 400, "/items", "object");
  ExpectProblem(ParseMeasurementItems(json(), "/items"), 400, "/items", "null");
}

// ---------------------------------------------------------------- CSV

TEST(MeasurementsCsv, AnySubsetAnyOrderEmptyCellsAbsent) {
  for (const std::string eol : {"\n", "\r\n"}) {
    const ParsedMeasurements p = Csv("phi_deg,t_s,delta_deg,speed_mps" + eol + "1.5,10,-2," + eol +
                                     ",10.1,3,7" + eol + " -4 , 10.2 ,, " + eol);
    ASSERT_EQ(p.items.size(), 3u);
    EXPECT_TRUE(p.rejected.empty());
    EXPECT_EQ(p.items[0].m.t_s, 10);
    EXPECT_EQ(p.items[0].m.phi_rad, DegToRad(1.5));
    EXPECT_EQ(p.items[0].m.delta_rad, DegToRad(-2));
    EXPECT_TRUE(std::isnan(p.items[0].m.speed_mps));
    EXPECT_TRUE(std::isnan(p.items[1].m.phi_rad));
    EXPECT_EQ(p.items[1].m.speed_mps, 7);
    EXPECT_EQ(p.items[2].m.phi_rad, DegToRad(-4));
    EXPECT_EQ(p.items[2].index, 2u);
    EXPECT_EQ(p.items[2].pointer, "/2");
  }
  // Every wire field as a column; no final line end; blank lines skipped; a byte order mark.
  const ParsedMeasurements all =
      Csv("\xEF\xBB\xBFt_s,phi_deg,p_deg_s,r_deg_s,psi_deg,delta_deg,fin_angle_deg,fin_force_n,"
          "speed_mps\n\n1,1,2,3,4,5,6,,8\n\n2,1,2,3,4,5,,7e3,8");
  ASSERT_EQ(all.items.size(), 2u);
  EXPECT_EQ(all.items[0].m.fin_angle_rad, DegToRad(6));
  EXPECT_EQ(all.items[1].m.fin_force_n, 7000);
  EXPECT_EQ(all.items[1].m.r_rad_s, DegToRad(3));
  EXPECT_EQ(all.items[1].index, 1u);  // data rows, blank lines not counted
  // A header alone: nothing to apply, nothing wrong.
  EXPECT_TRUE(Csv("t_s,psi_deg\n").items.empty());
}

TEST(MeasurementsCsv, EveryRowReasonWithItsPointer) {
  struct Case {
    std::string row, reason, pointer;
  };
  const std::vector<Case> cases = {
      {",1,,", "missing_time", "/1/t_s"},
      {" ,1,,", "missing_time", "/1/t_s"},
      {"1,abc,,", "malformed", "/1/phi_deg"},
      {"1,1.5.2,,", "malformed", "/1/phi_deg"},
      {"1,0x10,,", "malformed", "/1/phi_deg"},
      {"1,+1,,", "malformed", "/1/phi_deg"},
      {"1,1deg,,", "malformed", "/1/phi_deg"},
      {"1,\"1\",,", "malformed", "/1/phi_deg"},
      {"x,1,,", "malformed", "/1/t_s"},
      {"1,nan,,", "non_finite", "/1/phi_deg"},
      {"1,inf,,", "non_finite", "/1/phi_deg"},
      {"1,-inf,,", "non_finite", "/1/phi_deg"},
      {"1,1e400,,", "non_finite", "/1/phi_deg"},
      {"1e400,1,,", "non_finite", "/1/t_s"},
      {"1,61,,", "out_of_range", "/1/phi_deg"},
      {"1,,,16", "out_of_range", "/1/speed_mps"},
      {"-1,1,,", "out_of_range", "/1/t_s"},
      {"1,,36,2", "out_of_range", "/1/fin_angle_deg"},
      {"1,,", "column_count", "/1"},
      {"1,2,3,4,5", "column_count", "/1"},
      {"1", "column_count", "/1"},
      {"1,,,", "no_channel", "/1"},
  };
  for (const Case& c : cases) {
    const ParsedMeasurements p =
        Csv("t_s,phi_deg,fin_angle_deg,speed_mps\n0,1,,\n" + c.row + "\n2,,,3\n");
    ExpectOneRejection(p, c.reason, c.pointer, 1, c.row);
    ASSERT_EQ(p.items.size(), 2u) << c.row;
    EXPECT_EQ(p.items[1].index, 2u);
  }
  const ParsedMeasurements conflict = Csv("t_s,fin_angle_deg,fin_force_n\n1,2,3\n");
  ExpectOneRejection(conflict, "conflict", "/0/fin_force_n", 0, "fin angle and force");
  // A bare CR inside a line is not a line end: the cell is malformed.
  ExpectOneRejection(Csv("t_s,phi_deg\n1,2\r3\n"), "malformed", "/0/phi_deg", 0, "bare CR");
  // Quoted cells are not supported: a quoted number is malformed, a quoted comma splits the
  // cell (one cell too many); no crash either way.
  ExpectOneRejection(Csv("t_s,phi_deg\n\"1.5\",2\n"), "malformed", "/0/t_s", 0, "quoted");
  ExpectOneRejection(Csv("t_s,phi_deg\n\"1,5\",2\n"), "column_count", "/0", 0, "quoted comma");
  ExpectOneRejection(Csv("t_s,phi_deg\n1,\"\n"), "malformed", "/0/phi_deg", 0, "lone quote");
}

TEST(MeasurementsCsv, HeaderProblemsAreTheWholeBody) {
  ExpectProblem(ParseMeasurementsCsv(""), 400, "", "empty");
  ExpectProblem(ParseMeasurementsCsv("\n\r\n  \n"), 400, "", "blank");
  ExpectProblem(ParseMeasurementsCsv("phi_deg,psi_deg\n1,2\n"), 422, "/header", "no t_s");
  ExpectProblem(ParseMeasurementsCsv("t_s,roll_deg\n1,2\n"), 422, "/header/1", "unknown");
  ExpectProblem(ParseMeasurementsCsv("t_s,phi_rad\n1,2\n"), 422, "/header/1", "SI name");
  ExpectProblem(ParseMeasurementsCsv("t_s,phi_deg,t_s\n1,2,3\n"), 422, "/header/2", "repeated");
  ExpectProblem(ParseMeasurementsCsv("t_s,phi_deg,phi_deg\n1,2,3\n"), 422, "/header/2", "repeated");
  ExpectProblem(ParseMeasurementsCsv("t_s,,phi_deg\n1,,3\n"), 422, "/header/1", "empty name");
  ExpectProblem(ParseMeasurementsCsv("\"t_s\",phi_deg\n1,2\n"), 422, "/header/0", "quoted");
  ExpectProblem(ParseMeasurementsCsv("{\"items\": []}"), 422, "/header", "JSON as CSV");
  ExpectProblem(ParseMeasurementsCsv("$HEHDT,1.0,T*2C\r\n"), 422, "/header", "NMEA as CSV");
  ExpectProblem(ParseMeasurementsCsv(std::string(kMaxMeasurementBodyBytes + 1, '1')), 413, "",
                "bytes");
  // A header of many bad columns is one problem listing the first 20.
  const Result<ParsedMeasurements> wide =
      ParseMeasurementsCsv("t_s" + std::string(kMaxMeasurementBodyBytes / 2, ','));
  ExpectProblem(wide, 422, "/header/1", "half a million empty columns");
  EXPECT_EQ(wide.problem().errors.size(), 20u);
}

TEST(MeasurementsCsv, RowLimit) {
  std::string body = "t_s,psi_deg\n";
  for (size_t i = 0; i < kMaxMeasurementItems; ++i) body += std::to_string(i) + ",1\n";
  const ParsedMeasurements p = Csv(body);
  EXPECT_EQ(p.items.size(), kMaxMeasurementItems);
  ExpectProblem(ParseMeasurementsCsv(body + "1,1\n"), 413, "", "one row over");
  ExpectProblem(ParseMeasurementsCsv(body + "1,1\n2,2\n"), 413, "", "two rows over");
  // Rejected rows count toward the limit too.
  ExpectProblem(ParseMeasurementsCsv(body + "x\n"), 413, "", "a bad row over");
}

// ---------------------------------------------------------------- NMEA 0183

// "$" + between + "*HH" (no line end).
std::string Sentence(const std::string& between, char start = '$') {
  char hex[3];
  std::snprintf(hex, sizeof hex, "%02X", NmeaChecksum(between));
  return start + between + "*" + hex;
}

ParsedMeasurements Nmea(const std::string& body, double stamp = 100) {
  return Ok(ParseMeasurementsNmea(body, stamp));
}

TEST(MeasurementsNmea, ReadsEverySentenceWithItsUnitAndSign) {
  const std::string body = Sentence("HEHDT,123.4,T") + "\r\n" + Sentence("TIROT,-120.0,A") +
                           "\r\n" + Sentence("IIRSA,10.0,A,,V") + "\r\n" +
                           Sentence("IIXDR,A,2.0,D,PITCH,A,-3.5,D,ROLL") + "\r\n" +
                           Sentence("IIVHW,,T,,M,12.50,N,23.15,K") + "\r\n";
  const ParsedMeasurements p = Nmea(body, 1234.5);
  EXPECT_TRUE(p.rejected.empty()) << p.rejected.front().detail;
  ASSERT_EQ(p.items.size(), 1u);
  const core::Measurement& m = p.items[0].m;
  EXPECT_EQ(m.t_s, 1234.5);
  EXPECT_EQ(m.psi_rad, DegToRad(123.4));
  EXPECT_DOUBLE_EQ(m.r_rad_s, DegToRad(-2.0));        // deg/min, negative = bow to port
  EXPECT_EQ(m.delta_rad, DegToRad(-10.0));            // rudder to starboard = -delta
  EXPECT_EQ(m.phi_rad, DegToRad(-3.5));               // + = starboard side down
  EXPECT_DOUBLE_EQ(m.speed_mps, 12.5 * 1852 / 3600);  // knots preferred
  EXPECT_TRUE(std::isnan(m.p_rad_s) && std::isnan(m.fin_angle_rad) && std::isnan(m.fin_force_n));
  EXPECT_EQ(p.items[0].index, 0u);
  EXPECT_EQ(p.ignored, 0u);
  // LF only, any talker, '!' start, THS, km/h when the knots field is empty, lower-case hex.
  const std::string lf = Sentence("HETHS,359.9,A") + "\n" +
                         Sentence("IIVHW,,T,,M,,N,18.00,K", '!') + "\n" + Sentence("AGROT,60,A") +
                         "\n" + Sentence("XXRSA,-35.5,A,1.0,A");
  const ParsedMeasurements q = Nmea(lf);
  EXPECT_TRUE(q.rejected.empty()) << q.rejected.front().detail;
  ASSERT_EQ(q.items.size(), 1u);
  EXPECT_EQ(q.items[0].m.psi_rad, DegToRad(359.9));
  EXPECT_DOUBLE_EQ(q.items[0].m.speed_mps, 5.0);
  EXPECT_DOUBLE_EQ(q.items[0].m.r_rad_s, DegToRad(1.0));
  EXPECT_EQ(q.items[0].m.delta_rad, DegToRad(35.5));
  for (const std::string talker : {"GP", "HC", "II", "IN", "ZZ"}) {
    std::string s = Sentence(talker + "HDT,7.5,T");
    const ParsedMeasurements t = Nmea(s);
    ASSERT_EQ(t.items.size(), 1u) << s;
    EXPECT_EQ(t.items[0].m.psi_rad, DegToRad(7.5));
    // The checksum's hex digits in lower case are read too.
    for (size_t k = s.size() - 2; k < s.size(); ++k) s[k] = static_cast<char>(std::tolower(s[k]));
    EXPECT_EQ(Nmea(s).items.size(), 1u) << s;
  }
}

TEST(MeasurementsNmea, KnownSentencesWithoutAChannelAreIgnored) {
  const std::string body =
      Sentence("GPRMC,120000.00,A,5000.0000,N,00100.0000,W,7.50,90.0,171226,,,S") + "\r\n" +
      Sentence("GPGGA,120000.00,5000.0000,N,00100.0000,W,8,00,,0.0,M,0.0,M,,") + "\r\n" +
      Sentence("GPVTG,90.0,T,,M,7.50,N,13.89,K,S") + "\r\n" + Sentence("IIXDR,A,2.0,D,PITCH") +
      "\r\n" + Sentence("AIVDM,1,1,,A,13aEOK?P00PD2wVMdLDRhgvL289?,0", '!') + "\r\n";
  const ParsedMeasurements p = Nmea(body);
  EXPECT_TRUE(p.rejected.empty()) << p.rejected.front().detail;
  EXPECT_TRUE(p.items.empty());  // no channel: nothing to apply
  EXPECT_EQ(p.ignored, 5u);
}

TEST(MeasurementsNmea, EveryLineReasonWithItsPointer) {
  struct Case {
    std::string line, reason, pointer;
  };
  const std::string hdt = Sentence("HEHDT,10.0,T");
  const std::vector<Case> cases = {
      {hdt.substr(0, hdt.size() - 2) + "00", "bad_checksum", "/1"},
      {Sentence("HEHDT,10.1,T").substr(0, hdt.size() - 2) + hdt.substr(hdt.size() - 2),
       "bad_checksum", "/1"},
      {"$HEHDT,10.0,T", "missing_checksum", "/1"},
      {"$HEHDT,10.0,T*", "malformed", "/1"},
      {"$HEHDT,10.0,T*2", "malformed", "/1"},
      {"$HEHDT,10.0,T*2GG", "malformed", "/1"},
      {"$HEHDT,10.0,T*GG", "malformed", "/1"},
      {hdt.substr(1), "malformed", "/1"},
      {"#" + hdt.substr(1), "malformed", "/1"},
      {" " + hdt, "malformed", "/1"},
      {Sentence("HEHDT,10.0,T\xB0"), "malformed", "/1"},
      {Sentence("HEHDT,10.0,T\t"), "malformed", "/1"},
      {Sentence("HE,10.0,T"), "malformed", "/1"},
      {Sentence("hehdt,10.0,T"), "malformed", "/1"},
      {Sentence("HEHDTX,10.0,T"), "malformed", "/1"},
      {Sentence(""), "malformed", "/1"},
      {Sentence("GPTXT," + std::string(71, 'x')), "line_too_long", "/1"},
      {"$GPTXT," + std::string(200, 'x'), "line_too_long", "/1"},
      {Sentence("GPXYZ,1,2"), "unknown_sentence", "/1"},
      {Sentence("HEHDG,10.0,,,,"), "", ""},  // known, ignored
      {Sentence("PGRME,1.0,M,2.0,M,3.0,M"), "unknown_sentence", "/1"},
      {Sentence("HEHDT,,T"), "malformed", "/1/1"},
      {Sentence("HEHDT,10.0"), "malformed", "/1"},
      {Sentence("HEHDT,10.0,M"), "malformed", "/1/2"},
      {Sentence("HEHDT,1e1,T"), "malformed", "/1/1"},
      {Sentence("HEHDT,+10.0,T"), "malformed", "/1/1"},
      {Sentence("HEHDT,ten,T"), "malformed", "/1/1"},
      {Sentence("HEHDT,nan,T"), "malformed", "/1/1"},
      {Sentence("HEHDT,1.0.0,T"), "malformed", "/1/1"},
      {Sentence("HEHDT,-,T"), "malformed", "/1/1"},
      {Sentence("HEHDT,721.0,T"), "out_of_range", "/1/1"},
      {Sentence("HETHS,10.0,V"), "invalid_status", "/1/2"},
      {Sentence("HETHS,,V"), "invalid_status", "/1/2"},
      {Sentence("HETHS,10.0,X"), "malformed", "/1/2"},
      {Sentence("HETHS,,A"), "malformed", "/1/1"},
      {Sentence("TIROT,5.0,V"), "invalid_status", "/1/2"},
      {Sentence("TIROT,,V"), "invalid_status", "/1/2"},
      {Sentence("TIROT,5.0,"), "malformed", "/1/2"},
      {Sentence("TIROT,1800.6,A"), "out_of_range", "/1/1"},
      {Sentence("TIROT,-1801,A"), "out_of_range", "/1/1"},
      {Sentence("IIRSA,5.0,V,,V"), "invalid_status", "/1/2"},
      {Sentence("IIRSA,,A,,V"), "malformed", "/1/1"},
      {Sentence("IIRSA,45.5,A,,V"), "out_of_range", "/1/1"},
      {Sentence("IIRSA,-46,A"), "out_of_range", "/1/1"},
      {Sentence("IIXDR,A,,D,ROLL"), "malformed", "/1/2"},
      {Sentence("IIXDR,A,61.0,D,ROLL"), "out_of_range", "/1/2"},
      {Sentence("IIXDR,A,-60.5,D,ROLL"), "out_of_range", "/1/2"},
      {Sentence("IIXDR,A,1.0,R,ROLL"), "malformed", "/1/1"},
      {Sentence("IIXDR,G,1.0,D,ROLL"), "malformed", "/1/1"},
      {Sentence("IIXDR,A,1.0,D"), "malformed", "/1"},
      {Sentence("IIXDR,A,1.0,D,ROLL,A,2.0,D,ROLL"), "duplicate_channel", "/1/6"},
      {Sentence("IIVHW,,T,,M,,N,,K"), "malformed", "/1/5"},
      {Sentence("IIVHW,,T,,M,7.0,N,13.0"), "malformed", "/1"},
      {Sentence("IIVHW,,T,,M,7.0,K,13.0,K"), "malformed", "/1/6"},
      {Sentence("IIVHW,,T,,M,30.00,N,55.56,K"), "out_of_range", "/1/5"},
      {Sentence("IIVHW,,T,,M,,N,56.0,K"), "out_of_range", "/1/7"},
      {Sentence("IIVHW,,T,,M,-1.0,N,,K"), "out_of_range", "/1/5"},
  };
  for (const Case& c : cases) {
    // A good line of another channel before, an ignored one after.
    const bool xdr = c.line.find("XDR") != std::string::npos;
    const std::string good = xdr ? Sentence("HEHDT,10.0,T") : Sentence("IIXDR,A,1.5,D,ROLL");
    const ParsedMeasurements p = Nmea(good + "\r\n" + c.line + "\r\n" + Sentence("SDMTW,12.0,C"));
    if (c.reason.empty()) {
      EXPECT_TRUE(p.rejected.empty()) << c.line;
    } else {
      ExpectOneRejection(p, c.reason, c.pointer, 1, c.line);
    }
    // The good line still makes the sample.
    ASSERT_EQ(p.items.size(), 1u) << c.line;
    if (xdr) {
      EXPECT_EQ(p.items[0].m.psi_rad, DegToRad(10)) << c.line;
    } else {
      EXPECT_EQ(p.items[0].m.phi_rad, DegToRad(1.5)) << c.line;
    }
  }
}

TEST(MeasurementsNmea, LineLengthIsEightyTwoWithCrLf) {
  for (size_t n : {60, 75, 76}) {  // "$" + n + "*HH" = n + 4 characters, + CR LF = n + 6
    const std::string s = Sentence("GPTXT," + std::string(n - 6, 'x'));
    for (const std::string eol : {"\r\n", "\n", ""}) {
      const ParsedMeasurements p = Nmea(Sentence("HEHDT,1.0,T") + "\n" + s + eol);
      EXPECT_TRUE(p.rejected.empty()) << s.size();
      EXPECT_EQ(p.ignored, 1u) << s.size();
    }
  }
  for (size_t n : {77, 78, 100, 1000}) {
    const std::string s = Sentence("GPTXT," + std::string(n - 6, 'x'));
    for (const std::string eol : {"\r\n", "\n", ""}) {
      ExpectOneRejection(Nmea(Sentence("HEHDT,1.0,T") + "\n" + s + eol), "line_too_long", "/1", 1,
                         std::to_string(s.size()));
    }
  }
}

TEST(MeasurementsNmea, AChannelTwiceIsADuplicateUnlessTheHeadingAgrees) {
  const std::string a = Sentence("HEHDT,10.0,T"), b = Sentence("HEHDT,11.0,T");
  ExpectOneRejection(Nmea(a + "\r\n" + b + "\r\n"), "duplicate_channel", "/1/1", 1, "HDT twice");
  ExpectOneRejection(Nmea(a + "\r\n" + a + "\r\n"), "duplicate_channel", "/1/1", 1, "same HDT");
  ExpectOneRejection(Nmea(a + "\r\n" + Sentence("HETHS,10.5,A")), "duplicate_channel", "/1/1", 1,
                     "THS disagrees");
  ExpectOneRejection(Nmea(Sentence("TIROT,1.0,A") + "\r\n" + Sentence("TIROT,1.0,A")),
                     "duplicate_channel", "/1/1", 1, "ROT twice");
  ExpectOneRejection(Nmea(Sentence("IIXDR,A,1.0,D,ROLL") + "\n\n" + Sentence("IIXDR,A,1.0,D,ROLL")),
                     "duplicate_channel", "/2/2", 2, "XDR ROLL twice, blank line between");
  ExpectOneRejection(Nmea(Sentence("IIRSA,1.0,A") + "\n" + Sentence("IIRSA,2.0,A")),
                     "duplicate_channel", "/1/1", 1, "RSA twice");
  ExpectOneRejection(
      Nmea(Sentence("IIVHW,,T,,M,7.0,N,,K") + "\n" + Sentence("IIVHW,,T,,M,7.0,N,,K")),
      "duplicate_channel", "/1/5", 1, "VHW twice");
  // HDT and THS of one compass, the same value: the second is counted, not rejected.
  const ParsedMeasurements p = Nmea(a + "\r\n" + Sentence("HETHS,10.0,S") + "\r\n");
  EXPECT_TRUE(p.rejected.empty());
  EXPECT_EQ(p.ignored, 1u);
  ASSERT_EQ(p.items.size(), 1u);
  EXPECT_EQ(p.items[0].m.psi_rad, DegToRad(10));
  // The first value is kept when the later one is rejected.
  const ParsedMeasurements q = Nmea(a + "\r\n" + b);
  ASSERT_EQ(q.items.size(), 1u);
  EXPECT_EQ(q.items[0].m.psi_rad, DegToRad(10));
  // A rejected line does not take the channel: a later good line gives it.
  const ParsedMeasurements r = Nmea(Sentence("HEHDT,800.0,T") + "\n" + a);
  ExpectOneRejection(r, "out_of_range", "/0/1", 0, "bad then good");
  ASSERT_EQ(r.items.size(), 1u);
  EXPECT_EQ(r.items[0].m.psi_rad, DegToRad(10));
}

TEST(MeasurementsNmea, WholeBodyAndStamp) {
  ExpectProblem(ParseMeasurementsNmea("", 1), 400, "", "empty");
  ExpectProblem(ParseMeasurementsNmea("\r\n\r\n", 1), 400, "", "blank");
  ExpectProblem(ParseMeasurementsNmea(std::string(kMaxMeasurementBodyBytes + 1, '$'), 1), 413, "",
                "bytes");
  std::string lines;
  for (size_t i = 0; i < kMaxNmeaLines; ++i) lines += i % 2 ? "\n" : "x\n";
  const ParsedMeasurements at_limit = Nmea(lines);
  EXPECT_EQ(at_limit.rejected.size(), kMaxNmeaLines / 2);  // one per bad line, blank ones skipped
  ExpectProblem(ParseMeasurementsNmea(lines + "\n", 1), 413, "", "one line over");
  ExpectProblem(ParseMeasurementsNmea(lines + lines, 1), 413, "", "twice the lines");
  for (double stamp : {-1.0, 2e10, std::nan("")}) {
    const ParsedMeasurements p = Nmea(Sentence("HEHDT,1.0,T"), stamp);
    ExpectOneRejection(p, "out_of_range", "", 0, std::to_string(stamp));
    EXPECT_TRUE(p.items.empty());
  }
  // Every line is reported, each at its own line number, and garbage never crashes.
  const ParsedMeasurements g = Nmea("garbage\n$\n*\n$*00\n!,*2C\n" + Sentence(",,,") + "\n");
  EXPECT_EQ(g.rejected.size(), 6u);
  for (size_t i = 0; i < g.rejected.size(); ++i) {
    EXPECT_EQ(g.rejected[i].index, i);
    EXPECT_EQ(g.rejected[i].pointer.substr(0, 2), "/" + std::to_string(i));
  }
}

// A sample with every value the sentences carry inside the measurement ranges.
core::TelemetrySample RandomSample(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  core::TelemetrySample s;
  s.phi_rad = DegToRad(55 * u(rng));
  s.psi_rad = DegToRad(700 * u(rng));  // unwrapped; the sentences wrap it
  s.rot_rad_s = DegToRad(29 * u(rng));
  s.delta_rad = DegToRad(44 * u(rng));
  s.u_mps = 7.4 * (1 + u(rng));
  s.lat_rad = DegToRad(50);
  s.lon_rad = DegToRad(-1);
  s.status = core::TwinStatus::kRunning;
  return s;
}

double AngleDiffDeg(double a_rad, double b_rad) {
  const double d = std::fmod(RadToDeg(a_rad - b_rad), 360.0);
  return std::fabs(d > 180 ? d - 360 : d < -180 ? d + 360 : d);
}

TEST(MeasurementsNmea, WhatApiNmeaSendsReadsBackWithinThePrintedPrecision) {
  std::mt19937_64 rng(20261217);
  for (int trial = 0; trial < 500; ++trial) {
    core::TelemetrySample s = RandomSample(rng);
    if (trial == 0) {  // the edges: zero, a heading that prints as 0.0
      s.phi_rad = s.rot_rad_s = s.delta_rad = 0;
      s.psi_rad = DegToRad(359.97);
    }
    const std::string set = NmeaSentenceSet(s, 1'797'000'000'000'000'000);
    const ParsedMeasurements p = Nmea(set, 5);
    ASSERT_TRUE(p.rejected.empty()) << set << p.rejected.front().detail;
    EXPECT_EQ(p.ignored, 4u);  // RMC, GGA, VTG and THS (the same heading as HDT)
    ASSERT_EQ(p.items.size(), 1u) << set;
    const core::Measurement& m = p.items[0].m;
    EXPECT_EQ(m.t_s, 5);
    EXPECT_LE(AngleDiffDeg(m.psi_rad, s.psi_rad), 0.05 + 1e-9) << set;
    EXPECT_NEAR(RadToDeg(m.phi_rad), RadToDeg(s.phi_rad), 0.05 + 1e-9) << set;
    EXPECT_NEAR(RadToDeg(m.delta_rad), RadToDeg(s.delta_rad), 0.05 + 1e-9) << set;
    EXPECT_NEAR(RadToDeg(m.r_rad_s) * 60, RadToDeg(s.rot_rad_s) * 60, 0.05 + 1e-9) << set;
    EXPECT_NEAR(m.speed_mps * kKnotsPerMps, s.u_mps * kKnotsPerMps, 0.005 + 1e-9) << set;
    EXPECT_TRUE(std::isnan(m.p_rad_s) && std::isnan(m.fin_force_n));
  }
  // A faulted twin's sentences are all not valid: nothing is taken from them.
  core::TelemetrySample f = RandomSample(rng);
  f.status = core::TwinStatus::kFaulted;
  const ParsedMeasurements p = Nmea(NmeaSentenceSet(f, 0), 5);
  EXPECT_TRUE(p.items.empty());
  std::set<std::string> reasons;
  for (const MeasurementRejection& r : p.rejected) reasons.insert(r.reason);
  EXPECT_EQ(reasons, (std::set<std::string>{"invalid_status", "malformed"}));
  EXPECT_EQ(p.rejected.size(), 6u);  // HDT, THS, ROT, RSA, XDR, VHW
}

// ---------------------------------------------------------------- Signal K

ParsedMeasurements SignalK(const std::string& delta, double stamp = 50) {
  return Ok(ParseSignalKMeasurements(json::parse(delta), stamp));
}

TEST(MeasurementsSignalK, PathsAreTheOutTablesWithTheirSigns) {
  for (const SignalKMeasurementPath& p : SignalKMeasurementPaths()) {
    EXPECT_TRUE(signalk::PathIndex(p.path).has_value()) << p.path;
    EXPECT_NE(FindMeasurementField(p.channel), nullptr) << p.channel;
  }
  const ParsedMeasurements p = SignalK(R"({"context": "vessels.urn:mrn:imo:mmsi:230000001",
    "updates": [{"timestamp": "2026-12-17T08:40:00.250Z", "$source": "nmea0183.GP",
      "values": [{"path": "navigation.attitude", "value": {"roll": -0.1, "pitch": 0.02, "yaw": 1}},
                 {"path": "navigation.headingTrue", "value": 3.5},
                 {"path": "navigation.rateOfTurn", "value": -0.01},
                 {"path": "shiptwin.rollRate", "value": 0.05},
                 {"path": "steering.rudderAngle", "value": 0.2},
                 {"path": "navigation.speedThroughWater", "value": 6.5},
                 {"path": "shiptwin.fins.force", "value": -2500},
                 {"path": "environment.wind.speedApparent", "value": 8},
                 {"path": "navigation.position", "value": {"latitude": 50, "longitude": 1}}]},
     {"values": [{"path": "shiptwin.fins.angle", "value": 0.3}]}]})",
                                       77.5);
  EXPECT_EQ(p.context, "vessels.urn:mrn:imo:mmsi:230000001");
  EXPECT_TRUE(p.rejected.empty());
  EXPECT_EQ(p.ignored, 2u);
  ASSERT_EQ(p.items.size(), 2u);
  const core::Measurement& m = p.items[0].m;
  EXPECT_EQ(m.t_s, 1797496800.25);
  EXPECT_EQ(m.phi_rad, -0.1);
  EXPECT_EQ(m.psi_rad, 3.5);
  EXPECT_EQ(m.r_rad_s, -0.01);
  EXPECT_EQ(m.p_rad_s, 0.05);
  EXPECT_EQ(m.delta_rad, -0.2);  // rudder to starboard = -delta
  EXPECT_EQ(m.speed_mps, 6.5);
  EXPECT_EQ(m.fin_force_n, -2500);
  EXPECT_EQ(p.items[0].pointer, "/updates/0");
  EXPECT_EQ(p.items[1].m.t_s, 77.5);  // no timestamp: the stamp
  EXPECT_EQ(p.items[1].m.fin_angle_rad, 0.3);
  EXPECT_EQ(p.items[1].index, 1u);
  EXPECT_EQ(SignalK(R"({"updates": []})").context, "vessels.self");
}

TEST(MeasurementsSignalK, EveryValueReasonWithItsPointer) {
  struct Case {
    std::string value, reason, pointer;
  };
  const std::vector<Case> cases = {
      {"7", "not_an_object", "/updates/0/values/1"},
      {"null", "not_an_object", "/updates/0/values/1"},
      {R"({"value": 1})", "bad_type", "/updates/0/values/1/path"},
      {R"({"path": 5, "value": 1})", "bad_type", "/updates/0/values/1/path"},
      {R"({"path": "navigation.headingTrue", "value": "north"})", "bad_type",
       "/updates/0/values/1/value"},
      {R"({"path": "navigation.headingTrue", "value": [1]})", "bad_type",
       "/updates/0/values/1/value"},
      {R"({"path": "navigation.attitude", "value": 0.1})", "bad_type", "/updates/0/values/1/value"},
      {R"({"path": "navigation.attitude", "value": {"roll": "x"}})", "bad_type",
       "/updates/0/values/1/value/roll"},
      {R"({"path": "navigation.attitude", "value": {"roll": 1.1}})", "out_of_range",
       "/updates/0/values/1/value/roll"},
      {R"({"path": "navigation.headingTrue", "value": 13})", "out_of_range",
       "/updates/0/values/1/value"},
      {R"({"path": "navigation.rateOfTurn", "value": -0.6})", "out_of_range",
       "/updates/0/values/1/value"},
      {R"({"path": "steering.rudderAngle", "value": 0.8})", "out_of_range",
       "/updates/0/values/1/value"},
      {R"({"path": "navigation.speedThroughWater", "value": -1})", "out_of_range",
       "/updates/0/values/1/value"},
      {R"({"path": "shiptwin.fins.force", "value": 2e7})", "out_of_range",
       "/updates/0/values/1/value"},
      {R"({"path": "shiptwin.fins.angle", "value": 0.7})", "out_of_range",
       "/updates/0/values/1/value"},
      {R"({"path": "shiptwin.rollRate", "value": 1.6})", "out_of_range",
       "/updates/0/values/1/value"},
  };
  for (const Case& c : cases) {
    // A good value of another channel before and after.
    const bool attitude = c.value.find("attitude") != std::string::npos;
    const std::string before = attitude
                                   ? R"({"path": "navigation.headingTrue", "value": 0.1})"
                                   : R"({"path": "navigation.attitude", "value": {"roll": 0.1}})";
    const std::string delta = R"({"updates": [{"values": [)" + before + ", " + c.value +
                              R"(, {"path": "steering.rudderAngle", "value": 0.1}]}]})";
    const ParsedMeasurements p = SignalK(delta);
    ExpectOneRejection(p, c.reason, c.pointer, 0, c.value);
    // The other values of the update still make its item.
    ASSERT_EQ(p.items.size(), 1u) << c.value;
    EXPECT_EQ(attitude ? p.items[0].m.psi_rad : p.items[0].m.phi_rad, 0.1) << c.value;
    EXPECT_EQ(p.items[0].m.delta_rad, -0.1) << c.value;
  }
  // A path twice in one update: the later value is rejected, the first kept.
  for (const std::string& path :
       {std::string("navigation.headingTrue"), std::string("navigation.speedThroughWater"),
        std::string("shiptwin.fins.force")}) {
    const ParsedMeasurements p =
        SignalK(R"({"updates": [{"values": [{"path": ")" + path + R"(", "value": 1},
                 {"path": "navigation.rateOfTurn", "value": 0}, {"path": ")" +
                path + R"(", "value": 2}]}]})");
    ExpectOneRejection(p, "duplicate_channel", "/updates/0/values/2/value", 0, path);
    ASSERT_EQ(p.items.size(), 1u);
    EXPECT_EQ(FindMeasurementField(path == "navigation.headingTrue"         ? "psi_deg"
                                   : path == "navigation.speedThroughWater" ? "speed_mps"
                                                                            : "fin_force_n")
                  ->Of(p.items[0].m),
              1);
  }
  ExpectOneRejection(
      SignalK(R"({"updates": [{"values": [{"path": "navigation.attitude", "value": {"roll": 0.1}},
               {"path": "navigation.attitude", "value": {"roll": 0.2, "yaw": 1}}]}]})"),
      "duplicate_channel", "/updates/0/values/1/value/roll", 0, "attitude twice");
}

TEST(MeasurementsSignalK, UpdateReasonsAndWholeDeltaProblems) {
  const auto one = [](const std::string& update) {
    return SignalK(
        R"({"updates": [{"values": [{"path": "navigation.headingTrue", "value": 1}]}, )" + update +
        "]}");
  };
  struct Case {
    std::string update, reason, pointer;
  };
  const std::vector<Case> cases = {
      {"3", "not_an_object", "/updates/1"},
      {"[]", "not_an_object", "/updates/1"},
      {R"({"timestamp": 5, "values": []})", "bad_type", "/updates/1/timestamp"},
      {R"({"values": {}})", "bad_type", "/updates/1/values"},
      {R"({"values": "x"})", "bad_type", "/updates/1/values"},
  };
  for (const Case& c : cases) {
    const ParsedMeasurements p = one(c.update);
    ExpectOneRejection(p, c.reason, c.pointer, 1, c.update);
    EXPECT_EQ(p.items.size(), 1u);
  }
  for (const std::string ts :
       {"2026-12-17 08:40:00Z", "2026-12-17T08:40:00", "2026-12-17T08:40:00+00:00",
        "2026-12-17T08:40:00.Z", "2026-12-17T08:40Z", "2026-13-01T00:00:00Z",
        "2026-02-29T00:00:00Z", "2026-04-31T00:00:00Z", "2026-12-17T24:00:00Z",
        "2026-12-17T08:60:00Z", "2026-12-17T08:40:60Z", "2026-12-00T08:40:00Z",
        "2026-12-17T08:40:00.1234567890Z", "2026-12-17t08:40:00z", "+2026-12-17T08:40:00Z",
        "2026-1a-17T08:40:00Z", ""}) {
    const ParsedMeasurements p =
        one(R"({"timestamp": ")" + ts +
            R"(", "values": [{"path": "navigation.headingTrue", "value": 2}]})");
    ExpectOneRejection(p, "bad_timestamp", "/updates/1/timestamp", 1, ts);
    ASSERT_EQ(p.items.size(), 1u);  // the good update is kept
    EXPECT_EQ(p.items[0].m.psi_rad, 1);
  }
  // A timestamp before the Unix epoch is a real time but outside t_s's range.
  ExpectOneRejection(one(R"({"timestamp": "1969-12-31T23:59:59Z", "values": []})"), "out_of_range",
                     "/updates/1/timestamp", 1, "1969");
  // An update with no channel read is no item and no rejection (a client sends many paths).
  const ParsedMeasurements quiet = SignalK(
      R"({"updates": [{"values": [{"path": "navigation.position", "value": {}},
                                  {"path": "a.b", "value": null},
                                  {"path": "navigation.headingTrue", "value": null},
                                  {"path": "navigation.attitude", "value": {"pitch": 0.1}},
                                  {"path": "navigation.rateOfTurn"}]},
                      {"meta": [{"path": "navigation.headingTrue", "value": {}}]}]})");
  EXPECT_TRUE(quiet.items.empty());
  EXPECT_TRUE(quiet.rejected.empty());
  EXPECT_EQ(quiet.ignored, 5u);

  ExpectProblem(ParseSignalKMeasurements(json::array(), 1), 400, "", "array");
  ExpectProblem(ParseSignalKMeasurements(json(7), 1), 400, "", "number");
  ExpectProblem(ParseSignalKMeasurements(json::parse(R"({"context": 5, "updates": []})"), 1), 400,
                "/context", "context number");
  ExpectProblem(ParseSignalKMeasurements(json::parse(R"({"context": "vessels.self"})"), 1), 422,
                "/updates", "no updates");
  ExpectProblem(ParseSignalKMeasurements(json::parse(R"({"updates": {}})"), 1), 400, "/updates",
                "updates object");
  json many = {{"updates", json::array()}};
  for (size_t i = 0; i <= kMaxSignalKUpdates; ++i) many["updates"].push_back(json::object());
  ExpectProblem(ParseSignalKMeasurements(many, 1), 413, "/updates", "updates over the limit");
  json wide = {
      {"updates", json::array({{{"values", json::array()}}, {{"values", json::array()}}})}};
  for (size_t i = 0; i <= kMaxSignalKValues / 2; ++i) {
    for (int k = 0; k < 2; ++k) wide["updates"][k]["values"].push_back(json::object());
  }
  ExpectProblem(ParseSignalKMeasurements(wide, 1), 413, "/updates", "values over the limit");
}

TEST(MeasurementsSignalK, UtcTimestamps) {
  EXPECT_EQ(ParseUtcTimestamp("1970-01-01T00:00:00Z"), 0);
  EXPECT_EQ(ParseUtcTimestamp("1970-01-02T00:00:01Z"), 86401);
  EXPECT_EQ(ParseUtcTimestamp("2000-03-01T00:00:00Z"), 951868800);
  EXPECT_EQ(ParseUtcTimestamp("2024-02-29T12:00:00.5Z"), 1709208000.5);
  EXPECT_EQ(ParseUtcTimestamp("1969-12-31T23:59:59Z"), -1);
  EXPECT_NEAR(ParseUtcTimestamp("2026-12-17T08:40:00.123456789Z"), 1797496800.123456789, 1e-6);
  // What api/signalk.cpp writes reads back to its millisecond.
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int64_t> ns(0, int64_t{4'000'000'000} * 1'000'000'000);
  for (int i = 0; i < 2000; ++i) {
    const int64_t t = ns(rng);
    const double back = ParseUtcTimestamp(signalk::Timestamp(t));
    EXPECT_NEAR(back, static_cast<double>(t / 1'000'000) / 1000.0, 1e-6) << signalk::Timestamp(t);
  }
}

TEST(MeasurementsSignalK, WhatApiSignalKSendsReadsBackExactly) {
  std::mt19937_64 rng(99);
  const core::TwinConfig config;
  for (int trial = 0; trial < 200; ++trial) {
    core::TelemetrySample s = RandomSample(rng);
    s.p_rad_s = DegToRad(80 * std::uniform_real_distribution<double>(-1, 1)(rng));
    s.fin_force_n = 1e6 * std::uniform_real_distribution<double>(-1, 1)(rng);
    s.fin_angle_rad = DegToRad(30 * std::uniform_real_distribution<double>(-1, 1)(rng));
    const int64_t wall = 1'797'410'400'123'000'000 + trial * 100'000'000LL;
    const signalk::VesselInput in{"demo", "Demo", s, config, wall};
    const std::string text = signalk::DeltaJson(in);
    const ParsedMeasurements p = SignalK(text, 1);
    ASSERT_TRUE(p.rejected.empty()) << text << p.rejected.front().detail;
    ASSERT_EQ(p.items.size(), 1u) << text;
    EXPECT_EQ(p.context, signalk::VesselContext("demo"));
    const core::Measurement& m = p.items[0].m;
    EXPECT_NEAR(m.t_s, static_cast<double>(wall / 1'000'000) / 1000.0, 1e-6);
    EXPECT_EQ(m.phi_rad, s.phi_rad);
    EXPECT_LE(AngleDiffDeg(m.psi_rad, s.psi_rad), 1e-9);
    EXPECT_EQ(m.r_rad_s, s.rot_rad_s);
    EXPECT_EQ(m.p_rad_s, s.p_rad_s);
    EXPECT_EQ(m.delta_rad, s.delta_rad);
    EXPECT_EQ(m.speed_mps, s.u_mps);
    EXPECT_EQ(m.fin_force_n, s.fin_force_n);  // the force, not the angle derived from it
    EXPECT_TRUE(std::isnan(m.fin_angle_rad));
  }
}

}  // namespace
}  // namespace shiptwin::api
