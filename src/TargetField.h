// TargetField.h (internal): the target in target space for the design terms (Objective's Q6
// and Refine.h): on a lattice of the source's voxel size around the target, each voxel's
// distance to the target in voxels (0 inside) and, inside, the part whose target bone is
// nearest. The target is the target model, or without one the union of the target bones'
// capsules (radius capsuleRadius times the bone's length, at least two voxels).
#pragma once

#include "transformable/Skeleton.h"
#include "transformable/Voxelize.h"

#include <cstdint>
#include <vector>

namespace transformable::internal {

struct TargetField {
    VoxelLattice grid;
    std::vector<float> outside;    // distance to the target, voxels (0 inside)
    std::vector<uint8_t> region;   // the part whose target bone is nearest (inside the target and out)
    int insideLo[3] = {1 << 30, 1 << 30, 1 << 30};    // the index box of the voxels inside the target
    int insideHi[3] = {-1, -1, -1};                    // (lo > hi: none)
    std::vector<uint8_t> missed;   // after addSilhouettes: of the front and side silhouettes, how many miss the voxel (0..2)
    std::vector<char> silhouette[2];   // ... per pixel of the front (0) and side (1) view, whether the target's silhouette holds it
    struct View {
        Vec3 axis[3];      // the figure's frame (FigureFrame.h)
        double lo[3];      // the lattice's lowest coordinate along each axis
        int extent[3];     // pixels along each axis
    } view;                // after addSilhouettes: how the voxels project

    bool empty() const { return insideLo[0] > insideHi[0]; }  // no voxel inside the target
    // Distance to the target of a point (voxels); `far` off the lattice.
    float distance(const Vec3& p, float far) const;
    // After addSilhouettes: the pixel of the front (out[0]) and side (out[1]) view that voxel
    // (i, j, k) shows in. Computed, not stored: two arrays the size of the lattice cost more
    // in page faults than this costs in arithmetic.
    void pixelsOf(int i, int j, int k, int32_t out[2]) const;
};

// `bones`: the real bone of T of each part (at most 255 parts). With regionThickness > 0 and a
// target model, the regions are measured from each bone's surface thickened by that fraction
// of the target's depth along the bone, so that a thick bone keeps its own flesh: the head of a figure with
// no head bone goes to the body, not to the thin arms that start at the chest.
TargetField makeTargetField(double voxelSize, const Solid* target, const Skeleton& targetSkeleton,
                            const std::vector<int>& bones, double capsuleRadius, double regionThickness = 0.0);

// Fills `missed`: each voxel is projected along the figure's front axis (leftRight x up) and
// along its left-right axis, and counted once for each of the target's two silhouettes that
// its projection falls outside of.
void addSilhouettes(TargetField& field, const Vec3& leftRight, const Vec3& up);

}  // namespace transformable::internal
