#include "stages/grasp_files.hpp"

#include <map>
#include <stdexcept>
#include <string>

#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/dist/pack.hpp"

namespace funco {

void to_hand_layout(grasps::GraspRecord& r, const HandModel& hand, const std::string& where) {
  if (!r.dro_layout) return;
  Pose T;
  try {
    hand.from_dro_q(grasps::to_dro_q(r), T, r.q);
  } catch (const std::invalid_argument& e) {
    fail_input(where, e.what());
  }
  r.T_w = T.iso();
  r.dro_layout = false;
}

void to_dro_layout(grasps::GraspRecord& r, const HandModel& hand) {
  if (r.dro_layout) return;
  grasps::set_from_dro_q(r, hand.to_dro_q(Pose::from(r.T_w), r.q));
}

namespace {

// Each hand's model, loaded once, for the records that need a conversion.
template <class Convert>
void convert_all(std::vector<grasps::GraspRecord>& records, const std::filesystem::path& data_dir, bool from_dro,
                 Convert convert) {
  std::map<std::string, HandModel> hands;
  for (auto& r : records) {
    if (r.dro_layout != from_dro) continue;
    auto it = hands.find(r.hand);
    if (it == hands.end()) it = hands.emplace(r.hand, load_hand(data_dir, r.hand).model).first;
    convert(r, it->second);
  }
}

}  // namespace

void convert_to_hand_layout(std::vector<grasps::GraspRecord>& records, const std::filesystem::path& data_dir,
                            const std::string& where) {
  convert_all(records, data_dir, true, [&](grasps::GraspRecord& r, const HandModel& h) { to_hand_layout(r, h, where); });
}

std::vector<grasps::GraspRecord> read_hand_grasps(const std::filesystem::path& file, const std::filesystem::path& data_dir) {
  return read_grasp_file(file, data_dir).records;
}

GraspFile read_grasp_file(const std::filesystem::path& file, const std::filesystem::path& data_dir) {
  const std::string bytes = read_file(file);
  GraspFile f{file, grasps::parse_grasps(bytes, file), hash64(bytes)};
  convert_to_hand_layout(f.records, data_dir, file.string());
  return f;
}

void write_hand_grasps(const std::filesystem::path& file, std::vector<grasps::GraspRecord> records,
                       const std::filesystem::path& data_dir) {
  if (file.extension() == ".pt") convert_all(records, data_dir, false, to_dro_layout);
  grasps::write_grasps(file, records);
}

std::vector<grasps::GraspRecord> gather_records(const std::vector<grasps::GraspRecord>& mine) {
  return dist::gather_items(mine, [](auto& io, auto& r) { record_fields(io, r); });
}

}  // namespace funco
