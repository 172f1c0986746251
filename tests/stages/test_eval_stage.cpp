// The eval stage on grasp files: its cache key is the hash of the bytes it parsed. The parametric hand on the
// analytic sphere: no data folder needed.
#include <gtest/gtest.h>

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
