// Snapshot files on disk (docs/api.md "Snapshots"): the only file I/O of api/, kept here.
//
// Every file is reached through its folder: the folder is opened once per operation (O_DIRECTORY)
// and the file is opened, created, renamed or removed relative to it (openat, renameat, unlinkat),
// never following a symbolic link that sits in the folder (O_NOFOLLOW), and every file this code
// creates is created new (O_CREAT | O_EXCL), so a link or a file planted in the folder can neither
// redirect a write nor be read as a snapshot. The folder itself may be a symbolic link (the
// operator's --state-dir).
//
// WriteSnapshotFile() writes a new temporary file with a name of its own
// (`<name>.tmp-<16 random hex digits>`, mode 0600), fsyncs it once, renames it over `<path>`
// (which replaces a symbolic link there, never its target) and fsyncs the folder, so `<path>` is
// at every moment either the previous complete snapshot or the new complete one (rename(2) is
// atomic within a file system). A crash or `kill -9` mid-write leaves the previous good file and a
// stale temporary file, which cannot get in the way of the next write (its name is not reused)
// and which RemoveStaleSnapshotTemps() deletes at the next start.
// ReadSnapshotFile() decodes with DecodeSnapshot() (snapshot.h): bad records are reported and
// skipped, never fatal; a symbolic link or anything but a regular file is reported, not read.
// KeepSnapshotAside() copies a regular file that had problems next to it, so the evidence survives
// the next snapshot; the copy has the original's mode, never more.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "api/snapshot.h"

namespace shiptwin::api {

struct SnapshotWriteResult {
  bool ok = false;
  std::string error;   // "open /state/twins.snapshot.tmp-…: No space left on device", ...
  int error_code = 0;  // the errno behind `error`
};
SnapshotWriteResult WriteSnapshotFile(const std::string& path, std::string_view bytes);

struct SnapshotFileRead {
  bool exists = false;       // false: no file (a first start), result empty and no problem
  bool not_regular = false;  // a symbolic link (not followed) or a folder, FIFO, device...
  std::string link_target;   // what a symbolic link there pointed at (reported, never opened)
  std::string error;         // the file exists but could not or must not be read (result empty)
  SnapshotReadResult result;
};
SnapshotFileRead ReadSnapshotFile(const std::string& path);

// Copies the regular file `path` to `<path>.bad-<unix_s>` (a counter is appended when that name
// is taken, by anything, a symbolic link included); the copy is created O_EXCL | O_NOFOLLOW with
// the original's permission bits (only its owner's when the original belongs to another user or
// group). Returns the new path, or "" when nothing was copied (also for a symbolic link or a
// non-regular file, which are never opened).
std::string KeepSnapshotAside(const std::string& path, int64_t unix_s);

// Removes the temporary files `<path>.tmp*` that a crash left in the folder (unlinkat: a symbolic
// link is removed itself, its target untouched; a folder of that name is left and reported).
// Call it only while holding the folder's lock. Returns how many were removed; `problems` gets
// one line per entry that could not be.
size_t RemoveStaleSnapshotTemps(const std::string& path, std::string* problems);

// Opens `path` read-write for flock(2): an existing regular file as it is (never truncated or
// written); a missing one created O_CREAT | O_EXCL | O_NOFOLLOW with mode 0600; a symbolic link,
// FIFO, socket or device in its place is removed (never followed) and a new file created, which
// `replaced` reports ("symbolic link to /etc/x"). A folder in its place is an error.
struct LockFileOpen {
  int fd = -1;
  std::string error;
  std::string replaced;
};
LockFileOpen OpenLockFile(const std::string& path);

}  // namespace shiptwin::api
