#include "api/snapshot_file.h"

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <string>
#include <vector>

#include <dirent.h>
#include <fcntl.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

namespace shiptwin::api {

namespace {

std::string Errno(const std::string& what, const std::string& path, int err) {
  return what + " " + path + ": " + std::strerror(err);
}

// A file descriptor closed when it goes out of scope.
class Fd {
 public:
  explicit Fd(int fd = -1) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  Fd(Fd&& other) noexcept : fd_(other.Release()) {}
  Fd& operator=(Fd&& other) noexcept {
    if (this != &other) {
      if (fd_ >= 0) ::close(fd_);
      fd_ = other.Release();
    }
    return *this;
  }
  int get() const { return fd_; }
  bool ok() const { return fd_ >= 0; }
  // Closes now and reports close(2)'s answer (a deferred write error shows up here).
  bool Close() {
    const int fd = fd_;
    fd_ = -1;
    return fd < 0 || ::close(fd) == 0;
  }
  int Release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_;
};

// Writes all of `bytes` to `fd`, retrying short writes and EINTR.
bool WriteAll(int fd, std::string_view bytes) {
  const char* p = bytes.data();
  size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  return true;
}

struct SplitPath {
  std::string dir;
  std::string name;
};

SplitPath Split(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return {".", path};
  return {slash == 0 ? std::string("/") : path.substr(0, slash), path.substr(slash + 1)};
}

// The folder of a state file, opened for the *at() calls. The folder's own path may pass
// through symbolic links (it is the operator's --state-dir); its entries never do.
int OpenFolder(const std::string& dir) {
  return ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
}

std::string RandomHex() {
  uint64_t value = 0;
  if (::getrandom(&value, sizeof value, GRND_NONBLOCK) != static_cast<ssize_t>(sizeof value)) {
    // No entropy yet (early boot): a name unique to this process is enough, O_EXCL does the rest.
    static std::atomic<uint64_t> counter{0};
    value = static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
            (static_cast<uint64_t>(::getpid()) << 40) ^
            (counter.fetch_add(1) * 0x9e3779b97f4a7c15u);
  }
  static const char kDigits[] = "0123456789abcdef";
  std::string out(16, '0');
  for (int i = 15; i >= 0; --i) {
    out[static_cast<size_t>(i)] = kDigits[value & 0xf];
    value >>= 4;
  }
  return out;
}

std::string LinkTarget(int dfd, const std::string& name) {
  char buf[4096];
  const ssize_t n = ::readlinkat(dfd, name.c_str(), buf, sizeof buf);
  return n < 0 ? std::string() : std::string(buf, static_cast<size_t>(n));
}

const char* KindOf(mode_t mode) {
  if (S_ISLNK(mode)) return "a symbolic link";
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISCHR(mode) || S_ISBLK(mode)) return "a device";
  return "not a regular file";
}

// Opens `name` in the folder `dfd` for reading when it is a regular file: O_NOFOLLOW (a symbolic
// link is refused: ELOOP) and O_NONBLOCK (a FIFO does not hang the open), then fstat on what was
// opened. Sets `not_regular` / `link_target` for what it refuses.
struct OpenedForRead {
  Fd fd;
  struct stat st {};
  bool exists = false;
  bool not_regular = false;
  std::string link_target;
  std::string error;
};

void OpenRegularForRead(int dfd, const std::string& name, const std::string& path,
                        OpenedForRead& out) {
  const int fd = ::openat(dfd, name.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    if (err == ENOENT) return;
    out.exists = true;
    struct stat lst {};
    if (::fstatat(dfd, name.c_str(), &lst, AT_SYMLINK_NOFOLLOW) == 0 && !S_ISREG(lst.st_mode)) {
      out.not_regular = true;
      if (S_ISLNK(lst.st_mode)) out.link_target = LinkTarget(dfd, name);
      out.error = path + " is " + KindOf(lst.st_mode) + "; not followed or read";
      return;
    }
    out.error = Errno("open", path, err);
    return;
  }
  out.fd = Fd(fd);
  out.exists = true;
  if (::fstat(fd, &out.st) != 0) {
    out.error = Errno("fstat", path, errno);
    out.fd = Fd();
    return;
  }
  if (!S_ISREG(out.st.st_mode)) {
    out.not_regular = true;
    out.error = path + " is " + KindOf(out.st.st_mode) + "; not read";
    out.fd = Fd();
  }
}

bool ReadFd(int fd, std::string& out) {
  char buf[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    if (n == 0) return true;
    out.append(buf, static_cast<size_t>(n));
  }
}

}  // namespace

SnapshotWriteResult WriteSnapshotFile(const std::string& path, std::string_view bytes) {
  SnapshotWriteResult res;
  auto fail = [&res](std::string text, int err) {
    res.error = std::move(text);
    res.error_code = err;
    return res;
  };
  const SplitPath at = Split(path);
  Fd dir(OpenFolder(at.dir));
  if (!dir.ok()) {
    const int err = errno;
    return fail(Errno("open", at.dir, err), err);
  }
  // A name nobody else uses: never an existing file, link or folder (O_EXCL), so neither a stale
  // temporary file nor anything planted under a predictable name is written through or blocks.
  std::string tmp;
  int fd_raw = -1;
  int open_err = 0;
  for (int attempt = 0; attempt < 16 && fd_raw < 0; ++attempt) {
    tmp = at.name + ".tmp-" + RandomHex();
    fd_raw = ::openat(dir.get(), tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC,
                      0600);
    open_err = errno;
    if (fd_raw < 0 && open_err != EEXIST) break;
  }
  Fd fd(fd_raw);
  const std::string tmp_path = at.dir + "/" + tmp;
  if (!fd.ok()) return fail(Errno("open", tmp_path, open_err), open_err);
  auto drop = [&](const std::string& what) {
    const int err = errno;
    ::unlinkat(dir.get(), tmp.c_str(), 0);
    return fail(Errno(what, tmp_path, err), err);
  };
  if (!WriteAll(fd.get(), bytes)) return drop("write");
  if (::fsync(fd.get()) != 0) return drop("fsync");
  if (!fd.Close()) return drop("close");
  // renameat replaces whatever entry has the final name (a symbolic link is replaced, not
  // followed); it fails on a folder of that name.
  if (::renameat(dir.get(), tmp.c_str(), dir.get(), at.name.c_str()) != 0) {
    return drop("rename to " + path + ":");
  }
  // The rename itself is durable once the folder is synced.
  ::fsync(dir.get());
  res.ok = true;
  return res;
}

SnapshotFileRead ReadSnapshotFile(const std::string& path) {
  SnapshotFileRead out;
  const SplitPath at = Split(path);
  Fd dir(OpenFolder(at.dir));
  if (!dir.ok()) {
    const int err = errno;
    if (err != ENOENT) {
      out.exists = true;
      out.error = Errno("open", at.dir, err);
    }
    return out;
  }
  OpenedForRead file;
  OpenRegularForRead(dir.get(), at.name, path, file);
  out.exists = file.exists;
  out.not_regular = file.not_regular;
  out.link_target = file.link_target;
  out.error = file.error;
  if (!file.fd.ok()) return out;
  std::string bytes;
  if (!ReadFd(file.fd.get(), bytes)) {
    const int err = errno;
    out.error = Errno("read", path, err);
    return out;
  }
  out.result = DecodeSnapshot(bytes);
  return out;
}

std::string KeepSnapshotAside(const std::string& path, int64_t unix_s) {
  const SplitPath at = Split(path);
  Fd dir(OpenFolder(at.dir));
  if (!dir.ok()) return {};
  OpenedForRead file;
  OpenRegularForRead(dir.get(), at.name, path, file);
  if (!file.fd.ok()) return {};
  std::string bytes;
  if (!ReadFd(file.fd.get(), bytes)) return {};
  // The original's permission bits; only its owner's when it is someone else's file (a copy
  // owned by this process must not open it to this process's group or to others).
  mode_t mode = file.st.st_mode & 0666;
  if (file.st.st_uid != ::geteuid() || file.st.st_gid != ::getegid()) mode &= 0600;
  const std::string base = at.name + ".bad-" + std::to_string(unix_s);
  for (int n = 0; n < 1000; ++n) {
    const std::string target = n == 0 ? base : base + "-" + std::to_string(n);
    Fd out(::openat(dir.get(), target.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC,
                    mode));
    if (!out.ok()) {
      if (errno == EEXIST) continue;  // taken (a file, a link, a folder): the next name
      return {};
    }
    // Exactly the original's bits (the umask may only have narrowed them).
    const bool ok =
        ::fchmod(out.get(), mode) == 0 && WriteAll(out.get(), bytes) && ::fsync(out.get()) == 0;
    if (!out.Close() || !ok) {
      ::unlinkat(dir.get(), target.c_str(), 0);
      return {};
    }
    ::fsync(dir.get());
    return path + target.substr(at.name.size());
  }
  return {};
}

size_t RemoveStaleSnapshotTemps(const std::string& path, std::string* problems) {
  const SplitPath at = Split(path);
  Fd dir(OpenFolder(at.dir));
  if (!dir.ok()) return 0;
  const int list_fd = ::openat(dir.get(), ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (list_fd < 0) return 0;
  DIR* listing = ::fdopendir(list_fd);  // owns list_fd from here
  if (listing == nullptr) {
    ::close(list_fd);
    return 0;
  }
  const std::string prefix = at.name + ".tmp";
  std::vector<std::string> stale;
  while (const dirent* entry = ::readdir(listing)) {
    const std::string_view name(entry->d_name);
    if (name.substr(0, prefix.size()) == prefix) stale.emplace_back(name);
  }
  ::closedir(listing);
  size_t removed = 0;
  for (const std::string& name : stale) {
    struct stat st {};
    if (::fstatat(dir.get(), name.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0 && S_ISDIR(st.st_mode)) {
      if (problems) *problems += at.dir + "/" + name + " is a folder; left in place\n";
      continue;
    }
    if (::unlinkat(dir.get(), name.c_str(), 0) == 0) {
      ++removed;
    } else if (errno != ENOENT && problems) {
      *problems += Errno("unlink", at.dir + "/" + name, errno) + "\n";
    }
  }
  if (removed > 0) ::fsync(dir.get());
  return removed;
}

LockFileOpen OpenLockFile(const std::string& path) {
  LockFileOpen res;
  const SplitPath at = Split(path);
  Fd dir(OpenFolder(at.dir));
  if (!dir.ok()) {
    res.error = Errno("open", at.dir, errno);
    return res;
  }
  // Bounded: each round either opens, creates, or removes one entry that something else may
  // have put back since.
  for (int attempt = 0; attempt < 8; ++attempt) {
    Fd fd(::openat(dir.get(), at.name.c_str(), O_RDWR | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC));
    if (fd.ok()) {
      struct stat st {};
      if (::fstat(fd.get(), &st) != 0) {
        res.error = Errno("fstat", path, errno);
        return res;
      }
      if (S_ISREG(st.st_mode)) {
        res.fd = fd.Release();
        return res;
      }
      res.replaced = KindOf(st.st_mode);
    } else if (errno == ENOENT) {
      Fd created(::openat(dir.get(), at.name.c_str(),
                          O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600));
      if (created.ok()) {
        res.fd = created.Release();
        return res;
      }
      if (errno == EEXIST) continue;
      res.error = Errno("create", path, errno);
      return res;
    } else {
      const int err = errno;
      struct stat lst {};
      if (::fstatat(dir.get(), at.name.c_str(), &lst, AT_SYMLINK_NOFOLLOW) != 0) {
        if (errno == ENOENT) continue;
        res.error = Errno("open", path, err);
        return res;
      }
      if (S_ISDIR(lst.st_mode)) {
        res.error = path + " is a folder";
        return res;
      }
      if (S_ISREG(lst.st_mode)) {  // a regular file this process may not open
        res.error = Errno("open", path, err);
        return res;
      }
      res.replaced = KindOf(lst.st_mode);
      if (S_ISLNK(lst.st_mode)) res.replaced += " to " + LinkTarget(dir.get(), at.name);
    }
    // Not a regular file: remove the entry itself (never what a link points at) and create ours.
    if (::unlinkat(dir.get(), at.name.c_str(), 0) != 0 && errno != ENOENT) {
      res.error = Errno("remove", path, errno) + " (" + res.replaced + ")";
      return res;
    }
  }
  res.error = path + " keeps changing; cannot open it";
  return res;
}

}  // namespace shiptwin::api
