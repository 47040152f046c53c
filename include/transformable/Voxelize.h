// Voxelize.h: a triangle mesh becomes a solid on a regular voxel lattice.
//
// In: a mesh (any quality) and a lattice (from `resolution` voxels along the longest side
// of a reference box, or an explicit voxel size). Out: a Solid: per-voxel occupancy in
// [0, 1] (1 inside, fractional at the surface from the distance to the mesh, so volumes
// are accurate to well under a voxel layer), the list of occupied voxels in structure-of-
// arrays form for the queries of Volume.h, and which inside test ran.
//
// Inside tests, chosen from the mesh diagnostics (InsideTest::Auto):
//  - Winding: closed manifold meshes. Each shell's orientation is first made consistent
//    (and outward); then signed ray crossings along scanlines give the winding number,
//    inside where it is non-zero, so overlapping shells count once (their union).
//  - ParityVote: open or non-manifold meshes. Crossing parity along X, Y and Z scanlines,
//    inside where at least two of the three agree; a hole only misleads the rays through it.
// The distance to the surface comes from OpenVDB (meshToUnsignedDistanceField).
// Throws InputError when the mesh encloses no volume.
#pragma once

#include "transformable/Geometry.h"
#include "transformable/Mesh.h"

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace transformable {

enum class InsideTest { Auto, Winding, ParityVote };
const char* toString(InsideTest t);

// A regular lattice: voxel (i, j, k) has its centre at origin + h (i, j, k).
struct VoxelLattice {
    Vec3 origin{0.0};  // centre of voxel (0, 0, 0)
    double h = 1.0;    // voxel size
    int nx = 0, ny = 0, nz = 0;

    size_t count() const { return size_t(nx) * size_t(ny) * size_t(nz); }
    size_t index(int i, int j, int k) const { return (size_t(k) * size_t(ny) + size_t(j)) * size_t(nx) + size_t(i); }
    std::array<int, 3> ijk(size_t index) const {  // the inverse of index()
        return {int(index % size_t(nx)), int((index / size_t(nx)) % size_t(ny)), int(index / (size_t(nx) * size_t(ny)))};
    }
    Vec3 centre(int i, int j, int k) const { return origin + h * Vec3(i, j, k); }
    double voxelVolume() const { return h * h * h; }
    Box3 bounds() const;  // outer faces of the outer voxels

    // A lattice of voxel size h covering `box` with `pad` voxels to spare on each side;
    // voxel faces (not centres) lie on box.min.
    static VoxelLattice covering(const Box3& box, double h, int pad);
};

// Occupancy is stored as a 16-bit fixed-point fraction so that every volume is an integer
// sum, identical whatever the thread count.
constexpr uint32_t kFullOccupancy = 65535;

struct Solid {
    VoxelLattice lattice;
    std::vector<uint16_t> occupancy;  // dense, lattice.count() entries
    // Occupied voxels (occupancy > 0), in lattice order, structure of arrays.
    std::vector<float> x, y, z;       // voxel centres
    std::vector<uint16_t> weight;     // occupancy of each
    std::vector<uint32_t> voxel;      // lattice index of each
    uint64_t weightSum = 0;           // sum of weights
    size_t interiorVoxels = 0;        // voxels whose centre is inside
    Box3 bounds;                      // box of the occupied voxels (their faces)
    InsideTest insideTest = InsideTest::Auto;  // the test that ran

    double volume() const { return double(weightSum) / kFullOccupancy * lattice.voxelVolume(); }
    size_t size() const { return weight.size(); }
    // Occupancy fraction at the voxel containing p (0 outside the lattice).
    float occupancyAt(const Vec3& p) const;
};

struct VoxelizeOptions {
    long long resolution = 128;  // voxels along the longest side of `reference`
    double voxelSize = 0.0;      // explicit voxel size; overrides resolution when > 0
    Box3 reference;              // box that sets the voxel size (default: the mesh's bbox)
    Box3 domain;                 // region to voxelize (default: the mesh's bbox)
    int padding = 2;             // voxels of margin around the domain
    bool alignToGiven = false;   // put voxel centres on the lattice through `alignTo`
    Vec3 alignTo{0.0};           // a voxel centre of another lattice (with alignToGiven)
    InsideTest insideTest = InsideTest::Auto;  // which inside test to run
    size_t maxVoxels = (size_t(1) << 31) - 1;  // refuse larger lattices (InputError); indices are 31-bit
};

struct VoxelizeResult {
    Solid solid;
    MeshDiagnostics diagnostics;   // of the input mesh
    size_t reorientedTriangles = 0;  // flipped by the orientation repair (Winding only)
    double shellVolumeSum = 0.0;     // sum of the oriented shells' volumes (Winding only)
    bool overlappingShells = false;  // shells push into each other: their volumes add up to
                                     // more than the union (counted once in the solid)
    double seconds = 0.0;
};

// `name` is used in error messages (the mesh's file).
VoxelizeResult voxelize(const TriangleMesh& mesh, const VoxelizeOptions& options = {}, const std::string& name = "");

// Voxelizes `mesh` with the voxel size of `like` on a lattice in phase with it (the target
// on the source's lattice, a second solid for an overlap query).
VoxelizeResult voxelizeLike(const TriangleMesh& mesh, const Solid& like, const std::string& name = "");

// Voxel size for `resolution` voxels along the longest side of `box`.
double voxelSizeFor(const Box3& box, long long resolution);

namespace internal {
// Makes each closed manifold shell consistently and outwardly oriented; returns the number
// of triangles flipped. Shells that are not closed manifolds are left alone.
size_t orientShells(TriangleMesh& mesh);
}  // namespace internal

}  // namespace transformable
