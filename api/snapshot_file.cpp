#include "api/snapshot_file.h"

#include <cerrno>
#include <cstring>
#include <string>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace shiptwin::api {

namespace {

std::string Errno(const std::string& what, const std::string& path) {
  return what + " " + path + ": " + std::strerror(errno);
}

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

std::string DirectoryOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

bool ReadAll(const std::string& path, std::string& out, std::string& error, bool& exists) {
  exists = false;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno != ENOENT) {
      exists = true;
      error = Errno("open", path);
    }
    return false;
  }
  exists = true;
  char buf[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      error = Errno("read", path);
      ::close(fd);
      return false;
    }
    if (n == 0) break;
    out.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  return true;
}

}  // namespace

SnapshotWriteResult WriteSnapshotFile(const std::string& path, std::string_view bytes) {
  SnapshotWriteResult res;
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    res.error = Errno("open", tmp);
    return res;
  }
  if (!WriteAll(fd, bytes)) {
    res.error = Errno("write", tmp);
    ::close(fd);
    ::unlink(tmp.c_str());
    return res;
  }
  if (::fsync(fd) != 0) {
    res.error = Errno("fsync", tmp);
    ::close(fd);
    ::unlink(tmp.c_str());
    return res;
  }
  if (::close(fd) != 0) {
    res.error = Errno("close", tmp);
    ::unlink(tmp.c_str());
    return res;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    res.error = Errno("rename to " + path + ":", tmp);
    ::unlink(tmp.c_str());
    return res;
  }
  // The rename itself is durable once the directory is synced.
  const std::string dir = DirectoryOf(path);
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  res.ok = true;
  return res;
}

SnapshotFileRead ReadSnapshotFile(const std::string& path) {
  SnapshotFileRead out;
  std::string bytes;
  if (!ReadAll(path, bytes, out.error, out.exists)) return out;
  out.result = DecodeSnapshot(bytes);
  return out;
}

std::string KeepSnapshotAside(const std::string& path, int64_t unix_s) {
  std::string bytes, error;
  bool exists = false;
  if (!ReadAll(path, bytes, error, exists)) return {};
  const std::string base = path + ".bad-" + std::to_string(unix_s);
  for (int n = 0; n < 1000; ++n) {
    const std::string target = n == 0 ? base : base + "-" + std::to_string(n);
    const int fd = ::open(target.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) {
      if (errno == EEXIST) continue;
      return {};
    }
    const bool ok = WriteAll(fd, bytes) && ::fsync(fd) == 0;
    if (::close(fd) != 0 || !ok) {
      ::unlink(target.c_str());
      return {};
    }
    return target;
  }
  return {};
}

}  // namespace shiptwin::api
