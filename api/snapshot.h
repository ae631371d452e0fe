// Snapshot codec (docs/api.md "Snapshots"): every twin's identity, configuration and whole
// core::TwinState in one file, so that core::Twin::FromState() on a decoded record continues
// with the same future, bit for bit.
//
// Framing, integers little-endian:
//   header (28 bytes): magic "STWSNAP\x1a" (8) | u32 schema version | u32 record count |
//                      i64 created_unix_ns | u32 CRC-32 of the preceding 24 bytes
//   records, each:     u32 marker "TWRC" | u32 payload length | u32 CRC-32 of the payload | payload
// CRC-32 is the ISO-HDLC / zlib one (reflected polynomial 0xEDB88320).
//
// Schema 2 (written) payload, self-describing JSON:
//   {"id", "name", "id_given", "name_given", "seed_given",
//    "config": the wire configuration without id and name (ConfigJson: degrees, every field;
//              read back by ParseTwinSpec, so a field an older build did not write defaults),
//    "state": core::TwinState by the names its Visit declares (x by kTwinStateNames, 2-vectors
//             as arrays, the engine as its EngineStateWords, the metrics tracker as its Contents),
//    "extras": the server's (an object) or null}
// Doubles are numbers that parse back to the same bits; NaN and infinities are the strings
// "inf", "-inf", "nan" (the positive quiet NaN) or "nan:<16 hex digits of the bits>". Vessel
// coefficients and integrator options are not stored: they are the build's model, chosen by
// model_variant. Schema 1 (the first release's binary layout) is read by a frozen reader.
//
// Decoding never throws and never gives up on the whole file for one bad record: a record whose
// frame, checksum or content is bad is reported (offset, twin id when readable, reason) and
// skipped, and the decoder resynchronises on the next record marker whose checksum verifies. A
// record naming a member this build does not know (a newer build's), lacking a state member, or
// holding what the engine cannot run (the configuration fails the wire validation; enums,
// metrics indices or sizes out of range) is refused. Another schema version: no twins, one
// problem.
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

// One framed schema-2 record of a twin: its identity (identity.config is not used), effective
// configuration and whole state; `extras` is what the server keeps besides (null = none).
std::string EncodeSnapshotRecord(const TwinSpec& identity, const core::Twin& twin,
                                 const nlohmann::json& extras = nullptr);
std::string EncodeSnapshotRecord(const TwinSpec& identity, const core::TwinConfig& config,
                                 const core::TwinState& state,
                                 const nlohmann::json& extras = nullptr);
// The file: header + the framed records as given (each from EncodeSnapshotRecord).
std::string EncodeSnapshot(std::span<const std::string> records, int64_t created_unix_ns);

struct DecodedRecord {
  TwinSpec spec;  // id, name, flags and the effective configuration at snapshot time
  core::TwinState state;
  nlohmann::json extras;  // null when the record had none
  uint64_t offset = 0;    // of the record's marker in the file
  // core::Twin::FromState(spec.config, state).
  core::Twin Restore() const;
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
