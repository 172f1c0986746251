#pragma once
// D(R,O) Grasp's CMapDataset file `cmap_dataset.pt` (written by its data_utils/filter_dataset.py):
//   {'info': {robot: {'robot_name', 'num_total', 'num_upper_object', 'num_per_object': {object: n}}},
//    'metadata': [(q, object_name, robot_name), ...]}
// q is a float tensor [tx, ty, tz, roll, pitch, yaw, joints...] (intrinsic XYZ Euler, see record.hpp). The
// heatmap variant stores (heatmap, q, object, robot); both are read.
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "datasets/grasps/record.hpp"
#include "datasets/torch/value.hpp"

namespace funco::grasps {

struct CmapRobotInfo {
  std::string robot_name;
  int64_t num_total = 0, num_upper_object = 0;
  std::map<std::string, int64_t> num_per_object;
};

struct CmapDataset {
  std::vector<GraspRecord> records;              // method "cmap", in file order
  std::map<std::string, CmapRobotInfo> info;     // empty when the file has no 'info'
};

CmapDataset read_cmap_dataset(const std::filesystem::path& path);
CmapDataset cmap_from_value(const pt::PyValue& root, const std::string& where);

// Writes records in the same layout (q as float32, as D(R,O) stores it; 'info' computed from the records),
// so grasps made here can train or be evaluated with D(R,O)'s own code. Atomic.
void write_cmap_dataset(const std::filesystem::path& path, const std::vector<GraspRecord>& records);
pt::PyValue cmap_to_value(const std::vector<GraspRecord>& records);

}  // namespace funco::grasps
