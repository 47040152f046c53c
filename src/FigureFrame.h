// FigureFrame.h (internal): the target figure's axes, shared by the design metrics
// (Quality.h) and the silhouettes of the second level's target (TargetField.h): x its
// left-right axis (the sagittal normal), y its up axis made orthogonal to x (another axis
// when up is parallel to it), z = x cross y its front.
#pragma once

#include "transformable/Geometry.h"

#include <cmath>

namespace transformable::internal {

struct FigureFrame {
    Vec3 x, y, z;
};

inline FigureFrame figureFrame(const Vec3& leftRight, const Vec3& up) {
    FigureFrame f;
    f.x = glm::normalize(leftRight);
    Vec3 y = up - glm::dot(up, f.x) * f.x;
    if (glm::length(y) < 1e-9) y = std::abs(f.x.x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
    f.y = glm::normalize(y - glm::dot(y, f.x) * f.x);
    f.z = glm::cross(f.x, f.y);
    return f;
}

}  // namespace transformable::internal
