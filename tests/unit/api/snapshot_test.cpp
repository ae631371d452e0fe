// Snapshot codec (snapshot.h, snapshot_file.h): a restored twin continues exactly like one that
// was never interrupted (RK4 and CVODE, follows_heading, paused, faulted, mid-bumpless), and a
// damaged file loses only the damaged records, each reported with its offset and twin id.
#include "api/snapshot.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <unistd.h>

#include "api/snapshot_file.h"
#include "api/twin_codec.h"
#include "tests/unit/core/measured_feed.h"

namespace shiptwin::api {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

TwinSpec Spec(const std::string& id, const json& body = json::object()) {
  json b = body;
  b["id"] = id;
  if (!b.contains("seed")) b["seed"] = 42;
  Result<TwinSpec> r = ParseTwinSpec(b);
  EXPECT_TRUE(r.ok()) << ProblemJson(r.problem());
  TwinSpec s = r.ok() ? r.value() : TwinSpec{};
  ResolveDefaults(s, id, 0);
  return s;
}

void StepN(core::Twin& twin, int n) {
  for (int i = 0; i < n; ++i) twin.Step();
}

// Bitwise equality of two twins' whole state and configuration: the records they encode to are
// byte-identical (every double by its bits, the engine by its words), and, independently of the
// codec, the state vectors and the next random numbers agree.
void ExpectSameTwin(const core::Twin& a, const core::Twin& b, const std::string& what) {
  TwinSpec id;
  id.id = "x";
  EXPECT_EQ(EncodeSnapshotRecord(id, a), EncodeSnapshotRecord(id, b)) << what;
  for (int i = 0; i < core::kTwinStates; ++i) {
    EXPECT_EQ(std::bit_cast<uint64_t>(a.state().x[i]), std::bit_cast<uint64_t>(b.state().x[i]))
        << what << " x[" << i << "]";
  }
  EXPECT_EQ(a.state().t_s, b.state().t_s) << what;
  EXPECT_EQ(a.state().seq, b.state().seq) << what;
  EXPECT_EQ(a.state().status, b.state().status) << what;
  EXPECT_EQ(a.state().fault_reason, b.state().fault_reason) << what;
  std::mt19937_64 ra = a.state().rng, rb = b.state().rng;
  EXPECT_EQ(ra(), rb()) << what;
  const core::MetricsReport ma = a.Metrics(), mb = b.Metrics();
  EXPECT_EQ(ma.since_reset.rms_roll_rad, mb.since_reset.rms_roll_rad) << what;
  EXPECT_EQ(ma.window.rsr_roll_pct, mb.window.rsr_roll_pct) << what;
  // The wave filter in force, and so what the twin shows before its next tick.
  const core::WaveFilterParams &wa = a.wave_filter(), &wb = b.wave_filter();
  for (auto m : {&core::WaveFilterParams::omega0_rad_s, &core::WaveFilterParams::kw_rudder,
                 &core::WaveFilterParams::kw_fin, &core::WaveFilterParams::sigma_fin_n,
                 &core::WaveFilterParams::encounter_angle_rad}) {
    EXPECT_EQ(std::bit_cast<uint64_t>(wa.*m), std::bit_cast<uint64_t>(wb.*m)) << what;
  }
  EXPECT_EQ(a.Telemetry().w_rudder_rad, b.Telemetry().w_rudder_rad) << what;
  EXPECT_EQ(a.Telemetry().w_fin_n, b.Telemetry().w_fin_n) << what;
}

// Snapshot `twin` into a one-record file, decode it and restore it.
core::Twin RoundTrip(const TwinSpec& spec, const core::Twin& twin) {
  const std::vector<std::string> records = {EncodeSnapshotRecord(spec, twin)};
  const SnapshotReadResult read = DecodeSnapshot(EncodeSnapshot(records, 123));
  EXPECT_TRUE(read.header_ok);
  EXPECT_TRUE(read.problems.empty()) << (read.problems.empty() ? "" : read.problems[0].Text());
  EXPECT_EQ(read.twins.size(), 1u);
  if (read.twins.empty()) return twin;
  const DecodedRecord& rec = read.twins[0];
  EXPECT_EQ(rec.spec.id, spec.id);
  EXPECT_EQ(rec.spec.name, spec.name);
  EXPECT_TRUE(SameConfiguration(rec.spec, TwinSpec{{spec.id, spec.name}, twin.config()}));
  return rec.Restore();
}

// Runs `twin` for `before` ticks, snapshots and restores it, then runs the original and the
// restored copy `after` more ticks each and checks they stay bit-identical.
void ExpectContinuesExactly(const TwinSpec& spec, core::Twin twin, int after,
                            const std::string& what) {
  core::Twin restored = RoundTrip(spec, twin);
  ExpectSameTwin(twin, restored, what + " (at restore)");
  StepN(twin, after);
  StepN(restored, after);
  ExpectSameTwin(twin, restored, what + " (after " + std::to_string(after) + " ticks)");
}

// A schema-2 record's payload as JSON, and back as a framed record.
json RecordJson(const std::string& record) {
  return json::parse(record.substr(kSnapshotRecordHeaderBytes));
}
std::string Frame(const std::string& payload) {
  std::string out;
  for (uint32_t v :
       {kSnapshotRecordMarker, static_cast<uint32_t>(payload.size()), Crc32(payload)}) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
  }
  return out + payload;
}

TEST(Snapshot, Crc32CheckValue) {
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(Crc32(""), 0u);
  // Incremental use gives the same value.
  EXPECT_EQ(Crc32("56789", Crc32("1234")), 0xCBF43926u);
}

// The bit-at-a-time definition (reflected polynomial 0xEDB88320), independent of the tables.
uint32_t BitwiseCrc32(std::string_view bytes, uint32_t crc = 0) {
  crc = ~crc;
  for (char ch : bytes) {
    crc ^= static_cast<uint8_t>(ch);
    for (int k = 0; k < 8; ++k) crc = (crc & 1u) ? 0xEDB88320u ^ (crc >> 1) : crc >> 1;
  }
  return ~crc;
}

// Crc32 folds eight bytes at a time: every length (tails of 0-7 bytes), offset (alignment) and
// starting value gives the bitwise definition's result.
TEST(Snapshot, Crc32MatchesTheBitwiseDefinition) {
  std::mt19937_64 rng(7);
  std::string buf(20000, '\0');
  for (char& c : buf) c = static_cast<char>(rng() & 0xFFu);
  for (size_t offset = 0; offset < 9; ++offset) {
    for (size_t len = 0; len <= 80; ++len) {
      const std::string_view piece(buf.data() + offset, len);
      ASSERT_EQ(Crc32(piece), BitwiseCrc32(piece)) << offset << " " << len;
      const auto seed = static_cast<uint32_t>(rng());
      ASSERT_EQ(Crc32(piece, seed), BitwiseCrc32(piece, seed)) << offset << " " << len;
    }
  }
  for (int i = 0; i < 200; ++i) {
    const size_t offset = rng() % 100, len = rng() % (buf.size() - 100);
    const std::string_view piece(buf.data() + offset, len);
    ASSERT_EQ(Crc32(piece), BitwiseCrc32(piece)) << offset << " " << len;
  }
  EXPECT_EQ(BitwiseCrc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(Crc32(std::string(1000, '\xff')), BitwiseCrc32(std::string(1000, '\xff')));
}

// The engine through its text form, by the standard's operators (the reference).
std::vector<uint64_t> StreamWords(const std::mt19937_64& e) {
  std::ostringstream os;
  os << e;
  std::istringstream is(os.str());
  std::vector<uint64_t> words;
  for (uint64_t w = 0; is >> w;) words.push_back(w);
  return words;
}

// EngineStateWords / EngineFromStateWords give what operator<< prints and operator>> reads, for
// engines at every kind of position in their state and for arbitrary word sequences (the
// decoder accepts whatever operator>> accepts: a stored index past the state regenerates).
TEST(Snapshot, EngineWordsAreTheTextForm) {
  std::mt19937_64 seeds(99);
  for (unsigned long long discard :
       {0ull, 1ull, 2ull, 155ull, 311ull, 312ull, 313ull, 624ull, 1000ull, 12345ull}) {
    std::mt19937_64 e(seeds());
    e.discard(discard);
    const std::vector<uint64_t> words = EngineStateWords(e);
    ASSERT_EQ(words, StreamWords(e)) << discard;
    std::mt19937_64 back;
    ASSERT_TRUE(EngineFromStateWords(words, back));
    EXPECT_TRUE(back == e);
    for (int i = 0; i < 1000; ++i) ASSERT_EQ(back(), e());
  }
  EXPECT_EQ(EngineStateWords(std::mt19937_64{}), StreamWords(std::mt19937_64{}));
  const size_t n = StreamWords(std::mt19937_64{}).size();
  for (int iter = 0; iter < 50; ++iter) {
    std::vector<uint64_t> words(n);
    for (uint64_t& w : words) w = seeds();
    words.back() = iter < 10 ? static_cast<uint64_t>(iter) * 40 : seeds() % 400;
    if (iter == 10) words.back() = ~uint64_t{0};
    std::ostringstream os;
    for (uint64_t w : words) os << w << ' ';
    std::istringstream is(os.str());
    std::mt19937_64 want;
    is >> want;
    ASSERT_FALSE(is.fail());
    std::mt19937_64 got;
    ASSERT_TRUE(EngineFromStateWords(words, got));
    EXPECT_TRUE(got == want) << iter;
    EXPECT_EQ(EngineStateWords(got), words);
    for (int i = 0; i < 700; ++i) ASSERT_EQ(got(), want()) << iter;
  }
  std::mt19937_64 untouched(5);
  const std::mt19937_64 before = untouched;
  EXPECT_FALSE(EngineFromStateWords(std::vector<uint64_t>(n - 1, 7), untouched));
  EXPECT_FALSE(EngineFromStateWords(std::vector<uint64_t>(n + 1, 7), untouched));
  EXPECT_TRUE(untouched == before);
}

TEST(Snapshot, Rk4TwinContinuesBitForBit) {
  const TwinSpec spec = Spec("rk4", {{"name", "Rk4 twin"}, {"heading", {{"setpoint_deg", 10}}}});
  core::Twin twin(spec.config);
  StepN(twin, 777);  // not a multiple of the telemetry stride nor of a metrics bucket
  ExpectContinuesExactly(spec, twin, 2000, "rk4");
}

TEST(Snapshot, ContinuesLikeAnUninterruptedTwin) {
  // The reference runs 1500 ticks without a break; the other is snapshotted at 600.
  const TwinSpec spec = Spec("ref", {{"sea", {{"sea_state", 6}, {"encounter_angle_deg", 90}}}});
  core::Twin uninterrupted(spec.config);
  StepN(uninterrupted, 1500);
  core::Twin first(spec.config);
  StepN(first, 600);
  core::Twin restored = RoundTrip(spec, first);
  StepN(restored, 900);
  ExpectSameTwin(uninterrupted, restored, "uninterrupted vs restored");
}

TEST(Snapshot, CvodeTwinContinuesBitForBit) {
  const TwinSpec spec = Spec("cvode", {{"integrator", "cvode"}, {"control_hz", 20}});
  core::Twin twin(spec.config);
  StepN(twin, 150);
  ExpectContinuesExactly(spec, twin, 150, "cvode");
}

TEST(Snapshot, FollowsHeadingAfterAHeadingChange) {
  const TwinSpec spec =
      Spec("follow", {{"sea", {{"encounter_mode", "follows_heading"}, {"sea_state", 4}}},
                      {"model_variant", "mss"},
                      {"metrics_window_s", 20}});
  core::Twin twin(spec.config);
  StepN(twin, 300);
  twin.SetHeadingSetpoint(0.6);
  StepN(twin, 400);  // the ship turns: the encounter angle moves with it
  ExpectContinuesExactly(spec, twin, 1500, "follows_heading");
}

TEST(Snapshot, PausedTwinStaysPausedThenResumesIdentically) {
  const TwinSpec spec = Spec("paused");
  core::Twin twin(spec.config);
  StepN(twin, 250);
  twin.SetPaused(true);
  core::Twin restored = RoundTrip(spec, twin);
  EXPECT_EQ(restored.state().status, core::TwinStatus::kPaused);
  EXPECT_FALSE(restored.Step().advanced);
  twin.SetPaused(false);
  restored.SetPaused(false);
  StepN(twin, 500);
  StepN(restored, 500);
  ExpectSameTwin(twin, restored, "paused then resumed");
}

TEST(Snapshot, FaultedTwinKeepsItsReasonAndResetsIdentically) {
  const TwinSpec spec = Spec("faulted", {{"controller", {{"mode", "baseline"}}}});
  core::Twin twin(spec.config);
  StepN(twin, 120);
  twin.Fault("injected: non-finite state");
  core::Twin restored = RoundTrip(spec, twin);
  EXPECT_EQ(restored.state().status, core::TwinStatus::kFaulted);
  EXPECT_EQ(restored.state().fault_reason, "injected: non-finite state");
  twin.Reset();
  restored.Reset();
  StepN(twin, 300);
  StepN(restored, 300);
  ExpectSameTwin(twin, restored, "faulted then reset");
}

TEST(Snapshot, MidBumplessTransferAfterAControllerSwitch) {
  const TwinSpec spec = Spec("bumpless", {{"sea", {{"sea_state", 6}}}});
  core::Twin twin(spec.config);
  StepN(twin, 500);
  core::ControllerConfig off = twin.config().controller;
  off.mode = core::ControllerMode::kOff;
  twin.SetController(off);
  StepN(twin, 500);
  core::ControllerConfig vsc = twin.config().controller;
  vsc.mode = core::ControllerMode::kVsc;
  vsc.vsc.k_roll_rad_s2 = 0.3;
  twin.SetController(vsc);
  StepN(twin, 2);
  ASSERT_TRUE(twin.state().bumpless.active) << "the slew should still be running";
  ExpectContinuesExactly(spec, twin, 1000, "mid-bumpless");
}

TEST(Snapshot, CustomSeaAndEveryConfigurationFieldRoundTrip) {
  const TwinSpec spec = Spec(
      "custom",
      {{"name", "ünïcode name ⛵"},
       {"speed_mps", 9.5},
       {"sea", {{"hs_m", 3.25}, {"t1_s", 9.5}, {"encounter_angle_deg", 33.3}}},
       {"controller",
        {{"mode", "vsc"}, {"vsc", {{"lambda_roll_per_s", 1.1}, {"eps_yaw_s_per_rad", 7.5}}}}},
       {"actuators", {{"rudder_max_deg", 35}, {"fin_rate_deg_s", 11.5}, {"time_constant_s", 0.2}}},
       {"control_hz", 40},
       {"telemetry_hz", 8},
       {"time_scale", 12.5},
       {"seed", 9007199254740991ull},
       {"initial_state", {{"phi_deg", 12.5}, {"r_deg_s", -0.5}}}});
  core::TwinConfig config = spec.config;
  core::Twin twin(config);
  StepN(twin, 333);
  TwinSpec identity = spec;
  const SnapshotReadResult read =
      DecodeSnapshot(EncodeSnapshot(std::vector{EncodeSnapshotRecord(identity, twin)}, 7));
  ASSERT_EQ(read.twins.size(), 1u);
  const DecodedRecord& rec = read.twins[0];
  EXPECT_EQ(rec.spec.name, "ünïcode name ⛵");
  EXPECT_TRUE(rec.spec.id_given && rec.spec.name_given && rec.spec.seed_given);
  EXPECT_EQ(rec.spec.config.seed, 9007199254740991ull);
  EXPECT_EQ(TwinConfigJson(rec.spec), TwinConfigJson(TwinSpec{{spec.id, spec.name}, config}));
  EXPECT_EQ(read.created_unix_ns, 7);
  ExpectContinuesExactly(spec, twin, 500, "custom");
}

TEST(Snapshot, ExtrasRoundTrip) {
  const TwinSpec spec = Spec("extras");
  core::Twin twin(spec.config);
  const json extras = {{"events_emitted", 17},
                       {"events", json::array({{{"kind", "paused"}, {"t_s", 1.5}}})}};
  const SnapshotReadResult read =
      DecodeSnapshot(EncodeSnapshot(std::vector{EncodeSnapshotRecord(spec, twin, extras)}, 0));
  ASSERT_EQ(read.twins.size(), 1u);
  EXPECT_EQ(read.twins[0].extras, extras);
  const SnapshotReadResult none =
      DecodeSnapshot(EncodeSnapshot(std::vector{EncodeSnapshotRecord(spec, twin)}, 0));
  ASSERT_EQ(none.twins.size(), 1u);
  EXPECT_TRUE(none.twins[0].extras.is_null());
}

// Three twins a, b, c in one file; returns the file and the offsets of the records.
std::string ThreeTwins(std::vector<size_t>* offsets) {
  std::vector<std::string> records;
  for (const char* id : {"alpha", "bravo", "charlie"}) {
    core::Twin twin(Spec(id).config);
    StepN(twin, 50);
    records.push_back(EncodeSnapshotRecord(Spec(id), twin));
  }
  size_t at = kSnapshotHeaderBytes;
  for (const std::string& r : records) {
    offsets->push_back(at);
    at += r.size();
  }
  return EncodeSnapshot(records, 1);
}

std::vector<std::string> Ids(const SnapshotReadResult& r) {
  std::vector<std::string> ids;
  for (const DecodedRecord& d : r.twins) ids.push_back(d.spec.id);
  return ids;
}

TEST(Snapshot, ACorruptByteInRecordTwoLosesOnlyThatTwin) {
  std::vector<size_t> off;
  const std::string file = ThreeTwins(&off);
  const size_t len2 = off[2] - off[1];
  // Marker, length, checksum, the id, the middle of the state, the last byte.
  for (size_t rel : {size_t{0}, size_t{5}, size_t{9}, size_t{kSnapshotRecordHeaderBytes + 5},
                     len2 / 2, len2 - 1}) {
    std::string bad = file;
    bad[off[1] + rel] = static_cast<char>(bad[off[1] + rel] ^ 0x5A);
    const SnapshotReadResult r = DecodeSnapshot(bad);
    EXPECT_EQ(Ids(r), (std::vector<std::string>{"alpha", "charlie"})) << "byte " << rel;
    ASSERT_EQ(r.problems.size(), 1u)
        << "byte " << rel << ": " << (r.problems.size() > 1 ? r.problems[1].Text() : "");
    EXPECT_EQ(r.problems[0].offset, off[1]) << r.problems[0].Text();
    // The id is named when the damage left it readable: not in a damaged marker or id, nor
    // when a damaged length announces less than the id's prefix {"id":"bravo".
    const size_t announced = (len2 - kSnapshotRecordHeaderBytes) ^ 0x5A00u;
    if (rel != 0 && rel != kSnapshotRecordHeaderBytes + 5 && (rel != 5 || announced >= 13)) {
      EXPECT_EQ(r.problems[0].twin_id, "bravo") << "byte " << rel << ": " << r.problems[0].Text();
    }
    // The twins that loaded are usable.
    for (const DecodedRecord& d : r.twins) {
      core::Twin t = d.Restore();
      EXPECT_TRUE(t.Step().advanced);
    }
  }
}

TEST(Snapshot, TruncatedFiles) {
  std::vector<size_t> off;
  const std::string file = ThreeTwins(&off);
  // Inside the third record: two twins and a "truncated record" problem.
  SnapshotReadResult r = DecodeSnapshot(std::string_view(file).substr(0, off[2] + 100));
  EXPECT_EQ(Ids(r), (std::vector<std::string>{"alpha", "bravo"}));
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_NE(r.problems[0].reason.find("truncated"), std::string::npos) << r.problems[0].Text();
  EXPECT_EQ(r.problems[0].offset, off[2]);
  EXPECT_EQ(r.problems[0].twin_id, "charlie");
  // Exactly at a record boundary: the header's count tells.
  r = DecodeSnapshot(std::string_view(file).substr(0, off[2]));
  EXPECT_EQ(Ids(r), (std::vector<std::string>{"alpha", "bravo"}));
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_NE(r.problems[0].reason.find("announces 3 records"), std::string::npos)
      << r.problems[0].Text();
  // Inside a record header, inside the file header.
  r = DecodeSnapshot(std::string_view(file).substr(0, off[1] + 5));
  EXPECT_EQ(Ids(r), (std::vector<std::string>{"alpha"}));
  EXPECT_FALSE(r.problems.empty());
  r = DecodeSnapshot(std::string_view(file).substr(0, 10));
  EXPECT_TRUE(r.twins.empty());
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_NE(r.problems[0].reason.find("truncated header"), std::string::npos);
  // Every prefix decodes without crashing and never invents a twin.
  for (size_t n = 0; n < file.size(); n += 97) {
    const SnapshotReadResult p = DecodeSnapshot(std::string_view(file).substr(0, n));
    EXPECT_LE(p.twins.size(), 3u);
    EXPECT_FALSE(p.problems.empty()) << n;
  }
}

TEST(Snapshot, WrongMagicWrongVersionEmptyFile) {
  std::vector<size_t> off;
  const std::string file = ThreeTwins(&off);
  std::string magic = file;
  magic[0] = 'X';
  SnapshotReadResult r = DecodeSnapshot(magic);
  EXPECT_TRUE(r.twins.empty());
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_NE(r.problems[0].reason.find("magic"), std::string::npos);

  // A newer build's file (an older build refuses it whole), and every version but 1 and 2.
  for (int v : {0, 3, 4, 200}) {
    std::string version = file;
    version[8] = static_cast<char>(v);
    r = DecodeSnapshot(version);
    EXPECT_TRUE(r.twins.empty());
    ASSERT_EQ(r.problems.size(), 1u);
    EXPECT_NE(r.problems[0].reason.find("schema version " + std::to_string(v)), std::string::npos);
  }
  // Schema-2 records under a schema-1 header: each one refused and reported, none restored.
  std::string as_v1 = file;
  as_v1[8] = 1;
  r = DecodeSnapshot(as_v1);
  EXPECT_TRUE(r.twins.empty());
  EXPECT_EQ(r.problems.size(), 4u);  // the header checksum, three records

  r = DecodeSnapshot("");
  EXPECT_TRUE(r.twins.empty());
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0].reason, "empty file");

  r = DecodeSnapshot(std::string(5000, '\0'));
  EXPECT_TRUE(r.twins.empty());
  EXPECT_EQ(r.problems.size(), 1u);
}

TEST(Snapshot, CorruptHeaderChecksumStillLoadsTheRecords) {
  std::vector<size_t> off;
  std::string file = ThreeTwins(&off);
  file[12] = 9;  // the record count
  const SnapshotReadResult r = DecodeSnapshot(file);
  EXPECT_FALSE(r.header_ok);
  EXPECT_EQ(r.twins.size(), 3u);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_NE(r.problems[0].reason.find("header checksum"), std::string::npos);
}

TEST(Snapshot, GarbageBetweenRecordsIsSkipped) {
  std::vector<size_t> off;
  const std::string file = ThreeTwins(&off);
  const std::string garbage("TWRC garbage TWRC\x10\0\0\0more", 25);
  const std::string bad = file.substr(0, off[1]) + garbage + file.substr(off[1]);
  const SnapshotReadResult r = DecodeSnapshot(bad);
  EXPECT_EQ(r.twins.size(), 3u);
  EXPECT_EQ(r.problems.size(), 2u);  // the garbage, and the count (4 blocks seen, 3 announced)
}

TEST(Snapshot, DuplicateIdKeepsTheFirst) {
  core::Twin a(Spec("same").config), b(Spec("same").config);
  StepN(b, 10);
  const std::vector<std::string> records = {EncodeSnapshotRecord(Spec("same"), a),
                                            EncodeSnapshotRecord(Spec("same"), b)};
  const SnapshotReadResult r = DecodeSnapshot(EncodeSnapshot(records, 0));
  ASSERT_EQ(r.twins.size(), 1u);
  EXPECT_EQ(r.twins[0].state.tick, 0u);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0].twin_id, "same");
}

// Several ids, each repeated: the first record of each id is kept, every later one reported at
// its own offset, and the kept twins stay in file order.
TEST(Snapshot, DuplicateIdsAmongManyKeepTheFirstOfEach) {
  const std::vector<std::string> ids = {"a", "b", "a", "c", "b", "b", "d", "a"};
  std::vector<std::string> records;
  std::vector<uint64_t> offsets;
  uint64_t at = kSnapshotHeaderBytes;
  for (size_t i = 0; i < ids.size(); ++i) {
    core::Twin t(Spec(ids[i]).config);
    StepN(t, static_cast<int>(i));
    records.push_back(EncodeSnapshotRecord(Spec(ids[i]), t));
    offsets.push_back(at);
    at += records.back().size();
  }
  const SnapshotReadResult r = DecodeSnapshot(EncodeSnapshot(records, 0));
  ASSERT_EQ(r.twins.size(), 4u);
  const std::vector<std::pair<std::string, uint64_t>> kept = {
      {"a", 0}, {"b", 1}, {"c", 3}, {"d", 6}};
  for (size_t i = 0; i < kept.size(); ++i) {
    EXPECT_EQ(r.twins[i].spec.id, kept[i].first);
    EXPECT_EQ(r.twins[i].state.tick, kept[i].second);
    EXPECT_EQ(r.twins[i].offset, offsets[kept[i].second]);
  }
  const std::vector<size_t> dropped = {2, 4, 5, 7};
  ASSERT_EQ(r.problems.size(), dropped.size());
  for (size_t i = 0; i < dropped.size(); ++i) {
    EXPECT_EQ(r.problems[i].twin_id, ids[dropped[i]]);
    EXPECT_EQ(r.problems[i].offset, offsets[dropped[i]]);
    EXPECT_EQ(r.problems[i].reason, "duplicate twin id (the first record is kept)");
  }
}

// A record with a valid checksum but content the engine cannot run is refused, not restored.
TEST(Snapshot, ImpossibleRecordsAreRefused) {
  const TwinSpec spec = Spec("odd");
  core::Twin twin(spec.config);
  StepN(twin, 20);
  auto payload_of = [](const std::string& record) {
    return record.substr(kSnapshotRecordHeaderBytes);
  };
  struct Case {
    const char* what;
    std::function<void(TwinSpec&, core::TwinConfig&, core::TwinState&)> change;
  } cases[] = {
      {"control_hz 0", [](TwinSpec&, core::TwinConfig& c, core::TwinState&) { c.control_hz = 0; }},
      {"sea_state 9",
       [](TwinSpec&, core::TwinConfig& c, core::TwinState&) { c.sea.sea_state = 9; }},
      {"bad id", [](TwinSpec& s, core::TwinConfig&, core::TwinState&) { s.id = "Bad/Id"; }},
      {"NaN speed",
       [](TwinSpec&, core::TwinConfig& c, core::TwinState&) { c.speed_mps = std::nan(""); }},
      {"telemetry_hz 7",
       [](TwinSpec&, core::TwinConfig& c, core::TwinState&) { c.telemetry_hz = 7; }},
      {"inf t_s", [](TwinSpec&, core::TwinConfig&,
                     core::TwinState& s) { s.t_s = std::numeric_limits<double>::infinity(); }},
      {"NaN wave filter heading while running",
       [](TwinSpec&, core::TwinConfig&, core::TwinState& s) {
         s.wave_filter_psi_rad = std::nan("");
       }},
      {"NaN state while running",
       [](TwinSpec&, core::TwinConfig&, core::TwinState& s) { s.x[3] = std::nan(""); }},
      {"metrics window of another config",
       [](TwinSpec&, core::TwinConfig& c, core::TwinState&) { c.metrics_window_s = 600; }},
  };
  for (const Case& k : cases) {
    TwinSpec s = spec;
    core::TwinConfig c = twin.config();
    core::TwinState st = twin.state();
    k.change(s, c, st);
    const std::string record = EncodeSnapshotRecord(s, c, st);
    EXPECT_FALSE(DecodeSnapshotPayload(payload_of(record)).ok()) << k.what;
    const SnapshotReadResult r = DecodeSnapshot(EncodeSnapshot(std::vector{record}, 0));
    EXPECT_TRUE(r.twins.empty()) << k.what;
    EXPECT_EQ(r.problems.size(), 1u) << k.what;
  }
  // A faulted twin may carry the non-finite state that faulted it.
  core::TwinState faulted = twin.state();
  faulted.x[3] = std::nan("");
  faulted.status = core::TwinStatus::kFaulted;
  faulted.fault_reason = "non-finite state";
  EXPECT_TRUE(
      DecodeSnapshotPayload(payload_of(EncodeSnapshotRecord(spec, twin.config(), faulted))).ok());
  // Status byte out of range, and trailing bytes, with the checksum recomputed.
  std::string payload = payload_of(EncodeSnapshotRecord(spec, twin));
  EXPECT_TRUE(DecodeSnapshotPayload(payload).ok());
  EXPECT_FALSE(DecodeSnapshotPayload(payload + "x").ok());
  // Every prefix of a valid payload is refused cleanly.
  for (size_t n = 0; n < payload.size(); n += 13) {
    EXPECT_FALSE(DecodeSnapshotPayload(std::string_view(payload).substr(0, n)).ok()) << n;
  }
}

// Metrics bucket indices out of range never reach the tracker (which indexes its buckets with
// them): found by fuzz_snapshot as a hang once the tracker recomputed its window on restore.
TEST(Snapshot, MetricsIndicesOutOfRangeAreRefused) {
  const TwinSpec spec = Spec("idx");
  core::Twin twin(spec.config);
  StepN(twin, 10);
  const json record = RecordJson(EncodeSnapshotRecord(spec, twin));
  ASSERT_TRUE(DecodeSnapshotPayload(record.dump()).ok());
  json five = record;  // in range, with the tick counts a tracker at those indices holds
  json& m = five["state"]["metrics"];
  m["filled"] = 5;
  m["current"] = 7;
  m["buckets"][7] = m["buckets"][0];  // the one being filled: ticks_in_current (10) ticks
  const uint64_t bucket_ticks = m["bucket_ticks"];  // 51: 60 s over 59 buckets at 50 Hz
  for (int k = 2; k <= 6; ++k) {                    // five completed, bucket_ticks each
    m["buckets"][k] = m["buckets"][7];
    m["buckets"][k]["count"] = bucket_ticks;
  }
  m["buckets"][0] = m["buckets"][8];  // an unused slot
  {                                   // An in-range value lands in the tracker.
    const auto r = DecodeSnapshotPayload(five.dump());
    ASSERT_TRUE(r.ok()) << r.problem().detail;
    EXPECT_EQ(r->state.metrics.contents().filled, 5);
    EXPECT_EQ(r->state.metrics.contents().current, 7);
    EXPECT_EQ(r->state.metrics.contents().buckets[3].count, bucket_ticks);
    EXPECT_EQ(r->state.metrics.contents().buckets[7].count, 10u);
  }
  // Counts no tracker leaves: a completed bucket short of bucket_ticks, the filling one not at
  // ticks_in_current, an unused slot with ticks, more rate-limited ticks than ticks.
  for (const auto& [bucket, member, value] : {std::tuple<int, const char*, int64_t>{4, "count", 50},
                                              {7, "count", 11},
                                              {9, "count", 1},
                                              {5, "rudder_limited", 52},
                                              {5, "fin_limited", 52}}) {
    json bad = five;
    bad["state"]["metrics"]["buckets"][bucket][member] = value;
    const auto r = DecodeSnapshotPayload(bad.dump());
    ASSERT_FALSE(r.ok()) << bucket << " " << member << " " << value;
    EXPECT_NE(r.problem().detail.find("metrics"), std::string::npos) << r.problem().detail;
  }
  for (const auto& [member, value] : {std::pair<const char*, int64_t>{"filled", 0x7FFFFFFF},
                                      {"filled", 60},
                                      {"filled", -1},
                                      {"current", -1},
                                      {"current", 60},
                                      {"current", int64_t{1} << 40},
                                      {"bucket_ticks", 0},
                                      {"ticks_in_current", 1000}}) {
    json bad = record;
    bad["state"]["metrics"][member] = value;
    const auto r = DecodeSnapshotPayload(bad.dump());
    ASSERT_FALSE(r.ok()) << member << " " << value;
    EXPECT_NE(r.problem().detail.find("metrics"), std::string::npos) << r.problem().detail;
  }
}

// Doubles round-trip by their bits: random patterns (NaNs with payloads, infinities, -0,
// subnormals included) in a faulted twin's state, which may hold non-finite values.
TEST(Snapshot, EveryDoubleRoundTripsBitForBitNaNAndInfinitiesIncluded) {
  const TwinSpec spec = Spec("bits");
  core::Twin twin(spec.config);
  StepN(twin, 30);
  std::mt19937_64 rng(2024);
  const uint64_t special[] = {0x7ff8000000000000u, 0xfff8000000000000u, 0x7ff0000000000001u,
                              0x7ff0000000000000u, 0xfff0000000000000u, 0x8000000000000000u,
                              0x0000000000000001u, 0x000fffffffffffffu, 0x7fefffffffffffffu};
  for (int iter = 0; iter < 200; ++iter) {
    core::TwinState st = twin.state();
    st.status = core::TwinStatus::kFaulted;
    st.fault_reason = "non-finite state";
    for (int i = 0; i < core::kTwinStates; ++i) {
      const uint64_t bits = (iter + i) % 3 == 0 ? special[(iter + i) % std::size(special)] : rng();
      st.x[i] = std::bit_cast<double>(bits);
    }
    st.last_control.s1 = std::bit_cast<double>(rng());
    const std::string record = EncodeSnapshotRecord(spec, twin.config(), st);
    const auto r = DecodeSnapshotPayload(record.substr(kSnapshotRecordHeaderBytes));
    ASSERT_TRUE(r.ok()) << r.problem().detail;
    for (int i = 0; i < core::kTwinStates; ++i) {
      ASSERT_EQ(std::bit_cast<uint64_t>(r->state.x[i]), std::bit_cast<uint64_t>(st.x[i])) << i;
    }
    ASSERT_EQ(std::bit_cast<uint64_t>(r->state.last_control.s1),
              std::bit_cast<uint64_t>(st.last_control.s1));
    ASSERT_EQ(EncodeSnapshotRecord(r->spec, r->spec.config, r->state), record);
  }
  // How the non-finite values are written (docs/api.md "Snapshots").
  core::TwinState st = twin.state();
  st.status = core::TwinStatus::kFaulted;
  st.x[0] = std::numeric_limits<double>::quiet_NaN();
  st.x[1] = -std::numeric_limits<double>::infinity();
  st.x[2] = std::bit_cast<double>(uint64_t{0xfff8000000000000u});
  const json x = RecordJson(EncodeSnapshotRecord(spec, twin.config(), st))["state"]["x"];
  EXPECT_EQ(x["v_mps"], "nan");
  EXPECT_EQ(x["p_rad_s"], "-inf");
  EXPECT_EQ(x["r_rad_s"], "nan:fff8000000000000");
  EXPECT_EQ(x.size(), 16u);
}

// A record's members by name: a newer build's record (a member this build does not know, in
// the configuration, the state or the record) is refused and reported with its twin id, the
// other twins still load; an older build's record without a configuration field gets the
// field's default; a record without a state member is refused.
TEST(Snapshot, RecordsOfNewerAndOlderBuilds) {
  const TwinSpec spec = Spec("newer", {{"time_scale", 3}, {"actuators", {{"rudder_max_deg", 30}}}});
  core::Twin twin(spec.config);
  StepN(twin, 40);
  const json record = RecordJson(EncodeSnapshotRecord(spec, twin));
  const std::string other = EncodeSnapshotRecord(Spec("other"), core::Twin(Spec("other").config));
  auto edited = [&](const std::function<void(json&)>& edit) {
    json j = record;
    edit(j);
    return DecodeSnapshot(EncodeSnapshot(std::vector{Frame(j.dump()), other}, 0));
  };
  for (const auto& [what, edit] : std::vector<std::pair<std::string, std::function<void(json&)>>>{
           {"/sea/swell_m", [](json& j) { j["config"]["sea"]["swell_m"] = 1.5; }},
           {"/rudder_drag", [](json& j) { j["config"]["rudder_drag"] = true; }},
           {"state/sway_hold", [](json& j) { j["state"]["sway_hold"] = 0; }},
           {"state/x/surge_mps", [](json& j) { j["state"]["x"]["surge_mps"] = 0.5; }},
           {"state/metrics/total/sum_r2",
            [](json& j) { j["state"]["metrics"]["total"]["sum_r2"] = 1; }},
           {"checksum", [](json& j) { j["checksum"] = "x"; }},
           {"state/tick: missing", [](json& j) { j["state"].erase("tick"); }},
           {"state/x/psi_rad: missing", [](json& j) { j["state"]["x"].erase("psi_rad"); }},
           {"state/last_control/s2: missing",
            [](json& j) { j["state"]["last_control"].erase("s2"); }},
           {"state/rng", [](json& j) { j["state"]["rng"].erase(0); }},
           {"state/metrics/buckets", [](json& j) { j["state"]["metrics"]["buckets"].erase(0); }},
           {"state/command", [](json& j) { j["state"]["command"].push_back(0.0); }},
           {"state/status", [](json& j) { j["state"]["status"] = "sleeping"; }},
           {"seed", [](json& j) { j["config"].erase("seed"); }},
       }) {
    const SnapshotReadResult r = edited(edit);
    EXPECT_EQ(Ids(r), std::vector<std::string>{"other"}) << what;
    ASSERT_EQ(r.problems.size(), 1u) << what;
    EXPECT_EQ(r.problems[0].twin_id, "newer") << what;
    EXPECT_EQ(r.problems[0].offset, kSnapshotHeaderBytes) << what;
    EXPECT_NE(r.problems[0].reason.find(what), std::string::npos) << r.problems[0].Text();
  }
  // Fields an older build did not write take their defaults; the state is the same.
  const SnapshotReadResult older = edited([](json& j) {
    j["config"].erase("time_scale");
    j["config"].erase("actuators");
  });
  ASSERT_EQ(Ids(older), (std::vector<std::string>{"newer", "other"}));
  EXPECT_TRUE(older.problems.empty());
  const core::TwinConfig& c = older.twins[0].spec.config;
  EXPECT_EQ(c.time_scale, core::TwinConfig{}.time_scale);
  EXPECT_EQ(c.actuators.rudder_max_rad, core::ActuatorConfig{}.rudder_max_rad);
  EXPECT_NE(spec.config.actuators.rudder_max_rad, c.actuators.rudder_max_rad);
  EXPECT_EQ(c.seed, spec.config.seed);
  EXPECT_EQ(older.twins[0].state.tick, 40u);
}

// The golden schema-1 file of the first release (tests/fixtures/state) reads through the frozen
// reader; re-encoded as schema 2 and read back, every twin is the same, bit for bit.
TEST(Snapshot, SchemaOneGoldenFileReadsAndRewritesAsSchemaTwo) {
  std::ifstream in("tests/fixtures/state/twins.snapshot", std::ios::binary);
  ASSERT_TRUE(in) << "run from the source tree (ctest does)";
  const std::string file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const SnapshotReadResult v1 = DecodeSnapshot(file);
  EXPECT_EQ(v1.schema_version, 1u);
  EXPECT_TRUE(v1.problems.empty()) << (v1.problems.empty() ? "" : v1.problems[0].Text());
  ASSERT_EQ(v1.twins.size(), 8u);
  std::vector<std::string> records;
  for (const DecodedRecord& d : v1.twins) {
    records.push_back(EncodeSnapshotRecord(d.spec, d.spec.config, d.state, d.extras));
  }
  const SnapshotReadResult v2 = DecodeSnapshot(EncodeSnapshot(records, v1.created_unix_ns));
  ASSERT_EQ(v2.twins.size(), v1.twins.size());
  EXPECT_TRUE(v2.problems.empty());
  for (size_t i = 0; i < v1.twins.size(); ++i) {
    const DecodedRecord &a = v1.twins[i], &b = v2.twins[i];
    EXPECT_TRUE(SameConfiguration(a.spec, b.spec)) << a.spec.id;
    EXPECT_EQ(a.extras, b.extras) << a.spec.id;
    EXPECT_EQ(a.state.wave_filter_psi_rad, a.state.x[core::kPlant + core::kPsi]) << a.spec.id;
    ExpectSameTwin(a.Restore(), b.Restore(), a.spec.id);
  }
  // One damaged byte in the frozen layout loses that twin only, reported with its id.
  std::string bad = file;
  bad[v1.twins[1].offset + kSnapshotRecordHeaderBytes + 200] ^= 0x20;
  const SnapshotReadResult r = DecodeSnapshot(bad);
  EXPECT_EQ(r.twins.size(), 7u);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0].twin_id, v1.twins[1].spec.id);
}

class SnapshotFileTest : public ::testing::Test {
 protected:
  SnapshotFileTest()
      : dir_(fs::temp_directory_path() / ("shiptwin-snapshot-" + std::to_string(::getpid()))) {
    fs::create_directories(dir_);
  }
  ~SnapshotFileTest() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

TEST_F(SnapshotFileTest, WriteReadReplaceAndKeepAside) {
  const std::string path = (dir_ / "snapshot.stw").string();
  SnapshotFileRead none = ReadSnapshotFile(path);
  EXPECT_FALSE(none.exists);
  EXPECT_TRUE(none.error.empty());

  std::vector<size_t> off;
  const std::string file = ThreeTwins(&off);
  ASSERT_TRUE(WriteSnapshotFile(path, file).ok);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  SnapshotFileRead read = ReadSnapshotFile(path);
  EXPECT_TRUE(read.exists);
  EXPECT_EQ(read.result.twins.size(), 3u);

  // A new snapshot replaces the old one whole.
  core::Twin one(Spec("solo").config);
  ASSERT_TRUE(WriteSnapshotFile(
                  path, EncodeSnapshot(std::vector{EncodeSnapshotRecord(Spec("solo"), one)}, 2))
                  .ok);
  read = ReadSnapshotFile(path);
  EXPECT_EQ(Ids(read.result), (std::vector<std::string>{"solo"}));

  const std::string aside = KeepSnapshotAside(path, 1700000000);
  EXPECT_EQ(aside, path + ".bad-1700000000");
  EXPECT_EQ(KeepSnapshotAside(path, 1700000000), path + ".bad-1700000000-1");
  std::ifstream in(aside, std::ios::binary);
  const std::string copy((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(DecodeSnapshot(copy).twins.size(), 1u);

  const SnapshotWriteResult bad = WriteSnapshotFile((dir_ / "no" / "such" / "x").string(), file);
  EXPECT_FALSE(bad.ok);
  EXPECT_NE(bad.error.find("open"), std::string::npos) << bad.error;
}

// A measured twin: the ship a feed samples, and a twin that has taken `items` of it.
core::TwinConfig ShipConfig() {
  core::TwinConfig cfg;
  cfg.seed = 17;
  cfg.sea.sea_state = 5;
  cfg.sea.encounter_angle_rad = core::Deg(135);
  cfg.controller.mode = core::ControllerMode::kVsc;
  return cfg;
}

void ExpectSameEstimator(const core::TwinState& a, const core::TwinState& b,
                         const std::string& what) {
  const core::EstimatorState &ea = a.estimator, &eb = b.estimator;
  for (int i = 0; i < core::kEstStates; ++i) {
    EXPECT_EQ(std::bit_cast<uint64_t>(ea.x[i]), std::bit_cast<uint64_t>(eb.x[i])) << what;
    for (int k = 0; k < core::kEstStates; ++k) {
      EXPECT_EQ(std::bit_cast<uint64_t>(ea.P(i, k)), std::bit_cast<uint64_t>(eb.P(i, k)))
          << what << " P(" << i << "," << k << ")";
    }
  }
  EXPECT_EQ(ea.status, eb.status) << what;
  EXPECT_EQ(ea.updates, eb.updates) << what;
  EXPECT_EQ(ea.nis_dof, eb.nis_dof) << what;
  EXPECT_EQ(std::bit_cast<uint64_t>(a.time_origin_s), std::bit_cast<uint64_t>(b.time_origin_s))
      << what;
  EXPECT_EQ(std::bit_cast<uint64_t>(a.last_ship_t_s), std::bit_cast<uint64_t>(b.last_ship_t_s))
      << what;
  EXPECT_TRUE(a.advice == b.advice) << what;
}

// A measured twin survives snapshot and restore bit for bit (before its first item, and after
// many), and the restored twin takes the next items exactly as the original does.
TEST(Snapshot, MeasuredTwinRestoresAndContinuesBitForBit) {
  const TwinSpec spec = Spec("ship", {{"source", "measured"}});
  ASSERT_EQ(spec.config.source, core::TwinSource::kMeasured);
  for (int items : {0, 1, 60, 400}) {
    const std::string what = std::to_string(items) + " items";
    core::Twin twin(spec.config);
    core::testing::ShipFeed feed(ShipConfig(), 10, 99);
    for (int i = 0; i < items; ++i) ASSERT_TRUE(twin.Measure(feed.Next()).applied);
    core::Twin restored = RoundTrip(spec, twin);
    ExpectSameTwin(twin, restored, what + " (at restore)");
    ExpectSameEstimator(twin.state(), restored.state(), what + " (at restore)");
    for (int i = 0; i < 100; ++i) {
      const core::Measurement m = feed.Next();
      const core::MeasureResult a = twin.Measure(m), b = restored.Measure(m);
      ASSERT_EQ(a.telemetry_due, b.telemetry_due);
      ASSERT_EQ(std::bit_cast<uint64_t>(a.report.nis), std::bit_cast<uint64_t>(b.report.nis));
    }
    ExpectSameTwin(twin, restored, what + " (after 100 items)");
    ExpectSameEstimator(twin.state(), restored.state(), what + " (after 100 items)");
  }
  // The record: absent channels are null (read back as NaN), the covariance row-major.
  core::Twin twin(spec.config);
  core::testing::ShipFeed feed(ShipConfig(), 10, 98);
  for (int i = 0; i < 20; ++i) twin.Measure(feed.Next());
  const json st = RecordJson(EncodeSnapshotRecord(spec, twin))["state"];
  EXPECT_TRUE(st["last"]["p_rad_s"].is_null());
  EXPECT_TRUE(st["last"]["fin_angle_rad"].is_null());
  EXPECT_EQ(st["last"]["phi_rad"], twin.state().last->phi_rad);
  EXPECT_EQ(st["last"].size(), 9u);
  ASSERT_EQ(st["estimator"]["P"].size(), 121u);
  EXPECT_EQ(st["estimator"]["P"][1], twin.state().estimator->P(0, 1));
  EXPECT_EQ(st["estimator"]["P"][11], twin.state().estimator->P(1, 0));
  EXPECT_EQ(st["estimator"]["x"].size(), 11u);
  EXPECT_EQ(st["time_origin_s"], twin.time_origin_s());
  EXPECT_NEAR(twin.time_origin_s(), 1000.1, 1e-9);
  const core::Twin restored = RoundTrip(spec, twin);
  EXPECT_TRUE(std::isnan(restored.state().last->p_rad_s));
  EXPECT_EQ(restored.state().last->phi_rad, twin.state().last->phi_rad);
}

// A state file of a build without measured twins (no estimator, origin, last item or advice)
// restores: a simulated twin continues exactly, a measured one starts from its defaults.
TEST(Snapshot, StateFilesWithoutTheEstimatorMembersRestore) {
  const TwinSpec sim = Spec("sim");
  core::Twin twin(sim.config);
  StepN(twin, 50);
  json j = RecordJson(EncodeSnapshotRecord(sim, twin));
  for (const char* member : {"estimator", "time_origin_s", "last_ship_t_s", "last", "advice"}) {
    ASSERT_TRUE(j["state"].contains(member)) << member;
    j["state"].erase(member);
  }
  const SnapshotReadResult r = DecodeSnapshot(EncodeSnapshot(std::vector{Frame(j.dump())}, 0));
  ASSERT_TRUE(r.problems.empty()) << r.problems[0].Text();
  ASSERT_EQ(r.twins.size(), 1u);
  core::Twin restored = r.twins[0].Restore();
  ExpectSameTwin(twin, restored, "without the estimator members");
  StepN(twin, 50);
  StepN(restored, 50);
  ExpectSameTwin(twin, restored, "without the estimator members, 50 ticks on");
  EXPECT_FALSE(restored.state().estimator->initialised);
  EXPECT_TRUE(std::isnan(restored.state().time_origin_s));
  // Each member alone may be missing too.
  const json full = RecordJson(EncodeSnapshotRecord(sim, twin));
  for (const char* member : {"estimator", "time_origin_s", "last_ship_t_s", "last", "advice"}) {
    json k = full;
    k["state"].erase(member);
    const SnapshotReadResult one = DecodeSnapshot(EncodeSnapshot(std::vector{Frame(k.dump())}, 0));
    EXPECT_TRUE(one.problems.empty()) << member;
    EXPECT_EQ(one.twins.size(), 1u) << member;
  }
}

// A measured twin's state written before the steady offsets and the variance matching of
// K_w,fin: the sea's arrays hold 5 parameters and the sums are absent. It restores with the
// five as they were, the offsets at their prior from the next item, and the record of K_w,fin
// seeded from the filter's own estimate, so the reported K_w,fin continues instead of falling
// back to the prior.
TEST(Snapshot, SeaEstimatesOfFiveParametersRestore) {
  const TwinSpec spec = Spec("sea5", {{"source", "measured"}});
  core::Twin twin(spec.config);
  core::testing::ShipFeed feed(ShipConfig(), 10, 96);
  for (int i = 0; i < 1500; ++i) ASSERT_TRUE(twin.Measure(feed.Next()).applied);
  const core::EstimatorState& e = twin.state().estimator;
  ASSERT_TRUE(e.sea_initialised);
  // 150 s of SS5: the filter's own K_w,fin has settled, so an old file's estimate is seeded.
  const double settled = core::SeaTuning{}.kw_fin_settled_sd;
  ASSERT_LT(e.sea_P(core::kSeaLnKwFin, core::kSeaLnKwFin), settled * settled);
  json j = RecordJson(EncodeSnapshotRecord(spec, twin));
  json& est = j["state"]["estimator"];
  const int n = core::kSeaParams, old = core::kSeaParamsBeforeOffsets;
  json sea = json::array(), P = json::array(), cross = json::array();
  for (int r = 0; r < old; ++r) {
    sea.push_back(est["sea"][r]);
    for (int c = 0; c < old; ++c) P.push_back(est["sea_P"][r * n + c]);
  }
  for (int r = 0; r < core::kEstStates; ++r) {
    for (int c = 0; c < old; ++c) cross.push_back(est["sea_cross"][r * n + c]);
  }
  est["sea"] = sea;
  est["sea_P"] = P;
  est["sea_cross"] = cross;
  for (const char* member :
       {"kw_weight_s", "kw_weight2_s", "kw_ratio_sum_s", "kw_theta", "kw_var"}) {
    ASSERT_TRUE(est.contains(member)) << member;
    est.erase(member);
  }
  const SnapshotReadResult r = DecodeSnapshot(EncodeSnapshot(std::vector{Frame(j.dump())}, 0));
  ASSERT_TRUE(r.problems.empty()) << r.problems[0].Text();
  core::Twin restored = r.twins[0].Restore();
  const core::EstimatorState& b = restored.state().estimator;
  for (int i = 0; i < old; ++i) {
    EXPECT_EQ(b.sea[i], e.sea[i]) << i;
    for (int k = 0; k < old; ++k) EXPECT_EQ(b.sea_P(i, k), e.sea_P(i, k)) << i << "," << k;
  }
  EXPECT_EQ(b.sea_P(core::kSeaRudderOffset, core::kSeaRudderOffset), 0.0);
  EXPECT_LT(b.kw_weight_s, 0);  // absent: to be seeded
  const core::Measurement next = feed.Next();
  ASSERT_TRUE(restored.Measure(next).applied);
  ASSERT_TRUE(twin.Measure(next).applied);
  const core::EstimatorModel m = restored.estimator_model();
  // The offsets start again from their prior (the filter's update narrows them a little).
  EXPECT_LE(b.sea_P(core::kSeaRudderOffset, core::kSeaRudderOffset),
            std::pow(m.sea.prior_sd_rudder_offset_rad, 2));
  EXPECT_GT(b.sea_P(core::kSeaRudderOffset, core::kSeaRudderOffset),
            0.5 * std::pow(m.sea.prior_sd_rudder_offset_rad, 2));
  // The record of K_w,fin was seeded from the filter's estimate and continues from it.
  EXPECT_GT(b.kw_weight_s, 0);
  EXPECT_GT(b.kw_var, 0);
  const core::SeaReading was = core::ReadSea(m, e), is = core::ReadSea(m, b);
  EXPECT_NEAR(std::log(is.waves.kw_fin / was.waves.kw_fin), 0, 0.1);
  EXPECT_NEAR(is.sd[core::kSeaLnKwFin], was.sd[core::kSeaLnKwFin], 0.5 * was.sd[core::kSeaLnKwFin]);
}

// The new members are read strictly: wrong sizes, unknown or missing channels, a non-finite
// estimate on a live twin, and an origin without a last item time are refused.
TEST(Snapshot, BadEstimatorMembersAreRefused) {
  const TwinSpec spec = Spec("est", {{"source", "measured"}});
  core::Twin twin(spec.config);
  core::testing::ShipFeed feed(ShipConfig(), 10, 97);
  for (int i = 0; i < 30; ++i) twin.Measure(feed.Next());
  const json record = RecordJson(EncodeSnapshotRecord(spec, twin));
  for (const auto& [what, edit] : std::vector<std::pair<std::string, std::function<void(json&)>>>{
           {"state/estimator/P", [](json& j) { j["state"]["estimator"]["P"].erase(0); }},
           {"state/estimator/x", [](json& j) { j["state"]["estimator"]["x"].push_back(0.0); }},
           {"state/estimator/x/3", [](json& j) { j["state"]["estimator"]["x"][3] = "zero"; }},
           {"state/estimator/nis_dof", [](json& j) { j["state"]["estimator"]["nis_dof"] = 0.5; }},
           {"state/estimator/status",
            [](json& j) { j["state"]["estimator"]["status"] = "asleep"; }},
           {"state/estimator/nis: missing", [](json& j) { j["state"]["estimator"].erase("nis"); }},
           {"state/last/heave_m", [](json& j) { j["state"]["last"]["heave_m"] = 0.1; }},
           {"state/last/phi_rad: missing", [](json& j) { j["state"]["last"].erase("phi_rad"); }},
           {"state/last/psi_rad", [](json& j) { j["state"]["last"]["psi_rad"] = "north"; }},
           {"state/advice", [](json& j) { j["state"]["advice"] = json::array({0.0}); }},
           {"estimator state is not finite",
            [](json& j) { j["state"]["estimator"]["P"][12] = "nan"; }},
           {"time_origin_s and last_ship_t_s",
            [](json& j) { j["state"]["last_ship_t_s"] = "nan"; }},
       }) {
    json j = record;
    edit(j);
    const SnapshotReadResult r = DecodeSnapshot(EncodeSnapshot(std::vector{Frame(j.dump())}, 0));
    EXPECT_TRUE(r.twins.empty()) << what;
    ASSERT_EQ(r.problems.size(), 1u) << what;
    EXPECT_EQ(r.problems[0].twin_id, "est") << what;
    EXPECT_NE(r.problems[0].reason.find(what), std::string::npos) << r.problems[0].Text();
  }
}

}  // namespace
}  // namespace shiptwin::api
