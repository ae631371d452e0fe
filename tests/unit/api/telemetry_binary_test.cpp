// The binary telemetry frame (telemetry_binary.h, docs/api.md "Binary telemetry frames"): the
// bytes at their documented offsets against a buffer built by hand, a golden frame (version 1
// is frozen), a round trip bit for bit
// (NaN, inf and -0 included), the same numbers as the JSON frame, alignment for every id length,
// the decoder's refusals, and the subprotocol negotiation.
#include "api/telemetry_binary.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/units.h"
#include "api/views.h"
#include "tests/unit/api/telemetry_sample.h"

namespace shiptwin::api {
namespace {

// The documented order, restated as the oracle (docs/api.md's table lists the same names).
const std::vector<std::string> kDocumentedValues = {
    "t_s",         "phi_deg",       "p_deg_s",        "psi_deg",      "r_deg_s",
    "v_mps",       "psi_d_deg",     "delta_cmd_deg",  "delta_deg",    "fin_force_cmd_n",
    "fin_force_n", "fin_angle_deg", "w_rudder_deg",   "w_fin_n",      "s1",
    "s2",          "eta",           "phi_shadow_deg", "rsr_roll_pct", "rsr_roll_rate_pct"};

core::TelemetrySample Sample() { return test_fixture::TelemetrySampleWithEveryField(); }

constexpr int64_t kTickWall = 1700000000123456789;

std::string Bytes(std::initializer_list<int> bytes) {
  std::string out;
  for (int b : bytes) out.push_back(static_cast<char>(static_cast<uint8_t>(b)));
  return out;
}

// Little-endian bytes of a double, written independently of the encoder.
std::string DoubleLe(double v) {
  const auto bits = std::bit_cast<uint64_t>(v);
  std::string out;
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xFF));
  return out;
}

TEST(TelemetryBinary, ValuesAreTheDocumentedJsonFields) {
  const auto names = BinaryTelemetryFieldNames();
  EXPECT_EQ(std::vector<std::string>(names.begin(), names.end()), kDocumentedValues);
  // Each is a numeric field of the JSON frame (which may have more).
  const auto numeric = TelemetryNumericFieldNames();
  for (std::string_view n : names) {
    EXPECT_NE(std::find(numeric.begin(), numeric.end(), n), numeric.end()) << n;
  }
}

// Version 1 is frozen: one sample's frame, byte for byte (values computed independently, in
// Python's IEEE doubles: struct.pack("<BBBBHB", ...) + id + padding + "<Qq" + "<20d").
TEST(TelemetryBinary, GoldenFrame) {
  const std::string golden_hex =
      "530101011400076d792d7368697000002a0000000000000015cd853dfe9c9717"
      "00000000000029409401837b16eb1640a9670296ab55e23fb949179720117940"
      "753f6a56df55bdbf000000000000d03f00000000000024409401837b16eb0640"
      "a9670296ab55024000000000004ccd4000000000006ac8409401837b16eb2640"
      "753f6a56df55ad3f0000000000c872c0333333333333d33f9a9999999999d9bf"
      "fca9f1d24d62503f2e41a2dc503031400000000000e056400000000000105640";
  const std::string frame = TelemetryFrameBinary("my-ship", Sample(), kTickWall);
  std::string hex;
  for (char c : frame) {
    static constexpr char kHex[] = "0123456789abcdef";
    hex.push_back(kHex[static_cast<uint8_t>(c) >> 4]);
    hex.push_back(kHex[static_cast<uint8_t>(c) & 0xF]);
  }
  EXPECT_EQ(hex, golden_hex);
}

TEST(TelemetryBinary, BytesSitAtTheDocumentedOffsets) {
  const core::TelemetrySample s = Sample();
  const std::string frame = TelemetryFrameBinary("my-ship", s, kTickWall);
  // Header: 'S', version 1, type 1, status 1 (paused), N = 20 (u16 LE), L = 7, the id, then
  // 7 + 7 = 14 rounded up to 16 with two zero bytes.
  std::string want = Bytes(
      {0x53, 0x01, 0x01, 0x01, 0x14, 0x00, 0x07, 'm', 'y', '-', 's', 'h', 'i', 'p', 0x00, 0x00});
  want += Bytes({0x2a, 0, 0, 0, 0, 0, 0, 0});                       // 16: seq 42
  want += Bytes({0x15, 0xcd, 0x85, 0x3d, 0xfe, 0x9c, 0x97, 0x17});  // 24: tick wall
  want += Bytes({0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x29, 0x40});  // 32: t_s = 12.5
  // 40 ...: the other 19 values, each the number the JSON frame writes for it.
  const nlohmann::json j = nlohmann::json::parse(TelemetryFrameJson("my-ship", s, kTickWall));
  for (size_t i = 1; i < kDocumentedValues.size(); ++i) {
    want += DoubleLe(j.at(kDocumentedValues[i]).get<double>());
  }
  ASSERT_EQ(frame.size(), 192u);
  EXPECT_EQ(BinaryFrameSize(7, 20), 192u);
  EXPECT_EQ(BinaryFrameSeqOffset(7), 16u);
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(static_cast<uint8_t>(frame[i]), static_cast<uint8_t>(want[i])) << "offset " << i;
  }
  EXPECT_EQ(frame, want);
  // phi_deg at offset 40 is degrees: 0.1 rad.
  EXPECT_EQ(frame.substr(40, 8), DoubleLe(RadToDeg(0.1)));
}

TEST(TelemetryBinary, RoundTripIsBitForBitIncludingNonFiniteValues) {
  core::TelemetrySample s = Sample();
  s.status = core::TwinStatus::kFaulted;
  s.seq = 0xFEDCBA9876543210ull;
  s.phi_rad = std::numeric_limits<double>::quiet_NaN();
  s.eta = std::numeric_limits<double>::infinity();
  s.s1 = -std::numeric_limits<double>::infinity();
  s.s2 = -0.0;
  s.w_fin_n = std::numeric_limits<double>::denorm_min();
  s.fin_force_n = std::numeric_limits<double>::max();
  const std::string frame = TelemetryFrameBinary("b-17", s, -5);
  std::string error;
  const auto decoded = DecodeTelemetryFrameBinary(frame, &error);
  ASSERT_TRUE(decoded) << error;
  EXPECT_EQ(decoded->status, 2);
  EXPECT_EQ(decoded->twin, "b-17");
  EXPECT_EQ(decoded->seq, 0xFEDCBA9876543210ull);
  EXPECT_EQ(decoded->tick_wall_unix_ns, -5);
  // The value of each v1 name among the sample's numeric fields in wire units.
  const auto all = TelemetryNumericValues(s);
  const auto numeric = TelemetryNumericFieldNames();
  ASSERT_EQ(decoded->values.size(), kBinaryV1FieldCount);
  for (size_t i = 0; i < kBinaryV1FieldCount; ++i) {
    const size_t at = static_cast<size_t>(
        std::find(numeric.begin(), numeric.end(), kDocumentedValues[i]) - numeric.begin());
    ASSERT_LT(at, numeric.size());
    EXPECT_EQ(std::bit_cast<uint64_t>(decoded->values[i]), std::bit_cast<uint64_t>(all[at]))
        << kDocumentedValues[i];
  }
  EXPECT_TRUE(std::isnan(decoded->values[1]));  // phi_deg: NaN stays NaN (JSON writes null)
  EXPECT_EQ(decoded->values[16], std::numeric_limits<double>::infinity());  // eta
  EXPECT_TRUE(std::signbit(decoded->values[15]));                           // s2 = -0
  // The JSON frame of the same sample is unchanged by all this: null for the non-finite ones.
  const std::string json_text = TelemetryFrameJson("b-17", s, -5);
  EXPECT_NE(json_text.find("\"phi_deg\":null"), std::string::npos);
  EXPECT_NE(json_text.find("\"eta\":null"), std::string::npos);
}

TEST(TelemetryBinary, EveryIdLengthKeepsTheEightByteFieldsAligned) {
  const core::TelemetrySample s = Sample();
  for (size_t len = 1; len <= 40; ++len) {
    const std::string id(len, 'a');
    const std::string frame = TelemetryFrameBinary(id, s, kTickWall);
    const size_t h = BinaryFrameSeqOffset(len);
    EXPECT_EQ(h % 8, 0u) << len;
    EXPECT_GE(h, 7 + len) << len;
    EXPECT_LT(h, 7 + len + 8) << len;
    EXPECT_EQ(frame.size(), h + 16 + 8 * kBinaryV1FieldCount) << len;
    EXPECT_EQ(static_cast<uint8_t>(frame[6]), len);
    for (size_t i = 7 + len; i < h; ++i) EXPECT_EQ(frame[i], '\0') << len << " at " << i;
    const auto d = DecodeTelemetryFrameBinary(frame);
    ASSERT_TRUE(d) << len;
    EXPECT_EQ(d->twin, id);
    EXPECT_EQ(d->seq, 42u);
  }
  EXPECT_EQ(BinaryFrameSeqOffset(1), 8u);
  EXPECT_EQ(BinaryFrameSeqOffset(9), 16u);
  EXPECT_EQ(BinaryFrameSeqOffset(10), 24u);
  EXPECT_EQ(BinaryFrameSeqOffset(36), 48u);  // the longest valid id
}

TEST(TelemetryBinary, AppendsAfterWhatIsThere) {
  std::string out = "xyz";
  AppendTelemetryFrameBinary(out, "my-ship", Sample(), kTickWall);
  EXPECT_EQ(out.substr(0, 3), "xyz");
  EXPECT_EQ(out.substr(3), TelemetryFrameBinary("my-ship", Sample(), kTickWall));
}

TEST(TelemetryBinary, StatusCodes) {
  EXPECT_EQ(BinaryStatusCode(core::TwinStatus::kRunning), 0);
  EXPECT_EQ(BinaryStatusCode(core::TwinStatus::kPaused), 1);
  EXPECT_EQ(BinaryStatusCode(core::TwinStatus::kFaulted), 2);
  core::TelemetrySample s = Sample();
  s.status = core::TwinStatus::kRunning;
  EXPECT_EQ(TelemetryFrameBinary("a", s, 0)[3], '\0');
}

TEST(TelemetryBinary, DecoderRefusesAnythingButOneWellFormedFrame) {
  const std::string good = TelemetryFrameBinary("my-ship", Sample(), kTickWall);
  ASSERT_TRUE(DecodeTelemetryFrameBinary(good));
  auto refused = [](std::string bytes) {
    std::string error;
    const bool ok = DecodeTelemetryFrameBinary(bytes, &error).has_value();
    return !ok && !error.empty();
  };
  EXPECT_TRUE(refused(""));
  EXPECT_TRUE(refused(good.substr(0, 6)));
  EXPECT_TRUE(refused(good.substr(0, good.size() - 1)));  // truncated
  EXPECT_TRUE(refused(good + '\0'));                      // trailing byte
  std::string b = good;
  b[0] = '{';  // a JSON text frame
  EXPECT_TRUE(refused(b));
  b = good;
  b[1] = 2;  // a future version
  EXPECT_TRUE(refused(b));
  b = good;
  b[2] = 2;  // another type
  EXPECT_TRUE(refused(b));
  b = good;
  b[3] = 3;  // unknown status
  EXPECT_TRUE(refused(b));
  b = good;
  b[4] = 19;  // N no longer matches the length
  EXPECT_TRUE(refused(b));
  b = good;
  b[15] = 1;  // padding
  EXPECT_TRUE(refused(b));
  b = good;
  b[6] = 10;  // id length: H would be 24, the length no longer matches
  EXPECT_TRUE(refused(b));
  // Version 1 carries exactly its 20 values: a frame with another N (consistent with its
  // length) is another version's.
  for (int n : {0, 19, 21, 40}) {
    std::string other = good.substr(0, 32);  // header, seq, tick wall
    other[4] = static_cast<char>(n);
    for (int i = 0; i < n; ++i) other += DoubleLe(1.5);
    EXPECT_TRUE(refused(other)) << n;
  }
}

TEST(TelemetryBinary, BinaryFrameIsAFractionOfTheJsonFrame) {
  const std::string json_text = TelemetryFrameJson("my-ship", Sample(), kTickWall);
  const std::string binary = TelemetryFrameBinary("my-ship", Sample(), kTickWall);
  EXPECT_GT(json_text.size(), 2 * binary.size()) << json_text.size() << " vs " << binary.size();
}

TEST(StreamProtocol, TheClientsFirstKnownTokenWins) {
  using V = std::vector<std::string_view>;
  auto pick = [](V lines) { return NegotiateStreamProtocol(lines); };
  EXPECT_EQ(pick({"shiptwin.bin.v1"}).format, StreamFormat::kBinary);
  EXPECT_EQ(pick({"shiptwin.bin.v1"}).selected, "shiptwin.bin.v1");
  EXPECT_EQ(pick({"chat, shiptwin.bin.v1"}).selected, "shiptwin.bin.v1");
  EXPECT_EQ(pick({"chat,shiptwin.bin.v1 ,x"}).format, StreamFormat::kBinary);
  EXPECT_EQ(pick({"chat", " \tshiptwin.bin.v1"}).format, StreamFormat::kBinary);  // two lines
  EXPECT_EQ(pick({"shiptwin.json.v1, shiptwin.bin.v1"}).format, StreamFormat::kJson);
  EXPECT_EQ(pick({"shiptwin.json.v1, shiptwin.bin.v1"}).selected, "shiptwin.json.v1");
  EXPECT_EQ(pick({"shiptwin.bin.v1", "shiptwin.json.v1"}).selected, "shiptwin.bin.v1");
  for (const V& none : {V{}, V{""}, V{"chat"}, V{"Shiptwin.bin.v1"}, V{"shiptwin.bin.v1x"},
                        V{"shiptwin.bin.v2, shiptwin.bin"}, V{",,"}}) {
    const StreamProtocolChoice c = NegotiateStreamProtocol(none);
    EXPECT_EQ(c.format, StreamFormat::kJson);
    EXPECT_TRUE(c.selected.empty()) << (none.empty() ? "" : none[0]);
  }
}

}  // namespace
}  // namespace shiptwin::api
