#pragma once
// Simulating grasp records with the D(R,O) protocol, shared by the `eval` stage and the grasp-set filter:
// records are grouped per hand x object (one GraspSimulator each) and run on all cores.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/grasps/record.hpp"
#include "eval/contact_shape.hpp"
#include "eval/convex_decomposition.hpp"
#include "models/object/object_model.hpp"
#include "eval/simulator.hpp"

namespace funco {

// The object model (mesh, samples, SDF) of an objects-stage object or of an analytic shape (built, same size).
object::ObjectModel object_model(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                 const std::string& object);

// Cache-key fragments: what a simulation of this hand / object depends on (annotation + URDF, mesh + build).
nlohmann::json hand_key(const std::filesystem::path& data_dir, const std::string& hand);
nlohmann::json object_key(const std::filesystem::path& data_dir, const std::string& object);

// The object's convex decomposition for MuJoCo (eval/convex_decomposition.hpp), cached per object under
// <cache>/decomposition (keyed on the object and kDecompositionVersion).
eval::ConvexPieces object_pieces(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                 const std::string& object, const eval::ContactShape& shape);

// One result per record, in record order, simulated by `engine` (eval::engine_names()). `where` names the records'
// source in errors (joint count mismatch), which number the records from first_record + 1 (a part of a larger file).
std::vector<eval::SimResult> simulate_records(const std::filesystem::path& cache_root, const std::filesystem::path& data_dir,
                                              const std::vector<grasps::GraspRecord>& records, const std::string& where,
                                              const eval::SimOptions& opt, int jobs, const std::string& engine = "simbody",
                                              size_t first_record = 0);

}  // namespace funco
