// Output checks and the removal of temporaries a killed writer left: a writer is killed for real
// in the middle of its write (SIGXFSZ from a file-size limit, as deterministic as a kill can be),
// and the next run's start must leave none of its temporary files behind, and nothing else touched.
#include "lightloc/data/output_files.h"

#include "base/atomic_file.h"
#include "base/error.h"
#include "ops/tensor/tensor_file.h"
#include "tests/lightloc/data/fixtures.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <csignal>
#include <functional>
#include <string>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace lightloc::data {
namespace {

using test::expectInputError;
using test::writeText;

// Runs `write` in a child whose files may not grow past 4 KiB: the kernel kills it mid-write.
// Returns the child's pid (its temporary files carry it).
pid_t killedDuringWrite(const std::function<void()>& write) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_DFL);
    const rlimit limit{4096, 4096}, no_core{0, 0};
    ::setrlimit(RLIMIT_CORE, &no_core);
    ::setrlimit(RLIMIT_FSIZE, &limit);
    try {
      write();
    } catch (...) {
    }
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGXFSZ) << "the writer was not killed mid-write";
  return pid;
}

TEST(OutputFiles, NoStaleTemporaryRemainsAfterAKillDuringWrite) {
  const auto dir = lightloc::test::makeTempDir();
  const auto out = dir / "m.llt";
  const pid_t tensor_writer = killedDuringWrite([&] {
    ops::TensorFile file;
    file.tensors.push_back(ops::makeNamedTensor("w", {64, 1024}, std::vector<float>(64 * 1024, 1.0f)));
    ops::writeTensorFile(dir / "m.llt.ckpt", file);
  });
  const pid_t log_writer =
      killedDuringWrite([&] { writeFileAtomically(dir / "m.llt.log.json", std::string(1 << 20, 'x')); });
  const auto log_tmp = dir / ("m.llt.log.json.tmp" + std::to_string(log_writer));
  const auto ckpt_tmp = dir / ("m.llt.ckpt.tmp" + std::to_string(tensor_writer));
  ASSERT_TRUE(std::filesystem::exists(ckpt_tmp));
  ASSERT_TRUE(std::filesystem::exists(log_tmp));
  writeText(dir / "m.llt.log.json.tmp", "an older version's temporary");
  EXPECT_FALSE(std::filesystem::exists(dir / "m.llt.ckpt"));
  // Files of other outputs, other patterns, and a running process (pid 1) must survive.
  writeText(dir / "m.llt.tmp1", "a live writer's");
  writeText(dir / "m.llt.tmpnotes", "not a writer's");
  writeText(dir / "other.llt.tmp99999999", "another output's");
  writeText(dir / "m.llt.tmp999999999", "a dead writer's");

  // The next run's start, as `lightloc train` does it for its three outputs.
  size_t removed = 0;
  for (const char* file : {"m.llt", "m.llt.ckpt", "m.llt.log.json"})
    removed += removeStaleTemporaries(dir / file).size();
  EXPECT_EQ(removed, 4u);
  EXPECT_FALSE(std::filesystem::exists(ckpt_tmp));
  EXPECT_FALSE(std::filesystem::exists(log_tmp));
  EXPECT_FALSE(std::filesystem::exists(dir / "m.llt.log.json.tmp"));
  EXPECT_FALSE(std::filesystem::exists(dir / "m.llt.tmp999999999"));
  EXPECT_TRUE(std::filesystem::exists(dir / "m.llt.tmp1"));
  EXPECT_TRUE(std::filesystem::exists(dir / "m.llt.tmpnotes"));
  EXPECT_TRUE(std::filesystem::exists(dir / "other.llt.tmp99999999"));
}

// Issue 18: an --out that is a folder, in a missing folder or unwritable is refused up front.
TEST(OutputFiles, UnwritableOutputsAreRefusedUpFront) {
  const auto dir = lightloc::test::makeTempDir();
  std::filesystem::create_directories(dir / "taken.llt");
  expectInputError([&] { checkOutputFile(dir / "taken.llt", "--out"); }, {"--out", "taken.llt", "is a folder"});
  expectInputError([&] { checkOutputFile(dir / "no" / "m.llt", "--out"); }, {"--out", "does not exist"});
  checkOutputFile(dir / "m.llt", "--out");
  EXPECT_TRUE(std::filesystem::is_empty(dir / "taken.llt"));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1) << "the probe file was left behind";
  writeText(dir / "file", "x");
  expectInputError([&] { createOutputFolder(dir / "file", "--out"); }, {"--out", "cannot create the folder"});
  expectInputError([&] { createOutputFolder(dir / "file" / "sub", "--out"); }, {"--out", "cannot create the folder"});
  if (::geteuid() != 0) {  // root writes anywhere
    std::filesystem::create_directories(dir / "ro");
    std::filesystem::permissions(dir / "ro", std::filesystem::perms::owner_read | std::filesystem::perms::owner_exec);
    expectInputError([&] { checkOutputFile(dir / "ro" / "m.llt", "--out"); }, {"--out", "cannot be written"});
  }
}

}  // namespace
}  // namespace lightloc::data
