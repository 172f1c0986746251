#pragma once
// What the grasp simulator needs from an object: a signed distance (negative inside) with a CONTINUOUS
// gradient field (CPodes stalls on a discontinuous normal field, docs/design.md §9), mass properties at a density,
// and a triangle mesh for rendering. Analytic shapes for tests and benchmarks; GridShape adapts the object
// models' grid SDF (models/object/sdf.hpp, smooth_grad).
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "models/object/mass.hpp"
#include "models/mesh/mesh.hpp"

namespace funco::object {
struct ObjectModel;
}

namespace funco::eval {

struct ShapeMass {
  double mass = 0;                                    // kg
  Eigen::Vector3d com = Eigen::Vector3d::Zero();      // object frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about the COM, object axes (kg m^2)
};

class ContactShape {
 public:
  virtual ~ContactShape() = default;
  // Signed distance at p (object frame) and a unit-length, continuous outward direction in grad.
  virtual double sdf(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const = 0;
  double sdf(const Eigen::Vector3d& p) const {
    Eigen::Vector3d g;
    return sdf(p, g);
  }
  virtual ShapeMass mass(double density) const = 0;
  virtual TriMesh mesh() const = 0;
  // Radius of a ball about the object-frame origin containing the shape (broad phase).
  virtual double bounding_radius() const = 0;
  virtual std::string name() const = 0;

  // Contact fast path (exact culling: a culled point would have given no force anyway).
  // Object-frame box containing every point where sdf < 0 (bounds may be infinite); sdf >= 0 outside it.
  // Default: all of space.
  virtual void inside_box(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const {
    lo.setConstant(-INFINITY);
    hi.setConstant(INFINITY);
  }
  // For points inside inside_box (the caller tests that first). Returns false only where sdf(p) >= 0 is
  // guaranteed (d and grad then unspecified); otherwise sets d = sdf(p, grad) and returns true. Default: always
  // evaluates. GridShape skips grid cells whose 8 nodes are all >= 0 without interpolating.
  virtual bool sdf_if_inside(const Eigen::Vector3d& p, double& d, Eigen::Vector3d& grad) const {
    d = sdf(p, grad);
    return true;
  }
};

// Mass properties of {sdf < 0} by midpoint integration on an n^3 grid over the box [-r, r]^3
// (r = bounding_radius), each cell weighted by its fraction inside estimated from the SDF value
// (clamp(0.5 - d / h, 0, 1)), which makes the error O(h^2) on smooth surfaces.
ShapeMass integrate_mass(const ContactShape& s, double density, int n = 96);

class SphereShape : public ContactShape {
 public:
  explicit SphereShape(double radius);
  double sdf(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const override;
  using ContactShape::sdf;
  ShapeMass mass(double density) const override;  // closed form
  TriMesh mesh() const override;
  double bounding_radius() const override { return r_; }
  std::string name() const override;
  void inside_box(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const override;

 private:
  double r_;
};

// Box of the given full size, centred at the origin, edges rounded with radius `rounding` (the SDF gradient
// is continuous everywhere within `rounding` of the surface, i.e. for every penetration shallower than it).
class BoxShape : public ContactShape {
 public:
  explicit BoxShape(const Eigen::Vector3d& size, double rounding = 0.004);
  double sdf(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const override;
  using ContactShape::sdf;
  ShapeMass mass(double density) const override;  // integrate_mass (rounded solid)
  TriMesh mesh() const override;
  double bounding_radius() const override { return half_.norm(); }
  std::string name() const override;
  void inside_box(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const override;

 private:
  Eigen::Vector3d half_;
  double r_;
};

// Capped cylinder along z, centred at the origin, rim rounded with radius `rounding`.
class CylinderShape : public ContactShape {
 public:
  CylinderShape(double radius, double height, double rounding = 0.004);
  double sdf(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const override;
  using ContactShape::sdf;
  ShapeMass mass(double density) const override;  // integrate_mass (rounded solid)
  TriMesh mesh() const override;
  double bounding_radius() const override { return std::hypot(R_, H_); }
  std::string name() const override;
  void inside_box(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const override;

 private:
  double R_, H_, r_;  // radius, half height, rounding
};

// A shape placed by a rigid transform: sdf_out(p) = sdf_in(T^-1 p). For tests of the frame handling.
class TransformedShape : public ContactShape {
 public:
  TransformedShape(std::shared_ptr<const ContactShape> inner, const Eigen::Matrix3d& R, const Eigen::Vector3d& t);
  double sdf(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const override;
  using ContactShape::sdf;
  ShapeMass mass(double density) const override;
  TriMesh mesh() const override;
  double bounding_radius() const override { return inner_->bounding_radius() + t_.norm(); }
  std::string name() const override { return inner_->name() + "@transformed"; }
  void inside_box(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const override;  // box of the inner box's corners

 private:
  std::shared_ptr<const ContactShape> inner_;
  Eigen::Matrix3d R_;
  Eigen::Vector3d t_;
};

// Adapter for an object model built by models/object: the grid SDF with its C0 smooth gradient, mass
// properties of the model (recomputed at `density` by scaling, since they are linear in it), its mesh.
class GridShape : public ContactShape {
 public:
  explicit GridShape(std::shared_ptr<const object::ObjectModel> model);
  double sdf(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const override;
  using ContactShape::sdf;
  ShapeMass mass(double density) const override;
  TriMesh mesh() const override;
  double bounding_radius() const override { return radius_; }
  std::string name() const override;
  // Box of the grid cells that have a negative node (infinite on a side where such cells touch the grid
  // border: the extrapolation outside the grid copies the border cell). The interpolated value in a cell is a
  // convex combination of its 8 nodes (plus a non-negative outside term), so cells without a negative node
  // can only give sdf >= 0.
  void inside_box(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const override;
  bool sdf_if_inside(const Eigen::Vector3d& p, double& d, Eigen::Vector3d& grad) const override;

 private:
  std::shared_ptr<const object::ObjectModel> model_;
  double radius_ = 0;
  std::vector<unsigned char> cell_may_be_inside_;  // per grid cell (nx-1)(ny-1)(nz-1): some node < 0
  Eigen::Vector3d box_lo_, box_hi_;
};

// "box", "sphere", "cylinder" with the toolkit's demo sizes (a 6 cm cube, r 3 cm sphere, r 3 cm x 10 cm
// cylinder); InputError otherwise.
std::shared_ptr<ContactShape> make_demo_shape(const std::string& kind);

// Objects named "shape+box|sphere|cylinder" are the analytic demo shapes; others come from the objects stage.
bool is_analytic_object(const std::string& object);
// The contact shape of an objects-stage object (its cached model as a GridShape) or of an analytic shape.
std::shared_ptr<const ContactShape> object_shape(const std::filesystem::path& cache_root,
                                                 const std::filesystem::path& data_dir, const std::string& object);

}  // namespace funco::eval
