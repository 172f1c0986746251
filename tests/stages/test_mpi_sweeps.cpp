// The sweeps under mpirun (docs/scaling.md): `funco generate --hands`, `grasps --build` and `grasps --filter` on 2
// ranks write what one process writes. The parametric hand on three analytic shapes (no data folder needed): three
// pairs, shares of 2 and 1. Every run has its own cache and one thread per process. Skipped without mpirun.
#include <gtest/gtest.h>

#include "datasets/grasps/grasp_set.hpp"
#include "datasets/grasps/text_io.hpp"
#include "eval/simulator.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "pipeline/dist/pack.hpp"
#include "stages/grasp_files.hpp"
#include "tests/support/support.hpp"

using namespace funco;
namespace fs = std::filesystem;

namespace {

const std::string kPairs = " --hands parametric --objects shape+box,shape+sphere,shape+cylinder";

// `funco --cache DIR/CACHE --jobs 1 ARGS` in one process or on 2 ranks; its exit code, stdout and stderr in DIR/log.
int funco_run(const fs::path& dir, bool two_ranks, const std::string& cache, const std::string& args) {
  return test::run_shell((two_ranks ? test::mpirun_2() : std::string()) + FUNCO_EXE + " --cache " + (dir / cache).string() +
                         " --jobs 1 " + args + " >" + (dir / "log").string() + " 2>&1");
}

#define EXPECT_RUNS(dir, ...) ASSERT_EQ(funco_run(dir, __VA_ARGS__), 0) << read_file(dir / "log")

// Records as the ranks exchange them (every field exactly): equal bytes, equal records.
std::string record_bytes(const std::vector<grasps::GraspRecord>& records) {
  dist::Packer p;
  for (const auto& r : records) record_fields(p, r);
  return p.bytes;
}

// A stage set's manifest without the pairs' CPU seconds (timings, which differ between any two runs).
nlohmann::json without_timings(nlohmann::json extra) {
  for (auto& p : extra.at("pairs")) p.erase("synth_cpu_s"), p.erase("filter_cpu_s");
  return extra;
}

}  // namespace

// The pairs' seeds depend on the pair alone, so a rank generating its share writes the one-process bytes; with
// --refine --best-of 2 too. An unknown hand on rank 1 ends both ranks with exit 2 and its name, while rank 0 waits
// in the gather; a single --hand is refused.
TEST(MpiSweeps, GenerateOnTwoRanksWritesTheOneProcessFile) {
  FUNCO_REQUIRE_MPIRUN();
  const fs::path dir = make_temp_dir("mpi_generate");
  for (bool two : {false, true}) {
    const std::string tag = two ? "two" : "one";
    EXPECT_RUNS(dir, two, "c" + tag, "generate" + kPairs + " --n 3 --out " + (dir / (tag + ".csv")).string());
    EXPECT_RUNS(dir, two, "c" + tag, "generate" + kPairs + " --n 1 --refine --best-of 2 --json --out " +
                                         (dir / (tag + ".fgs")).string());
    const std::string log = read_file(dir / "log");
    EXPECT_EQ(log.find("\"grasps\":3"), log.rfind("\"grasps\":3")) << log;  // printed once, by rank 0
  }
  const std::string csv = read_file(dir / "one.csv");
  EXPECT_EQ(grasps::parse_csv(csv, "one.csv").size(), 9u);
  EXPECT_EQ(read_file(dir / "two.csv"), csv);
  EXPECT_TRUE(read_file(dir / "two.fgs") == read_file(dir / "one.fgs"));
  EXPECT_EQ(grasps::read_grasp_set(dir / "one.fgs").records.at(0).method, "funco+refine+best2");

  EXPECT_EQ(funco_run(dir, true, "ctwo", "generate --hands parametric,nohand --objects shape+box --n 1 --out " +
                                             (dir / "bad.csv").string()), 2) << read_file(dir / "log");
  EXPECT_NE(read_file(dir / "log").find("nohand"), std::string::npos) << read_file(dir / "log");
  EXPECT_FALSE(fs::exists(dir / "bad.csv"));
  EXPECT_EQ(funco_run(dir, true, "ctwo", "generate --hand parametric --object shape+box --n 1"), 2);
  EXPECT_NE(read_file(dir / "log").find("under mpirun give a sweep"), std::string::npos) << read_file(dir / "log");
}

// Each rank builds and commits its share of the pairs: the set has the one-process records and per-pair counters
// (all but the CPU seconds), and each pair's committed survivors, from which a later run resumes on any number of
// ranks, are the one-process bytes.
TEST(MpiSweeps, GraspsBuildOnTwoRanksMatchesOneProcess) {
  FUNCO_REQUIRE_MPIRUN();
  const fs::path dir = make_temp_dir("mpi_build");
  const std::string build = "grasps --build" + kPairs + " --target 1 --round 2 --max-candidates 4 --out ";
  EXPECT_RUNS(dir, false, "cone", build + (dir / "one.fgs").string());
  EXPECT_RUNS(dir, true, "ctwo", build + (dir / "two.fgs").string());
  const auto one = grasps::read_grasp_set(dir / "one.fgs"), two = grasps::read_grasp_set(dir / "two.fgs");
  ASSERT_FALSE(one.records.empty());
  EXPECT_TRUE(record_bytes(two.records) == record_bytes(one.records));
  EXPECT_EQ(without_timings(two.manifest.extra), without_timings(one.manifest.extra));
  EXPECT_EQ(two.manifest.extra.at("pairs").size(), 3u);
  for (const char* item : {"parametric.shape+box", "parametric.shape+sphere", "parametric.shape+cylinder"}) {
    const fs::path committed = fs::path("grasps") / (std::string(item) + ".fgs");
    EXPECT_TRUE(read_file(dir / "ctwo" / committed) == read_file(dir / "cone" / committed)) << item;
  }
}

// Each pair's grasps are split over the ranks, the robust margin's wrist directions drawn by the index in the pair:
// the same bytes as one process. A partial file that says a pair with survivors is done (with none of its grasps
// kept) is resumed from: rank 0 reads it and the ranks skip that pair.
TEST(MpiSweeps, GraspsFilterOnTwoRanksMatchesOneProcessAndResumes) {
  FUNCO_REQUIRE_MPIRUN();
  const fs::path dir = make_temp_dir("mpi_filter");
  const std::string input = (dir / "cands.csv").string();
  EXPECT_RUNS(dir, false, "cone", "grasps --candidates 2 --out " + input + kPairs);
  const std::string filter = "grasps --filter " + input + " --robust-wrist 0.002 --robust-trials 1 --json --out ";
  EXPECT_RUNS(dir, false, "cone", filter + (dir / "one.fgs").string());
  EXPECT_RUNS(dir, true, "ctwo", filter + (dir / "two.fgs").string());
  EXPECT_TRUE(read_file(dir / "two.fgs") == read_file(dir / "one.fgs"));
  const auto one = grasps::read_grasp_set(dir / "one.fgs");

  const nlohmann::json key = {{"input_hash", hex64(hash_file(input))}, {"hands", nlohmann::json::array()},
                              {"objects", nlohmann::json::array()}, {"robust_wrist_m", 0.002}, {"robust_trials", 1},
                              {"simulator", eval::kSimulatorVersion}};
  ASSERT_FALSE(one.records.empty());
  const std::string first = one.records[0].hand + "/" + one.records[0].object;  // a pair with survivors
  grasps::GraspSetManifest m;
  m.generator = "test", m.extra = {{"key", key}, {"done", {first}}};
  grasps::write_grasp_set(dir / "resumed.partial.fgs", {}, m);
  EXPECT_RUNS(dir, true, "ctwo", filter + (dir / "resumed.fgs").string());
  EXPECT_NE(read_file(dir / "log").find("\"resumed_pairs\":1"), std::string::npos) << read_file(dir / "log");
  std::vector<grasps::GraspRecord> rest;
  for (const auto& r : one.records)
    if (r.hand + "/" + r.object != first) rest.push_back(r);
  EXPECT_TRUE(record_bytes(grasps::read_grasp_set(dir / "resumed.fgs").records) == record_bytes(rest));
  EXPECT_FALSE(fs::exists(dir / "resumed.partial.fgs"));
}
