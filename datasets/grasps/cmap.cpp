#include "datasets/grasps/cmap.hpp"

#include <cmath>

#include "datasets/torch/pt.hpp"

namespace funco::grasps {

using pt::PyCursor;
using pt::PyValue;

CmapDataset cmap_from_value(const PyValue& root, const std::string& where) {
  CmapDataset out;
  PyCursor c(root, where);
  PyCursor meta = c["metadata"];
  size_t n = meta.size();
  out.records.reserve(n);
  std::map<std::string, std::pair<Eigen::Index, size_t>> dof;  // robot → (q length, first entry)
  for (size_t i = 0; i < n; ++i) {
    PyCursor m = meta[i];
    size_t len = m.size();
    if (len != 3 && len != 4) m.fail("expected (q, object_name, robot_name) or (heatmap, q, object, robot), got " + std::to_string(len) + " items");
    size_t qi = len - 3;
    const pt::Tensor& t = m[qi].tensor();
    if (t.dim() != 1) m[qi].fail("expected a 1-D q tensor, got shape " + t.shape_str());
    Eigen::VectorXd q = t.to_vector(m[qi].where());
    if (q.size() < 6) m[qi].fail("q has " + std::to_string(q.size()) + " values, needs 6 wrist values plus joints");
    for (Eigen::Index k = 0; k < q.size(); ++k)
      if (!std::isfinite(q(k))) m[qi].fail("q[" + std::to_string(k) + "] is NaN/Inf");
    GraspRecord r;
    r.object = m[qi + 1].str();
    r.hand = m[qi + 2].str();
    r.method = "cmap";
    set_from_dro_q(r, q);
    auto [it, fresh] = dof.emplace(r.hand, std::make_pair(q.size(), i));
    if (!fresh && it->second.first != q.size())
      m[qi].fail("robot '" + r.hand + "' has q of length " + std::to_string(q.size()) + " here but " +
                 std::to_string(it->second.first) + " at metadata[" + std::to_string(it->second.second) + "]");
    validate(r, m.where());
    out.records.push_back(std::move(r));
  }
  if (c.has("info")) {
    PyCursor info = c["info"];
    for (size_t i = 0; i < info.size(); ++i) {
      PyCursor robot = info.dict_value(i);
      if (!robot.value().is_dict()) continue;  // e.g. 'cmap_func': a string describing the heatmap function
      CmapRobotInfo ri;
      ri.robot_name = robot["robot_name"].str();
      ri.num_total = robot["num_total"].integer();
      ri.num_upper_object = robot["num_upper_object"].integer();
      PyCursor per = robot["num_per_object"];
      auto keys = per.keys();
      for (size_t k = 0; k < keys.size(); ++k) ri.num_per_object[keys[k]] = per.dict_value(k).integer();
      out.info[ri.robot_name] = std::move(ri);
    }
  }
  return out;
}

CmapDataset read_cmap_dataset(const std::filesystem::path& path) { return cmap_from_value(pt::load(path), path.string()); }

PyValue cmap_to_value(const std::vector<GraspRecord>& records) {
  std::map<std::string, CmapRobotInfo> info;
  PyValue meta = PyValue::list();
  for (auto& r : records) {
    Eigen::VectorXd q = to_dro_q(r);
    std::vector<float> qf(size_t(q.size()));
    for (Eigen::Index k = 0; k < q.size(); ++k) qf[size_t(k)] = float(q(k));
    meta.append(PyValue::tuple({PyValue::tensor(pt::Tensor::from<float>({int64_t(qf.size())}, qf)), PyValue::str(r.object),
                                PyValue::str(r.hand)}));
    auto& ri = info[r.hand];
    ri.robot_name = r.hand;
    ++ri.num_total;
    ri.num_upper_object = std::max(ri.num_upper_object, ++ri.num_per_object[r.object]);
  }
  PyValue info_v = PyValue::dict();
  for (auto& [name, ri] : info) {
    PyValue per = PyValue::dict();
    for (auto& [obj, cnt] : ri.num_per_object) per.set(PyValue::str(obj), PyValue::integer(cnt));
    PyValue d = PyValue::dict();
    d.set(PyValue::str("robot_name"), PyValue::str(ri.robot_name));
    d.set(PyValue::str("num_total"), PyValue::integer(ri.num_total));
    d.set(PyValue::str("num_upper_object"), PyValue::integer(ri.num_upper_object));
    d.set(PyValue::str("num_per_object"), per);
    info_v.set(PyValue::str(name), d);
  }
  PyValue root = PyValue::dict();
  root.set(PyValue::str("info"), info_v);
  root.set(PyValue::str("metadata"), meta);
  return root;
}

void write_cmap_dataset(const std::filesystem::path& path, const std::vector<GraspRecord>& records) {
  for (size_t i = 0; i < records.size(); ++i) validate(records[i], path.string() + ": record " + std::to_string(i));
  pt::save(path, cmap_to_value(records));
}

}  // namespace funco::grasps
