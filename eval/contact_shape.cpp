#include "eval/contact_shape.hpp"

#include <algorithm>
#include <cmath>

#include "datasets/object/object_cache.hpp"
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

void SphereShape::inside_box(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const {
  hi.setConstant(r_);
  lo = -hi;
}

TriMesh SphereShape::mesh() const { return make_sphere(r_, 3); }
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

void BoxShape::inside_box(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const {
  hi = half_;
  lo = -hi;
}

TriMesh BoxShape::mesh() const { return make_box(2 * half_); }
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

void CylinderShape::inside_box(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const {
  hi = Eigen::Vector3d(R_, R_, H_);
  lo = -hi;
}

TriMesh CylinderShape::mesh() const { return make_cylinder(R_, 2 * H_, 48); }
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

void TransformedShape::inside_box(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const {
  Eigen::Vector3d ilo, ihi;
  inner_->inside_box(ilo, ihi);
  if (!(ilo.allFinite() && ihi.allFinite())) {  // an unbounded inner box: all of space
    lo.setConstant(-INFINITY);
    hi.setConstant(INFINITY);
    return;
  }
  lo.setConstant(INFINITY);
  hi.setConstant(-INFINITY);
  for (int c = 0; c < 8; ++c) {
    Eigen::Vector3d corner((c & 1) ? ihi.x() : ilo.x(), (c & 2) ? ihi.y() : ilo.y(), (c & 4) ? ihi.z() : ilo.z());
    Eigen::Vector3d p = R_ * corner + t_;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
}

TriMesh TransformedShape::mesh() const {
  TriMesh m = inner_->mesh();
  for (auto& v : m.vertices) v = R_ * v + t_;
  return m;
}

// ---------------------------------------------------------------- grid

GridShape::GridShape(std::shared_ptr<const object::ObjectModel> model) : model_(std::move(model)) {
  if (!model_ || model_->sdf.empty()) throw InputError("GridShape: object model has no SDF grid");
  if (!(model_->mass.mass > 0)) throw InputError("GridShape: object '" + model_->name + "' has no positive mass");
  for (auto& v : model_->mesh.vertices) radius_ = std::max(radius_, v.norm());
  // Cells with at least one negative node, and their bounding box (see inside_box).
  const object::SdfGrid& g = model_->sdf;
  const auto& dims = g.dims();
  const size_t nx = size_t(dims[0]), ny = size_t(dims[1]), nz = size_t(dims[2]);
  if (nx < 2 || ny < 2 || nz < 2) throw InputError("GridShape: object '" + model_->name + "' has a degenerate SDF grid");
  const std::vector<float>& v = g.values();
  cell_may_be_inside_.assign((nx - 1) * (ny - 1) * (nz - 1), 0);
  size_t lo[3] = {nx, ny, nz}, hi[3] = {0, 0, 0};
  for (size_t k = 0; k + 1 < nz; ++k)
    for (size_t j = 0; j + 1 < ny; ++j)
      for (size_t i = 0; i + 1 < nx; ++i) {
        bool neg = false;
        for (int q = 0; q < 8 && !neg; ++q)
          neg = !(v[(i + (q & 1)) + nx * ((j + ((q >> 1) & 1)) + ny * (k + ((q >> 2) & 1)))] >= 0);  // NaN counts as negative
        if (!neg) continue;
        cell_may_be_inside_[i + (nx - 1) * (j + (ny - 1) * k)] = 1;
        const size_t c[3] = {i, j, k};
        for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], c[a]), hi[a] = std::max(hi[a], c[a]);
      }
  const size_t n[3] = {nx, ny, nz};
  for (int a = 0; a < 3; ++a) {
    if (lo[a] > hi[a]) {  // no negative node at all: nothing is inside
      box_lo_.setConstant(INFINITY);
      box_hi_.setConstant(-INFINITY);
      break;
    }
    // A cell on the grid border also serves every point beyond that border (clamped lookup).
    box_lo_[a] = lo[a] == 0 ? -INFINITY : g.origin()[a] + g.voxel() * double(lo[a]);
    box_hi_[a] = hi[a] + 2 == n[a] ? INFINITY : g.origin()[a] + g.voxel() * double(hi[a] + 1);
  }
}

void GridShape::inside_box(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const {
  lo = box_lo_;
  hi = box_hi_;
}

bool GridShape::sdf_if_inside(const Eigen::Vector3d& p, double& d, Eigen::Vector3d& grad) const {
  // The same cell choice as SdfGrid::eval: clamp to the grid, then the lower corner, at most n - 2.
  const object::SdfGrid& g = model_->sdf;
  const auto& dims = g.dims();
  size_t c[3];
  for (int a = 0; a < 3; ++a) {
    const int n = dims[size_t(a)];
    double u = (p[a] - g.origin()[a]) / g.voxel();
    if (!(u >= 0)) u = 0;  // also NaN: the full evaluation below decides
    else if (u > n - 1) u = n - 1;
    c[a] = std::min(size_t(u), size_t(n - 2));
  }
  const size_t nx = size_t(dims[0]) - 1, ny = size_t(dims[1]) - 1;
  if (!cell_may_be_inside_[c[0] + nx * (c[1] + ny * c[2])] && p.allFinite()) return false;
  d = sdf(p, grad);
  return true;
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

TriMesh GridShape::mesh() const { return model_->mesh; }
std::string GridShape::name() const { return model_->name; }

std::shared_ptr<ContactShape> make_demo_shape(const std::string& kind) {
  if (kind == "box") return std::make_shared<BoxShape>(Eigen::Vector3d::Constant(0.06));
  if (kind == "sphere") return std::make_shared<SphereShape>(0.03);
  if (kind == "cylinder") return std::make_shared<CylinderShape>(0.03, 0.10);
  throw InputError("unknown shape '" + kind + "' (known: box, sphere, cylinder)");
}

bool is_analytic_object(const std::string& object) { return object.rfind("shape+", 0) == 0; }

std::shared_ptr<const ContactShape> object_shape(const std::filesystem::path& cache_root,
                                                 const std::filesystem::path& data_dir, const std::string& object) {
  if (is_analytic_object(object)) return make_demo_shape(object.substr(6));
  return std::make_shared<GridShape>(
      std::make_shared<const object::ObjectModel>(object::load_object(cache_root, data_dir, object)));
}

}  // namespace funco::eval
