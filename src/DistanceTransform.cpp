#include "DistanceTransform.h"

#include <tbb/parallel_for.h>

#include <cmath>

namespace transformable::internal {

namespace {

// One line of n samples at stride `step`, in place (the 1D lower envelope).
void transformLine(float* f, size_t step, int n, std::vector<float>& d, std::vector<int>& v, std::vector<float>& z) {
    d.resize(size_t(n));
    v.resize(size_t(n));
    z.resize(size_t(n) + 1);
    int k = 0;
    int first = -1;
    for (int q = 0; q < n; ++q)
        if (f[size_t(q) * step] < kFarSquared) {
            first = q;
            break;
        }
    if (first < 0) return;  // no feature on this line: everything stays far
    v[0] = first;
    z[0] = -std::numeric_limits<float>::infinity();
    z[1] = std::numeric_limits<float>::infinity();
    for (int q = first + 1; q < n; ++q) {
        const float fq = f[size_t(q) * step];
        if (!(fq < kFarSquared)) continue;
        float s;
        for (;;) {
            const int p = v[size_t(k)];
            s = ((fq + float(q) * float(q)) - (f[size_t(p) * step] + float(p) * float(p))) / (2.0f * float(q - p));
            if (s <= z[size_t(k)] && k > 0) {
                --k;
                continue;
            }
            break;
        }
        ++k;
        v[size_t(k)] = q;
        z[size_t(k)] = s;
        z[size_t(k) + 1] = std::numeric_limits<float>::infinity();
    }
    k = 0;
    for (int q = 0; q < n; ++q) {
        while (z[size_t(k) + 1] < float(q)) ++k;
        const int p = v[size_t(k)];
        d[size_t(q)] = float(q - p) * float(q - p) + f[size_t(p) * step];
    }
    for (int q = 0; q < n; ++q) f[size_t(q) * step] = d[size_t(q)];
}

}  // namespace

void squaredDistanceTransform(std::vector<float>& f, int nx, int ny, int nz) {
    if (nx <= 0 || ny <= 0 || nz <= 0) return;
    const size_t sx = 1, sy = size_t(nx), sz = size_t(nx) * size_t(ny);
    // Along x: lines indexed by (j, k).
    tbb::parallel_for(0, ny * nz, [&](int line) {
        thread_local std::vector<float> d, z;
        thread_local std::vector<int> v;
        const size_t j = size_t(line % ny), k = size_t(line / ny);
        transformLine(&f[j * sy + k * sz], sx, nx, d, v, z);
    });
    tbb::parallel_for(0, nx * nz, [&](int line) {
        thread_local std::vector<float> d, z;
        thread_local std::vector<int> v;
        const size_t i = size_t(line % nx), k = size_t(line / nx);
        transformLine(&f[i + k * sz], sy, ny, d, v, z);
    });
    tbb::parallel_for(0, nx * ny, [&](int line) {
        thread_local std::vector<float> d, z;
        thread_local std::vector<int> v;
        const size_t i = size_t(line % nx), j = size_t(line / nx);
        transformLine(&f[i + j * sy], sz, nz, d, v, z);
    });
}

}  // namespace transformable::internal
