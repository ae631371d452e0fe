#include "api/telemetry_binary.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cstdlib>

#include "api/views.h"

namespace shiptwin::api {

namespace {

constexpr size_t kFixedHeaderBytes = 7;  // magic, version, type, status, N (u16), L

bool IsTokenSpace(char c) { return c == ' ' || c == '\t'; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsTokenSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsTokenSpace(s.back())) s.remove_suffix(1);
  return s;
}

// Little-endian, byte by byte: the same bytes on any host.
void PutLe(char* p, uint64_t v, size_t bytes) {
  for (size_t i = 0; i < bytes; ++i) p[i] = static_cast<char>(static_cast<uint8_t>(v >> (8 * i)));
}

uint64_t GetLe(const char* p, size_t bytes) {
  uint64_t v = 0;
  for (size_t i = 0; i < bytes; ++i) {
    v |= static_cast<uint64_t>(static_cast<uint8_t>(p[i])) << (8 * i);
  }
  return v;
}

std::optional<BinaryTelemetryFrame> Fail(std::string* error, std::string reason) {
  if (error) *error = std::move(reason);
  return std::nullopt;
}

}  // namespace

StreamProtocolChoice NegotiateStreamProtocol(std::span<const std::string_view> header_values) {
  for (std::string_view line : header_values) {
    while (!line.empty()) {
      const size_t comma = line.find(',');
      const std::string_view token = Trim(line.substr(0, comma));
      line = comma == std::string_view::npos ? std::string_view{} : line.substr(comma + 1);
      if (token == kStreamProtocolBinary) return {StreamFormat::kBinary, kStreamProtocolBinary};
      if (token == kStreamProtocolJson) return {StreamFormat::kJson, kStreamProtocolJson};
    }
  }
  return {};
}

std::span<const std::string_view> BinaryTelemetryFieldNames() {
  static constexpr std::string_view kV1[kBinaryV1FieldCount] = {
      "t_s",         "phi_deg",       "p_deg_s",        "psi_deg",      "r_deg_s",
      "v_mps",       "psi_d_deg",     "delta_cmd_deg",  "delta_deg",    "fin_force_cmd_n",
      "fin_force_n", "fin_angle_deg", "w_rudder_deg",   "w_fin_n",      "s1",
      "s2",          "eta",           "phi_shadow_deg", "rsr_roll_pct", "rsr_roll_rate_pct"};
  return kV1;
}

size_t BinaryFrameSeqOffset(size_t id_bytes) { return (kFixedHeaderBytes + id_bytes + 7) / 8 * 8; }

size_t BinaryFrameSize(size_t id_bytes, size_t field_count) {
  return BinaryFrameSeqOffset(id_bytes) + 16 + 8 * field_count;
}

uint8_t BinaryStatusCode(core::TwinStatus status) {
  switch (status) {
    case core::TwinStatus::kRunning:
      return 0;
    case core::TwinStatus::kPaused:
      return 1;
    case core::TwinStatus::kFaulted:
      return 2;
  }
  return 0;
}

void AppendTelemetryFrameBinary(std::string& out, std::string_view twin_id,
                                const core::TelemetrySample& sample, int64_t tick_wall_unix_ns) {
  if (twin_id.size() > kBinaryFrameMaxIdBytes) std::abort();  // ids are <= 36 bytes
  // Where each v1 value sits among the sample's numeric fields (a v1 name the sample lost is a
  // broken invariant: abort).
  static const std::array<size_t, kBinaryV1FieldCount> index = [] {
    std::array<size_t, kBinaryV1FieldCount> at{};
    const auto names = TelemetryNumericFieldNames();
    for (size_t i = 0; i < at.size(); ++i) {
      at[i] = static_cast<size_t>(
          std::find(names.begin(), names.end(), BinaryTelemetryFieldNames()[i]) - names.begin());
      if (at[i] == names.size()) std::abort();
    }
    return at;
  }();
  const std::array<double, kTelemetryNumericFieldCount> all = TelemetryNumericValues(sample);
  const size_t begin = out.size();
  const size_t h = BinaryFrameSeqOffset(twin_id.size());
  out.resize(begin + BinaryFrameSize(twin_id.size(), kBinaryV1FieldCount), '\0');  // padding 0
  char* p = out.data() + begin;
  p[0] = static_cast<char>(kBinaryFrameMagic);
  p[1] = static_cast<char>(kBinaryFrameVersion);
  p[2] = static_cast<char>(kBinaryFrameTypeTelemetry);
  p[3] = static_cast<char>(BinaryStatusCode(sample.status));
  PutLe(p + 4, kBinaryV1FieldCount, 2);
  p[6] = static_cast<char>(static_cast<uint8_t>(twin_id.size()));
  twin_id.copy(p + kFixedHeaderBytes, twin_id.size());
  PutLe(p + h, sample.seq, 8);
  PutLe(p + h + 8, static_cast<uint64_t>(tick_wall_unix_ns), 8);
  for (size_t i = 0; i < kBinaryV1FieldCount; ++i) {
    PutLe(p + h + 16 + 8 * i, std::bit_cast<uint64_t>(all[index[i]]), 8);
  }
}

std::string TelemetryFrameBinary(std::string_view twin_id, const core::TelemetrySample& sample,
                                 int64_t tick_wall_unix_ns) {
  std::string out;
  AppendTelemetryFrameBinary(out, twin_id, sample, tick_wall_unix_ns);
  return out;
}

std::optional<BinaryTelemetryFrame> DecodeTelemetryFrameBinary(std::string_view bytes,
                                                               std::string* error) {
  if (bytes.size() < kFixedHeaderBytes) return Fail(error, "shorter than the 7-byte header");
  const char* p = bytes.data();
  if (static_cast<uint8_t>(p[0]) != kBinaryFrameMagic) return Fail(error, "bad magic");
  if (static_cast<uint8_t>(p[1]) != kBinaryFrameVersion) return Fail(error, "unknown version");
  if (static_cast<uint8_t>(p[2]) != kBinaryFrameTypeTelemetry) return Fail(error, "unknown type");
  BinaryTelemetryFrame frame;
  frame.status = static_cast<uint8_t>(p[3]);
  if (frame.status > 2) return Fail(error, "unknown status");
  const size_t n = static_cast<size_t>(GetLe(p + 4, 2));
  const size_t id_bytes = static_cast<uint8_t>(p[6]);
  if (n != kBinaryV1FieldCount) return Fail(error, "N is not 20");
  if (bytes.size() != BinaryFrameSize(id_bytes, n)) {
    return Fail(error, "length " + std::to_string(bytes.size()) + " is not " +
                           std::to_string(BinaryFrameSize(id_bytes, n)) + " (id length and N)");
  }
  const size_t h = BinaryFrameSeqOffset(id_bytes);
  for (size_t i = kFixedHeaderBytes + id_bytes; i < h; ++i) {
    if (p[i] != '\0') return Fail(error, "non-zero padding");
  }
  frame.twin.assign(p + kFixedHeaderBytes, id_bytes);
  frame.seq = GetLe(p + h, 8);
  frame.tick_wall_unix_ns = static_cast<int64_t>(GetLe(p + h + 8, 8));
  frame.values.resize(n);
  for (size_t i = 0; i < n; ++i)
    frame.values[i] = std::bit_cast<double>(GetLe(p + h + 16 + 8 * i, 8));
  return frame;
}

}  // namespace shiptwin::api
