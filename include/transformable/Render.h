// Render.h: part masks and pictures of posed parts, by ray casting with Embree.
//
// In: triangle meshes, each with a rigid pose, a colour and a non-zero id; a pinhole camera.
// Out: per pixel, at the pixel centre, the id of the nearest surface (0 = background), its
// camera depth and world normal; over a regular n x n grid of samples per pixel, the shaded
// colour with alpha coverage and, for every id seen, the fraction of samples it covers
// (ranked, most first), which is what Cryptomatte's ranking filter stores. Sampling is a fixed
// grid, so a render is deterministic on any thread count. Colour is premultiplied (nothing
// behind the parts), as compositors expect; Pictures.h's toImage puts it over white.
// Preconditions: at least one item with a non-empty mesh; width, height and spp positive.
#pragma once

#include "transformable/Geometry.h"
#include "transformable/Mesh.h"

#include <array>
#include <cstdint>
#include <vector>

namespace transformable {

// A pinhole camera looking from `eye` at `target`; image rows go down from the top.
struct Camera {
    Vec3 eye{0.0, 0.0, 5.0};     // position
    Vec3 target{0.0};            // point at the image centre
    Vec3 up{0.0, 1.0, 0.0};      // world direction that appears upward
    double fovYDeg = 30.0;       // vertical field of view, degrees
    int width = 640;             // pixels
    int height = 480;            // pixels

    Vec3 forward() const;  // unit view direction
    Vec3 right() const;    // unit image-right direction
    Vec3 upward() const;   // unit image-up direction (orthogonal to forward)
    // OpenEXR's worldToCamera convention: x right, y up, +z along the view direction
    // (a left-handed frame); returned column-major, p_cam = M * (p, 1).
    std::array<double, 16> worldToCamera() const;
    // World to OpenEXR's normalized device coordinates: (0, 0) at the image's top-left
    // corner and (1, 1) at its bottom-right after division by w (= camera depth); column-major.
    std::array<double, 16> worldToNDC() const;
};

// A camera looking along `viewDir` (from the camera toward the model) that frames `box` with
// a small margin, `up` appearing upward.
Camera frameBox(const Box3& box, int width, int height, Vec3 viewDir = Vec3(-0.55, -0.45, -0.70),
                double fovYDeg = 30.0, Vec3 up = Vec3(0.0, 1.0, 0.0));

struct RenderItem {
    const TriangleMesh* mesh = nullptr;          // in its own coordinates
    RigidTransform pose;                         // mesh coordinates -> world
    std::array<float, 3> colour{{0.8f, 0.8f, 0.8f}};  // linear RGB
    uint32_t id = 1;                             // written to the id buffer; 0 is the background
};

struct RenderOptions {
    int samplesPerAxis = 3;                          // n: n x n samples per pixel for colour and coverage
    int maxRanks = 6;                                // ids kept per pixel for coverage (Cryptomatte's 6)
};

inline constexpr float kBackgroundDepth = 1e10f;  // depth written where no surface is hit

struct RenderResult {
    int width = 0, height = 0;
    std::vector<uint32_t> id;        // [pixel] item id at the pixel centre (0 = background)
    std::vector<float> depth;        // [pixel] camera depth at the pixel centre, kBackgroundDepth if none
    std::vector<float> normal;       // [3 * pixel] world normal facing the camera, 0 for background
    std::vector<float> rgba;         // [4 * pixel] shaded colour over samples, premultiplied by alpha = coverage
    int ranks = 0;                   // coverage entries per pixel
    std::vector<uint32_t> rankId;    // [ranks * pixel] ids by coverage, most first (0 = unused)
    std::vector<float> rankCoverage; // [ranks * pixel] their fraction of the pixel's samples
};

RenderResult render(const std::vector<RenderItem>& items, const Camera& camera, const RenderOptions& options = {});

// The world bounding box of the posed items.
Box3 itemBounds(const std::vector<RenderItem>& items);

}  // namespace transformable
