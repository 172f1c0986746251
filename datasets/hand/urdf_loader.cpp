#include "datasets/hand/urdf_loader.hpp"

#include <algorithm>
#include <map>
#include <cctype>
#include <set>

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace fs = std::filesystem;

namespace funco {

namespace {

Pose to_pose(const urdf::Pose& p) {
  Pose out;
  out.t = {p.position.x, p.position.y, p.position.z};
  out.R = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z).normalized().toRotationMatrix();
  return out;
}

// Joint names in declaration order (urdfdom keeps joints in a name-sorted map, but D(R,O)'s q layout
// and our topological order follow the file's order, like pytorch_kinematics). A plain scan, not std::regex, whose
// backtracking overflows the stack on a long comment.
std::vector<std::string> joint_declaration_order(const std::string& xml) {
  std::vector<std::string> names;
  std::set<std::string> seen;  // <transmission> blocks name joints again
  for (size_t at = 0; (at = xml.find('<', at)) != std::string::npos;) {
    if (xml.compare(at, 4, "<!--") == 0) {
      const size_t end = xml.find("-->", at + 4);
      if (end == std::string::npos) break;
      at = end + 3;
      continue;
    }
    const size_t tag_end = xml.find('>', at);
    if (tag_end == std::string::npos) break;
    const bool joint = xml.compare(at, 6, "<joint") == 0 && at + 6 < xml.size() &&
                       (std::isspace(static_cast<unsigned char>(xml[at + 6])) || xml[at + 6] == '>' || xml[at + 6] == '/');
    if (joint) {
      // name = "..." inside the tag, the attribute name standing on its own.
      for (size_t n = xml.find("name", at + 6); n != std::string::npos && n < tag_end; n = xml.find("name", n + 4)) {
        if (!std::isspace(static_cast<unsigned char>(xml[n - 1]))) continue;
        size_t k = n + 4;
        while (k < tag_end && std::isspace(static_cast<unsigned char>(xml[k]))) ++k;
        if (k >= tag_end || xml[k] != '=') continue;
        ++k;
        while (k < tag_end && std::isspace(static_cast<unsigned char>(xml[k]))) ++k;
        if (k >= tag_end || (xml[k] != '"' && xml[k] != '\'')) continue;
        const size_t close = xml.find(xml[k], k + 1);
        if (close == std::string::npos || close > tag_end) break;
        std::string name = xml.substr(k + 1, close - k - 1);
        if (seen.insert(name).second) names.push_back(std::move(name));
        break;
      }
    }
    at = tag_end + 1;
  }
  return names;
}

class MeshResolver {
 public:
  MeshResolver(fs::path base, std::string where) : base_(std::move(base)), where_(std::move(where)) {}

  fs::path resolve(const std::string& filename, const std::string& link) const {
    std::string rel = filename;
    std::vector<fs::path> candidates;
    if (rel.rfind("package://", 0) == 0) {
      std::string rest = rel.substr(10);
      auto slash = rest.find('/');
      rest = slash == std::string::npos ? rest : rest.substr(slash + 1);
      // The package root is the URDF folder or one of its ancestors.
      for (fs::path dir = base_; !dir.empty(); dir = dir.parent_path()) {
        candidates.push_back(dir / rest);
        if (dir == dir.parent_path() || candidates.size() > 4) break;
      }
    } else if (rel.rfind("file://", 0) == 0) {
      candidates.push_back(rel.substr(7));
    } else {
      candidates.push_back(fs::path(rel).is_absolute() ? fs::path(rel) : base_ / rel);
    }
    for (auto& c : candidates)
      if (fs::exists(c)) return fs::weakly_canonical(c);
    fail_input(where_, "link '" + link + "': mesh '" + filename + "' not found (looked at " + candidates.front().string() +
                           (candidates.size() > 1 ? " and " + std::to_string(candidates.size() - 1) + " more" : "") + ")");
  }

  const TriMesh& load(const fs::path& p, const Eigen::Vector3d& scale) {
    std::string key = p.string() + "|" + std::to_string(scale.x()) + "," + std::to_string(scale.y()) + "," +
                      std::to_string(scale.z());
    auto it = cache_.find(key);
    if (it == cache_.end()) {
      it = cache_.emplace(key, load_mesh(p, {.scale = scale, .weld_positions = false})).first;
      if (std::find(files_.begin(), files_.end(), p.string()) == files_.end()) files_.push_back(p.string());
    }
    return it->second;
  }
  const std::vector<std::string>& files() const { return files_; }

 private:
  fs::path base_;
  std::string where_;
  std::map<std::string, TriMesh> cache_;
  std::vector<std::string> files_;
};

template <class Elem>
TriMesh geometry_mesh(const std::vector<std::shared_ptr<Elem>>& elems, const std::string& link, MeshResolver& res,
                      const std::string& where) {
  TriMesh out;
  for (const auto& e : elems) {
    if (!e || !e->geometry) continue;
    TriMesh local;
    switch (e->geometry->type) {
      case urdf::Geometry::MESH: {
        auto* g = static_cast<urdf::Mesh*>(e->geometry.get());
        local = res.load(res.resolve(g->filename, link), {g->scale.x, g->scale.y, g->scale.z});
        break;
      }
      case urdf::Geometry::BOX: {
        auto* g = static_cast<urdf::Box*>(e->geometry.get());
        local = make_box({g->dim.x, g->dim.y, g->dim.z});
        break;
      }
      case urdf::Geometry::CYLINDER: {
        auto* g = static_cast<urdf::Cylinder*>(e->geometry.get());
        local = make_cylinder(g->radius, g->length, 24);
        break;
      }
      case urdf::Geometry::SPHERE: {
        auto* g = static_cast<urdf::Sphere*>(e->geometry.get());
        local = make_sphere(g->radius, 2);
        break;
      }
      default:
        fail_input(where, "link '" + link + "': unsupported geometry type");
    }
    out.append(local, to_pose(e->origin));
  }
  return out;
}

const char* kVirtual[6] = {"virtual_joint_x", "virtual_joint_y", "virtual_joint_z",
                           "virtual_joint_roll", "virtual_joint_pitch", "virtual_joint_yaw"};

}  // namespace

HandModel load_hand_urdf_string(const std::string& xml, const fs::path& base_dir, const std::string& name,
                                const std::string& where) {
  // urdfdom's warnings (e.g. undefined materials) are noise here; its errors explain a rejected file.
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_ERROR);
  urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(xml);
  if (!model) fail_input(where, "not a valid URDF (urdfdom could not parse it)");

  HandModel hand;
  hand.name = name.empty() ? model->getName() : name;
  hand.source = where;

  // Strip D(R,O)'s virtual wrist chain: the hand's root is the child of the last virtual joint.
  std::string root_name = model->getRoot()->name;
  std::set<std::string> skipped_links;
  if (auto yaw = model->getJoint(kVirtual[5])) {
    for (int i = 0; i < 6; ++i) {
      auto j = model->getJoint(kVirtual[i]);
      if (!j) fail_input(where, std::string("virtual wrist chain incomplete: joint '") + kVirtual[i] + "' missing");
      Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
      Pose o = to_pose(j->parent_to_joint_origin_transform);
      if ((axis - Eigen::Vector3d::Unit(i % 3)).norm() > 1e-9 || o.t.norm() > 1e-12 || (o.R - Eigen::Matrix3d::Identity()).norm() > 1e-9)
        fail_input(where, std::string("joint '") + kVirtual[i] + "': virtual wrist joints must have identity origins and x/y/z axes");
      skipped_links.insert(j->parent_link_name);
    }
    root_name = yaw->child_link_name;
    skipped_links.insert(root_name);
    if (auto robot = model->getJoint("virtual_robot"); robot && robot->parent_link_name == yaw->child_link_name) {
      hand.mount = to_pose(robot->parent_to_joint_origin_transform);
      root_name = robot->child_link_name;
    }
    skipped_links.erase(root_name);
    hand.has_virtual_wrist = true;
  }

  // Children of each link in declaration order.
  std::map<std::string, std::vector<urdf::JointConstSharedPtr>> children;
  for (const auto& jn : joint_declaration_order(xml)) {
    auto j = model->getJoint(jn);
    if (j) children[j->parent_link_name].push_back(j);
  }
  MeshResolver resolver(base_dir, where);
  std::map<std::string, std::pair<int, std::string>> mimic_of;  // link index -> leader joint

  // Depth-first traversal from the root: topological order and D(R,O)'s joint order at once.
  std::vector<std::pair<std::string, urdf::JointConstSharedPtr>> stack{{root_name, nullptr}};
  std::vector<int> parent_of_stack{-1};
  std::set<std::string> visited;
  while (!stack.empty()) {
    auto [link_name, joint] = stack.back();
    int parent = parent_of_stack.back();
    stack.pop_back();
    parent_of_stack.pop_back();
    auto ul = model->getLink(link_name);
    if (!ul) fail_input(where, "link '" + link_name + "' referenced by a joint is not defined");
    if (!visited.insert(link_name).second)
      fail_input(where, "link '" + link_name + "' is reached twice from the root (a joint cycle, or two parents)");
    Link l;
    l.name = link_name;
    l.parent = parent;
    if (joint) {
      l.joint = joint->name;
      l.origin = to_pose(joint->parent_to_joint_origin_transform);
      switch (joint->type) {
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS: l.type = JointType::Revolute; break;
        case urdf::Joint::PRISMATIC: l.type = JointType::Prismatic; break;
        case urdf::Joint::FIXED: l.type = JointType::Fixed; break;
        default: fail_input(where, "joint '" + joint->name + "': unsupported type (floating/planar)");
      }
      if (l.type != JointType::Fixed) {
        Eigen::Vector3d axis(joint->axis.x, joint->axis.y, joint->axis.z);
        if (!(axis.norm() > 1e-9)) fail_input(where, "joint '" + joint->name + "': zero axis");
        l.axis = axis.normalized();
        double lo = -M_PI, hi = M_PI;
        if (joint->limits && joint->type != urdf::Joint::CONTINUOUS) lo = joint->limits->lower, hi = joint->limits->upper;
        if (!(lo <= hi)) fail_input(where, "joint '" + joint->name + "': lower limit above upper limit");
        if (joint->mimic) {
          l.mimic = true;
          l.mult = joint->mimic->multiplier;
          l.offset = joint->mimic->offset;
          mimic_of[link_name] = {0, joint->mimic->joint_name};
        } else {
          l.dof = hand.dof();
          hand.dof_names.push_back(joint->name);
          hand.lower.conservativeResize(hand.dof());
          hand.upper.conservativeResize(hand.dof());
          hand.lower[l.dof] = lo;
          hand.upper[l.dof] = hi;
        }
      }
    }
    l.visual = geometry_mesh(ul->visual_array, link_name, resolver, where);
    l.collision = geometry_mesh(ul->collision_array, link_name, resolver, where);
    int index = int(hand.links.size());
    if (l.type != JointType::Fixed) hand.dro_links.push_back(index);
    hand.links.push_back(std::move(l));
    const auto& kids = children[link_name];
    for (auto it = kids.rbegin(); it != kids.rend(); ++it) {  // reversed: first child is visited first
      if (skipped_links.count((*it)->child_link_name)) continue;
      stack.push_back({(*it)->child_link_name, *it});
      parent_of_stack.push_back(index);
    }
  }
  for (auto& l : hand.links) {
    if (!l.mimic) continue;
    const std::string& leader = mimic_of[l.name].second;
    l.dof = hand.dof_index(leader);
    if (l.dof < 0) fail_input(where, "joint '" + l.joint + "': mimics '" + leader + "', which is not an independent joint of the hand");
  }
  for (size_t i = 0; i < hand.links.size(); ++i) {
    std::vector<int> chain;
    for (int k = int(i); k >= 0; k = hand.links[k].parent)
      if (hand.links[k].dof >= 0) chain.insert(chain.begin(), k);
    hand.links[i].movable_chain = chain;
  }
  if (hand.dof() == 0) fail_input(where, "hand has no movable joints");
  hand.mesh_files = resolver.files();
  return hand;
}

HandModel load_hand_urdf(const fs::path& urdf_path, const std::string& name) {
  std::string xml = read_file(urdf_path);
  return load_hand_urdf_string(xml, urdf_path.parent_path(), name.empty() ? urdf_path.stem().string() : name,
                               urdf_path.string());
}

}  // namespace funco
