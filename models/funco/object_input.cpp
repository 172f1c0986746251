#include "models/funco/object_input.hpp"

#include <stdexcept>

namespace funco::model {

Tensor strided_cloud(const std::vector<float>& xyz, int64_t points) {
  const int64_t N = int64_t(xyz.size() / 3);
  if (N < 1) throw std::invalid_argument("strided_cloud: empty cloud");
  points = std::min(points, N);
  Tensor t({points, 3});
  for (int64_t i = 0; i < points; ++i) {
    int64_t j = i * N / points;
    for (int a = 0; a < 3; ++a) t.data()[i * 3 + a] = xyz[size_t(j * 3 + a)];
  }
  return t;
}

nn::SdfView sdf_view(const object::SdfGrid& g) {
  nn::SdfView v;
  v.values = g.values().data();
  v.dims = g.dims();
  for (int a = 0; a < 3; ++a) v.origin[size_t(a)] = float(g.origin()[a]);
  v.voxel = float(g.voxel());
  return v;
}

ObjectInput make_object_input(const nn::VqVae& vqvae, const Tensor& cloud, double object_scale, const object::SdfGrid* sdf) {
  nn::ObjectCode code = vqvae.encode(cloud);
  ObjectInput o;
  o.conditioning = code.conditioning();
  const int64_t M = code.centres.size(0);
  o.centres = Tensor({M, 3});
  Tensor c = code.centres.contiguous();
  for (int64_t m = 0; m < M; ++m)
    for (int a = 0; a < 3; ++a) o.centres.data()[m * 3 + a] = code.origin[size_t(a)] + code.scale * c.data()[m * 3 + a];
  o.scale = float(object_scale);
  if (sdf) o.sdf = sdf_view(*sdf);
  return o;
}

Tensor sphere_cloud(int64_t n, float r) {
  Tensor t({n, 3});
  for (int64_t i = 0; i < n; ++i) {
    double z = 1 - 2 * (i + 0.5) / double(n), rho = std::sqrt(1 - z * z), phi = 2.399963 * double(i);
    t.data()[i * 3] = float(r * rho * std::cos(phi)), t.data()[i * 3 + 1] = float(r * rho * std::sin(phi));
    t.data()[i * 3 + 2] = float(r * z);
  }
  return t;
}

}  // namespace funco::model
