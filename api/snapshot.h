// Snapshot codec (docs/api.md "Snapshots"): every twin's whole state — identity, the effective
// core::TwinConfig (vessel parameters and integrator options included), core::TwinState in full
// (time, tick, seq, the 16-state vector, held command and noise, last control output, bumpless
// transfer, the mt19937_64 engine, the metrics tracker's accumulators, wave direction, status,
// fault reason) and the server's extras — in one file, so that core::Twin::FromState() on the
// decoded record continues with the same future, bit for bit.
//
// File format, schema version 1, all integers little-endian:
//   header (28 bytes): magic "STWSNAP\x1a" (8) | u32 schema version | u32 record count |
//                      i64 created_unix_ns | u32 CRC-32 of the preceding 24 bytes
//   records, each:     u32 marker "TWRC" | u32 payload length | u32 CRC-32 of the payload |
//                      payload
// Doubles are their raw IEEE-754 bits (8 bytes), so they round-trip exactly; strings are a u32
// byte length + bytes; the engine is its standard text form (operator<<, exact by [rand.req.eng])
// stored as its u64 words. CRC-32 is the ISO-HDLC / zlib one (reflected polynomial 0xEDB88320,
// check value 0xCBF43926 for "123456789").
//
// Decoding never throws and never gives up on the whole file for one bad record: a record whose
// frame, checksum or content is bad is reported (offset, twin id when readable, reason) and
// skipped, and the decoder resynchronises on the next record marker whose checksum verifies, so
// the other twins still load. A decoded record is also checked for what the engine assumes (the
// configuration passes the wire validation of twin_codec.h; enums, metrics bucket indices and
// sizes in range), so a well-formed but impossible record is refused rather than restored.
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

inline constexpr uint32_t kSnapshotSchemaVersion = 1;
inline constexpr std::string_view kSnapshotMagic{"STWSNAP\x1a", 8};
inline constexpr uint32_t kSnapshotRecordMarker = 0x43525754;  // "TWRC" little-endian
inline constexpr size_t kSnapshotHeaderBytes = 28;
inline constexpr size_t kSnapshotRecordHeaderBytes = 12;
inline constexpr uint32_t kMaxSnapshotPayloadBytes = 16u << 20;  // one record
inline constexpr size_t kMaxSnapshotExtrasBytes = 8u << 20;      // the extras' JSON text

// CRC-32 (ISO-HDLC, as zlib's crc32): Crc32("123456789") == 0xCBF43926.
uint32_t Crc32(std::string_view bytes, uint32_t crc = 0);

// The engine as the words of its standard text form (operator<<, exact by [rand.req.eng]), and
// the engine those words describe (what operator>> reads from them; false when they are not a
// state this build's engine reads and prints back the same). When the engine object is laid out
// as exactly these words (libstdc++: 312 state words, then the index; checked once at first use)
// the words are copied, else printed and parsed. Exposed for tests.
std::vector<uint64_t> EngineStateWords(const std::mt19937_64& rng);
bool EngineFromStateWords(std::span<const uint64_t> words, std::mt19937_64& rng);

// One framed record (marker, length, checksum, payload) of a twin: its identity (id, name and
// the *_given flags; identity.config is not used), the twin's effective configuration and its
// whole state. `extras` is what the server keeps besides (a JSON object, e.g. the event counter
// and the event-log tail); null = none.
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
  // "record at byte 1234 (twin 'a1'): checksum mismatch"
  std::string Text() const;
};

struct SnapshotReadResult {
  bool header_ok = false;  // magic, version and header checksum all good
  uint32_t schema_version = 0;
  uint32_t records_declared = 0;
  int64_t created_unix_ns = 0;
  std::vector<DecodedRecord> twins;       // in file order; ids unique
  std::vector<SnapshotProblem> problems;  // every record (or header) that was not used
};

// Decodes a whole file. Wrong magic or an unknown schema version: no twins, one problem.
SnapshotReadResult DecodeSnapshot(std::string_view file_bytes);

// One record's payload (without its frame), with the same checks; exposed for tests and the
// fuzzer (which cannot forge checksums). The problem's detail says what is wrong.
Result<DecodedRecord> DecodeSnapshotPayload(std::string_view payload);

}  // namespace shiptwin::api
