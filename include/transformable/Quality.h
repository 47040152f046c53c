// Quality.h: how well a design works, measured exactly on the voxels (docs/design.md
// decision 15).
//
// In: the source solid Ms, the design's kept solid and labeling (Refine.h; for a one-level
// run, Ms and the annealer's labels), the parts' transforms Ti, the target model Mt on a
// lattice of Ms's voxel size (optional) and the target figure's axes (its left-right axis,
// the sagittal normal, and its up axis). Out: the figures of report.json `quality`.
// Everything is sampled on a lattice of Ms's voxel size aligned with the figure's axes: a
// point is in the transformed model when Ti^-1 takes it into a voxel of part i that is at
// least half inside, and in the target when Mt's occupancy there is at least one half.
#pragma once

#include "transformable/Geometry.h"
#include "transformable/Volume.h"
#include "transformable/Voxelize.h"

#include <string>
#include <vector>

namespace transformable {

struct SilhouetteIou {
    double front = 0.0;  // projected along the figure's front axis (up x left-right)
    double side = 0.0;   // along its left-right axis
    double top = 0.0;    // along its up axis
};

struct DesignQuality {
    double endPoseOverlapFraction = 0.0;  // volume inside two or more transformed parts / part volume
    double targetPrecision = 0.0;         // V(model ∩ Mt) / V(model)   (0 without a target)
    double targetRecall = 0.0;            // V(model ∩ Mt) / V(Mt)
    double targetIou = 0.0;               // V(model ∩ Mt) / V(model ∪ Mt)
    SilhouetteIou silhouette;             // of the model against Mt (0 without a target)
    double partsVolumeFraction = 0.0;     // Σ V(Pi) / V(Ms)
    double sourceSurfaceKept = 0.0;       // surface voxels of Ms that belong to a part / all of them
    double largestPartFraction = 0.0;     // V(largest part) / Σ V(Pi)
    std::vector<int> componentsPerPart;   // 6-connected pieces of each part
    int maxComponents = 0;                // the largest of those
    // Joint groups that no straight way and no turn about their joint take out of the
    // transformed pose, with the base's group in place (Disassemble.h): left unmeasured here,
    // the pipeline sets it, since it knows the groups. A design with any cannot be put
    // together one group at a time that way, which is where the planner fails
    // (docs/design.md decision 19).
    std::vector<std::string> lockedGroups;
    // Parts that no straight way and no turn about their joint take out of the source pose,
    // one at a time, with the base part in place (Disassemble.h, disassembleParts): the
    // planner's moves start there, so such a part cannot begin its way (two arms whose cut
    // interlocks). Set by the pipeline, as lockedGroups.
    std::vector<std::string> lockedAtRest;
    // Neither: the design can be taken apart at rest and put together in its transformed pose.
    bool assemblable() const { return lockedGroups.empty() && lockedAtRest.empty(); }
};

struct QualityInput {
    const Solid* source = nullptr;           // Ms
    const Solid* kept = nullptr;             // the design's solid (Ms less hollows)
    const Labeling* labeling = nullptr;      // on `kept`
    std::vector<RigidTransform> transforms;  // Ti
    const Solid* target = nullptr;           // Mt (optional)
    Vec3 leftRight{1.0, 0.0, 0.0};           // the figure's left-right axis (sagittal normal)
    Vec3 up{0.0, 1.0, 0.0};                  // the figure's up axis
};

DesignQuality measureDesign(const QualityInput& input);

// One principal view of a design and its target, as measureDesign projects them: one pixel
// per lattice voxel, rows from the top (the figure's up axis pointing up).
struct SilhouetteView {
    enum : uint8_t { kModel = 1, kTarget = 2 };  // bits of a pixel
    int width = 0, height = 0;
    std::vector<uint8_t> pixel;  // row-major: kModel where the transformed model shows, kTarget where the target does
    double iou() const;          // the silhouette IoU measureDesign reports for this view
};

struct SilhouetteViews {
    SilhouetteView front;  // along the front axis: left-right across, up upward
    SilhouetteView side;   // along the left-right axis: the front axis across, up upward
    SilhouetteView top;    // along the up axis: left-right across, the front axis upward
};

// The three views measureDesign scores (its silhouette IoU are their iou()); without a
// target the kTarget bits are all clear. Same preconditions as measureDesign.
SilhouetteViews silhouetteViews(const QualityInput& input);

}  // namespace transformable
