#include "eval/contact_shape.hpp"

#include <algorithm>
#include <cmath>

#include "models/object/object_model.hpp"
#include "pipeline/core/error.hpp"

namespace funco::eval {

ShapeMass integrate_mass(const ContactShape& s, double density, int n) {
  const double r = s.bounding_radius() * 1.02;
  const double h = 2 * r / n;
  double m = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();  // sum of w * p p^T
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        Eigen::Vector3d p(-r + (i + 0.5) * h, -r + (j + 0.5) * h, -r + (k + 0.5) * h);
        double w = std::clamp(0.5 - s.sdf(p) / h, 0.0, 1.0);
        if (w == 0) continue;
        m += w;
        first += w * p;
        second += w * p * p.transpose();
      }
  const double cell = density * h * h * h;
  ShapeMass out;
  out.mass = m * cell;
  if (m == 0) return out;
  out.com = first / m;
  // I = sum w (|p|^2 I - p p^T) about the origin, then shifted to the COM (parallel axis theorem).
  Eigen::Matrix3d I0 = (second.trace() * Eigen::Matrix3d::Identity() - second) * cell;
  out.inertia = I0 - out.mass * (out.com.squaredNorm() * Eigen::Matrix3d::Identity() - out.com * out.com.transpose());
  return out;
}

// ---------------------------------------------------------------- sphere

SphereShape::SphereShape(double radius) : r_(radius) {
  if (!(radius > 0)) throw InputError("SphereShape: radius must be positive");
}

double SphereShape::sdf(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const {
  double n = p.norm();
  grad = n > 0 ? Eigen::Vector3d(p / n) : Eigen::Vector3d::UnitZ();
  return n - r_;
}

ShapeMass SphereShape::mass(double density) const {
  ShapeMass m;
  m.mass = density * 4.0 / 3.0 * M_PI * r_ * r_ * r_;
  m.inertia = Eigen::Matrix3d::Identity() * (0.4 * m.mass * r_ * r_);
  return m;
}

object::TriMesh SphereShape::mesh() const { return object::make_sphere(r_, 3); }
std::string SphereShape::name() const { return "sphere_r" + std::to_string(int(std::lround(r_ * 1000))) + "mm"; }

// ---------------------------------------------------------------- box

BoxShape::BoxShape(const Eigen::Vector3d& size, double rounding) : half_(size / 2), r_(rounding) {
  if (!(size.minCoeff() > 0)) throw InputError("BoxShape: sizes must be positive");
  if (!(rounding >= 0 && rounding < half_.minCoeff())) throw InputError("BoxShape: rounding must be in [0, min half size)");
}

double BoxShape::sdf(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const {
  Eigen::Vector3d q = p.cwiseAbs() - (half_ - Eigen::Vector3d::Constant(r_));
  Eigen::Vector3d sgn(p.x() < 0 ? -1 : 1, p.y() < 0 ? -1 : 1, p.z() < 0 ? -1 : 1);
  Eigen::Vector3d w = q.cwiseMax(0.0);
  double wn = w.norm();
  if (wn > 0) {  // outside the inner core: distance to a rounded (C1) surface
    grad = sgn.cwiseProduct(w) / wn;
    return wn - r_;
  }
  int k;
  double m = q.maxCoeff(&k);
  grad = Eigen::Vector3d::Zero();
  grad[k] = sgn[k];
  return m - r_;
}

ShapeMass BoxShape::mass(double density) const {
  if (r_ == 0) {  // closed form for the sharp box
    ShapeMass m;
    Eigen::Vector3d s = 2 * half_;
    m.mass = density * s.prod();
    m.inertia.diagonal() << s.y() * s.y() + s.z() * s.z(), s.x() * s.x() + s.z() * s.z(), s.x() * s.x() + s.y() * s.y();
    m.inertia.diagonal() *= m.mass / 12;
    return m;
  }
  return integrate_mass(*this, density);
}

object::TriMesh BoxShape::mesh() const { return object::make_box(2 * half_); }
std::string BoxShape::name() const {
  auto mm = [](double v) { return std::to_string(int(std::lround(v * 2000))); };
  return "box_" + mm(half_.x()) + "x" + mm(half_.y()) + "x" + mm(half_.z()) + "mm";
}

// ---------------------------------------------------------------- cylinder

CylinderShape::CylinderShape(double radius, double height, double rounding) : R_(radius), H_(height / 2), r_(rounding) {
  if (!(radius > 0 && height > 0)) throw InputError("CylinderShape: radius and height must be positive");
  if (!(rounding >= 0 && rounding < std::min(R_, H_))) throw InputError("CylinderShape: rounding must be in [0, min(radius, height/2))");
}

double CylinderShape::sdf(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const {
  double rho = std::hypot(p.x(), p.y());
  Eigen::Vector3d radial = rho > 0 ? Eigen::Vector3d(p.x() / rho, p.y() / rho, 0) : Eigen::Vector3d::UnitX();
  double sz = p.z() < 0 ? -1 : 1;
  double a = rho - (R_ - r_), b = std::abs(p.z()) - (H_ - r_);
  double wa = std::max(a, 0.0), wb = std::max(b, 0.0);
  double wn = std::hypot(wa, wb);
  if (wn > 0) {
    grad = (wa * radial + wb * sz * Eigen::Vector3d::UnitZ()) / wn;
    return wn - r_;
  }
  if (a > b) {
    grad = radial;
    return a - r_;
  }
  grad = sz * Eigen::Vector3d::UnitZ();
  return b - r_;
}

ShapeMass CylinderShape::mass(double density) const {
  if (r_ == 0) {
    ShapeMass m;
    double h = 2 * H_;
    m.mass = density * M_PI * R_ * R_ * h;
    double ixx = m.mass * (3 * R_ * R_ + h * h) / 12;
    m.inertia.diagonal() << ixx, ixx, 0.5 * m.mass * R_ * R_;
    return m;
  }
  return integrate_mass(*this, density);
}

object::TriMesh CylinderShape::mesh() const { return object::make_cylinder(R_, 2 * H_, 48); }
std::string CylinderShape::name() const {
  return "cylinder_r" + std::to_string(int(std::lround(R_ * 1000))) + "_h" + std::to_string(int(std::lround(H_ * 2000))) + "mm";
}

// ---------------------------------------------------------------- transformed

TransformedShape::TransformedShape(std::shared_ptr<const ContactShape> inner, const Eigen::Matrix3d& R, const Eigen::Vector3d& t)
    : inner_(std::move(inner)), R_(R), t_(t) {}

double TransformedShape::sdf(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const {
  Eigen::Vector3d g;
  double d = inner_->sdf(R_.transpose() * (p - t_), g);
  grad = R_ * g;
  return d;
}

ShapeMass TransformedShape::mass(double density) const {
  ShapeMass m = inner_->mass(density);
  m.com = R_ * m.com + t_;
  m.inertia = R_ * m.inertia * R_.transpose();
  return m;
}

object::TriMesh TransformedShape::mesh() const {
  object::TriMesh m = inner_->mesh();
  for (auto& v : m.vertices) v = R_ * v + t_;
  return m;
}

// ---------------------------------------------------------------- grid

GridShape::GridShape(std::shared_ptr<const object::ObjectModel> model) : model_(std::move(model)) {
  if (!model_ || model_->sdf.empty()) throw InputError("GridShape: object model has no SDF grid");
  if (!(model_->mass.mass > 0)) throw InputError("GridShape: object '" + model_->name + "' has no positive mass");
  for (auto& v : model_->mesh.vertices) radius_ = std::max(radius_, v.norm());
}

double GridShape::sdf(const Eigen::Vector3d& p, Eigen::Vector3d& grad) const {
  double d = model_->sdf.sdf_and_smooth_grad(p, grad);
  double n = grad.norm();
  grad = n > 0 ? Eigen::Vector3d(grad / n) : Eigen::Vector3d::UnitZ();
  return d;
}

ShapeMass GridShape::mass(double density) const {
  double s = density / model_->mass.density;  // mass properties are linear in the density
  return {model_->mass.mass * s, model_->mass.com, model_->mass.inertia * s};
}

object::TriMesh GridShape::mesh() const { return model_->mesh; }
std::string GridShape::name() const { return model_->name; }

std::shared_ptr<ContactShape> make_demo_shape(const std::string& kind) {
  if (kind == "box") return std::make_shared<BoxShape>(Eigen::Vector3d::Constant(0.06));
  if (kind == "sphere") return std::make_shared<SphereShape>(0.03);
  if (kind == "cylinder") return std::make_shared<CylinderShape>(0.03, 0.10);
  throw InputError("unknown shape '" + kind + "' (known: box, sphere, cylinder)");
}

}  // namespace funco::eval
