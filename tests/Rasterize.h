// An independent z-buffer rasterizer, to cross-examine the Embree renderer.
#pragma once

#include "transformable/Render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace testutil {

// An independent z-buffer rasterizer: every pixel centre inside a projected triangle takes
// the id of the nearest one (depth interpolated perspective-correctly).
inline std::vector<uint32_t> rasterize(const std::vector<transformable::RenderItem>& items, const transformable::Camera& cam) {
    using transformable::Vec3;
    const int W = cam.width, H = cam.height;
    std::vector<uint32_t> id(size_t(W) * size_t(H), 0);
    std::vector<double> zbuf(id.size(), std::numeric_limits<double>::infinity());
    const Vec3 f = cam.forward(), r = cam.right(), u = cam.upward();
    const double ty = std::tan(0.5 * cam.fovYDeg * M_PI / 180.0), tx = ty * W / H;
    for (const auto& it : items)
        for (const auto& t : it.mesh->triangles) {
            double sx[3], sy[3], iz[3];
            bool behind = false;
            for (int k = 0; k < 3; ++k) {
                const Vec3 p = it.pose.apply(it.mesh->vertices[t[size_t(k)]]) - cam.eye;
                const double z = glm::dot(p, f);
                if (z <= 1e-9) behind = true;
                sx[k] = (glm::dot(p, r) / z / tx + 1.0) * 0.5 * W;
                sy[k] = (1.0 - glm::dot(p, u) / z / ty) * 0.5 * H;
                iz[k] = 1.0 / z;
            }
            if (behind) continue;
            const double area = (sx[1] - sx[0]) * (sy[2] - sy[0]) - (sx[2] - sx[0]) * (sy[1] - sy[0]);
            if (std::abs(area) < 1e-12) continue;
            const int x0 = std::max(0, int(std::floor(std::min({sx[0], sx[1], sx[2]})))),
                      x1 = std::min(W - 1, int(std::ceil(std::max({sx[0], sx[1], sx[2]})))),
                      y0 = std::max(0, int(std::floor(std::min({sy[0], sy[1], sy[2]})))),
                      y1 = std::min(H - 1, int(std::ceil(std::max({sy[0], sy[1], sy[2]}))));
            for (int y = y0; y <= y1; ++y)
                for (int x = x0; x <= x1; ++x) {
                    const double px = x + 0.5, py = y + 0.5;
                    double w[3];
                    for (int k = 0; k < 3; ++k) {
                        const int a = (k + 1) % 3, b = (k + 2) % 3;
                        w[k] = ((sx[b] - sx[a]) * (py - sy[a]) - (px - sx[a]) * (sy[b] - sy[a])) / area;
                    }
                    if (w[0] < 0 || w[1] < 0 || w[2] < 0) continue;
                    const double z = 1.0 / (w[0] * iz[0] + w[1] * iz[1] + w[2] * iz[2]);
                    const size_t p = size_t(y) * size_t(W) + size_t(x);
                    if (z < zbuf[p]) zbuf[p] = z, id[p] = it.id;
                }
        }
    return id;
}

}  // namespace testutil
