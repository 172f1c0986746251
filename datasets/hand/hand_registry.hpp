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
// `name` is a registered hand (or a finger-scaled variant of one) or a path to an annotation YAML.
fs::path annotation_path(const std::string& name);

// A finger-scaled variant of a hand, named "<hand>@fingers<S>" (e.g. leaphand@fingers1.20): every finger link, its
// meshes and the joint offsets below it stretched by S along its part's forward axis (scale_fingers), the functional
// parts derived again on the scaled model. Every command that takes a hand name takes it (generate, eval, report,
// export), so grasps of a scaled hand are simulated on the scaled hand. S in [kMinFingerScale, kMaxFingerScale].
constexpr double kMinFingerScale = 0.5, kMaxFingerScale = 2.0;
struct HandName {
  std::string base;           // the annotated hand
  double finger_scale = 1.0;  // 1: the hand itself
};
HandName parse_hand_name(const std::string& name);  // InputError for a malformed or out-of-range scale
// "<hand>@fingers<S>" with S to two decimals; the hand's own name for S = 1.
std::string finger_scaled_name(const std::string& hand, double scale);

// The hand split, read once from datasets/hand_split.yaml (the one place that names the training hands):
// `seen` are the hands the models are trained on, `unseen` the paper's held-out hands in its table order.
struct HandSplit {
  std::vector<std::string> seen, unseen;
};
const HandSplit& hand_split();
bool is_seen_hand(const std::string& hand);  // a finger-scaled variant counts as its base hand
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
