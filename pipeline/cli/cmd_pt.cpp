// `funco pt --file F [--json]`: prints the structure of a PyTorch .pt file (keys, types, tensor dtypes
// and shapes) without Python — handy for checking D(R,O) files before converting them.
#include <chrono>
#include <cstdio>
#include <random>

#include "datasets/grasps/cmap.hpp"
#include "datasets/grasps/grasp_set.hpp"
#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "pipeline/core/paths.hpp"

#include "datasets/torch/pt.hpp"
#include "datasets/torch/zip.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/format.hpp"
#include "pipeline/core/io.hpp"
#include "stages/grasp_files.hpp"

namespace funco::cli {
namespace {

Registrar reg("pt", "print the structure of a PyTorch .pt file (keys, types, tensor shapes and dtypes)",
              [](CLI::App& sub, Globals& g) {
                static std::string file;
                static size_t max_items = 8;
                static std::string export_to;
                sub.add_option("--file,file", file, ".pt file to inspect")->required();
                sub.add_option("--max-items", max_items, "entries shown per container (default 8)")
                    ->check(CLI::Range(size_t(0), size_t(1) << 20));
                sub.add_option("--export", export_to,
                               "treat the file as D(R,O) cmap_dataset.pt and write its grasps to this .csv/.jsonl/.fgs");
                sub.callback([&g] {
                  std::string bytes = read_file(file);
                  pt::PyValue v = pt::load_bytes(bytes, file);
                  if (!export_to.empty()) {
                    auto d = grasps::cmap_from_value(v, file);
                    convert_to_hand_layout(d.records, g.optional_data_dir(), file);
                    write_hand_grasps(export_to, d.records, g.optional_data_dir());
                    nlohmann::json out = {{"file", file}, {"export", export_to}, {"records", d.records.size()}};
                    emit(g, out, file + ": wrote " + std::to_string(d.records.size()) + " grasps to " + export_to + "\n");
                    return;
                  }
                  zip::Reader z(bytes, file);
                  size_t tensor_bytes = 0;
                  for (auto& e : z.entries())
                    if (e.name.find("/data/") != std::string::npos) tensor_bytes += e.size;
                  nlohmann::json out = {{"file", file},
                                        {"bytes", bytes.size()},
                                        {"records", z.entries().size()},
                                        {"storage_bytes", tensor_bytes},
                                        {"structure", pt::describe_json(v, max_items)}};
                  emit(g, out, strprintf("%s: %zu bytes, %zu zip records, %zu bytes of tensor storage\n", file.c_str(),
                                         bytes.size(), z.entries().size(), tensor_bytes) +
                                   pt::describe_text(v, max_items));
                });
              });

double seconds_of(const std::function<void()>& f, int reps) {
  auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < reps; ++i) f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
}

// `funco bench data`: .pt decoding against a plain file read, and the binary grasp set against CSV.
BenchRegistrar breg("data", [](const Globals& g) {
  std::vector<BenchResult> out;
  std::filesystem::path dir = g.optional_data_dir();
  std::vector<std::filesystem::path> pts;
  if (!dir.empty() && std::filesystem::exists(dir / "PointCloud/robot"))
    for (auto& e : std::filesystem::directory_iterator(dir / "PointCloud/robot"))
      if (e.path().extension() == ".pt") pts.push_back(e.path());
  if (!pts.empty()) {
    double read = seconds_of([&] { for (auto& p : pts) read_file(p); }, 50) / double(pts.size());
    double load = seconds_of([&] { for (auto& p : pts) pt::load(p); }, 50) / double(pts.size());
    out.push_back({"pt_load_robot_pointcloud", load * 1e6, "us/file", read * 1e6, load / read});
  }
  // 10k synthetic records of mixed hands, as a synthesiser would produce.
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<grasps::GraspRecord> recs(10000);
  const int dofs[] = {16, 8, 22};  // joint counts of typical hands; the records only exercise the file formats
  const auto& hands = hand_split().seen;
  for (size_t i = 0; i < recs.size(); ++i) {
    auto& r = recs[i];
    r.hand = hands[i % hands.size()];
    r.object = "contactdb+object" + std::to_string(i % 48);
    r.T_w.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    r.T_w.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.2;
    r.q = Eigen::VectorXd::NullaryExpr(dofs[i % 3], [&] { return u(rng); });
    r.method = "synth";
    r.seed = int64_t(i);
  }
  auto tmp = make_temp_dir("bench_data");
  grasps::write_csv(tmp / "g.csv", recs);
  grasps::write_grasp_set(tmp / "g.fgs", recs, {});
  double csv_bytes = double(std::filesystem::file_size(tmp / "g.csv"));
  double fgs_bytes = double(std::filesystem::file_size(tmp / "g.fgs"));
  out.push_back({"grasp_set_10k_bytes", fgs_bytes, "bytes", csv_bytes, fgs_bytes / csv_bytes});
  double t_csv = seconds_of([&] { grasps::read_csv(tmp / "g.csv"); }, 3);
  double t_fgs = seconds_of([&] { grasps::read_grasp_set(tmp / "g.fgs"); }, 3);
  out.push_back({"grasp_set_10k_read", t_fgs * 1e3, "ms", t_csv * 1e3, t_fgs / t_csv});
  std::filesystem::remove_all(tmp);
  return out;
});

}  // namespace
}  // namespace funco::cli
