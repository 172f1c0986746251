#pragma once
// Grasp files as the funco commands read and write them: records in D(R,O)'s layout (`dro_q` columns, a
// cmap_dataset.pt) are converted with each hand's URDF (its root mount and mimic joints, HandModel::from_dro_q)
// into the hand's root pose + internal joints, and a .pt is written back in D(R,O)'s layout the same way, so
// D(R,O)'s own code reads it. The plain readers in datasets/grasps leave D(R,O) records as they are.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "datasets/grasps/record.hpp"
#include "models/hand/hand_model.hpp"

namespace funco {

// In place; `where` names the source in errors (a joint vector of the wrong length for the hand).
void to_hand_layout(grasps::GraspRecord& r, const HandModel& hand, const std::string& where);
void to_dro_layout(grasps::GraspRecord& r, const HandModel& hand);

// Every D(R,O)-layout record of `records` (each hand's model loaded once from data_dir).
void convert_to_hand_layout(std::vector<grasps::GraspRecord>& records, const std::filesystem::path& data_dir,
                            const std::string& where);
std::vector<grasps::GraspRecord> read_hand_grasps(const std::filesystem::path& file, const std::filesystem::path& data_dir);

// A grasp file read once: its records (converted as above) and the hash of the very bytes they were parsed from.
// Stages key their caches on that hash: hashing the file a second time could hash a file replaced in between.
struct GraspFile {
  std::filesystem::path path;
  std::vector<grasps::GraspRecord> records;
  uint64_t hash = 0;
};
GraspFile read_grasp_file(const std::filesystem::path& file, const std::filesystem::path& data_dir);
void write_hand_grasps(const std::filesystem::path& file, std::vector<grasps::GraspRecord> records,
                       const std::filesystem::path& data_dir);

// A record's fields for the ranks' exchanges under mpirun (pipeline/dist/pack.hpp): every number exactly, the
// pose as its 4x4 matrix (a grasp set's quaternion would round it). A new GraspRecord field must be added here.
template <class IO, class R>
void record_fields(IO& io, R& r) {
  io.str(r.hand), io.str(r.object), io.str(r.method), io.opt(r.seed), io.opt(r.score), io.raw(r.dro_layout);
  for (int i = 0; i < 16; ++i) io.raw(r.T_w.matrix().data()[i]);
  io.vec(r.q);
}

// Every rank's records to rank 0 in rank order (dist::gather_items); the other ranks get none.
std::vector<grasps::GraspRecord> gather_records(const std::vector<grasps::GraspRecord>& mine);

}  // namespace funco
