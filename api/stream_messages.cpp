#include "api/stream_messages.h"

#include <cmath>
#include <string>

#include "api/json_body.h"
#include "api/twin_codec.h"

namespace shiptwin::api {

using nlohmann::json;

const char* ToWire(ClientOpKind kind) {
  switch (kind) {
    case ClientOpKind::kSubscribe:
      return "subscribe";
    case ClientOpKind::kUnsubscribe:
      return "unsubscribe";
    case ClientOpKind::kSetRate:
      return "set_rate";
    case ClientOpKind::kResume:
      return "resume";
    case ClientOpKind::kPing:
      return "ping";
    case ClientOpKind::kMeasure:
      return "measure";
  }
  return "ping";
}

namespace {

void CheckKeys(const json& msg, std::initializer_list<std::string_view> allowed,
               ProblemCollector& problems) {
  for (auto it = msg.begin(); it != msg.end(); ++it) {
    bool known = false;
    for (std::string_view a : allowed) known = known || a == it.key();
    if (!known) problems.ValueError(JsonPointerAppend("", it.key()), "unknown field");
  }
}

void ReadHz(const json& msg, bool required, ClientOp& op, ProblemCollector& problems) {
  auto hz = msg.find("hz");
  if (hz == msg.end()) {
    if (required) problems.ValueError("/hz", "required");
    return;
  }
  if (!hz->is_number()) {
    problems.TypeError("/hz", "must be a number, got " + std::string(hz->type_name()));
    return;
  }
  const double v = hz->get<double>();
  if (!(v > 0 && v <= kMaxStreamHz)) {
    problems.ValueError("/hz", "must be in (0, 100] Hz");
    return;
  }
  op.hz = v;
}

void ReadTwins(const json& msg, ClientOp& op, ProblemCollector& problems) {
  auto twins = msg.find("twins");
  if (twins == msg.end()) {
    problems.ValueError("/twins", "required");
    return;
  }
  if (!twins->is_array()) {
    problems.TypeError("/twins", "must be an array of twin ids");
    return;
  }
  if (twins->size() > kMaxSubscribeTwins) {
    problems.ValueError("/twins", "at most " + std::to_string(kMaxSubscribeTwins) + " ids");
    return;
  }
  for (size_t i = 0; i < twins->size(); ++i) {
    const json& t = (*twins)[i];
    const std::string at = JsonPointerAppend("/twins", i);
    if (!t.is_string()) {
      problems.TypeError(at, "must be a string");
    } else if (!IsValidTwinId(t.get_ref<const std::string&>())) {
      problems.ValueError(at, "must match ^[a-z0-9][a-z0-9-]{0,35}$");
    } else {
      op.twins.push_back(t.get<std::string>());
    }
  }
}

}  // namespace

Result<ClientOp> ParseClientOp(std::string_view text) {
  try {
    JsonBodyLimits limits;
    limits.max_bytes = kMaxStreamMessageBytes;
    limits.max_depth = 4;
    limits.max_array_length = kMaxSubscribeTwins;
    Result<json> parsed = ParseJsonBody(text, limits);
    if (!parsed.ok()) return std::move(parsed).problem();
    const json& msg = parsed.value();
    ProblemCollector problems;
    if (!msg.is_object()) {
      problems.TypeError("", "a message must be a JSON object");
      return problems.Build();
    }
    auto op_it = msg.find("op");
    if (op_it == msg.end()) {
      problems.ValueError("/op", "required");
      return problems.Build();
    }
    if (!op_it->is_string()) {
      problems.TypeError("/op", "must be a string");
      return problems.Build();
    }
    const std::string& name = op_it->get_ref<const std::string&>();
    ClientOp op;
    if (name == "subscribe") {
      op.kind = ClientOpKind::kSubscribe;
      CheckKeys(msg, {"op", "twins", "hz"}, problems);
      ReadTwins(msg, op, problems);
      ReadHz(msg, false, op, problems);
    } else if (name == "unsubscribe") {
      op.kind = ClientOpKind::kUnsubscribe;
      CheckKeys(msg, {"op", "twins"}, problems);
      ReadTwins(msg, op, problems);
    } else if (name == "set_rate") {
      op.kind = ClientOpKind::kSetRate;
      CheckKeys(msg, {"op", "hz", "twins"}, problems);
      ReadHz(msg, true, op, problems);
      if (msg.contains("twins")) ReadTwins(msg, op, problems);
    } else if (name == "resume") {
      op.kind = ClientOpKind::kResume;
      CheckKeys(msg, {"op", "since_seq", "twin"}, problems);
      auto s = msg.find("since_seq");
      if (s == msg.end()) {
        problems.ValueError("/since_seq", "required");
      } else if (!s->is_number_integer() ||
                 (s->is_number_integer() && !s->is_number_unsigned() && s->get<int64_t>() < 0)) {
        if (s->is_number_integer()) {
          problems.ValueError("/since_seq", "must be >= 0");
        } else {
          problems.TypeError("/since_seq", "must be a non-negative integer");
        }
      } else {
        op.since_seq = s->get<uint64_t>();
      }
      if (auto t = msg.find("twin"); t != msg.end()) {
        if (!t->is_string()) {
          problems.TypeError("/twin", "must be a string");
        } else if (!IsValidTwinId(t->get_ref<const std::string&>())) {
          problems.ValueError("/twin", "must match ^[a-z0-9][a-z0-9-]{0,35}$");
        } else {
          op.twins.push_back(t->get<std::string>());
        }
      }
    } else if (name == "ping") {
      op.kind = ClientOpKind::kPing;
      CheckKeys(msg, {"op"}, problems);
    } else if (name == "measure") {
      op.kind = ClientOpKind::kMeasure;
      CheckKeys(msg, {"op", "items"}, problems);
      auto items = msg.find("items");
      if (items == msg.end()) {
        problems.ValueError("/items", "required");
      } else if (!items->is_array()) {
        problems.TypeError("/items", "must be an array of measurement items, got " +
                                         std::string(items->type_name()));
      } else if (items->empty()) {
        problems.ValueError("/items", "must hold at least one item");
      } else {
        op.items = *items;
      }
    } else {
      problems.ValueError("/op",
                          "must be one of subscribe, unsubscribe, set_rate, resume, ping, measure");
    }
    if (!problems.empty()) return problems.Build();
    return op;
  } catch (const std::exception& e) {
    return MakeProblem(400, std::string("invalid message: ") + e.what());
  }
}

}  // namespace shiptwin::api
