// The eval stage on grasp files: its cache key is the hash of the bytes it parsed, and an interrupted run resumes
// from the results it saved. The parametric hand on the analytic sphere: no data folder needed.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "datasets/grasps/text_io.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"
#include "stages/eval.hpp"
#include "stages/targets.hpp"
#include "tests/stages/changing_file.hpp"

namespace fs = std::filesystem;
using namespace funco;

namespace {

// The grasp of the parametric hand on the analytic sphere that `funco eval --demo --shape sphere --save` writes (it
// holds), once per dx with its wrist moved dx metres along x.
std::string sphere_grasps(const std::vector<double>& dx) {
  std::string out = "hand,object,tx,ty,tz,qw,qx,qy,qz,q,method,seed,score\n";
  for (double d : dx)
    out += "parametric,shape+sphere," + std::to_string(0.0016942653098069456 + d) +
           ",-0.041999999962747066,-0.040019592693380165,1,0,0,0,0 1.5 1.02 0.015 0 1.5 0.72 0.045 0 1.5 0.945 0.03 0 "
           "1.5 0.885 0.165,approach-seed,,\n";
  return out;
}

// The document without the CPU seconds of each grasp (the one field that differs between runs).
nlohmann::json without_cpu(nlohmann::json doc) {
  for (auto& r : doc["results"]) r.erase("cpu_s");
  return doc;
}

fs::path find_in(const fs::path& dir, const std::string& suffix) {
  std::error_code ec;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) return it->path();
  }
  return {};
}

}  // namespace

// A grasp file replaced while eval read it: eval hashed it, parsed it and hashed it again, so the results of the
// replacement (0 % here) were cached under the original's hash, and the original (100 %) then read them as cached.
TEST(EvalStage, TheCacheKeyIsTheHashOfTheBytesParsed) {
  const fs::path dir = make_temp_dir("eval_key");
  const std::string holds = sphere_grasps({0}), misses = sphere_grasps({0.3});
  EvalStageOptions o;
  o.jobs = 1;
  {
    test::ChangingFile f(dir / "g.csv", {holds, misses, holds});
    EXPECT_EQ(run_eval_stage(dir / "cache", {}, dir / "g.csv", o).doc["success"], 1.0);
  }
  write_file_atomic(dir / "g.csv", holds);
  EXPECT_EQ(run_eval_stage(dir / "cache", {}, dir / "g.csv", o).doc["success"], 1.0);
  write_file_atomic(dir / "g.csv", misses);
  EXPECT_EQ(run_eval_stage(dir / "cache", {}, dir / "g.csv", o).doc["success"], 0.0);
}

// The same for the targets stage (train reads its grasps through it): parsed once, keyed on what it parsed.
TEST(TargetsStage, TheCacheKeyIsTheHashOfTheBytesParsed) {
  const fs::path dir = make_temp_dir("targets_key");
  const std::string two = sphere_grasps({0, 0.001}), three = sphere_grasps({0, 0.001, 0.002});
  auto scale = [](const std::string&) { return 0.05; };
  {
    test::ChangingFile f(dir / "g.csv", {two, three});
    EXPECT_EQ(run_targets_stage(dir / "cache", {}, dir / "g.csv", scale).at(0).targets.size(), 2u);
  }
  write_file_atomic(dir / "g.csv", three);
  EXPECT_EQ(run_targets_stage(dir / "cache", {}, dir / "g.csv", scale).at(0).targets.size(), 3u);
}

// `funco eval` killed after it saved some results, then run again: it simulates only the rest, says how many it
// resumed, and writes the document of an uninterrupted run (the CPU seconds aside).
TEST(EvalStage, AKilledRunResumesFromItsSavedResultsWithTheSameDocument) {
  const fs::path dir = make_temp_dir("eval_resume");
  std::vector<double> dx;
  for (int i = 0; i < 12; ++i) dx.push_back(0.001 * (i % 4) - 0.15 * (i % 3 == 2));  // some hold, some miss
  write_file_atomic(dir / "g.csv", sphere_grasps(dx));
  EvalStageOptions o;
  o.jobs = 1;
  const auto whole = run_eval_stage(dir / "whole", {}, dir / "g.csv", o);
  ASSERT_EQ(whole.doc["count"], 12);

  const pid_t child = ::fork();
  if (child == 0) {
    const int quiet = ::open("/dev/null", O_WRONLY);
    ::dup2(quiet, 1), ::dup2(quiet, 2);
    ::execl(FUNCO_EXE, FUNCO_EXE, "--cache", (dir / "cut").c_str(), "--jobs", "1", "eval", "--grasps",
            (dir / "g.csv").c_str(), "--save-every", "2", nullptr);
    ::_exit(127);
  }
  ASSERT_GT(child, 0);
  fs::path partial;
  for (int i = 0; i < 6000 && partial.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    partial = find_in(dir / "cut" / "eval", ".partial.bin");
  }
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_FALSE(partial.empty()) << "the run saved no progress";
  ASSERT_TRUE(find_in(dir / "cut" / "eval", ".manifest.json").empty()) << "the run finished before it was killed";

  const auto resumed = run_eval_stage(dir / "cut", {}, dir / "g.csv", o);
  EXPECT_TRUE(resumed.rebuilt);
  EXPECT_GE(resumed.resumed, 2u);
  EXPECT_LT(resumed.resumed, 12u);
  EXPECT_EQ(without_cpu(resumed.doc), without_cpu(whole.doc));
  EXPECT_FALSE(fs::exists(partial)) << "the progress file outlived the document";
  EXPECT_FALSE(run_eval_stage(dir / "cut", {}, dir / "g.csv", o).rebuilt);
}
