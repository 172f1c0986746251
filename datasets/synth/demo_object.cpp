#include "datasets/synth/demo_object.hpp"

#include "models/mesh/mesh.hpp"
#include "pipeline/core/error.hpp"

namespace funco::synth {

bool is_demo_object(const std::string& name) { return name == "box" || name == "sphere" || name == "cylinder"; }

object::ObjectModel demo_object(const std::string& kind, int resolution) {
  TriMesh mesh;
  if (kind == "box") mesh = make_box(Eigen::Vector3d::Constant(0.06));
  else if (kind == "sphere") mesh = make_sphere(0.03);
  else if (kind == "cylinder") mesh = make_cylinder(0.03, 0.10);
  else fail_input("demo_object", "unknown demo object '" + kind + "' (box, sphere, cylinder)");
  object::ObjectBuildOptions opt;
  opt.sdf.resolution = resolution;
  opt.samples = 4000;
  opt.check_points = 200;
  return object::build_object_model("shape+" + kind, mesh, opt);
}

}  // namespace funco::synth
