// Mesh.h: the triangle mesh every stage works on, and its diagnostics.
//
// In: vertices and triangles (indices into the vertices). Out of `diagnose`: counts of
// boundary, non-manifold and inconsistently oriented edges, degenerate triangles, shells
// (connected components), closedness, the bounding box and the signed volume. Loaders
// (io/MeshIO.h) deliver meshes with coincident vertices welded, so that the edge counts
// describe the surface rather than the file's per-corner attributes.
#pragma once

#include "transformable/Geometry.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace transformable {

struct TriangleMesh {
    std::vector<Vec3> vertices;                      // positions
    std::vector<std::array<uint32_t, 3>> triangles;  // counter-clockwise seen from outside

    Box3 bounds() const;
    void transform(const struct Affine& a);  // applies p -> a(p) to every vertex
    void append(const TriangleMesh& other);  // adds other's vertices and triangles
};

// p -> linear * p + translation; linear is row-major.
struct Affine {
    std::array<std::array<double, 3>, 3> linear{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
    Vec3 translation{0.0};

    Vec3 apply(const Vec3& p) const {
        return Vec3(linear[0][0] * p.x + linear[0][1] * p.y + linear[0][2] * p.z,
                    linear[1][0] * p.x + linear[1][1] * p.y + linear[1][2] * p.z,
                    linear[2][0] * p.x + linear[2][1] * p.y + linear[2][2] * p.z) +
               translation;
    }
    Affine then(const Affine& next) const;  // next(this(p))
    static Affine scaling(double s, const Vec3& centre);
    static Affine translationBy(const Vec3& t);
    // Rotation by Euler angles in degrees about `centre`: X first, then Y, then Z (fixed axes).
    static Affine rotationXYZDeg(const Vec3& deg, const Vec3& centre);
};

struct MeshDiagnostics {
    size_t vertices = 0;               // vertex count
    size_t triangles = 0;              // triangle count
    size_t degenerateTriangles = 0;    // zero area or repeated indices
    size_t boundaryEdges = 0;          // edges used by one triangle
    size_t nonManifoldEdges = 0;       // edges used by three or more triangles
    size_t inconsistentEdges = 0;      // manifold edges whose two triangles disagree in orientation
    size_t shells = 0;                 // connected components over shared edges
    bool closed = false;               // no boundary and no non-manifold edges
    bool consistentlyOriented = false; // no inconsistent edges
    Box3 bounds;                       // bounding box of the referenced vertices
    double signedVolume = 0.0;         // divergence-theorem volume (negative: inside out)
    double area = 0.0;                 // surface area
};

MeshDiagnostics diagnose(const TriangleMesh& mesh);

// The divergence-theorem volume a mesh encloses (negative: inside out; 0 for an empty mesh).
double signedVolume(const TriangleMesh& mesh);

}  // namespace transformable
