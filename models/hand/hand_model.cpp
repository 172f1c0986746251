#include "models/hand/hand_model.hpp"

#include <stdexcept>

namespace funco {

int HandModel::link_index(const std::string& n) const {
  for (size_t i = 0; i < links.size(); ++i)
    if (links[i].name == n) return int(i);
  return -1;
}

int HandModel::dof_index(const std::string& n) const {
  for (size_t i = 0; i < dof_names.size(); ++i)
    if (dof_names[i] == n) return int(i);
  return -1;
}

Eigen::VectorXd HandModel::clamp(const Eigen::VectorXd& q) const { return q.cwiseMax(lower).cwiseMin(upper); }

Eigen::VectorXd HandModel::to_dro_q(const Pose& T_w, const Eigen::VectorXd& q) const {
  Eigen::VectorXd out(dro_dim());
  Pose yaw_link = T_w * mount.inverse();
  out.head<3>() = yaw_link.t;
  out.segment<3>(3) = matrix_to_euler_xyz(yaw_link.R);
  for (size_t i = 0; i < dro_links.size(); ++i) {
    const Link& l = links[dro_links[i]];
    out[6 + i] = l.mult * q[l.dof] + l.offset;
  }
  return out;
}

void HandModel::from_dro_q(const Eigen::VectorXd& dro, Pose& T_w, Eigen::VectorXd& q) const {
  if (dro.size() != dro_dim())
    throw std::invalid_argument(name + ": D(R,O) q-vector has " + std::to_string(dro.size()) + " values, expected " +
                                std::to_string(dro_dim()));
  Pose yaw_link{euler_xyz_to_matrix(dro.segment<3>(3)), dro.head<3>()};
  T_w = yaw_link * mount;
  q.resize(dof());
  for (size_t i = 0; i < dro_links.size(); ++i) {
    const Link& l = links[dro_links[i]];
    if (!l.mimic) q[l.dof] = dro[6 + i];
  }
}

static inline Pose joint_motion(const Link& l, double v) {
  Pose m;
  if (l.type == JointType::Revolute) m.R = Eigen::AngleAxisd(v, l.axis).toRotationMatrix();
  else if (l.type == JointType::Prismatic) m.t = v * l.axis;
  return m;
}

void forward_kinematics(const HandModel& m, const Pose& T_w, const Eigen::VectorXd& q, FkWorkspace& ws) {
  const size_t n = m.links.size();
  for (size_t i = 0; i < n; ++i) {
    const Link& l = m.links[i];
    if (l.parent < 0) {
      ws.link[i] = T_w;
      ws.axis_world[i].setZero();
      ws.origin_world[i] = T_w.t;
      continue;
    }
    Pose joint_frame = ws.link[l.parent] * l.origin;
    ws.axis_world[i] = joint_frame.R * l.axis;
    ws.origin_world[i] = joint_frame.t;
    ws.link[i] = l.dof >= 0 ? joint_frame * joint_motion(l, l.mult * q[l.dof] + l.offset) : joint_frame;
  }
}

void point_jacobian(const HandModel& m, const FkWorkspace& ws, int link, const Eigen::Vector3d& x,
                    Eigen::Ref<Eigen::MatrixXd> J) {
  J.setZero();
  J.leftCols<3>().setIdentity();
  // d(exp(δω) x)/dδω = -[x]x
  J(0, 4) = x.z(), J(0, 5) = -x.y();
  J(1, 3) = -x.z(), J(1, 5) = x.x();
  J(2, 3) = x.y(), J(2, 4) = -x.x();
  for (int k : m.links[link].movable_chain) {
    const Link& l = m.links[k];
    Eigen::Vector3d col = l.type == JointType::Revolute ? ws.axis_world[k].cross(x - ws.origin_world[k])
                                                        : ws.axis_world[k];
    J.col(6 + l.dof) += l.mult * col;
  }
}

std::vector<SurfaceSample> sample_surface(const HandModel& m, int n, uint64_t seed, bool collision,
                                          const std::vector<int>& links) {
  std::vector<int> chosen = links;
  if (chosen.empty())
    for (size_t i = 0; i < m.links.size(); ++i) chosen.push_back(int(i));
  struct Tri {
    int link;
    const TriMesh* mesh;
    int f;
  };
  std::vector<Tri> tris;
  std::vector<double> cdf;
  double total = 0;
  for (int li : chosen) {
    const TriMesh& mesh = collision ? m.links[li].collision : m.links[li].visual;
    for (int f = 0; f < int(mesh.triangles.size()); ++f) {
      const double a = mesh.triangle_area(size_t(f));
      if (a <= 0) continue;
      total += a;
      tris.push_back({li, &mesh, f});
      cdf.push_back(total);
    }
  }
  std::vector<SurfaceSample> out;
  if (tris.empty() || n <= 0) return out;
  out.reserve(n);
  std::mt19937_64 rng(seed);
  for (int s = 0; s < n; ++s) {
    double u = uniform01(rng) * total;
    size_t k = std::min(size_t(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin()), tris.size() - 1);
    const Tri& tri = tris[k];
    const auto& f = tri.mesh->triangles[tri.f];
    const Eigen::Vector3d &a = tri.mesh->vertices[f[0]], &b = tri.mesh->vertices[f[1]], &c = tri.mesh->vertices[f[2]];
    double r1 = std::sqrt(uniform01(rng)), r2 = uniform01(rng);
    Eigen::Vector3d p = (1 - r1) * a + r1 * (1 - r2) * b + r1 * r2 * c;
    out.push_back({tri.link, p, (b - a).cross(c - a).normalized()});
  }
  return out;
}

std::vector<SurfaceSample> link_contact_samples(const HandModel& m, int link, double spacing, int min_n, int max_n,
                                                uint64_t seed) {
  const Link& l = m.links[size_t(link)];
  const bool col = !l.collision.empty();
  const TriMesh& mesh = col ? l.collision : l.visual;
  if (mesh.empty()) return {};
  int n = int(std::ceil(mesh.area() / (spacing * spacing)));
  n = std::clamp(n, min_n, max_n);
  return sample_surface(m, n, seed + 7919 * uint64_t(link), col, {link});
}

std::vector<std::vector<Pose>> link_poses_at(const HandModel& m, const std::vector<Eigen::VectorXd>& configs) {
  std::vector<std::vector<Pose>> out;
  FkWorkspace ws(m);
  for (const auto& q : configs) {
    forward_kinematics(m, Pose::identity(), m.clamp(q), ws);
    out.push_back(ws.link);
  }
  return out;
}

bool on_one_chain(const HandModel& m, int a, int b) {
  auto ancestor = [&](int x, int y) {  // x is y or an ancestor of y
    for (; y >= 0; y = m.links[size_t(y)].parent)
      if (y == x) return true;
    return false;
  };
  return ancestor(a, b) || ancestor(b, a);
}

}  // namespace funco
