#pragma once
// Where hands come from: the annotation files (one per hand) name the URDF; the parametric hand is built in.
#include <filesystem>
#include <string>
#include <vector>

#include "datasets/hand/annotation.hpp"
#include "models/hand/functional.hpp"
#include "models/hand/hand_model.hpp"

namespace fs = std::filesystem;

namespace funco {

// Where annotation files (<hand>.yaml) are found, in this order: the folders given with `--annotations DIR`
// (add_annotation_dir), the colon-separated folders of $FUNCO_ANNOTATIONS, then the shipped datasets/annotations.
// A hand found in an earlier folder hides one of the same name later.
void add_annotation_dir(const fs::path& dir);  // InputError when `dir` is not a folder
std::vector<fs::path> annotation_dirs();
// Hands with an annotation file: the seen hands first, then the unseen ones of the split, then any others.
std::vector<std::string> registered_hands();
// `name` is a registered hand or a path to an annotation YAML.
fs::path annotation_path(const std::string& name);

// The hand split, read once from datasets/hand_split.yaml (the one place that names the training hands):
// `seen` are the hands the models are trained on, `unseen` the paper's held-out hands in its table order.
struct HandSplit {
  std::vector<std::string> seen, unseen;
};
const HandSplit& hand_split();
bool is_seen_hand(const std::string& hand);
// The annotation's `urdf` field: a key of urdf_assets_meta.json or a path relative to the data folder.
fs::path resolve_urdf(const fs::path& data_dir, const std::string& urdf_field, const std::string& where);
fs::path hand_urdf_path(const fs::path& data_dir, const std::string& name);

struct LoadedHand {
  HandModel model;
  Annotation annotation;
  FunctionalHand functional;
  std::vector<fs::path> inputs;  // files the hand was built from (URDF, annotation, meshes) for cache keys
};
// "parametric" is the built-in procedural hand (no data folder needed).
LoadedHand load_hand(const fs::path& data_dir, const std::string& name, const FunctionalOptions& opt = {});

}  // namespace funco
