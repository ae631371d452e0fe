// server/prometheus: text exposition (HELP/TYPE per family, cumulative buckets ending in +Inf,
// _sum/_count), label escaping, no per-twin labels, and the histogram quantile.
#include "server/prometheus.h"

#include <map>
#include <regex>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

namespace shiptwin::server {
namespace {

TEST(Prometheus, HistogramBucketsAndQuantile) {
  DurationHistogram h;
  for (int i = 0; i < 98; ++i) h.Observe(0.0002);  // (1e-4, 2.5e-4]
  h.Observe(0.003);                                // (2.5e-3, 5e-3]
  h.Observe(7.0);                                  // +Inf
  const auto s = h.Read();
  EXPECT_EQ(s.count, 100u);
  EXPECT_EQ(s.counts[4], 98u);
  EXPECT_EQ(s.counts.back(), 1u);
  EXPECT_NEAR(s.sum_s, 98 * 0.0002 + 0.003 + 7.0, 1e-9);
  const double p50 = HistogramQuantile(s, 0.5);
  EXPECT_GT(p50, 1e-4);
  EXPECT_LE(p50, 2.5e-4);
  const double p99 = HistogramQuantile(s, 0.99);
  EXPECT_GT(p99, 2.5e-3);
  EXPECT_LE(p99, 5e-3);
  EXPECT_EQ(HistogramQuantile(DurationHistogram::Snapshot{}, 0.99), 0.0);
  h.Observe(-1);  // clock oddities count as on time
  EXPECT_EQ(h.Read().counts[0], 1u);
}

TEST(Prometheus, RenderIsValidTextExposition) {
  ServerMetrics m;
  m.ticks_total = 1234;
  m.frames_sent_total = 10;
  m.frames_dropped_total = 2;
  m.http_connections = 3;
  m.tick_lateness.Observe(0.0001);
  m.tick_lateness.Observe(0.002);
  m.CountRequest("GET", "/api/v1/twins/{id}", 200);
  m.CountRequest("GET", "/api/v1/twins/{id}", 200);
  m.CountRequest("POST", "/api/v1/twins", 422);
  m.CountRequest("GET", "we\"ird\\route", 404);
  ScrapeFigures f;
  f.twins = {5, 1, 2};
  const std::string text = m.Render(f, true, "0.1.0");

  EXPECT_NE(text.find("shiptwin_twins{status=\"running\"} 5\n"), std::string::npos);
  EXPECT_NE(text.find("shiptwin_twins{status=\"faulted\"} 2\n"), std::string::npos);
  EXPECT_NE(text.find("shiptwin_ticks_total 1234\n"), std::string::npos);
  EXPECT_NE(text.find("shiptwin_stream_frames_dropped_total 2\n"), std::string::npos);
  EXPECT_NE(text.find("shiptwin_connections{kind=\"http\"} 3\n"), std::string::npos);
  EXPECT_NE(text.find("shiptwin_http_requests_total{method=\"GET\",route=\"/api/v1/twins/{id}\","
                      "code=\"200\"} 2\n"),
            std::string::npos);
  EXPECT_NE(text.find("route=\"we\\\"ird\\\\route\""), std::string::npos);
  EXPECT_NE(text.find("shiptwin_tick_lateness_seconds_bucket{le=\"+Inf\"} 2\n"), std::string::npos);
  EXPECT_NE(text.find("shiptwin_tick_lateness_seconds_count 2\n"), std::string::npos);
  EXPECT_EQ(m.RequestCount("POST", "/api/v1/twins", 422), 1u);

  // Every sample line belongs to a family announced by # HELP and # TYPE before it; buckets are
  // cumulative (non-decreasing); nothing is labelled per twin.
  std::istringstream in(text);
  std::string line;
  std::set<std::string> typed;
  std::map<std::string, double> last_bucket;
  const std::regex sample(R"(^([a-z_]+)(\{.*\})? (\S+)$)");
  while (std::getline(in, line)) {
    if (line.rfind("# TYPE ", 0) == 0) {
      typed.insert(line.substr(7, line.find(' ', 7) - 7));
      continue;
    }
    if (line.rfind("# HELP ", 0) == 0) continue;
    std::smatch mm;
    ASSERT_TRUE(std::regex_match(line, mm, sample)) << line;
    std::string family = mm[1];
    for (std::string suffix : {"_bucket", "_sum", "_count"}) {
      if (family.size() > suffix.size() &&
          family.compare(family.size() - suffix.size(), suffix.size(), suffix) == 0 &&
          typed.count(family.substr(0, family.size() - suffix.size()))) {
        family = family.substr(0, family.size() - suffix.size());
      }
    }
    EXPECT_TRUE(typed.count(family)) << "untyped sample " << line;
    EXPECT_EQ(line.find("twin="), std::string::npos) << line;
    if (std::string(mm[1]).find("_bucket") != std::string::npos) {
      const double v = std::stod(mm[3]);
      EXPECT_GE(v, last_bucket[mm[1]]) << line;
      last_bucket[mm[1]] = v;
    }
  }
  EXPECT_TRUE(typed.count("shiptwin_tick_lateness_seconds"));
  EXPECT_TRUE(typed.count("shiptwin_http_requests_total"));
}

}  // namespace
}  // namespace shiptwin::server
