// Writes the seed corpus of the fuzz targets with the project's own writers (data files are never committed):
//   fuzz_seeds tests/fuzz/corpus
// Small valid files, one folder per reader, covering each format's variants (both grasp layouts, the optional
// fields, a tensor of each dtype). The annotation target's seeds are datasets/annotations itself.
#include <cstdio>
#include <filesystem>

#include "datasets/grasps/cmap.hpp"
#include "datasets/grasps/grasp_set.hpp"
#include "datasets/grasps/text_io.hpp"
#include "datasets/torch/pt.hpp"
#include "training/vqvae_training.hpp"
#include "pipeline/core/cache.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"

namespace fs = std::filesystem;
using namespace funco;

namespace {

// Three grasps of two hands: one with every optional field, one without, one pose away from the identity.
std::vector<grasps::GraspRecord> sample_records() {
  std::vector<grasps::GraspRecord> out(3);
  out[0].hand = "allegro", out[0].object = "ycb+mug", out[0].q = Eigen::VectorXd::LinSpaced(16, -0.2, 1.4);
  out[0].method = "synth", out[0].seed = 7, out[0].score = 0.25;
  out[1].hand = "barrett", out[1].object = "contactdb+apple", out[1].q = Eigen::VectorXd::LinSpaced(8, 0.0, 1.2);
  out[2] = out[0];
  out[2].T_w.translation() << 0.05, -0.02, 0.11;
  out[2].T_w.linear() = Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2).normalized().toRotationMatrix();
  return out;
}

void write_grasp_seeds(const fs::path& root) {
  const auto records = sample_records();
  auto dro = records;
  for (auto& r : dro) grasps::set_from_dro_q(r, grasps::to_dro_q(r));
  grasps::write_csv(root / "csv/pose.csv", records);
  grasps::write_csv(root / "csv/dro.csv", records, grasps::Layout::Dro);
  grasps::write_jsonl(root / "jsonl/pose.jsonl", records);
  grasps::write_jsonl(root / "jsonl/dro.jsonl", records, grasps::Layout::Dro);
  grasps::GraspSetManifest manifest;
  manifest.generator = "fuzz_seeds";
  manifest.seeds = {1, 2};
  grasps::write_grasp_set(root / "fgs/set.fgs", records, manifest);
  grasps::write_cmap_dataset(root / "pt/cmap_dataset.pt", dro);
}

// Every value kind and tensor dtype the unpickler knows, shared sub-trees (memo references) included.
void write_value_seed(const fs::path& file) {
  pt::PyValue shared = pt::PyValue::list({pt::PyValue::integer(-3), pt::PyValue::real(2.5), pt::PyValue()});
  pt::PyValue d = pt::PyValue::dict();
  d.set(pt::PyValue::str("f32"), pt::PyValue::tensor(pt::Tensor::from<float>({2, 2}, std::vector<float>{1, 2, 3, 4})));
  d.set(pt::PyValue::str("f64"), pt::PyValue::tensor(pt::Tensor::from<double>({3}, std::vector<double>{0.5, -1, 1e300})));
  d.set(pt::PyValue::str("i64"), pt::PyValue::tensor(pt::Tensor::from<int64_t>({2}, std::vector<int64_t>{-1, 1LL << 40})));
  d.set(pt::PyValue::str("u8"), pt::PyValue::tensor(pt::Tensor::from<uint8_t>({1, 3}, std::vector<uint8_t>{0, 7, 255})));
  d.set(pt::PyValue::str("flags"), pt::PyValue::tensor(pt::Tensor::from<bool>({2}, std::vector<bool>{true, false})));
  d.set(pt::PyValue::integer(5), pt::PyValue::tuple({shared, shared, pt::PyValue::boolean(true)}));
  pt::save(file, d);
}

// A VQ-VAE small enough that its checkpoint is a few KB.
void write_checkpoint_seed(const fs::path& file) {
  nn::VqVaeConfig c;
  c.num_points = 16, c.encoder.centres = 2, c.encoder.group = 4, c.encoder.mlp = {4}, c.encoder.out = 4;
  c.code_groups = 2, c.codebook_size = 4, c.points_per_patch = 2, c.decoder = {4};
  nn::save_vqvae(file, nn::VqVae(c));
}

// A fresh cache item as the manifest target sets it up: stage "fuzz" version 1, output item.bin = "output".
void write_manifest_seed(const fs::path& root) {
  const fs::path dir = make_temp_dir("fuzz_seeds");
  StageCache cache(dir, "fuzz", 1);
  fs::create_directories(cache.dir());
  write_file_atomic(cache.path("item"), "output");
  cache.commit("item", {{"input", "fuzz"}}, {cache.path("item")});
  fs::copy_file(cache.manifest_path("item"), root / "manifest/item.manifest.json", fs::copy_options::overwrite_existing);
  fs::remove_all(dir);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_seeds CORPUS_DIR\n");
    return 2;
  }
  const fs::path root = argv[1];
  for (const char* d : {"csv", "jsonl", "fgs", "pt", "checkpoint", "manifest"}) fs::create_directories(root / d);
  write_grasp_seeds(root);
  write_value_seed(root / "pt/values.pt");
  write_checkpoint_seed(root / "checkpoint/vqvae.ckpt");
  write_manifest_seed(root);
  std::printf("seeds written to %s\n", root.c_str());
  return 0;
}
