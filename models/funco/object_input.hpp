#pragma once
// Object side of the model: the frozen VQ-VAE's conditioning O for a cloud, patch centres mapped back into
// the object frame (metres), the object scale and a view of the object's SDF grid for the losses.
#include "models/funco/diffusion.hpp"
#include "models/nn/vqvae.hpp"
#include "models/object/sdf.hpp"

namespace funco::model {

// The `points` (of `n` in cloud) evenly strided rows of a row-major N×3 float cloud → Tensor [points, 3].
Tensor strided_cloud(const std::vector<float>& xyz, int64_t points);
// n Fibonacci points on a sphere of radius r about the origin (a stand-in object for tests and timing).
Tensor sphere_cloud(int64_t n, float r);

// Encodes `cloud` [N, 3] (object frame, m). object_scale: the scale the grasp state is normalised by
// (ObjectModel::scale = bounding radius about the origin). sdf may be null (generation needs none).
ObjectInput make_object_input(const nn::VqVae& vqvae, const Tensor& cloud, double object_scale,
                              const object::SdfGrid* sdf = nullptr);

nn::SdfView sdf_view(const object::SdfGrid& g);

}  // namespace funco::model
