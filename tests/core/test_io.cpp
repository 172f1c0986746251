#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstring>
#include <fstream>

#include "pipeline/core/cache.hpp"
#include "pipeline/core/format.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/lock.hpp"
#include "pipeline/core/parallel.hpp"
#include "pipeline/core/paths.hpp"

namespace fs = std::filesystem;
using namespace funco;

TEST(Io, BlobRoundTripAndCorruptionDetected) {
  fs::path dir = make_temp_dir("blob");
  fs::path p = dir / "a.bin";
  std::string payload(1000, 'x');
  payload[17] = 'y';
  save_blob(p, "test", 3, payload);
  EXPECT_EQ(load_blob(p, "test", 3), payload);
  EXPECT_THROW(load_blob(p, "other", 3), CorruptCache);
  EXPECT_THROW(load_blob(p, "test", 4), CorruptCache);

  std::string bytes = read_file(p);
  write_file_atomic(p, bytes.substr(0, bytes.size() - 10));  // truncated
  EXPECT_THROW(load_blob(p, "test", 3), CorruptCache);
  bytes[bytes.size() - 5] ^= 1;  // flipped bit
  write_file_atomic(p, bytes);
  EXPECT_THROW(load_blob(p, "test", 3), CorruptCache);
  EXPECT_THROW(load_blob(dir / "missing.bin", "test", 3), CorruptCache);
}

// A payload-size field claiming a terabyte (or 2^62 bytes) is refused against the file's length before anything
// is allocated (it used to be allocated: std::bad_alloc / std::length_error instead of CorruptCache).
TEST(Io, BlobSizeFieldIsCheckedBeforeAllocating) {
  fs::path p = make_temp_dir("blob_size") / "a.bin";
  save_blob(p, "test", 3, std::string(100, 'x'));
  const std::string good = read_file(p);
  for (uint64_t claim : {uint64_t(1) << 40, uint64_t(1) << 62, uint64_t(99), uint64_t(101)}) {
    std::string bad = good;
    std::memcpy(bad.data() + 8 + 8 + 4 + 4, &claim, 8);  // magic, kind "test", version, then the size
    write_file_atomic(p, bad);
    try {
      load_blob(p, "test", 3);
      ADD_FAILURE() << "size " << claim << " loaded";
    } catch (const CorruptCache& e) {
      EXPECT_NE(std::string(e.what()).find(p.string() + ": payload size field says " + std::to_string(claim)), std::string::npos) << e.what();
    }
  }
}

TEST(Io, ReadMissingFileNamesIt) {
  try {
    read_file("/nonexistent/file.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/file.yaml"), std::string::npos);
  }
}

TEST(Io, HashDiffersOnOneByte) {
  std::string a(100, 'a'), b = a;
  b[99] = 'b';
  EXPECT_NE(hash64(a), hash64(b));
  EXPECT_EQ(hash64(a), hash64(std::string(100, 'a')));
  EXPECT_NE(hash64("", 0), hash64("a", 1));
}

TEST(Io, BinReaderRejectsTruncation) {
  BinWriter w;
  w.put<double>(1.5);
  w.put_vec(std::vector<float>{1, 2, 3});
  BinReader r(w.bytes(), "mem");
  EXPECT_EQ(r.get<double>(), 1.5);
  EXPECT_EQ(r.get_vec<float>().size(), 3u);
  EXPECT_TRUE(r.at_end());
  std::string cut = w.bytes().substr(0, w.bytes().size() - 1);
  BinReader r2(cut, "mem");
  r2.get<double>();
  EXPECT_THROW(r2.get_vec<float>(), CorruptCache);
}

TEST(Cache, FreshOnlyWhenKeyAndOutputsMatch) {
  fs::path dir = make_temp_dir("cache");
  StageCache cache(dir, "stage", 1);
  nlohmann::json key = {{"input", "abc"}};
  EXPECT_FALSE(cache.fresh("item", key));
  save_blob(cache.path("item"), "k", 1, "payload");
  cache.commit("item", key, {cache.path("item")});
  EXPECT_TRUE(cache.fresh("item", key));
  EXPECT_FALSE(cache.fresh("item", {{"input", "abd"}}));
  EXPECT_FALSE(StageCache(dir, "stage", 2).fresh("item", key));
  write_file_atomic(cache.path("item"), "garbage");
  EXPECT_FALSE(cache.fresh("item", key));
}

TEST(Parallel, ResultsIndependentOfJobs) {
  std::vector<double> a(1000), b(1000);
  parallel_for(a.size(), 1, [&](size_t i) { a[i] = std::sin(double(i)); });
  parallel_for(b.size(), 2, [&](size_t i) { b[i] = std::sin(double(i)); });
  EXPECT_EQ(a, b);
  EXPECT_THROW(parallel_for(10, 2, [](size_t i) { if (i == 7) throw std::runtime_error("x"); }), std::runtime_error);
}

// A write the file system refuses (here: over the file-size limit, as a full disk would) names the file and the
// system's reason, leaves no temporary behind and keeps the old file as it was.
TEST(Io, AFailedWriteNamesTheFileAndTheReasonAndLeavesNothing) {
  const fs::path dir = make_temp_dir("io_full");
  const fs::path file = dir / "out.bin";
  write_file_atomic(file, "old contents");
  struct rlimit old {};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  auto previous = std::signal(SIGXFSZ, SIG_IGN);  // the write then fails with EFBIG instead of killing us
  struct rlimit small = old;
  small.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string message;
  try {
    write_file_atomic(file, std::string(1 << 20, 'x'));
  } catch (const std::runtime_error& e) {
    message = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, previous);
  EXPECT_NE(message.find(file.string() + ": write failed (File too large)"), std::string::npos) << message;
  EXPECT_EQ(read_file(file), "old contents");
  int entries = 0;
  for ([[maybe_unused]] auto& e : fs::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1) << "a temporary was left behind";
  fs::remove_all(dir);
}

namespace {

std::string this_host() {
  char buf[256] = {0};
  ::gethostname(buf, sizeof buf - 1);
  return buf;
}

// Creates the files as they are (not through write_file_atomic, which would tidy them).
void touch(std::initializer_list<fs::path> files) {
  for (const auto& f : files) {
    fs::create_directories(f.parent_path());
    std::ofstream(f) << "x";
  }
}

}  // namespace

// Pids above any pid_max (999999999) are gone; a temporary of another host sharing the folder is left alone (its pid
// means nothing here), and so is a live process's.
TEST(Cache, OpeningAStageRemovesTheTemporariesOfKilledRuns) {
  const fs::path root = make_temp_dir("cache_tmp");
  const fs::path dead = root / "stage" / "item.fgs.tmp.999999999";  // an older version's name: no host
  const fs::path dead_here = root / "stage" / ("item.bin.tmp.999999999@" + this_host());
  const fs::path elsewhere = root / "stage" / "item.bin.tmp.999999999@another-host";
  const fs::path live = root / "stage" / ("item.json.tmp.1@" + this_host());  // init's: always running
  const fs::path other = root / "stage" / "notes.tmp.txt";
  touch({dead, dead_here, elsewhere, live, other});
  StageCache cache(root, "stage", 1);
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_FALSE(fs::exists(dead_here));
  EXPECT_TRUE(fs::exists(elsewhere));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(other));
  fs::remove_all(root);
}

// Outside any cache too (an --out file): writing a file removes its own stale temporaries, no one else's.
TEST(Io, WritingAFileRemovesTheTemporariesKilledRunsLeftOfIt) {
  const fs::path dir = make_temp_dir("out_tmp");
  const fs::path dead = dir / ("out.csv.tmp.999999999@" + this_host());
  const fs::path live = dir / ("out.csv.tmp.1@" + this_host());  // init's: always running
  const fs::path elsewhere = dir / "out.csv.tmp.999999999@another-host";
  const fs::path sibling = dir / ("other.csv.tmp.999999999@" + this_host());
  touch({dead, live, elsewhere, sibling});
  write_file_atomic(dir / "out.csv", "a,b\n");
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(elsewhere));
  EXPECT_TRUE(fs::exists(sibling));
  EXPECT_EQ(read_file(dir / "out.csv"), "a,b\n");
  fs::remove_all(dir);
}

TEST(DirLock, ASecondWriterOfOneRunIsRefusedUntilTheFirstEnds) {
  const fs::path dir = make_temp_dir("lock") / "run";
  {
    DirLock first(dir);
    try {
      DirLock second(dir);
      FAIL() << "two locks on one run";
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(dir.string() + ": another process (pid " + std::to_string(::getpid()) + ")"), std::string::npos) << msg;
    }
  }
  EXPECT_NO_THROW(DirLock again(dir));
}

// Across processes (as two `train` runs on one --out): the second is refused naming the directory and the holder's
// pid; once the holder is killed, its lock is gone with it and the directory can be taken.
TEST(DirLock, AnotherProcessIsRefusedAndAKilledHoldersLockIsTakenOver) {
  const fs::path dir = make_temp_dir("lock_proc") / "run";
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t holder = ::fork();
  if (holder == 0) {
    DirLock lock(dir);
    (void)!::write(ready[1], "1", 1);
    ::pause();  // holds the lock until killed
    ::_exit(0);
  }
  ASSERT_GT(holder, 0);
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  try {
    DirLock second(dir);
    ADD_FAILURE() << "a second process took a held lock";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(dir.string() + ": another process (pid " + std::to_string(holder) + ") is writing this run"),
              std::string::npos) << e.what();
  }
  ::kill(holder, SIGKILL);
  ::waitpid(holder, nullptr, 0);
  ::close(ready[0]), ::close(ready[1]);
  EXPECT_NO_THROW(DirLock taken(dir));
}

TEST(Format, StrprintfIsNotTruncated) {
  const std::string path(5000, 'p');
  const std::string s = strprintf("%zu grasps -> %s; %.2f s", size_t(3), path.c_str(), 0.5);
  EXPECT_EQ(s, "3 grasps -> " + path + "; 0.50 s");
  EXPECT_EQ(strprintf("%s", ""), "");
}
