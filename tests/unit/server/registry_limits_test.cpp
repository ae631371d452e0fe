// server/twin_registry limits (--max-sim-load on create, fork and PATCH,
// --max-subscribers-per-twin) and the --state-dir path: CopyAll + the snapshot codec + Restore()
// give back a twin that continues bit for bit, with its event log and a `restored` event; the
// Snapshotter writes, restores, reports and keeps aside damaged files, and locks its folder.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "api/snapshot.h"
#include "server/logging.h"
#include "server/router.h"
#include "server/snapshotter.h"
#include "server/twin_registry.h"

namespace shiptwin::server {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

api::TwinSpec Spec(const std::string& id, double time_scale = 1.0, double control_hz = 50) {
  api::TwinSpec s;
  s.id = id;
  s.id_given = s.seed_given = true;
  s.config.seed = 17;
  s.config.time_scale = time_scale;
  s.config.control_hz = control_hz;
  s.config.telemetry_hz = 10;
  api::ResolveDefaults(s, id, 17);
  return s;
}

// --max-sim-load weighs a twin by what its ticks cost (server/cost_model.h): a CVODE tick counts
// as many RK4 ticks, so three CVODE twins at 100 Hz x 100 cannot pass for 30,000 ticks/s.
TEST(RegistryLimits, ATwinIsChargedItsMeasuredCost) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  RegistryOptions options;
  options.max_sim_load = 100000;
  TwinRegistry registry(scheduler, metrics, options);
  const double w = scheduler.costs().Weight(core::IntegratorKind::kCvode);
  ASSERT_GT(w, 10);
  EXPECT_TRUE(registry.Create(Spec("rk4", 100, 100), TwinRegistry::CreateMode::kPost).ok());
  EXPECT_EQ(registry.sim_load(), 10000);
  api::TwinSpec heavy = Spec("cvode", 100, 100);
  heavy.config.integrator = core::IntegratorKind::kCvode;
  auto refused = registry.Create(heavy, TwinRegistry::CreateMode::kPost);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.problem().status, 429);
  EXPECT_EQ(refused.problem().errors.at(0).pointer, "/time_scale");
  EXPECT_NE(refused.problem().detail.find("cvode"), std::string::npos);
  EXPECT_EQ(registry.sim_load(), 10000);
  api::TwinSpec light = Spec("cvode-slow", 1, 50);
  light.config.integrator = core::IntegratorKind::kCvode;
  ASSERT_TRUE(registry.Create(light, TwinRegistry::CreateMode::kPost).ok());
  EXPECT_NEAR(registry.sim_load(), 10000 + 50 * w, 1e-6);
  // The weight moves with measurements; a deletion gives back exactly what was charged.
  for (int i = 0; i < 200; ++i) scheduler.costs().Observe(core::IntegratorKind::kCvode, 1e7);
  EXPECT_GT(scheduler.costs().Weight(core::IntegratorKind::kCvode), w);
  ASSERT_TRUE(registry.Delete("cvode-slow"));
  EXPECT_NEAR(registry.sim_load(), 10000, 1e-6);
}

TEST(RegistryLimits, SimulatedLoadIsBounded) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  RegistryOptions options;
  options.max_twins = 100;
  options.history_s = 10;
  options.max_sim_load = 1000;  // ticks/s
  TwinRegistry registry(scheduler, metrics, options);
  EXPECT_TRUE(registry.Create(Spec("a", 10, 50), TwinRegistry::CreateMode::kPost).ok());  // 500
  EXPECT_EQ(registry.sim_load(), 500);
  auto over = registry.Create(Spec("b", 12, 50), TwinRegistry::CreateMode::kPost);  // +600
  ASSERT_FALSE(over.ok());
  EXPECT_EQ(over.problem().status, 429);
  ASSERT_FALSE(over.problem().errors.empty());
  EXPECT_EQ(over.problem().errors[0].pointer, "/time_scale");
  EXPECT_NE(over.problem().detail.find("--max-sim-load"), std::string::npos);
  EXPECT_EQ(registry.size(), 1u);
  EXPECT_EQ(registry.sim_load(), 500);  // a refusal changes nothing
  EXPECT_TRUE(registry.Create(Spec("b", 10, 50), TwinRegistry::CreateMode::kPost).ok());
  EXPECT_EQ(registry.sim_load(), 1000);
  // A fork adds its load too.
  std::optional<core::Twin> copy;
  registry.WithTwin("a", [&](TwinEntry& e, Shard&) { copy.emplace(e.twin); });
  auto fork = registry.Adopt(api::TwinSpec{}, *copy);
  ASSERT_FALSE(fork.ok());
  EXPECT_EQ(fork.problem().status, 429);
  // PATCH time_scale through the router: a rise over the limit is refused, a fall is not.
  std::atomic<bool> ready{true};
  StaticFiles files("");
  Router router(RouterContext{registry, metrics, files, ready, 10, 2, "t"});
  HttpRequest patch;
  patch.method = "PATCH";
  patch.target = "/api/v1/twins/a";
  patch.content_type = "application/merge-patch+json";
  patch.body = R"({"time_scale": 11})";
  HttpResponse r = router.Handle(patch);
  EXPECT_EQ(r.status, 429) << r.body;
  EXPECT_NE(r.body.find("/time_scale"), std::string::npos);
  registry.WithTwin("a", [&](TwinEntry& e, Shard&) { EXPECT_EQ(e.twin.config().time_scale, 10); });
  patch.body = R"({"time_scale": 2})";
  EXPECT_EQ(router.Handle(patch).status, 200);
  EXPECT_EQ(registry.sim_load(), 600);
  EXPECT_TRUE(registry.Delete("b"));
  EXPECT_EQ(registry.sim_load(), 100);
  EXPECT_TRUE(registry.Delete("a"));
  EXPECT_EQ(registry.sim_load(), 0);
}

TEST(RegistryLimits, SubscribersPerTwinAreBounded) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  RegistryOptions options;
  options.max_subscribers_per_twin = 2;
  TwinRegistry registry(scheduler, metrics, options);
  ASSERT_TRUE(registry.Create(Spec("a"), TwinRegistry::CreateMode::kPost).ok());
  auto s1 = std::make_shared<StreamSink>();
  auto s2 = std::make_shared<StreamSink>();
  auto s3 = std::make_shared<StreamSink>();
  EXPECT_TRUE(registry.Subscribe("a", s1, 0, true, std::nullopt, nullptr).ok());
  EXPECT_TRUE(registry.Subscribe("a", s2, 0, true, std::nullopt, nullptr).ok());
  EXPECT_TRUE(registry.Subscribe("a", s2, 5, true, std::nullopt, nullptr).ok());  // same sink
  auto third = registry.Subscribe("a", s3, 0, true, std::nullopt, nullptr);
  ASSERT_FALSE(third.ok());
  EXPECT_EQ(third.problem().status, 429);
  EXPECT_EQ(s3->queued(), 0u);  // no hello for a refused subscription
  // The upgrade is refused before it happens, with 429.
  std::atomic<bool> ready{true};
  StaticFiles files("");
  Router router(RouterContext{registry, metrics, files, ready, 10, 2, "t"});
  HttpRequest up;
  up.method = "GET";
  up.target = "/api/v1/twins/a/stream";
  auto resolved = router.ResolveStream(up);
  ASSERT_TRUE(std::holds_alternative<HttpResponse>(resolved));
  EXPECT_EQ(std::get<HttpResponse>(resolved).status, 429);
  registry.Unsubscribe("a", s1.get());
  EXPECT_TRUE(registry.Subscribe("a", s3, 0, true, std::nullopt, nullptr).ok());
  EXPECT_TRUE(std::holds_alternative<HttpResponse>(router.ResolveStream(up)));
}

// Steps a twin as a worker would.
void Advance(TwinRegistry& registry, ServerMetrics& metrics, const std::string& id, int ticks) {
  registry.WithTwin(id, [&](TwinEntry& e, Shard&) {
    for (int i = 0; i < ticks; ++i) {
      if (e.twin.Step().telemetry_due) PublishTelemetry(e, 1000 + i, metrics);
    }
  });
}

// Everything the engine would carry into the future, as bytes.
std::string StateBytes(TwinRegistry& registry, const std::string& id) {
  std::string out;
  registry.WithTwin(
      id, [&](TwinEntry& e, Shard&) { out = api::EncodeSnapshotRecord(e.identity, e.twin); });
  return out;
}

TEST(RegistrySnapshot, CopyEncodeRestoreContinuesBitForBit) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);  // workers never started: the test steps the twins
  TwinRegistry live(scheduler, metrics, {});
  api::TwinSpec spec = Spec("keep");
  spec.name = "kept twin";
  spec.name_given = true;
  ASSERT_TRUE(live.Create(spec, TwinRegistry::CreateMode::kPost).ok());
  ASSERT_TRUE(live.Create(Spec("paused"), TwinRegistry::CreateMode::kPost).ok());
  Advance(live, metrics, "keep", 137);
  live.WithTwin("keep", [&](TwinEntry& e, Shard&) {
    EmitEvent(e, api::EventKind::kSetpointChanged, {{"setpoint_deg", 3}}, metrics);
  });
  Advance(live, metrics, "keep", 50);
  live.WithTwin("paused", [&](TwinEntry& e, Shard&) {
    e.twin.SetPaused(true);
    EmitEvent(e, api::EventKind::kPaused, json::object(), metrics);
  });

  std::vector<std::string> records;
  live.CopyAll(kSnapshotEvents, [&](std::vector<TwinCopy>& batch) {
    for (const TwinCopy& c : batch) {
      json events = json::array();
      for (const SharedText& t : c.events) events.push_back(*t);
      records.push_back(api::EncodeSnapshotRecord(
          c.identity, c.config, c.state,
          {{"events_emitted", c.events_emitted}, {"events", std::move(events)}}));
    }
  });
  ASSERT_EQ(records.size(), 2u);
  const api::SnapshotReadResult read = api::DecodeSnapshot(api::EncodeSnapshot(records, 42));
  ASSERT_TRUE(read.problems.empty());
  ASSERT_EQ(read.twins.size(), 2u);

  Scheduler scheduler2(1, metrics);
  RegistryOptions tight;
  tight.max_twins = 1;  // limits do not apply to restored twins
  TwinRegistry restored(scheduler2, metrics, tight);
  for (const api::DecodedRecord& r : read.twins) {
    ASSERT_TRUE(restored.Restore(r.spec, r.Restore(), r.extras, {{"why", "test"}}).ok());
  }
  EXPECT_EQ(restored.size(), 2u);
  EXPECT_EQ(StateBytes(restored, "keep"), StateBytes(live, "keep"));
  EXPECT_EQ(StateBytes(restored, "paused"), StateBytes(live, "paused"));
  restored.WithTwin("keep", [&](TwinEntry& e, Shard&) {
    EXPECT_EQ(e.identity.name, "kept twin");
    ASSERT_EQ(e.events.size(), 2u);  // setpoint_changed, restored
    EXPECT_NE(e.events[0].json->find("setpoint_changed"), std::string::npos);
    EXPECT_EQ(e.events[0].event_id, 1u);
    EXPECT_NE(e.events[1].json->find("\"restored\""), std::string::npos);
    EXPECT_EQ(e.events[1].event_id, 2u);
    EXPECT_EQ(e.events_emitted, 2u);
  });
  restored.WithTwin("paused", [&](TwinEntry& e, Shard&) {
    EXPECT_EQ(e.twin.state().status, core::TwinStatus::kPaused);
  });
  // The same future: both step identically from here.
  Advance(live, metrics, "keep", 500);
  Advance(restored, metrics, "keep", 500);
  EXPECT_EQ(StateBytes(restored, "keep"), StateBytes(live, "keep"));
  // An id already hosted is refused.
  EXPECT_EQ(restored.Restore(read.twins[0].spec, read.twins[0].Restore(), nullptr, nullptr)
                .problem()
                .status,
            409);
}

TEST(RegistrySnapshot, HostileExtrasAreSanitised) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  TwinRegistry registry(scheduler, metrics, {});
  api::TwinSpec spec = Spec("x");
  const json extras = {{"events_emitted", "many"},
                       {"events", {"not json", 5, "[1]", R"({"kind":"paused"})"}}};
  ASSERT_TRUE(registry.Restore(spec, core::Twin(spec.config), extras, json::object()).ok());
  registry.WithTwin("x", [&](TwinEntry& e, Shard&) {
    ASSERT_EQ(e.events.size(), 2u);  // the one object, then `restored`
    EXPECT_EQ(*e.events[0].json, R"({"kind":"paused"})");
    EXPECT_EQ(e.events_emitted, 2u);
  });
}

class SnapshotterTest : public ::testing::Test {
 protected:
  SnapshotterTest()
      : dir_(fs::temp_directory_path() / ("shiptwin-snap-" + std::to_string(::getpid()))),
        log_(LogLevel::kError, LogFormat::kText, log_text_) {
    fs::remove_all(dir_);
  }
  ~SnapshotterTest() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::ostringstream log_text_;
  Logger log_;
};

TEST_F(SnapshotterTest, WritesRestoresAndLocksItsFolder) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  TwinRegistry registry(scheduler, metrics, {});
  for (const char* id : {"a", "b", "c"}) {
    ASSERT_TRUE(registry.Create(Spec(id), TwinRegistry::CreateMode::kPost).ok());
    Advance(registry, metrics, id, 25);
  }
  {
    Snapshotter snap(registry, metrics, log_, dir_.string(), 60);
    ASSERT_EQ(snap.Open(), "");
    Snapshotter second(registry, metrics, log_, dir_.string(), 60);
    EXPECT_NE(second.Open().find("another shiptwin-server"), std::string::npos);
    const RestoreReport first = snap.RestoreAll();  // a first start: nothing there
    EXPECT_FALSE(first.file_found);
    EXPECT_TRUE(snap.Final());
    EXPECT_EQ(metrics.snapshots_total.load(), 1u);
    EXPECT_EQ(metrics.snapshot_last_twins.load(), 3u);
  }
  ServerMetrics metrics2;
  Scheduler scheduler2(1, metrics2);
  TwinRegistry back(scheduler2, metrics2, {});
  Snapshotter snap(back, metrics2, log_, dir_.string(), 60);
  ASSERT_EQ(snap.Open(), "");  // the lock was released with the first one
  const RestoreReport report = snap.RestoreAll();
  EXPECT_TRUE(report.file_found);
  EXPECT_EQ(report.restored, 3u);
  EXPECT_EQ(report.problems, 0u);
  EXPECT_TRUE(report.kept_aside.empty());
  for (const char* id : {"a", "b", "c"}) EXPECT_EQ(StateBytes(back, id), StateBytes(registry, id));
}

TEST_F(SnapshotterTest, DamagedRecordsAreSkippedAndTheFileKeptAside) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  TwinRegistry registry(scheduler, metrics, {});
  for (const char* id : {"a", "b", "c"}) {
    ASSERT_TRUE(registry.Create(Spec(id), TwinRegistry::CreateMode::kPost).ok());
  }
  {
    Snapshotter snap(registry, metrics, log_, dir_.string(), 60);
    ASSERT_EQ(snap.Open(), "");
    ASSERT_TRUE(snap.SnapshotNow());
  }
  const fs::path file = dir_ / std::string(kSnapshotFileName);
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  // Flip a byte in the middle record's payload, then cut the last record short.
  const size_t record = (bytes.size() - api::kSnapshotHeaderBytes) / 3;
  bytes[api::kSnapshotHeaderBytes + record + record / 2] ^= 0x5a;
  bytes.resize(bytes.size() - 100);
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out << bytes;
  }
  {
    ServerMetrics metrics2;
    Scheduler scheduler2(1, metrics2);
    TwinRegistry back(scheduler2, metrics2, {});
    Snapshotter snap(back, metrics2, log_, dir_.string(), 60);
    ASSERT_EQ(snap.Open(), "");
    const RestoreReport report = snap.RestoreAll();
    EXPECT_EQ(report.restored, 1u);
    EXPECT_EQ(report.problems, 2u);
    ASSERT_FALSE(report.kept_aside.empty());
    EXPECT_TRUE(fs::exists(report.kept_aside));
    EXPECT_EQ(fs::file_size(report.kept_aside), bytes.size());
    EXPECT_EQ(metrics2.snapshot_restore_problems_total.load(), 2u);
    EXPECT_NE(log_text_.str().find("snapshot record skipped"), std::string::npos);
  }
  // Garbage: nothing restored, nothing fatal.
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out << "not a snapshot at all";
  }
  ServerMetrics metrics3;
  Scheduler scheduler3(1, metrics3);
  TwinRegistry none(scheduler3, metrics3, {});
  Snapshotter snap(none, metrics3, log_, dir_.string(), 60);
  ASSERT_EQ(snap.Open(), "");
  const RestoreReport garbage = snap.RestoreAll();
  EXPECT_TRUE(garbage.file_found);
  EXPECT_EQ(garbage.restored, 0u);
  EXPECT_GE(garbage.problems, 1u);
  EXPECT_FALSE(garbage.kept_aside.empty());
}

TEST_F(SnapshotterTest, AFolderThatCannotBeMadeIsAnError) {
  ServerMetrics metrics;
  Scheduler scheduler(1, metrics);
  TwinRegistry registry(scheduler, metrics, {});
  fs::create_directories(dir_);
  std::ofstream(dir_ / "file") << "x";
  Snapshotter snap(registry, metrics, log_, (dir_ / "file" / "sub").string(), 60);
  EXPECT_NE(snap.Open().find("--state-dir"), std::string::npos);
}

}  // namespace
}  // namespace shiptwin::server
