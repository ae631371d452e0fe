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
