// server/logging and request ids: JSON lines parse and carry the fields, text lines quote what
// needs quoting, levels filter, and X-Request-Id is echoed only when well-formed.
#include "server/logging.h"

#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/http_session.h"

namespace shiptwin::server {
namespace {

TEST(Logging, JsonLinesCarryTheFields) {
  std::ostringstream out;
  Logger log(LogLevel::kInfo, LogFormat::kJson, out);
  log.Info("request", {{"request_id", "abc"},
                       {"status", 200},
                       {"duration_ms", 1.5},
                       {"peer", "quote\"and\nnewline"}});
  const std::string line = out.str();
  ASSERT_EQ(line.back(), '\n');
  const auto j = nlohmann::json::parse(line);
  EXPECT_EQ(j["level"], "info");
  EXPECT_EQ(j["msg"], "request");
  EXPECT_EQ(j["request_id"], "abc");
  EXPECT_EQ(j["status"], 200);
  EXPECT_EQ(j["duration_ms"], 1.5);
  EXPECT_EQ(j["peer"], "quote\"and\nnewline");
  EXPECT_EQ(j["ts"].get<std::string>().size(), 24u);  // 2026-12-14T18:00:00.123Z
}

TEST(Logging, TextLinesAndLevels) {
  std::ostringstream out;
  Logger log(LogLevel::kWarn, LogFormat::kText, out);
  log.Info("hidden");
  log.Debug("hidden");
  EXPECT_TRUE(out.str().empty());
  log.Warn("accept failed", {{"error", "too many open files"}, {"n", 3}});
  EXPECT_NE(out.str().find(" WARN accept failed error=\"too many open files\" n=3\n"),
            std::string::npos)
      << out.str();
  EXPECT_EQ(Rfc3339(0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(Rfc3339(1'700'000'000'123'456'789), "2023-11-14T22:13:20.123Z");
}

TEST(RequestId, EchoedWhenWellFormedElseMade) {
  EXPECT_EQ(ResolveRequestId("abc-123_x.y:z"), "abc-123_x.y:z");
  for (std::string bad : {std::string(""), std::string("has space"), std::string(129, 'a'),
                          std::string("semi;colon"), std::string("new\nline")}) {
    const std::string made = ResolveRequestId(bad);
    EXPECT_EQ(made.size(), 32u) << bad;
    EXPECT_EQ(made.find_first_not_of("0123456789abcdef"), std::string::npos);
  }
  EXPECT_NE(ResolveRequestId(""), ResolveRequestId(""));
}

}  // namespace
}  // namespace shiptwin::server
