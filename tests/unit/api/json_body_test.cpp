// ParseJsonBody: size, depth, array, UTF-8, NaN/Infinity, duplicate keys, overflow (json_body.h).
#include "api/json_body.h"

#include <gtest/gtest.h>

#include <string>

namespace shiptwin::api {
namespace {

TEST(JsonBody, ParsesAnObject) {
  auto r = ParseJsonBody(R"({"a": [1, 2.5, "x"], "b": {"c": null}})");
  ASSERT_TRUE(r.ok()) << r.problem().detail;
  EXPECT_EQ(r.value()["a"][1], 2.5);
  EXPECT_TRUE(r.value()["b"]["c"].is_null());
}

TEST(JsonBody, BodyOverTheLimitIs413) {
  std::string body = "\"" + std::string(kMaxBodyBytes, 'x') + "\"";
  auto r = ParseJsonBody(body);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.problem().status, 413);
  // Exactly at the limit is fine.
  std::string at_limit = "\"" + std::string(kMaxBodyBytes - 2, 'x') + "\"";
  EXPECT_TRUE(ParseJsonBody(at_limit).ok());
}

TEST(JsonBody, MalformedIs400) {
  for (const char* bad : {"{not json", "", "{\"a\":1,}", "[1 2]", "{\"a\" 1}", "nul"}) {
    auto r = ParseJsonBody(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.problem().status, 400) << bad;
    EXPECT_FALSE(r.problem().errors.empty()) << bad;
  }
}

TEST(JsonBody, NanAndInfinityAreNotJson) {
  for (const char* bad : {R"({"x": NaN})", R"({"x": Infinity})", R"({"x": -Infinity})"}) {
    auto r = ParseJsonBody(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.problem().status, 400);
    EXPECT_EQ(r.problem().errors.at(0).pointer, "/x");
  }
}

TEST(JsonBody, OverflowingNumberIs422NamingTheField) {
  auto r = ParseJsonBody(R"({"sea": {"hs_m": 1e400}})");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.problem().status, 422);
  ASSERT_EQ(r.problem().errors.size(), 1u);
  EXPECT_EQ(r.problem().errors[0].pointer, "/sea/hs_m");
  auto arr = ParseJsonBody(R"({"events": [{"t_s": 1}, {"t_s": -1e999}]})");
  ASSERT_FALSE(arr.ok());
  EXPECT_EQ(arr.problem().errors.at(0).pointer, "/events/1/t_s");
}

TEST(JsonBody, InvalidUtf8Is400) {
  for (std::string bad : {std::string("{\"name\": \"\xC3\x28\"}"),          // bad continuation
                          std::string("{\"name\": \"\xC0\xAF\"}"),          // overlong
                          std::string("{\"name\": \"\xED\xA0\x80\"}"),      // surrogate
                          std::string("{\"name\": \"\xF4\x90\x80\x80\"}"),  // > U+10FFFF
                          std::string("{\"name\": \"\xE2\x82\"}")}) {       // truncated
    auto r = ParseJsonBody(bad);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.problem().status, 400);
  }
  EXPECT_TRUE(ParseJsonBody("{\"name\": \"\xC3\xA9\xE2\x82\xAC\xF0\x9F\x9A\xA2\"}").ok());
}

TEST(JsonBody, DepthLimit) {
  JsonBodyLimits limits;
  limits.max_depth = 4;
  EXPECT_TRUE(ParseJsonBody("[[[[1]]]]", limits).ok());
  auto r = ParseJsonBody("[[[[[1]]]]]", limits);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.problem().status, 400);
  EXPECT_EQ(r.problem().errors.at(0).pointer, "/0/0/0/0");
  // The default limit (32) stops a deeply nested body without recursion trouble.
  std::string deep(10000, '[');
  deep += std::string(10000, ']');
  EXPECT_EQ(ParseJsonBody(deep).problem().status, 400);
}

TEST(JsonBody, ArrayLengthLimit) {
  JsonBodyLimits limits;
  limits.max_array_length = 3;
  EXPECT_TRUE(ParseJsonBody(R"({"a": [1, 2, 3]})", limits).ok());
  auto r = ParseJsonBody(R"({"a": [1, 2, 3, 4]})", limits);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.problem().errors.at(0).pointer, "/a/3");
  EXPECT_FALSE(ParseJsonBody(R"({"a": [1, 2, 3, {}]})", limits).ok());
}

TEST(JsonBody, DuplicateKeysAre400) {
  auto r = ParseJsonBody(R"({"sea": {"hs_m": 1, "hs_m": 2}})");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.problem().status, 400);
  EXPECT_EQ(r.problem().errors.at(0).pointer, "/sea/hs_m");
}

TEST(JsonBody, PointerTokensAreEscaped) {
  EXPECT_EQ(JsonPointerAppend("/a", "b/c~d"), "/a/b~1c~0d");
  EXPECT_EQ(JsonPointerAppend("", size_t{7}), "/7");
}

TEST(JsonBody, Utf8Length) {
  EXPECT_EQ(Utf8Length("abc"), 3u);
  EXPECT_EQ(Utf8Length("\xC3\xA9t\xC3\xA9"), 3u);
}

TEST(Problem, JsonShape) {
  Problem p = MakeProblem(422, "2 invalid fields", {{"/a", "x"}, {"/b", "y"}});
  auto j = nlohmann::json::parse(ProblemJson(p));
  EXPECT_EQ(j["status"], 422);
  EXPECT_EQ(j["title"], "Unprocessable Content");
  EXPECT_TRUE(j["type"].get<std::string>().find("invalid-field") != std::string::npos);
  EXPECT_EQ(j["errors"].size(), 2u);
  EXPECT_EQ(j["errors"][1]["pointer"], "/b");
  // Invalid UTF-8 echoed from a request never throws.
  Problem bad = MakeProblem(422, "bad key \xC3\x28", {{"/\xC3\x28", "unknown field"}});
  EXPECT_NO_THROW(nlohmann::json::parse(ProblemJson(bad)));
}

TEST(Problem, CollectorStatus) {
  ProblemCollector c;
  c.ValueError("/a", "range");
  EXPECT_EQ(c.Build().status, 422);
  c.TypeError("/b", "type");
  EXPECT_EQ(c.Build().status, 400);
  EXPECT_EQ(c.Build().errors.size(), 2u);
}

}  // namespace
}  // namespace shiptwin::api
