// Closed, outward-oriented test meshes with known volumes.
#pragma once

#include "transformable/Mesh.h"

#include <cmath>

namespace shapes {

using transformable::TriangleMesh;
using transformable::Vec3;

inline const double kPi = std::acos(-1.0);

inline TriangleMesh box(const Vec3& lo, const Vec3& hi) {
    TriangleMesh m;
    for (int i = 0; i < 8; ++i)
        m.vertices.emplace_back(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z);
    m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                   {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
    return m;
}

// UV sphere: `slices` around, `stacks` from pole to pole; poles are single vertices.
inline TriangleMesh sphere(const Vec3& c, double r, int slices = 256, int stacks = 128) {
    TriangleMesh m;
    m.vertices.push_back(c + Vec3(0, 0, -r));
    for (int s = 1; s < stacks; ++s) {
        const double phi = -kPi / 2 + kPi * s / stacks;
        for (int k = 0; k < slices; ++k) {
            const double th = 2 * kPi * k / slices;
            m.vertices.push_back(c + r * Vec3(std::cos(phi) * std::cos(th), std::cos(phi) * std::sin(th), std::sin(phi)));
        }
    }
    m.vertices.push_back(c + Vec3(0, 0, r));
    const uint32_t top = uint32_t(m.vertices.size() - 1);
    auto ring = [&](int s, int k) { return uint32_t(1 + (s - 1) * slices + (k % slices)); };
    for (int k = 0; k < slices; ++k) m.triangles.push_back({0, ring(1, k + 1), ring(1, k)});
    for (int s = 1; s < stacks - 1; ++s)
        for (int k = 0; k < slices; ++k) {
            m.triangles.push_back({ring(s, k), ring(s, k + 1), ring(s + 1, k + 1)});
            m.triangles.push_back({ring(s, k), ring(s + 1, k + 1), ring(s + 1, k)});
        }
    for (int k = 0; k < slices; ++k) m.triangles.push_back({ring(stacks - 1, k), ring(stacks - 1, k + 1), top});
    return m;
}

// Torus about the Z axis: major radius R, minor radius r.
inline TriangleMesh torus(double R, double r, int nu = 256, int nv = 128) {
    TriangleMesh m;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const double u = 2 * kPi * i / nu, v = 2 * kPi * j / nv;
            m.vertices.emplace_back((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v));
        }
    auto id = [&](int i, int j) { return uint32_t((i % nu) * nv + (j % nv)); };
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return m;
}

// Closed cylinder along Z from z0 to z1 with `n` sides.
inline TriangleMesh cylinder(double r, double z0, double z1, int n = 256) {
    TriangleMesh m;
    for (int k = 0; k < n; ++k) {
        const double t = 2 * kPi * k / n;
        m.vertices.emplace_back(r * std::cos(t), r * std::sin(t), z0);
        m.vertices.emplace_back(r * std::cos(t), r * std::sin(t), z1);
    }
    m.vertices.emplace_back(0, 0, z0);
    m.vertices.emplace_back(0, 0, z1);
    const uint32_t b = uint32_t(2 * n), t = b + 1;
    for (int k = 0; k < n; ++k) {
        const uint32_t a0 = uint32_t(2 * k), a1 = uint32_t(2 * k + 1), c0 = uint32_t(2 * ((k + 1) % n)), c1 = c0 + 1;
        m.triangles.push_back({a0, c0, c1});
        m.triangles.push_back({a0, c1, a1});
        m.triangles.push_back({b, c0, a0});
        m.triangles.push_back({t, a1, c1});
    }
    return m;
}

}  // namespace shapes
