// libFuzzer target: WebSocket client messages -> api::ParseClientOp.
//
// Checks, each a crash when broken: an accepted message satisfies the contract (known op, ids
// that match the id pattern, at most kMaxSubscribeTwins of them, hz in (0, 100], since_seq
// present for resume); a refused one is a 400 / 413 / 422 whose problem document is complete,
// names at least one field (except 413) and serialises to valid JSON whatever bytes came in.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "api/problem.h"
#include "api/stream_messages.h"
#include "api/twin_codec.h"
#include "api/views.h"

namespace {

using shiptwin::api::ClientOp;
using shiptwin::api::ClientOpKind;

[[noreturn]] void Fail(const char* what, std::string_view input) {
  std::fprintf(stderr, "fuzz_client_op: %s\ninput: %.*s\n", what,
               static_cast<int>(std::min<size_t>(input.size(), 500)), input.data());
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  const shiptwin::api::Result<ClientOp> r = shiptwin::api::ParseClientOp(in);
  if (r.ok()) {
    const ClientOp& op = r.value();
    if (op.twins.size() > shiptwin::api::kMaxSubscribeTwins) Fail("too many twins", in);
    for (const std::string& id : op.twins) {
      if (!shiptwin::api::IsValidTwinId(id)) Fail("invalid id accepted", in);
    }
    if (op.hz && !(*op.hz > 0 && *op.hz <= shiptwin::api::kMaxStreamHz)) Fail("bad hz", in);
    if (op.kind == ClientOpKind::kSetRate && !op.hz) Fail("set_rate without hz", in);
    if (op.kind == ClientOpKind::kResume && !op.since_seq) Fail("resume without since_seq", in);
    if (op.kind == ClientOpKind::kUnsubscribe && op.hz) Fail("unsubscribe with hz", in);

    return 0;
  }
  const shiptwin::api::Problem& p = r.problem();
  if (p.status != 400 && p.status != 413 && p.status != 422) Fail("unexpected status", in);
  if (p.status != 413 && p.errors.empty()) Fail("problem without a field", in);
  for (const auto& e : p.errors) {
    if (!e.pointer.empty() && e.pointer[0] != '/') Fail("pointer is not a JSON Pointer", in);
  }
  // The error message the server would send must be valid JSON, whatever the input was.
  const std::string text = shiptwin::api::ErrorMessageJson(p);
  if (!nlohmann::json::accept(text)) Fail("error message is not JSON", in);
  if (!nlohmann::json::accept(shiptwin::api::ProblemJson(p))) Fail("problem is not JSON", in);
  return 0;
}
