#include "server/snapshotter.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include "api/snapshot.h"
#include "server/thread_name.h"

namespace shiptwin::server {

namespace fs = std::filesystem;

Snapshotter::Snapshotter(TwinRegistry& registry, ServerMetrics& metrics, Logger& log,
                         std::string state_dir, double interval_s)
    : registry_(registry),
      metrics_(metrics),
      log_(log),
      dir_(std::move(state_dir)),
      interval_s_(interval_s) {}

Snapshotter::~Snapshotter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

std::string Snapshotter::path() const { return (fs::path(dir_) / kSnapshotFileName).string(); }

std::string Snapshotter::Open() {
  std::error_code ec;
  const fs::path dir(dir_);
  std::string leaf = dir_;
  while (leaf.size() > 1 && leaf.back() == '/') leaf.pop_back();
  // The folder holds every twin's state: made private (0700, before the umask) when this
  // creates it; an existing folder keeps its permissions.
  if (const fs::path parent = fs::path(leaf).parent_path(); !parent.empty()) {
    fs::create_directories(parent, ec);
    if (ec) return "--state-dir " + dir_ + ": cannot create it: " + ec.message();
  }
  if (::mkdir(leaf.c_str(), 0700) != 0 && errno != EEXIST) {
    return "--state-dir " + dir_ + ": cannot create it: " + std::strerror(errno);
  }
  if (!fs::is_directory(dir_, ec)) return "--state-dir " + dir_ + ": not a folder";
  const std::string lock_path = (dir / kLockFileName).string();
  api::LockFileOpen lock = api::OpenLockFile(lock_path);
  if (lock.fd < 0) return "--state-dir " + dir_ + ": not writable (" + lock.error + ")";
  if (!lock.replaced.empty()) {
    log_.Warn("lock file was not a regular file; replaced it (not followed)",
              {{"file", lock_path}, {"was", lock.replaced}});
  }
  lock_fd_ = lock.fd;
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(lock_fd_);
    lock_fd_ = -1;
    if (err == EWOULDBLOCK) {
      return "--state-dir " + dir_ + ": another shiptwin-server is using it (" + lock_path +
             " is locked)";
    }
    return "--state-dir " + dir_ + ": cannot lock " + lock_path + ": " + std::strerror(err);
  }
  // Holding the lock: every temporary snapshot file in the folder is a crash's leftover.
  std::string problems;
  const size_t stale = api::RemoveStaleSnapshotTemps(path(), &problems);
  if (stale > 0) {
    log_.Info("removed temporary snapshot files left by an earlier run",
              {{"folder", dir_}, {"files", static_cast<int64_t>(stale)}});
  }
  if (!problems.empty()) {
    log_.Warn("temporary snapshot files not removed", {{"folder", dir_}, {"problems", problems}});
  }
  return {};
}

RestoreReport Snapshotter::RestoreAll() {
  RestoreReport report;
  const std::string file = path();
  const auto started = std::chrono::steady_clock::now();
  api::SnapshotFileRead read = api::ReadSnapshotFile(file);
  report.file_found = read.exists;
  if (!read.exists) {
    log_.Info("no snapshot to restore (first start)", {{"file", file}});
    return report;
  }
  const int64_t now_s = std::chrono::duration_cast<std::chrono::seconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count();
  if (read.not_regular) {
    // Never followed or read (a link could point at any file of this machine); the next
    // snapshot's rename replaces the entry itself.
    ++report.problems;
    metrics_.snapshot_restore_problems_total.fetch_add(1);
    log_.Error("snapshot is not a regular file; not followed, starting without it",
               {{"file", file}, {"error", read.error}, {"link_target", read.link_target}});
    return report;
  }
  if (!read.error.empty()) {
    ++report.problems;
    metrics_.snapshot_restore_problems_total.fetch_add(1);
    report.kept_aside = api::KeepSnapshotAside(file, now_s);
    log_.Error("snapshot unreadable; starting without it",
               {{"file", file}, {"error", read.error}, {"kept_aside", report.kept_aside}});
    return report;
  }
  api::SnapshotReadResult& result = read.result;
  report.snapshot_created_unix_ns = result.created_unix_ns;
  for (const api::SnapshotProblem& p : result.problems) {
    log_.Error("snapshot record skipped", {{"file", file}, {"problem", p.Text()}});
  }
  report.problems += result.problems.size();
  const nlohmann::json details = {{"snapshot_created_unix_ns", result.created_unix_ns},
                                  {"file", std::string(kSnapshotFileName)}};
  for (const api::DecodedRecord& record : result.twins) {
    // Restore() checks what the engine assumes; a throw here must not stop the start.
    try {
      auto hosted = registry_.Restore(record.spec, record.Restore(), record.extras, details);
      if (!hosted) {
        ++report.problems;
        log_.Error(
            "snapshot record skipped",
            {{"file", file}, {"twin", record.spec.id}, {"problem", hosted.problem().detail}});
        continue;
      }
      ++report.restored;
    } catch (const std::exception& e) {
      ++report.problems;
      log_.Error("snapshot record skipped",
                 {{"file", file}, {"twin", record.spec.id}, {"problem", e.what()}});
    }
  }
  metrics_.twins_restored_total.fetch_add(report.restored);
  metrics_.snapshot_restore_problems_total.fetch_add(report.problems);
  if (report.problems > 0) {
    report.kept_aside = api::KeepSnapshotAside(file, now_s);
    log_.Warn("snapshot had problems; the file is kept aside",
              {{"file", file}, {"kept_aside", report.kept_aside}});
  }
  const double took =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  log_.Info("restored twins from snapshot",
            {{"file", file},
             {"twins", static_cast<int64_t>(report.restored)},
             {"problems", static_cast<int64_t>(report.problems)},
             {"snapshot_age_s", static_cast<double>(WallNowNs() - result.created_unix_ns) * 1e-9},
             {"duration_ms", took * 1e3}});
  return report;
}

std::string SnapshotUnreadyReason(const ServerMetrics& metrics,
                                  std::chrono::steady_clock::time_point now) {
  const uint64_t failures = metrics.snapshot_consecutive_failures.load();
  const double stale_after_s = metrics.snapshot_stale_after_s.load();
  const double since_good_s =
      static_cast<double>(
          std::chrono::duration_cast<std::chrono::nanoseconds>(now.time_since_epoch()).count() -
          metrics.snapshot_good_steady_ns.load()) *
      1e-9;
  const bool stale = stale_after_s > 0 && since_good_s > stale_after_s;
  if (failures < kSnapshotFailuresUnready && !stale) return {};
  std::string reason = "snapshots failing: ";
  if (failures > 0) {
    reason += std::to_string(failures) + " in a row";
    if (const int err = metrics.snapshot_last_errno.load(); err != 0) {
      reason += std::string(" (") + std::strerror(err) + ")";
    }
  } else {
    reason += "none has completed";
  }
  if (stale_after_s > 0) {
    char age[32];
    std::snprintf(age, sizeof age, "%.1f", since_good_s);
    reason += std::string("; ") +
              (metrics.snapshot_last_unix_ns.load() > 0 ? "the last good one was "
                                                        : "no good one since the start, ") +
              age + " s ago";
  }
  return reason;
}

api::SnapshotWriteResult Snapshotter::Write() {
  const auto started = std::chrono::steady_clock::now();
  const int64_t created = WallNowNs();
  std::vector<std::string> records;
  records.reserve(registry_.size());
  registry_.CopyAll(kSnapshotEvents, [&](std::vector<TwinCopy>& batch) {
    for (const TwinCopy& c : batch) {
      nlohmann::json events = nlohmann::json::array();
      for (const SharedText& text : c.events) events.push_back(*text);
      const nlohmann::json extras = {{"events_emitted", c.events_emitted},
                                     {"events", std::move(events)}};
      records.push_back(api::EncodeSnapshotRecord(c.identity, c.config, c.state, extras));
    }
  });
  std::string bytes = api::EncodeSnapshot(records, created);
  const size_t twins = records.size();
  records.clear();
  records.shrink_to_fit();
  api::SnapshotWriteResult written = api::WriteSnapshotFile(path(), bytes);
  const auto finished = std::chrono::steady_clock::now();
  const double took = std::chrono::duration<double>(finished - started).count();
  if (!written.ok) {
    metrics_.snapshot_failures_total.fetch_add(1);
    metrics_.snapshot_last_errno.store(written.error_code);
    const uint64_t in_a_row = metrics_.snapshot_consecutive_failures.fetch_add(1) + 1;
    // Once per run of failures at error level (and once more when /readyz turns 503); the
    // previous good file is still in place.
    log_.Log(failing_ ? LogLevel::kDebug : LogLevel::kError, "snapshot not written",
             {{"file", path()}, {"error", written.error}});
    if (in_a_row == kSnapshotFailuresUnready) {
      log_.Error("snapshots failing; /readyz answers 503 until one is written",
                 {{"file", path()},
                  {"failures_in_a_row", static_cast<int64_t>(in_a_row)},
                  {"error", written.error}});
    }
    failing_ = true;
    return written;
  }
  if (failing_) log_.Info("snapshots written again", {{"file", path()}});
  failing_ = false;
  metrics_.snapshot_consecutive_failures.store(0);
  metrics_.snapshot_good_steady_ns.store(
      std::chrono::duration_cast<std::chrono::nanoseconds>(finished.time_since_epoch()).count());
  metrics_.snapshots_total.fetch_add(1);
  metrics_.snapshot_last_unix_ns.store(created);
  metrics_.snapshot_last_bytes.store(bytes.size());
  metrics_.snapshot_last_twins.store(twins);
  metrics_.snapshot_last_duration_s.store(took);
  log_.Debug("snapshot written", {{"file", path()},
                                  {"twins", static_cast<int64_t>(twins)},
                                  {"bytes", static_cast<int64_t>(bytes.size())},
                                  {"duration_ms", took * 1e3}});
  return written;
}

bool Snapshotter::SnapshotNow() {
  std::lock_guard<std::mutex> write_lock(write_mutex_);
  return Write().ok;
}

void Snapshotter::Start() {
  if (thread_.joinable()) return;
  // From now on, no good snapshot for this long makes /readyz 503 (a write that never returns
  // counts no failure).
  metrics_.snapshot_good_steady_ns.store(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                             std::chrono::steady_clock::now().time_since_epoch())
                                             .count());
  metrics_.snapshot_stale_after_s.store(std::max(3 * interval_s_, kSnapshotStaleMinS));
  thread_ = std::thread([this] {
    NameThisThread("snapshot");
    Run();
  });
}

void Snapshotter::Run() {
  using clock = std::chrono::steady_clock;
  const auto interval =
      std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(interval_s_));
  auto next = clock::now() + interval;
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    if (cv_.wait_until(lock, next, [&] { return stop_; })) break;
    lock.unlock();
    SnapshotNow();
    lock.lock();
    // Start-to-start spacing; after a snapshot longer than the interval, the next one starts at
    // once rather than bunching several.
    next += interval;
    const auto now = clock::now();
    if (next < now) next = now;
  }
}

bool Snapshotter::Final() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  metrics_.snapshot_stale_after_s.store(0);
  api::SnapshotWriteResult written;
  {
    std::lock_guard<std::mutex> write_lock(write_mutex_);
    written = Write();
  }
  if (!written.ok) {
    log_.Error("final snapshot failed: the twins' last state is not on disk",
               {{"file", path()},
                {"error", written.error},
                {"twins", static_cast<int64_t>(registry_.size())},
                {"exit_status", kExitFinalSnapshotFailed}});
    return false;
  }
  log_.Info("final snapshot", {{"file", path()},
                               {"ok", static_cast<int64_t>(1)},
                               {"twins", static_cast<int64_t>(registry_.size())}});
  return true;
}

}  // namespace shiptwin::server
