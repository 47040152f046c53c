#include "transformable/Render.h"

#include "transformable/Error.h"

#include "EmbreeScene.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace transformable {

Vec3 Camera::forward() const { return glm::normalize(target - eye); }
Vec3 Camera::right() const {
    Vec3 r = glm::cross(forward(), up);
    if (glm::length(r) < 1e-9) r = glm::cross(forward(), Vec3(0.0, 0.0, 1.0));
    return glm::normalize(r);
}
Vec3 Camera::upward() const { return glm::cross(right(), forward()); }

std::array<double, 16> Camera::worldToCamera() const {
    const Vec3 r = right(), u = upward(), f = forward();
    // Column-major: element (row, col) at [col * 4 + row].
    std::array<double, 16> m{};
    const Vec3 rows[3] = {r, u, f};
    for (int i = 0; i < 3; ++i) {
        m[0 * 4 + i] = rows[i].x;
        m[1 * 4 + i] = rows[i].y;
        m[2 * 4 + i] = rows[i].z;
        m[3 * 4 + i] = -glm::dot(rows[i], eye);
    }
    m[15] = 1.0;
    return m;
}

std::array<double, 16> Camera::worldToNDC() const {
    const double ty = std::tan(0.5 * fovYDeg * M_PI / 180.0);
    const double tx = ty * double(width) / double(height);
    const std::array<double, 16> c = worldToCamera();
    // OpenEXR's (RenderMan's) NDC: (0, 0) at the image's top-left corner, (1, 1) at its
    // bottom-right, after division by w = camera depth. Rows: x = (x / tx + z) / 2,
    // y = (z - y / ty) / 2, z kept, w = z.
    std::array<double, 16> m{};
    for (int col = 0; col < 4; ++col) {
        m[col * 4 + 0] = 0.5 * (c[col * 4 + 0] / tx + c[col * 4 + 2]);
        m[col * 4 + 1] = 0.5 * (c[col * 4 + 2] - c[col * 4 + 1] / ty);
        m[col * 4 + 2] = c[col * 4 + 2];
        m[col * 4 + 3] = c[col * 4 + 2];
    }
    return m;
}

Camera frameBox(const Box3& box, int width, int height, Vec3 viewDir, double fovYDeg, Vec3 up) {
    if (box.empty()) throw std::invalid_argument("frameBox: empty box");
    Camera c;
    c.up = up;
    c.width = width;
    c.height = height;
    c.fovYDeg = fovYDeg;
    c.target = box.centre();
    viewDir = glm::normalize(viewDir);
    c.eye = c.target - viewDir;  // provisional, for the camera axes
    const Vec3 r = c.right(), u = c.upward();
    // The distance at which every box corner fits the narrower half-angle, with a margin.
    const double ty = std::tan(0.5 * fovYDeg * M_PI / 180.0);
    const double tx = ty * double(width) / double(height);
    double dist = 0.0;
    for (int k = 0; k < 8; ++k) {
        const Vec3 p(k & 1 ? box.max.x : box.min.x, k & 2 ? box.max.y : box.min.y, k & 4 ? box.max.z : box.min.z);
        const Vec3 d = p - c.target;
        const double along = glm::dot(d, viewDir);  // toward the far side is positive
        dist = std::max(dist, std::abs(glm::dot(d, r)) / tx - along);
        dist = std::max(dist, std::abs(glm::dot(d, u)) / ty - along);
    }
    dist = std::max(dist * 1.08, 1e-6 + box.diagonal());
    c.eye = c.target - dist * viewDir;
    return c;
}

Box3 itemBounds(const std::vector<RenderItem>& items) {
    Box3 b;
    for (const RenderItem& it : items)
        if (it.mesh)
            for (const Vec3& v : it.mesh->vertices) b.extend(it.pose.apply(v));
    return b;
}

namespace {

// The items with a mesh in one committed Embree scene of dev; per geometry id, its item.
std::vector<const RenderItem*> buildScene(internal::EmbreeScene& dev, const std::vector<RenderItem>& items) {
    std::vector<const RenderItem*> byGeom;
    for (const RenderItem& it : items) {
        if (!it.mesh || it.mesh->triangles.empty()) continue;
        const unsigned geomId = internal::addTriangles(dev, *it.mesh, it.pose);
        if (geomId != byGeom.size()) throw RuntimeFailure("embree", "unexpected geometry id");
        byGeom.push_back(&it);
    }
    if (byGeom.empty()) throw std::invalid_argument("render: nothing to render");
    rtcCommitScene(dev.scene);
    return byGeom;
}

// A result of W x H pixels and R ranks, all background.
RenderResult blankResult(int W, int H, int R) {
    const size_t N = size_t(W) * size_t(H);
    RenderResult res;
    res.width = W;
    res.height = H;
    res.ranks = R;
    res.id.assign(N, 0);
    res.depth.assign(N, kBackgroundDepth);
    res.normal.assign(3 * N, 0.0f);
    res.rgba.assign(4 * N, 0.0f);
    res.rankId.assign(size_t(R) * N, 0);
    res.rankCoverage.assign(size_t(R) * N, 0.0f);
    return res;
}

// What a camera ray hits.
struct Hit {
    int item = -1;  // index into byGeom, -1 for none
    float depth = 0.0f;
    Vec3 normal{0.0};
};

// Pixel p's ranked ids into res: the ids its samples saw (counts: id, samples) by coverage,
// most first, at most R of them (inv: one sample's share of the pixel).
void storeRanks(std::vector<std::pair<uint32_t, int>>& counts, double inv, int R, size_t p, RenderResult& res) {
    // Most coverage first; equal coverage by id, so the order is deterministic.
    std::sort(counts.begin(), counts.end(), [](const auto& a, const auto& b) {
        return a.second != b.second ? a.second > b.second : a.first < b.first;
    });
    for (size_t r = 0; r < counts.size() && int(r) < R; ++r) {
        res.rankId[size_t(R) * p + r] = counts[r].first;
        res.rankCoverage[size_t(R) * p + r] = float(counts[r].second * inv);
    }
}

}  // namespace

RenderResult render(const std::vector<RenderItem>& items, const Camera& camera, const RenderOptions& options) {
    if (camera.width <= 0 || camera.height <= 0 || options.samplesPerAxis <= 0 || options.maxRanks <= 0)
        throw std::invalid_argument("render: width, height, samples and ranks must be positive");
    internal::EmbreeScene dev;
    const std::vector<const RenderItem*> byGeom = buildScene(dev, items);

    const int W = camera.width, H = camera.height, n = options.samplesPerAxis, R = options.maxRanks;
    RenderResult res = blankResult(W, H, R);

    const Vec3 eye = camera.eye, fwd = camera.forward(), rgt = camera.right(), up = camera.upward();
    const double ty = std::tan(0.5 * camera.fovYDeg * M_PI / 180.0);
    const double tx = ty * double(W) / double(H);
    const Vec3 key = glm::normalize(-fwd + 0.9 * up + 0.5 * rgt);

    // trace, shade and the pixel loop stay together: moved apart, GCC 12's vectorizer drops the
    // float rounding of two of shade's channels in some pixels (rgba changes by an ulp).
    auto trace = [&](double px, double py) {  // px, py in pixels from the top-left corner
        const double sx = (2.0 * px / double(W) - 1.0) * tx;
        const double sy = (1.0 - 2.0 * py / double(H)) * ty;
        const Vec3 dir = glm::normalize(fwd + sx * rgt + sy * up);
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        RTCRayHit rh{};
        rh.ray.org_x = float(eye.x), rh.ray.org_y = float(eye.y), rh.ray.org_z = float(eye.z);
        rh.ray.dir_x = float(dir.x), rh.ray.dir_y = float(dir.y), rh.ray.dir_z = float(dir.z);
        rh.ray.tnear = 0.0f;
        rh.ray.tfar = std::numeric_limits<float>::infinity();
        rh.ray.mask = ~0u;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(dev.scene, &context, &rh);
        Hit h;
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::make_pair(h, dir);
        h.item = int(rh.hit.geomID);
        h.depth = float(double(rh.ray.tfar) * glm::dot(dir, fwd));
        Vec3 ng(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
        const double len = glm::length(ng);
        ng = len > 0.0 ? ng / len : -dir;
        if (glm::dot(ng, dir) > 0.0) ng = -ng;  // two-sided: face the camera
        h.normal = ng;
        return std::make_pair(h, dir);
    };
    auto shade = [&](const Hit& h, const Vec3& dir) {
        const auto& c = byGeom[size_t(h.item)]->colour;
        const double head = std::max(0.0, -glm::dot(h.normal, dir));
        const double k = std::max(0.0, glm::dot(h.normal, key));
        const double l = std::min(1.0, 0.22 + 0.5 * head + 0.4 * k);
        return std::array<float, 3>{{float(c[0] * l), float(c[1] * l), float(c[2] * l)}};
    };

    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rows) {
        std::vector<std::pair<uint32_t, int>> counts;  // per-pixel scratch
        for (int y = rows.begin(); y != rows.end(); ++y) {
            for (int x = 0; x < W; ++x) {
                const size_t p = size_t(y) * size_t(W) + size_t(x);
                const auto centre = trace(x + 0.5, y + 0.5);
                if (centre.first.item >= 0) {
                    res.id[p] = byGeom[size_t(centre.first.item)]->id;
                    res.depth[p] = centre.first.depth;
                    for (int k = 0; k < 3; ++k) res.normal[3 * p + size_t(k)] = float(centre.first.normal[k]);
                }
                counts.clear();
                double rgb[3] = {0.0, 0.0, 0.0};
                int covered = 0;
                for (int sy = 0; sy < n; ++sy)
                    for (int sx = 0; sx < n; ++sx) {
                        const auto s = trace(x + (sx + 0.5) / n, y + (sy + 0.5) / n);
                        if (s.first.item < 0) continue;  // premultiplied: a miss adds nothing
                        ++covered;
                        const auto c = shade(s.first, s.second);
                        for (int k = 0; k < 3; ++k) rgb[k] += c[size_t(k)];
                        const uint32_t id = byGeom[size_t(s.first.item)]->id;
                        auto it = std::find_if(counts.begin(), counts.end(), [id](const auto& e) { return e.first == id; });
                        if (it == counts.end()) counts.push_back({id, 1});
                        else ++it->second;
                    }
                const double inv = 1.0 / double(n * n);
                for (int k = 0; k < 3; ++k) res.rgba[4 * p + size_t(k)] = float(rgb[k] * inv);
                res.rgba[4 * p + 3] = float(covered * inv);
                storeRanks(counts, inv, R, p, res);
            }
        }
    });
    return res;
}

}  // namespace transformable
