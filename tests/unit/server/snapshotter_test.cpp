// The Snapshotter against a hostile or failing state folder: planted links in place of the lock
// file and the snapshot are never followed; snapshots that fail are counted, turn /readyz 503
// with the reason after kSnapshotFailuresUnready in a row (or when none succeeds for the stale
// bound) and 200 again after a good one; a failed final snapshot is an error. Runs as root in CI:
// failures are made with a folder in the snapshot's place (rename: EISDIR) and with the state
// folder replaced by a file (ENOTDIR), never with permissions.
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "server/logging.h"
#include "server/router.h"
#include "server/snapshotter.h"
#include "server/static_files.h"
#include "server/twin_registry.h"

namespace shiptwin::server {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

api::TwinSpec Spec(const std::string& id) {
  api::TwinSpec s;
  s.id = id;
  s.id_given = s.seed_given = true;
  s.config.seed = 21;
  s.config.telemetry_hz = 10;
  api::ResolveDefaults(s, id, 21);
  return s;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

bool IsRegular(const fs::path& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

class SnapshotterSafetyTest : public ::testing::Test {
 protected:
  SnapshotterSafetyTest()
      : root_(fs::temp_directory_path() / ("shiptwin-snapsafe-" + std::to_string(::getpid()))),
        dir_(root_ / "state"),
        outside_(root_ / "outside"),
        log_(LogLevel::kInfo, LogFormat::kText, log_text_),
        scheduler_(1, metrics_),
        registry_(scheduler_, metrics_, {}),
        static_files_(root_.string()),
        router_(RouterContext{registry_, metrics_, static_files_, ready_, 60, 2, "9.9.9"}) {
    fs::remove_all(root_);
    fs::create_directories(outside_);
    ready_.store(true);
  }
  ~SnapshotterSafetyTest() override {
    std::error_code ec;
    fs::remove_all(root_, ec);
  }
  HttpResponse Readyz() const {
    return router_.Handle(HttpRequest{"GET", "/readyz", "", "", "", ""});
  }

  fs::path root_, dir_, outside_;
  std::ostringstream log_text_;
  Logger log_;
  ServerMetrics metrics_;
  Scheduler scheduler_;
  TwinRegistry registry_;
  StaticFiles static_files_;
  std::atomic<bool> ready_{false};
  Router router_;
};

TEST_F(SnapshotterSafetyTest, ALinkedLockFileIsReplacedNeverFollowed) {
  const fs::path secret = outside_ / "secret";
  const fs::path folder = outside_ / "a-folder";
  const fs::path gone = outside_ / "gone";
  fs::create_directories(folder);
  for (const fs::path& target : {secret, folder, gone}) {
    SCOPED_TRACE(target);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    { std::ofstream(secret, std::ios::trunc) << "secret"; }
    ::chmod(secret.c_str(), 0600);
    fs::create_symlink(target, dir_ / "lock");
    Snapshotter snap(registry_, metrics_, log_, dir_.string(), 60);
    ASSERT_EQ(snap.Open(), "");
    EXPECT_TRUE(IsRegular(dir_ / "lock"));
    EXPECT_EQ(Slurp(secret), "secret");
    EXPECT_EQ(fs::status(secret).permissions(), fs::perms::owner_read | fs::perms::owner_write);
    EXPECT_TRUE(fs::is_empty(folder));
    EXPECT_FALSE(fs::exists(fs::symlink_status(gone)));
    EXPECT_NE(log_text_.str().find("lock file was not a regular file"), std::string::npos);
    // The new lock locks: a second server is refused.
    Snapshotter second(registry_, metrics_, log_, dir_.string(), 60);
    EXPECT_NE(second.Open().find("another shiptwin-server"), std::string::npos);
  }
}

TEST_F(SnapshotterSafetyTest, ALinkedSnapshotIsReportedNotRestored) {
  for (const char* id : {"a", "b"}) {
    ASSERT_TRUE(registry_.Create(Spec(id), TwinRegistry::CreateMode::kPost).ok());
  }
  {
    Snapshotter snap(registry_, metrics_, log_, dir_.string(), 60);
    ASSERT_EQ(snap.Open(), "");
    ASSERT_TRUE(snap.SnapshotNow());
  }
  const fs::path file = dir_ / std::string(kSnapshotFileName);
  const fs::path moved = outside_ / "twins.snapshot";
  fs::rename(file, moved);
  ::chmod(moved.c_str(), 0600);
  const std::string bytes = Slurp(moved);
  for (const fs::path& target : {moved, outside_, outside_ / "gone"}) {
    SCOPED_TRACE(target);
    std::error_code ec;
    fs::remove(file, ec);
    fs::create_symlink(target, file);
    ServerMetrics metrics;
    Scheduler scheduler(1, metrics);
    TwinRegistry back(scheduler, metrics, {});
    Snapshotter snap(back, metrics, log_, dir_.string(), 60);
    ASSERT_EQ(snap.Open(), "");
    const RestoreReport report = snap.RestoreAll();
    EXPECT_TRUE(report.file_found);
    EXPECT_EQ(report.restored, 0u);
    EXPECT_EQ(report.problems, 1u);
    EXPECT_EQ(report.kept_aside, "");
    EXPECT_EQ(back.size(), 0u);
    EXPECT_NE(log_text_.str().find("not a regular file"), std::string::npos);
    for (const auto& e : fs::directory_iterator(dir_)) {
      EXPECT_EQ(e.path().filename().string().find(".bad-"), std::string::npos) << e.path();
    }
    // The next snapshot replaces the link itself.
    ASSERT_TRUE(snap.SnapshotNow());
    EXPECT_TRUE(IsRegular(file));
    EXPECT_EQ(Slurp(moved), bytes);
  }
}

TEST_F(SnapshotterSafetyTest, FailuresInARowTurnReadinessOffUntilAGoodSnapshot) {
  ASSERT_TRUE(registry_.Create(Spec("kept"), TwinRegistry::CreateMode::kPost).ok());
  Snapshotter snap(registry_, metrics_, log_, dir_.string(), 60);
  ASSERT_EQ(snap.Open(), "");
  ASSERT_TRUE(snap.SnapshotNow());
  EXPECT_EQ(Readyz().status, 200);
  const fs::path file = dir_ / std::string(kSnapshotFileName);
  for (int round = 0; round < 2; ++round) {
    SCOPED_TRACE(round);
    // round 0: a folder in the snapshot's place; round 1: the state folder replaced by a file.
    const fs::path moved = root_ / "state.moved";
    if (round == 0) {
      fs::remove(file);
      fs::create_directories(file / "sub");
    } else {
      fs::rename(dir_, moved);
      std::ofstream(dir_) << "not a folder";
    }
    for (uint64_t n = 1; n <= kSnapshotFailuresUnready + 2; ++n) {
      EXPECT_FALSE(snap.SnapshotNow());
      EXPECT_EQ(metrics_.snapshot_consecutive_failures.load(), n);
      const HttpResponse r = Readyz();
      if (n < kSnapshotFailuresUnready) {
        EXPECT_EQ(r.status, 200) << n;
        continue;
      }
      EXPECT_EQ(r.status, 503) << n;
      EXPECT_NE(r.body.find("snapshots failing: " + std::to_string(n) + " in a row"),
                std::string::npos)
          << r.body;
      EXPECT_NE(r.body.find(round == 0 ? "Is a directory" : "Not a directory"), std::string::npos)
          << r.body;
    }
    const std::string metrics_text = metrics_.Render(registry_.Scrape(), true, "9.9.9");
    EXPECT_NE(metrics_text.find("shiptwin_snapshot_consecutive_failures " +
                                std::to_string(kSnapshotFailuresUnready + 2)),
              std::string::npos);
    if (round == 0) {
      fs::remove_all(file);
    } else {
      fs::remove(dir_);
      fs::rename(moved, dir_);
    }
    ASSERT_TRUE(snap.SnapshotNow());
    EXPECT_EQ(metrics_.snapshot_consecutive_failures.load(), 0u);
    EXPECT_EQ(Readyz().status, 200);
  }
  EXPECT_NE(log_text_.str().find("ERROR snapshots failing"), std::string::npos);
}

TEST_F(SnapshotterSafetyTest, NoGoodSnapshotForTheStaleBoundTurnsReadinessOff) {
  // A write that never returns counts no failure: the age of the last good snapshot does.
  const double interval = 20;
  Snapshotter snap(registry_, metrics_, log_, dir_.string(), interval);
  ASSERT_EQ(snap.Open(), "");
  snap.Start();
  const double bound = std::max(3 * interval, kSnapshotStaleMinS);
  const auto now = Clock::now();
  auto at = [&](double s) {
    return now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
  };
  EXPECT_EQ(SnapshotUnreadyReason(metrics_, at(bound - 1)), "");
  const std::string late = SnapshotUnreadyReason(metrics_, at(bound + 1));
  EXPECT_NE(late.find("none has completed"), std::string::npos) << late;
  EXPECT_NE(late.find("no good one since the start"), std::string::npos) << late;
  ASSERT_TRUE(snap.SnapshotNow());
  EXPECT_EQ(SnapshotUnreadyReason(metrics_, at(bound - 1)), "");
  const std::string later = SnapshotUnreadyReason(metrics_, at(2 * bound + 1));
  EXPECT_NE(later.find("the last good one was"), std::string::npos) << later;
  // A shorter interval: the 30 s floor.
  EXPECT_EQ(std::max(3 * 1.0, kSnapshotStaleMinS), 30.0);
}

TEST_F(SnapshotterSafetyTest, AFailedFinalSnapshotIsAnError) {
  ASSERT_TRUE(registry_.Create(Spec("last"), TwinRegistry::CreateMode::kPost).ok());
  for (int round = 0; round < 2; ++round) {
    SCOPED_TRACE(round);
    log_text_.str("");
    fs::remove_all(dir_);
    fs::remove_all(root_ / "state.moved");
    Snapshotter snap(registry_, metrics_, log_, dir_.string(), 3600);
    ASSERT_EQ(snap.Open(), "");
    snap.Start();
    if (round == 0) {
      fs::create_directories(dir_ / std::string(kSnapshotFileName) / "sub");
    } else {
      fs::rename(dir_, root_ / "state.moved");
      std::ofstream(dir_) << "not a folder";
    }
    EXPECT_FALSE(snap.Final());
    const std::string text = log_text_.str();
    EXPECT_NE(text.find("ERROR final snapshot failed"), std::string::npos) << text;
    EXPECT_NE(text.find("exit_status=3"), std::string::npos) << text;
    EXPECT_EQ(text.find("INFO final snapshot"), std::string::npos) << text;
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  EXPECT_EQ(kExitFinalSnapshotFailed, 3);
}

}  // namespace
}  // namespace shiptwin::server
