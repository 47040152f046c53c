// Objective.h: the segmentation objective Q = Q1 + Q2 + Q3 + Q4 + Q5 (paper 4.1 as read
// in docs/design.md decision 5) and the quality metrics of a segmentation.
//
// In: the voxelized source Ms (and target Mt), the target skeleton T, the sagittal plane and
// Ds; per evaluation, a skeleton S with T's bones. Out: the five terms. Part i is the
// Voronoi cell of real bone i of S (site: the bone's centre, or the whole bone segment)
// within Ms; Ti maps bone i of S onto bone i of T (BoneTransform.h). Volumes are exact on
// the voxels or, in BoundingBox mode, the paper's bounding boxes. Q5 is the symmetric
// Hausdorff distance between the transformed parts' surface voxels, computed exactly
// (early-break search, Taha and Hanbury 2015), over Ds; a pair with an empty part counts
// as Ds (a missing part is a gap as large as the model).
#pragma once

#include "transformable/Geometry.h"
#include "transformable/Scene.h"
#include "transformable/Skeleton.h"
#include "transformable/Volume.h"
#include "transformable/Voxelize.h"

#include <memory>
#include <string>
#include <vector>

namespace transformable {

enum Term : unsigned { TermQ1 = 1, TermQ2 = 2, TermQ3 = 4, TermQ4 = 8, TermQ5 = 16, TermQ6 = 32, TermQ7 = 64, AllTerms = 127 };
// Parses "Q2,Q5" (case-insensitive) into a mask of terms; throws InputError naming `what`.
unsigned parseTerms(const std::string& list, const std::string& what);
std::string termsToString(unsigned terms);


struct ObjectiveTerms {
    double q1 = 0, q2 = 0, q3 = 0, q4 = 0, q5 = 0;
    double q6 = 0;  // fit (not in the paper): how far the source's surface lands outside the target
    double q7 = 0;  // silhouettes (not in the paper): 1 - the front and side silhouette IoU
    double total() const { return q1 + q2 + q3 + q4 + q5 + q6 + q7; }
};

struct ObjectiveOptions {
    ObjectiveWeights weights;             // w1 .. w5 (w3 is ignored without a target)
    VolumeMode volume = VolumeMode::Exact;  // exact voxels or the paper's bounding boxes
    unsigned terms = AllTerms;            // terms that count (the others are 0)
    SiteKind sites = SiteKind::Point;     // Voronoi sites: bone centres or bone segments
    Vec3 up{0.0, 1.0, 0.0};               // the figure's up axis (Q7's silhouettes)
    bool incremental = true;              // evaluate(s) updates the last accepted state (exact volumes, point sites; the same terms)
};

// A point set for the Hausdorff search, in structure-of-arrays form: the points sorted into
// the non-empty cells of a coarse grid, each cell with its points' box, so that a search for
// the nearest point skips the cells too far to hold it; and a few points in a scattered
// order, searched first.
struct PointCloud {
    std::vector<float> x, y, z;     // up to 32 points, scattered over the set
    std::vector<float> cx, cy, cz;  // every point, by cell: cell c holds [start[c], start[c + 1])
    std::vector<uint32_t> start;    // one more than the cells
    std::vector<float> lox, loy, loz, hix, hiy, hiz;  // per cell: its points' box
    size_t size() const { return cx.size(); }
};
PointCloud makePointCloud(const std::vector<Vec3>& points);
// The same from float coordinates (the points' x, y and z, as float(p.x) etc.).
PointCloud makePointCloud(const std::vector<float>& x, const std::vector<float>& y, const std::vector<float>& z);

// The symmetric Hausdorff distance max(h(A, B), h(B, A)); exact (early-break search,
// Taha and Hanbury 2015, over the clouds' cells: a cell of A within the running max of the
// point that served its predecessor is passed over, and cells of B too far to hold a
// nearer point are skipped). Empty sets give 0.
double hausdorff(const PointCloud& a, const PointCloud& b);

namespace internal {
struct TargetField;
class Incremental;
}

class Objective {
public:
    Objective(const Solid& source, const Solid* target, const Skeleton& targetSkeleton, const Plane& plane,
              double ds, const ObjectiveOptions& options);
    ~Objective();
    Objective(const Objective&) = delete;
    Objective& operator=(const Objective&) = delete;

    // Labels the source by S's sites and evaluates every enabled term. With
    // ObjectiveOptions::incremental (and exact volumes, point sites, at most 64 parts) it
    // updates the state of the last accepted evaluation instead of starting afresh: only
    // what the sites, cylinders and transforms that changed can reach is recomputed, and
    // the terms are bit-identical to a full evaluation's (src/Incremental.h).
    ObjectiveTerms evaluate(const Skeleton& s);
    // Keeps the last evaluate(s) as the state the next one starts from (the annealer's
    // accepted move); without it, the next evaluate(s) starts from the one accepted before.
    void accept();
    // Evaluates a given labeling (one label per real bone of S) instead of S's Voronoi cells,
    // with the part transforms given (default: from S's bones to T's, decision 4).
    ObjectiveTerms evaluate(const Skeleton& s, const Labeling& labeling,
                            const std::vector<RigidTransform>* transforms = nullptr);

    std::vector<Site> sites(const Skeleton& s) const;
    const Labeling& labeling() const;  // of the last evaluate(s)
    // S's labeling, made afresh in the storage of the kept state, which it ends (the next
    // evaluate(s) starts from scratch): an annealer's last step, with no copy of the tables.
    Labeling takeLabeling(const Skeleton& s);
    // What the last incremental evaluate(s) recomputed: voxel bricks re-labelled, of all
    // bricks, and voxels whose label changed (zeros without the incremental evaluation).
    struct Reach {
        size_t bricks = 0, bricksRelabelled = 0, voxelsRelabelled = 0;
    };
    Reach lastReach() const;
    const std::vector<int>& bones() const { return bones_; }  // real bone of each part
    const Skeleton& target() const { return target_; }
    const Plane& plane() const { return plane_; }

private:
    const Solid& source_;
    const Solid* targetSolid_;
    Skeleton target_;
    Plane plane_;
    double ds_;
    ObjectiveOptions options_;
    std::vector<int> bones_;
    Labeling labeling_;
    // Q6: the target field and a scattered subset of the source's surface voxels.
    std::shared_ptr<const internal::TargetField> field_;
    std::vector<Vec3> surface_;
    // Q7: the figure's frame, the silhouette images' geometry, the target's silhouettes and
    // the source voxels sampled on every second lattice point.
    struct Silhouettes {
        Vec3 ex{1, 0, 0}, ey{0, 1, 0}, ez{0, 0, 1};
        Vec3 lo{0.0};       // frame coordinates of pixel (0, 0, 0)
        double pixel = 1.0;
        int nu = 0, nv = 0, nw = 0;
        std::vector<char> front, side;  // target masks: (u, v) and (w, v)
        std::vector<uint32_t> samples;  // source voxel numbers
    };
    std::shared_ptr<const Silhouettes> silhouettes_;
    std::shared_ptr<const Silhouettes> makeSilhouettes(const Solid& source, const Solid* target) const;
    double silhouetteIou(const Labeling& lab, const std::vector<RigidTransform>& transforms) const;
    // The terms other than Q5 from the part figures; Q5 from the labeling's surfaces.
    ObjectiveTerms terms(const Skeleton& s, const Labeling& lab, const std::vector<RigidTransform>& transforms,
                         const PartFigures& f) const;
    double q5(const Labeling& lab, const std::vector<RigidTransform>& transforms) const;
    ObjectiveTerms evaluateIncremental(const Skeleton& s);
    std::vector<Cylinder> cylinders(const Skeleton& s) const;  // Q1's, one per part
    std::unique_ptr<internal::Incremental> incremental_;
    bool incrementalOk_ = false;  // options and source allow the incremental evaluation
};

struct QualityMetrics {
    double targetIou = 0.0;               // V(∪Ti(Pi) ∩ Mt) / V(∪Ti(Pi) ∪ Mt) (0 without a target)
    double selfCollisionFraction = 0.0;   // V(points in two or more transformed parts) / V(Ms)
    double partsVolumeFraction = 0.0;     // Σ V(Pi) / V(Ms)
};

// Exact quality figures of a segmentation, sampled on the source lattice's voxel size.
QualityMetrics measureQuality(const Solid& source, const Labeling& labeling,
                              const std::vector<RigidTransform>& transforms, const Solid* target);

}  // namespace transformable
