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

// $FUNCO_ANNOTATIONS, else the source tree's datasets/annotations.
fs::path annotations_dir();
// Hands with an annotation file: the paper's seen hands first, then the unseen ones, then any others.
std::vector<std::string> registered_hands();
// `name` is a registered hand or a path to an annotation YAML.
fs::path annotation_path(const std::string& name);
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
