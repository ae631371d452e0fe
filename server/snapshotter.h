// --state-dir (docs/api.md "Snapshots"): every twin's whole state in one snapshot file
// (api/snapshot.h: schema version, a CRC-32 per record) written every --snapshot-interval-s and
// once more at shutdown, through api/snapshot_file.h (a temporary file, one fsync, rename, so the
// previous good file stays until the new one is complete); restored at start before /readyz turns
// 200.
//
// Threads: the periodic snapshots run on the snapshotter's own thread, never on a simulation
// worker or an I/O thread. A snapshot copies twins a batch at a time under their shard's lock
// (TwinRegistry::CopyAll, ~1 us per twin) and encodes and writes outside every lock. Consecutive
// snapshots start `interval` apart, so after a `kill -9` the file on disk is at most one interval
// (plus the time one snapshot takes) old.
//
// What a record holds: the twin's identity (id, name), its effective configuration, its whole
// engine state (time, tick, seq, plant and shadow, wave filter and actuator states, controller
// and bumpless-transfer state, RNG, metrics accumulators, status and fault reason) and, as the
// record's extras, {"events_emitted": N, "events": [the newest kSnapshotEvents event texts]}.
// The telemetry history is not kept (a restored twin starts a fresh one; seq continues).
//
// Restore: every good record becomes a twin again (running, paused or faulted as it was), with
// an event `restored`; each bad record (checksum, truncation, impossible content) is logged and
// skipped, and a file that had any problem is copied aside to `twins.snapshot.bad-<unix s>`
// before the next snapshot replaces it. A symbolic link (or anything but a regular file) in the
// snapshot's place is reported and neither followed nor read. Nothing in the folder can stop the
// server from starting. The folder is locked (flock on `<state-dir>/lock`) so two servers never
// share it. Files are created through api/snapshot_file.h (O_EXCL | O_NOFOLLOW, relative to the
// folder): nothing planted in the folder is ever written through.
//
// Health: a failed snapshot leaves the previous good file in place, and is counted. After
// kSnapshotFailuresUnready failures in a row, or when the periodic snapshots have had no success
// for max(3 intervals, kSnapshotStaleMinS) (a write that hangs), /readyz answers 503 with the
// reason (SnapshotUnreadyReason); the next good snapshot makes it 200 again. A final snapshot that
// fails is logged at error level and the process exits kExitFinalSnapshotFailed.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "api/snapshot_file.h"
#include "server/logging.h"
#include "server/prometheus.h"
#include "server/twin_registry.h"

namespace shiptwin::server {

inline constexpr size_t kSnapshotEvents = 32;
inline constexpr std::string_view kSnapshotFileName = "twins.snapshot";
inline constexpr std::string_view kLockFileName = "lock";
inline constexpr uint64_t kSnapshotFailuresUnready = 3;
inline constexpr double kSnapshotStaleMinS = 30;
// The server's exit status when its final snapshot could not be written (the twins' last state
// is not on disk); 1 and 2 are start-up errors and bad flags.
inline constexpr int kExitFinalSnapshotFailed = 3;

// Why /readyz must answer 503 because of the snapshots ("" = it need not), from the health
// figures the Snapshotter keeps in `metrics`.
std::string SnapshotUnreadyReason(const ServerMetrics& metrics,
                                  std::chrono::steady_clock::time_point now);

struct RestoreReport {
  bool file_found = false;  // a snapshot file existed (a first start has none)
  size_t restored = 0;      // twins back
  size_t problems = 0;      // records (or the header) reported and skipped
  std::string kept_aside;   // where the damaged file was copied ("" = nowhere)
  int64_t snapshot_created_unix_ns = 0;
};

class Snapshotter {
 public:
  Snapshotter(TwinRegistry& registry, ServerMetrics& metrics, Logger& log, std::string state_dir,
              double interval_s);
  ~Snapshotter();
  Snapshotter(const Snapshotter&) = delete;
  Snapshotter& operator=(const Snapshotter&) = delete;

  // Creates the folder, checks that it is writable and takes its lock; returns an error message
  // ("" on success).
  std::string Open();
  // Reads the snapshot file and hosts its twins (before the server turns ready).
  RestoreReport RestoreAll();
  // Starts the periodic snapshots (after RestoreAll).
  void Start();
  // Stops the periodic thread (waiting for a snapshot in progress) and writes the final one;
  // false (logged at error level) when it could not be written.
  bool Final();
  // One snapshot now (serialised with the periodic ones); false when it could not be written.
  bool SnapshotNow();

  std::string path() const;

 private:
  void Run();
  api::SnapshotWriteResult Write();

  TwinRegistry& registry_;
  ServerMetrics& metrics_;
  Logger& log_;
  std::string dir_;
  double interval_s_;
  int lock_fd_ = -1;
  std::mutex write_mutex_;  // one snapshot at a time
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool failing_ = false;  // the last write failed (log the next failure at debug only)
  std::thread thread_;
};

}  // namespace shiptwin::server
