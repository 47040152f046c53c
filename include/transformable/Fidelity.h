// Fidelity.h: how much of a mesh the voxel grid keeps (docs/design.md decision 17).
//
// In: a triangle mesh and the Solid voxelized from it (Voxelize.h). Out: distances from
// points sampled on the mesh's surface to the solid's surface, in voxels, and the fractions
// of the mesh's area that the grid loses or that lies on features thinner than two voxels.
//
// The solid's surface is the one the parts are cut from (solidSurface in ExtractParts.h):
// the zero level of the distance rebuilt from the voxel occupancies. The samples are the
// centroids of a regular barycentric subdivision of each triangle (at least one per
// triangle, about `samplesPerVoxelArea` per voxel face of area), each weighted by its share
// of the triangle's area, so the result needs no seed. Distances are exact closest-point
// queries against that surface's triangles (Embree's point query). The thickness at a sample is
// the distance along the surface normal to the mesh on the other side: inward for a closed
// manifold mesh (its shells oriented first), the nearer of both ways for an open one.
// A mesh the grid keeps well has every sample within a fraction of a voxel of that surface
// (edges and corners are rounded by up to about 0.9 voxels); a sample farther than one
// voxel marks surface the grid lost: a feature thinner than the grid breaks into fragments
// or vanishes, and the samples between the fragments are far from any.
// A sample deeper than that inside the solid lies on a shell inside another one (overlapping
// shells, counted once by the inside test): no resolution shows it, so it counts as hidden,
// not lost, and stays out of the distances.
// Preconditions: the solid was voxelized from this mesh (in the same coordinates).
#pragma once

#include "transformable/Mesh.h"
#include "transformable/Voxelize.h"

#include <cstddef>

namespace transformable {

// The area lost on thin features (FidelityResult::thinLostFraction) above which a run warns
// and `--resolution auto` looks further. Measured (docs/design.md decision 17): the paper
// scenes lose none at 48 to 256; a thin-legged asset loses 8.9 % at 64, 1.2 % at 128 and
// 0.8 % at 160, where its legs first come through whole in preview.png.
constexpr double kThinLostThreshold = 0.01;

struct FidelityOptions {
    double samplesPerVoxelArea = 2.0;  // surface samples per h^2 of mesh area
    size_t maxSamples = 400000;        // fewer, coarser samples beyond this many
    double lostDistanceVoxels = 1.0;   // a sample farther than this from the solid is lost
    double thinVoxels = 2.0;           // a feature thinner than this many voxels is thin
};

struct FidelityResult {
    double maxDistanceVoxels = 0.0;   // largest sample distance to the solid's surface (hidden aside)
    double meanDistanceVoxels = 0.0;  // area-weighted mean distance (hidden aside)
    double areaLostFraction = 0.0;    // area farther than lostDistanceVoxels from the solid
    double thinFeatureFraction = 0.0; // area on features thinner than thinVoxels
    double thinLostFraction = 0.0;    // area both lost and thin: what a finer grid would keep
    double hiddenFraction = 0.0;      // area deeper than lostDistanceVoxels inside the solid
    double area = 0.0;                // the mesh's area
    size_t samples = 0;               // surface samples taken
    double voxelSize = 0.0;           // the solid's voxel size
    double seconds = 0.0;
};

FidelityResult measureFidelity(const TriangleMesh& mesh, const Solid& solid, const FidelityOptions& options = {});

}  // namespace transformable
