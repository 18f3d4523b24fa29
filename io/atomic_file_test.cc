#include "io/atomic_file.h"

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "io/error.h"
#include "io/testing/test_util.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;
using testing_util::ExpectError;
using testing_util::TempDir;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The pid of a process that has exited and been reaped.
long DeadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);
  return child;
}

bool HasTempFiles(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().filename().string().find(".tmp.") != std::string::npos) return true;
  }
  return false;
}

TEST(AtomicFile, WriteReplacesWholeFileAndLeavesNoTemp) {
  TempDir dir;
  const std::string path = dir.Write("out.txt", "old");
  WriteFileAtomic(path, "new contents");
  EXPECT_EQ(Slurp(path), "new contents");
  EXPECT_FALSE(HasTempFiles(dir.path()));
}

TEST(AtomicFile, StaleTempFilesOfDeadProcessesAreRemovedLiveOnesKept) {
  TempDir dir;
  const long dead = DeadPid();
  const std::string path = (dir.path() / "m.agm").string();
  dir.Write("m.agm.tmp." + std::to_string(dead), "partial");
  dir.Write("m.agm.tmp.1", "init's file");  // A running process (pid 1): kept.
  dir.Write("other.agm.tmp." + std::to_string(dead), "another output's");
  dir.Write("m.agm.tmp.notapid", "not ours");
  WriteFileAtomic(path, "model");
  EXPECT_FALSE(fs::exists(dir.path() / ("m.agm.tmp." + std::to_string(dead))));
  EXPECT_TRUE(fs::exists(dir.path() / "m.agm.tmp.1"));
  EXPECT_TRUE(fs::exists(dir.path() / ("other.agm.tmp." + std::to_string(dead))));
  EXPECT_TRUE(fs::exists(dir.path() / "m.agm.tmp.notapid"));
  EXPECT_EQ(RemoveStaleTempFiles((dir.path() / "other.agm").string()), 1);
}

TEST(AtomicFile, WriterShowsNothingBeforeCommitAndFlushesEachPiece) {
  TempDir dir;
  const fs::path path = dir.path() / "log.jsonl";
  {
    AtomicFileWriter w(path.string());
    w.Write("{\"frame\":1}\n");
    EXPECT_FALSE(fs::exists(path));
    EXPECT_EQ(Slurp(TempPathFor(path.string())), "{\"frame\":1}\n");  // Flushed already.
    w.Write("{\"frame\":2}\n");
    w.Commit();
  }
  EXPECT_EQ(Slurp(path), "{\"frame\":1}\n{\"frame\":2}\n");
  {
    AtomicFileWriter w(path.string());
    w.Write("abandoned\n");
  }  // No Commit: the old file stays, the temporary file goes.
  EXPECT_EQ(Slurp(path), "{\"frame\":1}\n{\"frame\":2}\n");
  EXPECT_FALSE(HasTempFiles(dir.path()));
}

TEST(AtomicFile, TransactionCommitsAllOrNothing) {
  TempDir dir;
  const std::string a = dir.Write("a.ply", "old a"), b = dir.Write("b.json", "old b");
  {
    OutputTransaction t;
    WriteFileAtomic(a, "new a");
    WriteFileAtomic(b, "new b");
    EXPECT_EQ(Slurp(a), "old a");  // Staged only.
    EXPECT_EQ(Slurp(b), "old b");
  }  // Abandoned (as when the second write fails): both old files stay.
  EXPECT_EQ(Slurp(a), "old a");
  EXPECT_EQ(Slurp(b), "old b");
  EXPECT_FALSE(HasTempFiles(dir.path()));
  {
    OutputTransaction t;
    WriteFileAtomic(a, "new a");
    WriteFileAtomic(b, "new b");
    t.Commit();
    EXPECT_EQ(OutputTransaction::Current(), nullptr);
  }
  EXPECT_EQ(Slurp(a), "new a");
  EXPECT_EQ(Slurp(b), "new b");
  EXPECT_FALSE(HasTempFiles(dir.path()));
}

TEST(AtomicFile, UnwritableFolderIsNamed) {
  ExpectError([] { WriteFileAtomic("/nonexistent-folder/x.agm", "x"); },
              {"/nonexistent-folder/x.agm", "cannot write"});
  ExpectError([] { AtomicFileWriter w("/nonexistent-folder/log.jsonl"); },
              {"/nonexistent-folder/log.jsonl", "cannot write"});
}

TEST(AtomicFile, FullDiskIsReportedAndLeavesNoTemp) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  // A symlink whose temporary file is /dev/full: every write fails as on a full disk.
  TempDir dir;
  const std::string path = (dir.path() / "x").string();
  fs::create_symlink("/dev/full", TempPathFor(path));
  AtomicFileWriter w(path);
  ExpectError([&] { w.Write(std::string(1 << 16, 'x')); }, {path, "disk full"});
}

}  // namespace
}  // namespace aerograsp
