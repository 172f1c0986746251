#include "models/hand/hand_tensors.hpp"

#include "pipeline/core/io.hpp"

namespace funco {

static constexpr uint32_t kVersion = 1;

Eigen::Vector3d rotation_to_axis_angle(const Eigen::Matrix3d& R) {
  Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

std::vector<std::string> HandTensors::slot_names() const {
  std::vector<std::string> out;
  for (int s = 0; s < kSlots; ++s)
    if (valid[s]) out.push_back(slots()[s].name);
  return out;
}

int HandTensors::valid_count() const {
  int n = 0;
  for (auto v : valid) n += v;
  return n;
}

HandTensors make_hand_tensors(const HandModel& m, const FunctionalHand& fh, int references, uint64_t seed) {
  HandTensors t;
  t.hand = fh.hand;
  t.dof = m.dof();
  t.right_handed = fh.right_handed;
  t.fpa = fh.options.fpa;
  t.cfa = fh.options.cfa;
  t.cloud_points = fh.options.cloud_points;
  t.references = references;
  const int P = t.cloud_points;
  t.valid.assign(kSlots, 0);
  t.node_attr = fh.node_attributes(m);
  t.clouds.assign(size_t(kSlots) * P * 3, 0.f);
  t.region.assign(size_t(kSlots) * P, 0.f);
  const float flip = fh.right_handed ? -1.f : 1.f;  // lateral coordinate in the left-hand convention
  for (int s = 0; s < kSlots; ++s) {
    int pi = fh.slot_part[s];
    if (pi < 0) continue;
    t.valid[s] = 1;
    const FunctionalPart& p = fh.parts[pi];
    for (int j = 0; j < P && j < int(p.cloud.size()); ++j) {
      float* c = &t.clouds[(size_t(s) * P + j) * 3];
      c[0] = float(p.cloud[j].x()), c[1] = float(p.cloud[j].y()), c[2] = flip * float(p.cloud[j].z());
      t.region[size_t(s) * P + j] = p.region_weight[j];
    }
  }
  std::vector<int> part_slot(fh.parts.size());
  for (int s = 0; s < kSlots; ++s)
    if (fh.slot_part[s] >= 0) part_slot[fh.slot_part[s]] = s;
  for (auto [a, b] : fh.edges) t.edges.insert(t.edges.end(), {part_slot[a], part_slot[b]});
  t.hops = Eigen::MatrixXi::Constant(kSlots, kSlots, -1);
  for (size_t a = 0; a < fh.parts.size(); ++a)
    for (size_t b = 0; b < fh.parts.size(); ++b) t.hops(part_slot[a], part_slot[b]) = fh.hops(a, b);

  std::mt19937_64 rng(seed);
  FkWorkspace ws(m);
  std::vector<Pose> world, rel;
  t.ref_poses.assign(size_t(references) * kSlots * 6, 0.f);
  for (int k = 0; k < references; ++k) {
    Eigen::VectorXd q = sample_reference_config(m, rng);
    for (int d = 0; d < t.dof; ++d) t.q_ref.push_back(float(q[d]));
    forward_kinematics(m, Pose::identity(), q, ws);
    t.max_ortho_error = std::max(t.max_ortho_error, max_frame_orthonormality_error(fh, ws));
    part_poses(fh, ws, world);
    wrist_relative(fh, world, rel);
    for (size_t i = 0; i < rel.size(); ++i) {
      float* r = &t.ref_poses[(size_t(k) * kSlots + part_slot[i]) * 6];
      Eigen::Vector3d aa = rotation_to_axis_angle(rel[i].R);
      for (int c = 0; c < 3; ++c) r[c] = float(rel[i].t[c]), r[3 + c] = float(aa[c]);
    }
  }
  for (int d = 0; d < t.dof; ++d) {
    t.closing_sign.push_back(fh.roles[d].abduction ? 0 : fh.roles[d].closing_sign);
    t.lower.push_back(float(m.lower[d]));
    t.upper.push_back(float(m.upper[d]));
  }
  return t;
}

void save_hand_tensors(const std::filesystem::path& path, const HandTensors& t) {
  BinWriter w;
  w.put_str(t.hand);
  w.put<int32_t>(t.dof);
  w.put<uint8_t>(t.right_handed), w.put<uint8_t>(t.fpa), w.put<uint8_t>(t.cfa);
  w.put<int32_t>(t.cloud_points), w.put<int32_t>(t.references);
  w.put_vec(t.valid);
  w.put_vec(std::vector<float>(t.node_attr.data(), t.node_attr.data() + t.node_attr.size()));
  w.put_vec(t.clouds), w.put_vec(t.region), w.put_vec(t.edges);
  w.put_vec(std::vector<int>(t.hops.data(), t.hops.data() + t.hops.size()));
  w.put_vec(t.q_ref), w.put_vec(t.ref_poses), w.put_vec(t.closing_sign), w.put_vec(t.lower), w.put_vec(t.upper);
  w.put<double>(t.max_ortho_error);
  save_blob(path, "hand_tensors", kVersion, w.bytes());
}

HandTensors load_hand_tensors(const std::filesystem::path& path) {
  std::string payload = load_blob(path, "hand_tensors", kVersion);
  BinReader r(payload, path.string());
  HandTensors t;
  t.hand = r.get_str();
  t.dof = r.get<int32_t>();
  t.right_handed = r.get<uint8_t>(), t.fpa = r.get<uint8_t>(), t.cfa = r.get<uint8_t>();
  t.cloud_points = r.get<int32_t>(), t.references = r.get<int32_t>();
  t.valid = r.get_vec<uint8_t>();
  auto attr = r.get_vec<float>();
  t.clouds = r.get_vec<float>(), t.region = r.get_vec<float>(), t.edges = r.get_vec<int>();
  auto hops = r.get_vec<int>();
  t.q_ref = r.get_vec<float>(), t.ref_poses = r.get_vec<float>(), t.closing_sign = r.get_vec<int>();
  t.lower = r.get_vec<float>(), t.upper = r.get_vec<float>();
  t.max_ortho_error = r.get<double>();
  const size_t S = kSlots, P = size_t(std::max(t.cloud_points, 0)), K = size_t(std::max(t.references, 0)),
               D = size_t(std::max(t.dof, 0));
  if (t.valid.size() != S || attr.size() != S * kNodeAttr || t.clouds.size() != S * P * 3 || t.region.size() != S * P ||
      hops.size() != S * S || t.q_ref.size() != K * D || t.ref_poses.size() != K * S * 6 || t.closing_sign.size() != D ||
      t.lower.size() != D || t.upper.size() != D || t.edges.size() % 2 || !r.at_end())
    throw CorruptCache(path.string() + ": hand tensors have inconsistent shapes");
  t.node_attr = Eigen::Map<Eigen::MatrixXf>(attr.data(), S, kNodeAttr);
  t.hops = Eigen::Map<Eigen::MatrixXi>(hops.data(), S, S);
  return t;
}

}  // namespace funco
