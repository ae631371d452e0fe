// State files against a hostile folder (snapshot_file.h): whatever is planted in the state
// folder under the names the server uses — symbolic links to a file, to a folder, dangling; a
// stale temporary file; a FIFO — nothing is written through, read through or copied out, and a
// kept-aside copy never has wider permissions than the original. Runs as root in CI, so every
// check is about links and file kinds, never about permissions stopping a write.
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "api/snapshot.h"
#include "api/snapshot_file.h"

namespace shiptwin::api {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void Put(const fs::path& p, const std::string& data, mode_t mode = 0600) {
  {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out << data;
  }
  ::chmod(p.c_str(), mode);
}

mode_t ModeOf(const fs::path& p) {
  struct stat st {};
  EXPECT_EQ(::lstat(p.c_str(), &st), 0) << p;
  return st.st_mode & 07777;
}

bool IsRegular(const fs::path& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// Sets the umask for a scope (0: the code's own modes show unnarrowed).
class Umask {
 public:
  explicit Umask(mode_t m) : old_(::umask(m)) {}
  ~Umask() { ::umask(old_); }

 private:
  mode_t old_;
};

enum class LinkKind { kFile, kFolder, kDangling };
const LinkKind kLinkKinds[] = {LinkKind::kFile, LinkKind::kFolder, LinkKind::kDangling};
const char* Name(LinkKind k) {
  return k == LinkKind::kFile ? "file" : k == LinkKind::kFolder ? "folder" : "dangling";
}

class StateFolderTest : public ::testing::Test {
 protected:
  StateFolderTest()
      : root_(fs::temp_directory_path() / ("shiptwin-statefolder-" + std::to_string(::getpid()))),
        dir_(root_ / "state"),
        outside_(root_ / "outside") {
    fs::remove_all(root_);
    fs::create_directories(dir_);
    fs::create_directories(outside_);
  }
  ~StateFolderTest() override {
    std::error_code ec;
    fs::remove_all(root_, ec);
  }

  // A link at dir_/name of the given kind; returns its target.
  fs::path Plant(const std::string& name, LinkKind kind) {
    const fs::path target = outside_ / (name + "." + Name(kind));
    if (kind == LinkKind::kFile) Put(target, kSecret, 0600);
    if (kind == LinkKind::kFolder) fs::create_directories(target);
    fs::create_symlink(target, dir_ / name);
    return target;
  }
  void ExpectUntouched(const fs::path& target, LinkKind kind) {
    if (kind == LinkKind::kFile) {
      EXPECT_EQ(Slurp(target), kSecret) << target;
      EXPECT_EQ(ModeOf(target), 0600u) << target;
    } else if (kind == LinkKind::kFolder) {
      EXPECT_TRUE(fs::is_empty(target)) << target;
    } else {
      EXPECT_FALSE(fs::exists(fs::symlink_status(target))) << target << " was created";
    }
  }
  std::vector<std::string> Entries() const {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(dir_)) out.push_back(e.path().filename());
    std::sort(out.begin(), out.end());
    return out;
  }

  static inline const std::string kSecret = "secret: not for the snapshotter\n";
  const std::string empty_ = EncodeSnapshot({}, 1);
  fs::path root_, dir_, outside_;
};

TEST_F(StateFolderTest, WriteNeverFollowsALinkAtTheTemporaryName) {
  const std::string path = (dir_ / "twins.snapshot").string();
  for (LinkKind kind : kLinkKinds) {
    SCOPED_TRACE(Name(kind));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::remove_all(outside_);
    fs::create_directories(outside_);
    const fs::path target = Plant("twins.snapshot.tmp", kind);
    const Umask open(0);
    const SnapshotWriteResult w = WriteSnapshotFile(path, empty_);
    ASSERT_TRUE(w.ok) << w.error;
    ExpectUntouched(target, kind);
    EXPECT_TRUE(IsRegular(path));
    EXPECT_EQ(Slurp(path), empty_);
    EXPECT_EQ(ModeOf(path), 0600u);
    // Only the planted link besides the snapshot: no temporary file left behind.
    EXPECT_EQ(Entries(), (std::vector<std::string>{"twins.snapshot", "twins.snapshot.tmp"}));
  }
  // A link at the final name is replaced, its target untouched.
  {
    for (LinkKind kind : kLinkKinds) {
      SCOPED_TRACE(Name(kind));
      std::error_code ec;
      fs::remove(path, ec);
      const fs::path target = outside_ / (std::string("final.") + Name(kind));
      fs::remove_all(target);
      if (kind == LinkKind::kFile) Put(target, kSecret, 0600);
      if (kind == LinkKind::kFolder) fs::create_directories(target);
      fs::create_symlink(target, path);
      const SnapshotWriteResult w = WriteSnapshotFile(path, empty_);
      ASSERT_TRUE(w.ok) << w.error;
      EXPECT_TRUE(IsRegular(path));
      ExpectUntouched(target, kind);
    }
  }
}

TEST_F(StateFolderTest, AStaleTemporaryFileOrFolderDoesNotBlockAWrite) {
  const std::string path = (dir_ / "twins.snapshot").string();
  Put(dir_ / "twins.snapshot.tmp", "half a snapshot from a crash");
  fs::create_directories(dir_ / "twins.snapshot.tmp-0000000000000000" / "sub");
  for (int i = 0; i < 3; ++i) {
    const SnapshotWriteResult w = WriteSnapshotFile(path, empty_);
    ASSERT_TRUE(w.ok) << w.error;
  }
  EXPECT_EQ(Slurp(path), empty_);
  EXPECT_EQ(Slurp(dir_ / "twins.snapshot.tmp"), "half a snapshot from a crash");
}

TEST_F(StateFolderTest, ReadRefusesLinksAndAnythingButARegularFile) {
  const std::string path = (dir_ / "twins.snapshot").string();
  // A valid snapshot behind the link: following it would restore its twins.
  const std::string valid = EncodeSnapshot({}, 1700000000123456789);
  for (LinkKind kind : kLinkKinds) {
    SCOPED_TRACE(Name(kind));
    std::error_code ec;
    fs::remove(path, ec);
    const fs::path target = outside_ / (std::string("read.") + Name(kind));
    fs::remove_all(target);
    if (kind == LinkKind::kFile) Put(target, valid, 0600);
    if (kind == LinkKind::kFolder) fs::create_directories(target);
    fs::create_symlink(target, path);
    const SnapshotFileRead r = ReadSnapshotFile(path);
    EXPECT_TRUE(r.exists);
    EXPECT_TRUE(r.not_regular);
    EXPECT_EQ(r.link_target, target.string());
    EXPECT_NE(r.error.find("symbolic link"), std::string::npos) << r.error;
    EXPECT_EQ(r.result.created_unix_ns, 0);
    EXPECT_TRUE(r.result.twins.empty());
  }
  // A folder in its place: reported, not read.
  fs::remove(path);
  fs::create_directories(path);
  const SnapshotFileRead folder = ReadSnapshotFile(path);
  EXPECT_TRUE(folder.exists);
  EXPECT_TRUE(folder.not_regular);
  EXPECT_FALSE(folder.error.empty());
}

TEST_F(StateFolderTest, ReadDoesNotWaitOnAFifo) {
  const std::string path = (dir_ / "twins.snapshot").string();
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  // In a thread of its own, so that a read that blocks fails the test instead of hanging it
  // (the process exits with the thread still blocked).
  auto done = std::make_shared<std::promise<SnapshotFileRead>>();
  std::future<SnapshotFileRead> result = done->get_future();
  std::thread([done, path] { done->set_value(ReadSnapshotFile(path)); }).detach();
  ASSERT_EQ(result.wait_for(std::chrono::seconds(10)), std::future_status::ready)
      << "ReadSnapshotFile blocked on a FIFO";
  const SnapshotFileRead r = result.get();
  EXPECT_TRUE(r.exists);
  EXPECT_TRUE(r.not_regular);
  EXPECT_NE(r.error.find("FIFO"), std::string::npos) << r.error;
}

TEST_F(StateFolderTest, AKeptAsideCopyHasTheOriginalsModeNeverWider) {
  const std::string path = (dir_ / "twins.snapshot").string();
  const Umask open(0);  // the modes below are the code's, not narrowed by a umask
  int64_t t = 1700000000;
  for (mode_t m : {0600, 0640, 0400, 0644, 0660, 0000}) {
    SCOPED_TRACE(m);
    Put(path, "damaged bytes", m);
    const std::string aside = KeepSnapshotAside(path, ++t);
    ASSERT_EQ(aside, path + ".bad-" + std::to_string(t));
    EXPECT_EQ(ModeOf(aside), m);
    EXPECT_EQ(Slurp(aside), "damaged bytes");
  }
  // Another user's or group's file: the copy (this process's) is its owner's only.
  for (auto [uid, gid] :
       {std::pair<uid_t, gid_t>{4242, ::getegid()}, std::pair<uid_t, gid_t>{::geteuid(), 4242}}) {
    Put(path, "someone else's", 0644);
    if (::chown(path.c_str(), uid, gid) != 0) GTEST_SKIP() << "chown needs root";
    const std::string aside = KeepSnapshotAside(path, ++t);
    ASSERT_FALSE(aside.empty());
    EXPECT_EQ(ModeOf(aside), 0600u);
    EXPECT_EQ(Slurp(aside), "someone else's");
  }
}

TEST_F(StateFolderTest, KeepAsideNeverFollowsALink) {
  const std::string path = (dir_ / "twins.snapshot").string();
  // The snapshot itself a link: nothing is read, nothing copied.
  for (LinkKind kind : kLinkKinds) {
    SCOPED_TRACE(Name(kind));
    std::error_code ec;
    fs::remove(path, ec);
    const fs::path target = outside_ / (std::string("aside.") + Name(kind));
    fs::remove_all(target);
    if (kind == LinkKind::kFile) Put(target, kSecret, 0600);
    if (kind == LinkKind::kFolder) fs::create_directories(target);
    fs::create_symlink(target, path);
    EXPECT_EQ(KeepSnapshotAside(path, 1700000000), "");
    EXPECT_EQ(Entries(), (std::vector<std::string>{"twins.snapshot"}));
    ExpectUntouched(target, kind);
  }
  // Links under the copy's names: the copy takes the next free name, the targets stay as they
  // were (a dangling target is not created).
  fs::remove(path);
  Put(path, "damaged", 0600);
  const fs::path file = Plant("twins.snapshot.bad-1700000001", LinkKind::kFile);
  const fs::path dangling = Plant("twins.snapshot.bad-1700000001-1", LinkKind::kDangling);
  const fs::path folder = Plant("twins.snapshot.bad-1700000001-2", LinkKind::kFolder);
  const std::string aside = KeepSnapshotAside(path, 1700000001);
  EXPECT_EQ(aside, path + ".bad-1700000001-3");
  EXPECT_TRUE(IsRegular(aside));
  EXPECT_EQ(Slurp(aside), "damaged");
  ExpectUntouched(file, LinkKind::kFile);
  ExpectUntouched(dangling, LinkKind::kDangling);
  ExpectUntouched(folder, LinkKind::kFolder);
}

TEST_F(StateFolderTest, StaleTemporaryFilesAreRemovedNeverTheirTargets) {
  const std::string path = (dir_ / "twins.snapshot").string();
  Put(dir_ / "twins.snapshot.tmp", "crash");
  Put(dir_ / "twins.snapshot.tmp-89abcdef01234567", "crash 2");
  const fs::path file = Plant("twins.snapshot.tmp-link", LinkKind::kFile);
  const fs::path dangling = Plant("twins.snapshot.tmp-gone", LinkKind::kDangling);
  fs::create_directories(dir_ / "twins.snapshot.tmp-folder");
  Put(dir_ / "twins.snapshot", empty_);
  Put(dir_ / "unrelated.tmp", "not ours");
  std::string problems;
  EXPECT_EQ(RemoveStaleSnapshotTemps(path, &problems), 4u);
  EXPECT_NE(problems.find("twins.snapshot.tmp-folder is a folder"), std::string::npos) << problems;
  EXPECT_EQ(Entries(), (std::vector<std::string>{"twins.snapshot", "twins.snapshot.tmp-folder",
                                                 "unrelated.tmp"}));
  ExpectUntouched(file, LinkKind::kFile);
  ExpectUntouched(dangling, LinkKind::kDangling);
}

TEST_F(StateFolderTest, TheLockFileIsNeverFollowed) {
  const std::string path = (dir_ / "lock").string();
  // Missing: created, private.
  {
    const Umask open(0);
    LockFileOpen lock = OpenLockFile(path);
    ASSERT_GE(lock.fd, 0) << lock.error;
    EXPECT_TRUE(lock.replaced.empty());
    EXPECT_EQ(ModeOf(path), 0600u);
    ::close(lock.fd);
  }
  // An existing regular file: opened as it is, never truncated.
  Put(path, "left by the last run", 0600);
  {
    LockFileOpen lock = OpenLockFile(path);
    ASSERT_GE(lock.fd, 0) << lock.error;
    EXPECT_TRUE(lock.replaced.empty());
    EXPECT_EQ(Slurp(path), "left by the last run");
    ::close(lock.fd);
  }
  // A link of any kind: replaced by a new file, its target untouched.
  for (LinkKind kind : kLinkKinds) {
    SCOPED_TRACE(Name(kind));
    fs::remove(path);
    const fs::path target = Plant("lock", kind);
    LockFileOpen lock = OpenLockFile(path);
    ASSERT_GE(lock.fd, 0) << lock.error;
    EXPECT_NE(lock.replaced.find("symbolic link to " + target.string()), std::string::npos)
        << lock.replaced;
    EXPECT_TRUE(IsRegular(path));
    ExpectUntouched(target, kind);
    ::close(lock.fd);
  }
  // A FIFO: replaced; a folder: an error.
  fs::remove(path);
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  {
    LockFileOpen lock = OpenLockFile(path);
    ASSERT_GE(lock.fd, 0) << lock.error;
    EXPECT_EQ(lock.replaced, "a FIFO");
    EXPECT_TRUE(IsRegular(path));
    ::close(lock.fd);
  }
  fs::remove(path);
  fs::create_directories(path);
  const LockFileOpen folder = OpenLockFile(path);
  EXPECT_LT(folder.fd, 0);
  EXPECT_NE(folder.error.find("is a folder"), std::string::npos) << folder.error;
}

}  // namespace
}  // namespace shiptwin::api
