// libFuzzer target: the snapshot decoder (docs/api.md "Snapshots").
//
// Every input is decoded twice: as a whole file (DecodeSnapshot: header, framing, checksums,
// resynchronisation) and as one record payload of each schema (DecodeSnapshotPayload: the
// schema-2 JSON reader and the frozen schema-1 reader), which the fuzzer can reach without
// forging CRC-32s. Every record that decodes is then
//   - re-encoded and decoded again: the second encoding must equal the first byte for byte;
//   - restored (core::Twin::FromState) and stepped, with its telemetry frame and twin view
//     written: a record the decoder accepts must be one the engine can run (under UBSan).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "api/snapshot.h"
#include "api/views.h"

namespace {

[[noreturn]] void Fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_snapshot: %s %s\n", what, detail.c_str());
  std::abort();
}

void Exercise(const shiptwin::api::DecodedRecord& rec) {
  using shiptwin::api::EncodeSnapshotRecord;
  const std::string once = EncodeSnapshotRecord(rec.spec, rec.spec.config, rec.state, rec.extras);
  auto again = shiptwin::api::DecodeSnapshotPayload(
      std::string_view(once).substr(shiptwin::api::kSnapshotRecordHeaderBytes));
  if (!again.ok()) Fail("a re-encoded record does not decode:", again.problem().detail);
  const std::string twice =
      EncodeSnapshotRecord(again->spec, again->spec.config, again->state, again->extras);
  if (once != twice) Fail("re-encoding is not stable for twin", rec.spec.id);

  shiptwin::core::Twin twin = rec.Restore();
  for (int i = 0; i < 3; ++i) twin.Step();
  const std::string frame = shiptwin::api::TelemetryFrameJson(rec.spec.id, twin.Telemetry(), 0);
  if (!nlohmann::json::accept(frame)) Fail("telemetry frame is not JSON for", rec.spec.id);
  const std::string view = shiptwin::api::TwinViewText(rec.spec, twin, true);
  if (!nlohmann::json::accept(view)) Fail("twin view is not JSON for", rec.spec.id);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  const shiptwin::api::SnapshotReadResult file = shiptwin::api::DecodeSnapshot(in);
  if (file.twins.empty() && file.problems.empty() && !in.empty() && file.records_declared != 0) {
    Fail("records announced, none read and nothing reported", "");
  }
  for (const auto& p : file.problems) {
    if (p.offset > size) Fail("problem offset beyond the file:", p.Text());
  }
  for (const auto& rec : file.twins) Exercise(rec);

  for (uint32_t schema : {1u, 2u}) {
    auto payload = shiptwin::api::DecodeSnapshotPayload(in, schema);
    if (payload.ok()) Exercise(payload.value());
  }
  return 0;
}
