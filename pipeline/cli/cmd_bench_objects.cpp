// `funco bench objects`: SDF build time per object (every present object of the split, built from
// scratch, not from the cache), SDF query throughput (plain, batched, with gradients) against exact CGAL
// queries in the same run, and surface sampling time. Without a data folder it uses procedural primitives.
#include <chrono>
#include <ctime>
#include <cstdio>
#include <mutex>
#include <random>

#include "datasets/object/split.hpp"
#include "models/object/exact.hpp"
#include "models/object/repair.hpp"
#include "models/object/sampling.hpp"
#include "models/object/sdf.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/parallel.hpp"
#include "pipeline/core/progress.hpp"

namespace funco::cli {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
// Per-thread CPU time: per-object and per-query numbers stay meaningful on a shared, loaded machine.
double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

struct Built {
  std::string name;
  TriMesh mesh;
  object::InsideMethod inside;
  double sdf_seconds = 0, sample_seconds = 0;
  size_t nodes = 0, inside_tests = 0;
};

std::vector<BenchResult> bench_objects(const Globals& g) {
  std::vector<std::pair<std::string, TriMesh>> meshes;
  const auto data = g.optional_data_dir();
  if (!data.empty() && std::filesystem::is_regular_file(object::split_file(data))) {
    for (auto& e : object::read_split(data))
      if (e.present) meshes.emplace_back(e.name, load_mesh(e.mesh_path));
      else std::fprintf(stderr, "bench objects: %s missing (%s), skipped\n", e.name.c_str(), e.mesh_path.c_str());
  } else {
    std::fprintf(stderr, "bench objects: no data folder, using primitives\n");
    meshes.emplace_back("sphere", make_sphere(0.05, 5));
    meshes.emplace_back("box", make_box({0.1, 0.06, 0.2}));
    meshes.emplace_back("cylinder", make_cylinder(0.03, 0.15, 128));
  }
  std::vector<Built> built(meshes.size());
  object::SdfOptions opt;  // default resolution
  Progress progress("bench objects", meshes.size());
  auto t_all = Clock::now();
  parallel_for(meshes.size(), g.jobs, [&](size_t i) {
    Built& b = built[i];
    b.name = meshes[i].first;
    auto rr = object::repair_mesh(meshes[i].second);
    b.mesh = std::move(rr.mesh);
    b.inside = rr.report.inside;
    double c0 = cpu_now();
    object::ExactSdf exact(b.mesh, b.inside);
    object::SdfBuildStats st;
    object::build_sdf(b.mesh, exact, opt, &st);
    b.sdf_seconds = cpu_now() - c0;
    b.nodes = st.nodes, b.inside_tests = st.inside_tests;
    c0 = cpu_now();
    object::sample_surface(b.mesh);
    b.sample_seconds = cpu_now() - c0;
    progress.tick();
  });
  progress.finish();
  const double wall = since(t_all);

  std::vector<BenchResult> out;
  double sum_sdf = 0, sum_sample = 0, max_sdf = 0;
  for (const auto& b : built) {
    out.push_back({"sdf_build_cpu/" + b.name + " (" + object::to_string(b.inside) + ")", b.sdf_seconds, "s", std::nullopt, std::nullopt});
    sum_sdf += b.sdf_seconds, sum_sample += b.sample_seconds, max_sdf = std::max(max_sdf, b.sdf_seconds);
  }
  out.push_back({"sdf_build_total_cpu (" + std::to_string(built.size()) + " objects, res " + std::to_string(opt.resolution) + ")", sum_sdf, "s",
                 std::nullopt, std::nullopt});
  out.push_back({"sdf_build_total_wall (all jobs; baseline = cpu sum, ratio = parallel speed-up)", wall, "s", sum_sdf, sum_sdf / wall});
  out.push_back({"sdf_build_cpu_max_per_object", max_sdf, "s", std::nullopt, std::nullopt});
  out.push_back({"sampling_65536_cpu_mean", 1e3 * sum_sample / double(built.size()), "ms", std::nullopt, std::nullopt});
  size_t nodes = 0, tests = 0;
  for (const auto& b : built) nodes += b.nodes, tests += b.inside_tests;
  // Baseline: an exact inside test at every node; ratio = tests avoided by the flood fill.
  out.push_back({"sdf_exact_inside_tests", double(tests), "tests", double(nodes), double(nodes) / double(std::max<size_t>(tests, 1))});

  // Query throughput on the object with the most triangles (the hardest case for exact queries).
  size_t pick = 0;
  for (size_t i = 0; i < built.size(); ++i)
    if (built[i].mesh.num_triangles() > built[pick].mesh.num_triangles()) pick = i;
  const Built& b = built[pick];
  object::ExactSdf exact(b.mesh, b.inside);
  object::SdfGrid grid = object::build_sdf(b.mesh, exact, opt);
  const size_t n = 200000, n_exact = b.inside == object::InsideMethod::kRay ? 5000 : 200;
  std::vector<double> pts(3 * n), vals(n), grads(3 * n);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  for (size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) pts[3 * i + size_t(a)] = grid.origin()[a] + u(rng) * (grid.upper()[a] - grid.origin()[a]);
  volatile double sink = 0;
  double t0 = cpu_now();
  for (size_t i = 0; i < n_exact; ++i) sink = sink + exact.signed_distance({pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]});
  const double exact_ns = 1e9 * (cpu_now() - t0) / double(n_exact);
  t0 = cpu_now();
  for (size_t i = 0; i < n_exact; ++i) sink = sink + exact.distance({pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]});
  const double exact_dist_ns = 1e9 * (cpu_now() - t0) / double(n_exact);
  t0 = cpu_now();
  for (size_t i = 0; i < n; ++i) sink = sink + grid.sdf(Eigen::Vector3d(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]));
  const double plain_ns = 1e9 * (cpu_now() - t0) / double(n);
  t0 = cpu_now();
  grid.sdf(pts.data(), n, vals.data());
  const double batch_ns = 1e9 * (cpu_now() - t0) / double(n);
  t0 = cpu_now();
  grid.sdf_and_grad(pts.data(), n, vals.data(), grads.data());
  const double grad_ns = 1e9 * (cpu_now() - t0) / double(n);
  t0 = cpu_now();
  grid.sdf_and_smooth_grad(pts.data(), n, vals.data(), grads.data());
  const double smooth_ns = 1e9 * (cpu_now() - t0) / double(n);
  const std::string on = " [" + b.name + ", " + std::to_string(b.mesh.num_triangles()) + " tris]";
  out.push_back({"exact_cgal_signed_distance" + on, exact_ns, "ns/pt", std::nullopt, std::nullopt});
  out.push_back({"exact_cgal_unsigned_distance" + on, exact_dist_ns, "ns/pt", std::nullopt, std::nullopt});
  out.push_back({"grid_sdf_plain" + on, plain_ns, "ns/pt", exact_ns, exact_ns / plain_ns});
  out.push_back({"grid_sdf_batched" + on, batch_ns, "ns/pt", exact_ns, exact_ns / batch_ns});
  out.push_back({"grid_sdf_and_grad_batched" + on, grad_ns, "ns/pt", exact_ns, exact_ns / grad_ns});
  out.push_back({"grid_sdf_and_smooth_grad_batched" + on, smooth_ns, "ns/pt", exact_ns, exact_ns / smooth_ns});
  return out;
}

BenchRegistrar breg("objects", bench_objects);

}  // namespace
}  // namespace funco::cli
