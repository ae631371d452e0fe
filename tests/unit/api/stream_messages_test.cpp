// WebSocket client messages (stream_messages.h).
#include "api/stream_messages.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

namespace shiptwin::api {
namespace {

bool Names(const Problem& p, const std::string& pointer) {
  return std::any_of(p.errors.begin(), p.errors.end(),
                     [&](const FieldProblem& e) { return e.pointer == pointer; });
}

TEST(StreamMessages, ValidOps) {
  auto s = ParseClientOp(R"({"op": "subscribe", "twins": ["a", "b-2"], "hz": 5})");
  ASSERT_TRUE(s.ok()) << ProblemJson(s.problem());
  EXPECT_EQ(s->kind, ClientOpKind::kSubscribe);
  EXPECT_EQ(s->twins, (std::vector<std::string>{"a", "b-2"}));
  EXPECT_EQ(*s->hz, 5);
  auto u = ParseClientOp(R"({"op": "unsubscribe", "twins": ["a"]})");
  ASSERT_TRUE(u.ok());
  EXPECT_EQ(u->kind, ClientOpKind::kUnsubscribe);
  auto r = ParseClientOp(R"({"op": "set_rate", "hz": 2.5})");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r->hz, 2.5);
  auto res = ParseClientOp(R"({"op": "resume", "since_seq": 120})");
  ASSERT_TRUE(res.ok());
  EXPECT_EQ(*res->since_seq, 120u);
  auto p = ParseClientOp(R"({"op": "ping"})");
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->kind, ClientOpKind::kPing);
}

// The measure op's envelope: the items array is handed on as sent, for the measurement
// parser (api/measurements.h), which names each item's problems under /items.
TEST(StreamMessages, MeasureOp) {
  auto m = ParseClientOp(
      R"({"op": "measure", "items": [{"t_s": 10.5, "phi_deg": 1.25}, {"t_s": 10.6}, 7]})");
  ASSERT_TRUE(m.ok()) << ProblemJson(m.problem());
  EXPECT_EQ(m->kind, ClientOpKind::kMeasure);
  EXPECT_STREQ(ToWire(m->kind), "measure");
  ASSERT_TRUE(m->items.is_array());
  ASSERT_EQ(m->items.size(), 3u);
  EXPECT_EQ(m->items[0]["phi_deg"], 1.25);
  EXPECT_EQ(m->items[2], 7);  // an item's own problems are the item parser's
  EXPECT_TRUE(m->twins.empty());
  // Other ops carry no items.
  EXPECT_TRUE(ParseClientOp(R"({"op": "ping"})")->items.is_null());
  // Up to the stream's message limit: ~16 KiB of items, within the array limit.
  std::string many = R"({"op": "measure", "items": [)";
  size_t n = 0;
  while (many.size() < kMaxStreamMessageBytes - 64) {
    if (n) many += ",";
    many += R"({"t_s": )" + std::to_string(n++) + R"(, "phi_deg": 0.5})";
  }
  many += "]}";
  auto big = ParseClientOp(many);
  ASSERT_TRUE(big.ok()) << ProblemJson(big.problem());
  EXPECT_EQ(big->items.size(), n);
  EXPECT_GT(n, 300u);
  // An unknown op names measure among the ops.
  auto unknown = ParseClientOp(R"({"op": "measures"})");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.problem().errors.at(0).detail.find("measure"), std::string::npos);
}

TEST(StreamMessages, Problems) {
  struct Bad {
    const char* text;
    int status;
    const char* pointer;
  } bad[] = {
      {R"({"op": "dance"})", 422, "/op"},
      {R"({"twins": []})", 422, "/op"},
      {R"({"op": 1})", 400, "/op"},
      {R"({"op": "set_rate"})", 422, "/hz"},
      {R"({"op": "set_rate", "hz": 0})", 422, "/hz"},
      {R"({"op": "set_rate", "hz": 101})", 422, "/hz"},
      {R"({"op": "set_rate", "hz": "5"})", 400, "/hz"},
      {R"({"op": "subscribe"})", 422, "/twins"},
      {R"({"op": "subscribe", "twins": "a"})", 400, "/twins"},
      {R"({"op": "subscribe", "twins": ["ok", "Not OK"]})", 422, "/twins/1"},
      {R"({"op": "subscribe", "twins": ["a"], "extra": 1})", 422, "/extra"},
      {R"({"op": "resume"})", 422, "/since_seq"},
      {R"({"op": "resume", "since_seq": -1})", 422, "/since_seq"},
      {R"({"op": "resume", "since_seq": 1.5})", 400, "/since_seq"},
      {R"({"op": "ping", "x": 1})", 422, "/x"},
      {R"({"op": "measure"})", 422, "/items"},
      {R"({"op": "measure", "items": []})", 422, "/items"},
      {R"({"op": "measure", "items": {"t_s": 1}})", 400, "/items"},
      {R"({"op": "measure", "items": "t_s=1"})", 400, "/items"},
      {R"({"op": "measure", "items": null})", 400, "/items"},
      {R"({"op": "measure", "items": [{"t_s": 1}], "twin": "a"})", 422, "/twin"},
      {R"([1])", 400, ""},
  };
  for (const Bad& b : bad) {
    auto r = ParseClientOp(b.text);
    ASSERT_FALSE(r.ok()) << b.text;
    EXPECT_EQ(r.problem().status, b.status) << b.text << " " << ProblemJson(r.problem());
    EXPECT_TRUE(Names(r.problem(), b.pointer)) << b.text << " " << ProblemJson(r.problem());
  }
  EXPECT_EQ(ParseClientOp("{oops").problem().status, 400);
  EXPECT_EQ(ParseClientOp(std::string(kMaxStreamMessageBytes + 1, ' ')).problem().status, 413);
}

}  // namespace
}  // namespace shiptwin::api
