// Snapshot files on disk (docs/api.md "Snapshots"): the only file I/O of api/, kept here.
//
// WriteSnapshotFile() writes `<path>.tmp`, fsyncs it once, renames it over `<path>` and fsyncs
// the directory, so `<path>` is at every moment either the previous complete snapshot or the new
// complete one (rename(2) is atomic within a file system); a crash or `kill -9` mid-write leaves
// the previous good file (and at most a stale .tmp, overwritten next time).
// ReadSnapshotFile() decodes with DecodeSnapshot() (snapshot.h): bad records are reported and
// skipped, never fatal. KeepSnapshotAside() copies a file that had problems next to it, so the
// evidence survives the next snapshot.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "api/snapshot.h"

namespace shiptwin::api {

struct SnapshotWriteResult {
  bool ok = false;
  std::string error;  // "open /state/snapshot.stw.tmp: Permission denied", ...
};
SnapshotWriteResult WriteSnapshotFile(const std::string& path, std::string_view bytes);

struct SnapshotFileRead {
  bool exists = false;  // false: no file (a first start), result empty and no problem
  std::string error;    // the file exists but could not be read (result empty)
  SnapshotReadResult result;
};
SnapshotFileRead ReadSnapshotFile(const std::string& path);

// Copies `path` to `<path>.bad-<unix_s>` (a counter is appended when that exists); returns the
// new path, or "" when the copy failed.
std::string KeepSnapshotAside(const std::string& path, int64_t unix_s);

}  // namespace shiptwin::api
