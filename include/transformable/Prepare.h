// Prepare.h: preprocessing of the target skeleton (paper 3.2, docs/design.md decisions 1-3).
//
// In: the source mesh, the target skeleton T (in the target's coordinates) and optionally
// the target model. Out: T scaled by Ds/Dt (times the options' `scale`) about the target's bounding-box centre, rotated
// by `rotateDeg`, translated so that its bounding-box centre meets the source's, and
// symmetrized about the sagittal plane; the target model under the same transform; and
// S0, a copy of T embedded into the source bounding box, the annealer's start.
// Dt is the diagonal of the target model's bounding box, or of the skeleton's joints when
// there is no target model. Preconditions: a non-empty source mesh and a valid skeleton.
#pragma once

#include "transformable/Geometry.h"
#include "transformable/Mesh.h"
#include "transformable/Skeleton.h"

#include <string>

namespace transformable {

struct PrepareOptions {
    Vec3 rotateDeg{0.0};        // target rotation in degrees: X, then Y, then Z (fixed axes)
    double scale = 1.0;         // target size factor on top of Ds/Dt (> 0): 1.2 makes the figure a fifth larger
    bool planeNormalGiven = false;
    Vec3 planeNormal{1.0, 0.0, 0.0};  // sagittal plane normal (used when given)
    bool planePointGiven = false;
    Vec3 planePoint{0.0};             // point on the plane (default: source bbox centre)
    double embedFactor = 0.9;         // J <- f (J - pc) + pc per embedding step
    int maxEmbedSteps = 10000;        // safety bound on embedding steps per joint group
    std::string sourceName;           // source file, for error messages
    std::string targetName;           // target file (model, else skeleton), for error messages
};

struct PrepareResult {
    Skeleton target;            // T: scaled, aligned, rotated, symmetrized
    Skeleton embedded;          // S0: T embedded into the source bounding box
    TriangleMesh targetModel;   // the target model under the same transform (may be empty)
    Affine targetTransform;     // target coordinates -> source coordinates
    double scale = 1.0;         // Ds / Dt, times PrepareOptions::scale
    double ds = 0.0;            // source bounding-box diagonal
    double dt = 0.0;            // target bounding-box diagonal
    Box3 sourceBounds;          // source bounding box
    Plane plane;                // sagittal plane in source coordinates
    size_t embeddedJoints = 0;  // joints the embedding moved
};

PrepareResult prepare(const TriangleMesh& source, const Skeleton& target, const TriangleMesh* targetModel,
                      const PrepareOptions& options = {});

// Paper 3.2: a central joint goes to the midpoint of itself and its mirror image (onto the
// plane); a pair (left s1, right s2) goes to s1' = (s1 + mirror(s2)) / 2, s2' = mirror(s1').
void symmetrize(Skeleton& skeleton, const Plane& plane);

// Paper 3.2: J <- factor (J - centre) + centre, repeated until J is inside `box`; a pair
// moves together (as many steps as its outer joint needs) so that it stays mirrored.
// Joints already inside do not move. Returns the number of joints moved.
size_t embed(Skeleton& skeleton, const Box3& box, const Vec3& centre, double factor = 0.9, int maxSteps = 10000);

}  // namespace transformable
