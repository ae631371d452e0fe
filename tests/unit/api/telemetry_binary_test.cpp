// The binary telemetry frame (telemetry_binary.h, docs/api.md "Binary telemetry frames"): the
// bytes at their documented offsets against a buffer built by hand, a round trip bit for bit
// (NaN, inf and -0 included), the same numbers as the JSON frame, alignment for every id length,
// the decoder's refusals, and the subprotocol negotiation.
#include "api/telemetry_binary.h"

#include <gtest/gtest.h>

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

TEST(TelemetryBinary, ValuesAreTheJsonFramesNumericFieldsInOrder) {
  const auto names = BinaryTelemetryFieldNames();
  EXPECT_EQ(std::vector<std::string>(names.begin(), names.end()), kDocumentedValues);
  // = the JSON frame's fields without twin, seq, status, tick_wall_unix_ns, in the same order.
  std::vector<std::string> from_json;
  for (std::string_view n : TelemetryFieldNames()) {
    if (n != "twin" && n != "seq" && n != "status" && n != "tick_wall_unix_ns") {
      from_json.emplace_back(n);
    }
  }
  EXPECT_EQ(from_json, kDocumentedValues);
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
  const auto want = TelemetryNumericValues(s);
  ASSERT_EQ(decoded->values.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(std::bit_cast<uint64_t>(decoded->values[i]), std::bit_cast<uint64_t>(want[i]))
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
    EXPECT_EQ(frame.size(), h + 16 + 8 * kTelemetryNumericFieldCount) << len;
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
  // A frame with more values than this release writes (a later addition) still decodes.
  std::string longer = good;
  longer[4] = 21;
  longer += DoubleLe(1.5);
  const auto d = DecodeTelemetryFrameBinary(longer);
  ASSERT_TRUE(d);
  ASSERT_EQ(d->values.size(), 21u);
  EXPECT_EQ(d->values[20], 1.5);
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
