// Refine.h: the second level of the segmentation (docs/design.md decision 14): after
// annealing has fixed the skeleton S and so every part's rigid transform Ti, each source
// voxel takes one part label, or none where hollowing allows it.
//
// In: the voxelized source Ms, the target model Mt (optional; without one, the target
// skeleton's bone capsules stand for it), the target skeleton T, the parts' transforms Ti,
// their sites (the bone centres of S: part i keeps its start voxel nearest to the site
// among those that must be kept) and the annealer's labeling as the start. With
// fitTransforms, each round also moves every part's rigid transform (by coordinate descent
// on the same energy, a mirrored pair moving mirrored and a central part within the
// sagittal plane) so that its voxels sit better in the target; the animation can realize
// any per-part transform (Kinematics.h). Out: the kept solid (Ms less the interior voxels left
// out) and its labeling, each part one 6-connected piece holding its site.
//
// The energy, summed over the source voxels v with label l(v):
//  (a) target: Ti(v) inside the target costs -coverReward (plus regionCost when it lands
//      nearer another target bone than bone i); outside, outsideCost + outsideSlope times
//      its distance to the target in voxels; with pixelCost, the front and side views count
//      pixels as their silhouettes do: a pixel showing k images is worth pixelCost S(k)
//      outside the target's silhouette and -pixelReward S(k) inside it, S(k) = 1 - exp(-k /
//      pixelSpread), in the labels' steps and in every transform fit (there over all of a
//      part's voxels), and a voxel outside the target then costs hullCost whatever it shows;
//  (b) overlap: overlapWeight for every voxel of another part whose image falls in the same
//      target-space voxel;
//  (c) boundary: smoothness for every pair of 6-neighbours with different parts (half of it
//      between a part and a left-out voxel);
//  (d) connectivity, as a constraint: each part is cut down to the 6-connected piece of its
//      site voxel, and the voxels cut off join a neighbouring part (or are left out when
//      allowed). The site voxel lies on the kept shell, so no part is an island in a hollow.
//      With `resite` and the pixel term, a site that the steps cut off from its part's
//      largest piece moves to that piece first, so the piece is kept, not the remnant
//      around the old site.
// A left-out voxel costs 0 and is allowed only deeper than `hollowVoxels` below the source
// surface, so the source's outer surface is always kept. The minimizer is iterated
// conditional modes in lattice order with the overlap counts kept live (every step lowers
// the energy; deterministic, independent of the thread count), or alpha-expansion
// (RefineMethod::Expansion); see docs/design.md decision 14 for the measurements behind the
// choice of ICM. With `symmetric`, the labels are mirror-symmetric about the
// sagittal plane when the source lattice maps onto itself under the mirror with the plane
// between two rows of voxel centres: each step decides a voxel of the figure's left side
// together with its mirror image, which takes the mirror partner of its part (docs/design.md
// decision 16). Otherwise the labels are decided voxel by voxel. Last, with settleSweeps, the
// labels settle with the overlap made dear, and with separateRounds the transforms are
// fitted again at that weight (parts move out of each other) and the labels settle again;
// with clearKept, a kept-surface voxel still in another part's way is then left out where its
// part stays one piece (the source pose loses a pinhole of its shell, no part ends inside
// another there; docs/design.md decision 16).
#pragma once

#include "transformable/Choices.h"
#include "transformable/Geometry.h"
#include "transformable/Skeleton.h"
#include "transformable/Volume.h"
#include "transformable/Voxelize.h"

#include <cstdint>
#include <string>
#include <vector>

namespace transformable {

// How the labels are stepped: Icm decides voxel by voxel with the counts live; Expansion
// runs alpha-expansion moves (Boykov-Kolmogorov max-flow), each with (b) and the pixel term
// frozen at the labels before it, in place of the ICM sweeps (the settling stays voxel by
// voxel). Expansion needs `symmetric` off. docs/design.md decision 14 measures the two.
enum class RefineMethod { None, Icm, Expansion };

struct RefineOptions {
    RefineMethod method = RefineMethod::Icm;  // None keeps the annealer's labels (and solid parts)
    double hollowVoxels = 1.0;   // interior voxels deeper than this below the surface may be left out (< 0: never)
    double coverReward = 1.0;    // (a) a voxel whose image lies inside the target
    double regionCost = 0.5;     // (a) ... but in another target bone's region
    double confineCost = -1.0;   // (a) >= 0: an image in another target bone's region (see regionThickness) costs this instead, outside the target too and in the transform fits (each part kept to its bone's region)
    double outsideCost = 1.0;    // (a) a voxel whose image lies outside the target
    double outsideSlope = 0.25;  // (a) ... per voxel of distance to the target
    double hullCost = -1.0;      // (a) >= 0: outside the target costs this where the front and side silhouettes hide it, outsideCost per silhouette it shows in
    double pixelCost = -1.0;     // (a) >= 0: with hullCost, the principal views count pixels: a pixel outside the target's silhouette showing k images costs pixelCost (1 - exp(-k / pixelSpread)) ...
    double pixelReward = 0.0;    // ... and one inside it is worth pixelReward (1 - exp(-k / pixelSpread))
    double pixelSpread = 2.0;    // ... voxels over which a pixel's worth is spread
    bool resite = false;         // (d) with the pixel term: each part keeps its largest piece, a site cut off from it moving there
    double overlapWeight = 4.0;  // (b) per voxel of another part in the same target voxel
    double smoothness = 0.3;     // (c) per pair of neighbours in different parts
    double capsuleRadius = 0.25; // without a target model: bone capsules of this radius over bone length
    int maxSweeps = 12;          // ICM sweeps (or expansion cycles over the labels) per round (it stops earlier when no label changes)
    int rounds = 2;              // ICM, majority filter and connectivity, this many times
    int majorityPasses = 2;      // 3x3x3 majority filter passes after each ICM
    int settleSweeps = 0;        // sweeps at the end with the overlap weight times settleFactor, each part kept in one piece
    double settleFactor = 10.0;  // ... so that no part ends inside another
    int separateRounds = 0;      // then, with fitTransforms: each part's transform fitted again with the settling's overlap weight, and settled again, this many times
    bool clearKept = false;      // last, a kept-surface voxel still in another part's way is left out, where its part stays in one piece
    bool latticeAligned = false; // transforms keep axis-aligned turns and whole-voxel moves (snapped), so images share no voxel partly
    bool fitTransforms = false;  // after each round, move each part's transform to fit its voxels into the target
    int fitRounds = 4;           // rounds when fitting transforms
    bool placeParts = false;     // first place each part globally: its target region pulled back where it claims most source
    int placeStride = 4;         // placement: voxels between the positions tried on the coarse grid
    int placeSamples = 400;      // placement: target voxels per region scored on the coarse grid
    double placeShellBonus = 1.0;  // placement: extra worth of a kept-shell voxel over an interior one
    bool globalFit = false;      // the first transform fit also tries every axis-aligned turn at every coarse position
    bool globalWide = true;      // global fit: positions over the whole target lattice (margin included), else the target's box
    int globalKeep = 16;         // global fit: coarse candidates scored again on all samples
    int globalStride = 8;        // global fit: voxels between the positions tried
    int globalSamples = 200;     // global fit: voxels per part scored on the coarse grid
    int placePasses = 2;         // placement: passes over the parts (later passes place each again among the others)
    uint64_t placeVariant = 0;   // placement: 0 takes each part's best-scoring map; k > 0 one drawn (seeded by k) among the maps scoring within placeSlack of it
    double placeSlack = 0.05;    // placement: with placeVariant, the fraction below the best score a map may score and be drawn
    double regionThickness = 0.0;  // with a target model and > 0: each target voxel's region is the bone whose surface, thickened by this fraction of the target's depth along it, is nearest (0: the nearest bone)
    bool symmetric = false;      // mirror-symmetric labels: a voxel and its mirror image about the sagittal plane take mirrored parts (when the plane lies between two rows of voxel centres)
};

struct RefineInput {
    const Solid* source = nullptr;           // Ms
    const Solid* target = nullptr;           // Mt on a lattice of Ms's voxel size (optional)
    const Skeleton* targetSkeleton = nullptr;  // T (for the regions, and the capsules without Mt)
    std::vector<int> bones;                  // real bone of T for each part
    std::vector<RigidTransform> transforms;  // Ti
    std::vector<Vec3> sites;                 // a point of each part in source coordinates
    std::vector<int> mirror;                 // per part, its mirror partner (itself when central; -1: none)
    Plane plane;                             // the sagittal plane (mirrored parts move mirrored about it)
    Vec3 up{0.0, 1.0, 0.0};                  // the target figure's up axis (for its silhouettes)
    const Labeling* start = nullptr;         // the annealer's labels on Ms
};

struct RefineResult {
    Solid kept;              // Ms less the voxels left out (same lattice)
    Labeling labeling;       // on `kept`
    double energyStart = 0.0, energyEnd = 0.0;  // of the start labels and of the result
    int sweeps = 0;          // ICM sweeps run in all
    size_t changed = 0;      // voxels whose label differs from the start (left out included)
    size_t leftOut = 0;      // voxels left out: interior ones (hollowing), and the cleared ones
    size_t reattached = 0;   // voxels moved by the connectivity step
    size_t cleared = 0;      // kept-surface voxels left out by clearKept (counted in leftOut too)
    std::vector<long long> siteVoxels;  // per part, the lattice index of its site voxel (-1: empty part)
    std::vector<RigidTransform> transforms;  // the parts' transforms (moved when fitTransforms)
    double seconds = 0.0;
};

RefineResult refine(const RefineInput& input, const RefineOptions& options = {});

// The named second levels of `--refine` and the scene key `refine`:
//  none:  the annealer's labels, solid parts;
//  icm:   per-voxel labels for the annealer's transforms;
//  fit:   icm, and each part's transform fitted to the target by local descent;
//  place: each part first placed globally (placeParts), then fitted globally and locally
//         with whole-voxel, axis-aligned transforms (latticeAligned), the target's silhouettes
//         in the energy (hullCost, and with a target model the pixel term), and a last
//         settling that leaves no part inside another; each part confined to its bone's
//         region (confineCost 20).
RefineOptions refineOptionsFor(RefinePreset preset, double hollowVoxels);  // RefinePreset: Choices.h

// The same solid and labels with nothing refined (RefineMethod::None): a copy.
RefineResult keepLabels(const Solid& source, const Labeling& labeling);

// Recomputes a labeling's per-part weights and boxes from its labels on `solid`.
void recountLabeling(const Solid& solid, Labeling& labeling, size_t parts);

// Per part, the number of 6-connected pieces of its voxels (0 for an empty part).
std::vector<int> componentsPerPart(const Solid& solid, const Labeling& labeling);

}  // namespace transformable
