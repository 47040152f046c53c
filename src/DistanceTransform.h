// DistanceTransform.h (internal): exact Euclidean distance transforms on dense voxel boxes
// (Felzenszwalb and Huttenlocher 2012, separable lower envelopes of parabolas), in voxel
// units. Every line is independent, so the result does not depend on the thread count.
#pragma once

#include <cstddef>
#include <limits>
#include <vector>

namespace transformable::internal {

constexpr float kFarSquared = 1e20f;

// `f` holds nx * ny * nz values, x fastest: 0 at feature voxels, kFarSquared elsewhere. On
// return each value is the squared distance (in voxels) to the nearest feature voxel.
void squaredDistanceTransform(std::vector<float>& f, int nx, int ny, int nz);

}  // namespace transformable::internal
