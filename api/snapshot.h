// Snapshot codec (docs/api.md "Snapshots"): every twin's identity, configuration and whole
// core::TwinState in one file, so that core::Twin::FromState() on a decoded record continues
// with the same future, bit for bit.
//
// Framing (integers little-endian, CRC-32 as zlib's):
//   header (28 bytes): magic "STWSNAP\x1a" (8) | u32 schema version | u32 record count |
//                      i64 created_unix_ns | u32 CRC-32 of the preceding 24 bytes
//   records, each:     u32 marker "TWRC" | u32 payload length | u32 CRC-32 of the payload | payload
//
// Schema 2 (written): the payload is one JSON object naming every value (docs/api.md
// "Snapshots"): the identity, the wire configuration (ConfigJson, read back by ParseTwinSpec, so
// a field an older file lacks takes its default; vessel coefficients and integrator options are
// the build's model, not stored), core::TwinState by the names its Visit declares, the extras.
// Doubles parse back to the same bits; NaN and infinities are strings ("nan", "nan:<hex bits>",
// "inf", "-inf"). Schema 1 (the first release's binary layout) is read by a frozen reader.
//
// Decoding never throws nor gives up on a file for one bad record: a record whose frame,
// checksum or content is bad is reported (offset, twin id when readable, reason) and skipped,
// and decoding resynchronises on the next marker whose checksum verifies. Refused: a member this
// build does not know (a newer build's), a missing state member, what the engine cannot run
// (wire validation of the configuration, enums, metrics indices, sizes). Another schema version:
// no twins, one problem.
#pragma once

#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/problem.h"
#include "api/twin_codec.h"
#include "core/twin.h"

namespace shiptwin::api {

inline constexpr uint32_t kSnapshotSchemaVersion = 2;
inline constexpr std::string_view kSnapshotMagic{"STWSNAP\x1a", 8};
inline constexpr uint32_t kSnapshotRecordMarker = 0x43525754;  // "TWRC" little-endian
inline constexpr size_t kSnapshotHeaderBytes = 28;
inline constexpr size_t kSnapshotRecordHeaderBytes = 12;
inline constexpr uint32_t kMaxSnapshotPayloadBytes = 16u << 20;

// CRC-32 (ISO-HDLC, as zlib's crc32): Crc32("123456789") == 0xCBF43926.
uint32_t Crc32(std::string_view bytes, uint32_t crc = 0);

// The engine as the words of its standard text form (operator<<, exact by [rand.req.eng]), and
// back (false when they are not a state this build's engine reads and prints back the same);
// copied when the engine object is exactly these words (libstdc++, checked once).
std::vector<uint64_t> EngineStateWords(const std::mt19937_64& rng);
bool EngineFromStateWords(std::span<const uint64_t> words, std::mt19937_64& rng);

// One framed schema-2 record of a twin: its identity, effective
// configuration and whole state; `extras` is what the server keeps besides (null = none).
std::string EncodeSnapshotRecord(const TwinIdentity& identity, const core::Twin& twin,
                                 const nlohmann::json& extras = nullptr);
std::string EncodeSnapshotRecord(const TwinIdentity& identity, const core::TwinConfig& config,
                                 const core::TwinState& state,
                                 const nlohmann::json& extras = nullptr);
// The file: header + the framed records as given (each from EncodeSnapshotRecord).
std::string EncodeSnapshot(std::span<const std::string> records, int64_t created_unix_ns);

struct DecodedRecord {
  TwinSpec spec;  // id, name, flags and the effective configuration at snapshot time
  core::TwinState state;
  nlohmann::json extras;       // null when the record had none
  uint64_t offset = 0;         // of the record's marker in the file
  core::Twin Restore() const;  // core::Twin::FromState(spec.config, state)
};

struct SnapshotProblem {
  uint64_t offset = 0;
  std::string twin_id;  // "" when it could not be read
  std::string reason;
  std::string Text() const;  // "byte 1234 (twin 'a1'): checksum mismatch ..."
};

struct SnapshotReadResult {
  bool header_ok = false;  // magic, version and header checksum all good
  uint32_t schema_version = 0;
  uint32_t records_declared = 0;
  int64_t created_unix_ns = 0;
  std::vector<DecodedRecord> twins;       // in file order; ids unique
  std::vector<SnapshotProblem> problems;  // every record (or header) that was not used
};

// Decodes a whole file of schema 1 or 2.
SnapshotReadResult DecodeSnapshot(std::string_view file_bytes);

// One record's payload (without its frame), with the same checks; exposed for tests and the
// fuzzer (which cannot forge checksums).
Result<DecodedRecord> DecodeSnapshotPayload(std::string_view payload,
                                            uint32_t schema_version = kSnapshotSchemaVersion);

// The frozen schema-1 reader (api/snapshot_v1.cpp), before DecodeSnapshotPayload's checks; `id`
// gets the twin id when it is readable.
Result<DecodedRecord> ReadSnapshotPayloadV1(std::string_view payload, std::string* id);

}  // namespace shiptwin::api
