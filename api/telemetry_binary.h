// The compact binary telemetry frame (docs/api.md "Binary telemetry frames"), sent instead of the
// JSON telemetry frame to stream clients that negotiate the WebSocket subprotocol
// `shiptwin.bin.v1` (RFC 6455 4.2.2, Sec-WebSocket-Protocol). Every other stream message (hello,
// event, gap, error, pong) stays JSON text, and so do client messages.
//
// Layout, little-endian, no implicit padding (H = 7 + L rounded up to a multiple of 8):
//   0      u8     magic 0x53 ('S')
//   1      u8     version 1
//   2      u8     type 1 (telemetry)
//   3      u8     status: 0 running, 1 paused, 2 faulted
//   4      u16    N, the number of float64 values at H + 16
//   6      u8     L, the twin id's length in bytes
//   7      L      the twin id (ASCII)
//   7 + L  ...    zero bytes up to H, so the 8-byte fields below are 8-byte aligned (a browser
//                 can view them as a Float64Array without copying)
//   H      u64    seq
//   H + 8  i64    tick_wall_unix_ns
//   H + 16 N x f64  the values of BinaryTelemetryFieldNames(), in that order, in the JSON
//                 frame's units (degrees in _deg fields); NaN/inf as IEEE values (JSON
//                 writes null)
// Total H + 16 + 8 N bytes: 192 for a 7-character id and N = 20 (the JSON frame is ~700).
// Version 1 is frozen: its 20 fields are a list of their own, not the telemetry sample's (which
// may grow); a frame with other fields is a new version and subprotocol token, negotiated the
// same way.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/twin.h"

namespace shiptwin::api {

// Subprotocol tokens a stream client may offer in Sec-WebSocket-Protocol.
inline constexpr std::string_view kStreamProtocolBinary = "shiptwin.bin.v1";
inline constexpr std::string_view kStreamProtocolJson = "shiptwin.json.v1";

// kSignalK: the Signal K delta (api/signalk.h) of the Signal K stream, which negotiates no
// subprotocol (server/signalk_session.h); kNmea: NMEA 0183 sentence sets (api/nmea.h), the
// streams of GET .../nmea and --nmea-port.
enum class StreamFormat : uint8_t { kJson, kBinary, kSignalK, kNmea };

struct StreamProtocolChoice {
  StreamFormat format = StreamFormat::kJson;
  // The token to answer in Sec-WebSocket-Protocol; empty when the client offered none of ours
  // (then the response carries no Sec-WebSocket-Protocol and the stream is JSON: RFC 6455 leaves
  // it to the client to go on or close).
  std::string_view selected;
};

// The first of our tokens among the offered ones, in the client's order of preference.
// `header_values` are the Sec-WebSocket-Protocol header lines of the upgrade request, each a
// comma-separated token list (optional whitespace around the commas). Tokens compare exactly.
StreamProtocolChoice NegotiateStreamProtocol(std::span<const std::string_view> header_values);

inline constexpr uint8_t kBinaryFrameMagic = 0x53;  // 'S'
inline constexpr uint8_t kBinaryFrameVersion = 1;
inline constexpr uint8_t kBinaryFrameTypeTelemetry = 1;
inline constexpr size_t kBinaryFrameMaxIdBytes = 255;

// The names of a version-1 frame's float64 values, in order (JSON telemetry field names).
inline constexpr size_t kBinaryV1FieldCount = 20;
std::span<const std::string_view> BinaryTelemetryFieldNames();

// Offset of seq (H above) and the frame's total size for an id of `id_bytes` and N values.
size_t BinaryFrameSeqOffset(size_t id_bytes);
size_t BinaryFrameSize(size_t id_bytes, size_t field_count);

// 0 running, 1 paused, 2 faulted.
uint8_t BinaryStatusCode(core::TwinStatus status);

// Appends one frame. Twin ids are at most 36 bytes (IsValidTwinId); an id over
// kBinaryFrameMaxIdBytes cannot be framed and is a broken invariant (abort).
void AppendTelemetryFrameBinary(std::string& out, std::string_view twin_id,
                                const core::TelemetrySample& sample, int64_t tick_wall_unix_ns);
std::string TelemetryFrameBinary(std::string_view twin_id, const core::TelemetrySample& sample,
                                 int64_t tick_wall_unix_ns);

struct BinaryTelemetryFrame {
  uint8_t status = 0;  // BinaryStatusCode
  std::string twin;
  uint64_t seq = 0;
  int64_t tick_wall_unix_ns = 0;
  std::vector<double> values;  // BinaryTelemetryFieldNames() order
};

// Parses one frame; nullopt (with the reason in `error` when given) unless `bytes` is exactly
// one well-formed version-1 telemetry frame (magic, version, type, status 0-2, N = 20, zero
// padding, total length H + 16 + 8 N).
std::optional<BinaryTelemetryFrame> DecodeTelemetryFrameBinary(std::string_view bytes,
                                                               std::string* error = nullptr);

}  // namespace shiptwin::api
