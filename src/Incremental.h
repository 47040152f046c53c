// Incremental.h (internal): the exact objective's figures, kept across annealer moves
// (issue 15; docs/design.md, "Incremental evaluation").
//
// In: the source solid (and the target model), then per move the parts' point sites,
// cylinders and transforms. Out: what a full evaluation computes from them — the Voronoi
// labeling (labelVoronoi), the part figures (measureParts, exact mode) and the Hausdorff
// distance of each pair of moved part surfaces (Q5) — equal to it bit for bit. A move
// changes a few parts' geometry; update() re-labels only the 8^3 voxel bricks where an
// owner can change (a changed site's bound against the brick's largest distance), updates
// the volumes, boxes and the unchanged parts' and pairs' sums from the relabelled voxels
// alone, recomputes the sums of the parts whose geometry changed, and rebuilds only the
// surface clouds that changed. accept() keeps the last update; an update() that follows
// without accept() first rolls the last one back, so the state is always one accepted
// state plus at most one candidate. Preconditions: point sites (a == b), at most 64 parts,
// a lattice of fewer than 2^31 voxels with a one-voxel empty border, the solid's voxels in
// lattice order (as Voxelize makes them).
#pragma once

#include "PartProbes.h"
#include "transformable/Objective.h"
#include "transformable/Volume.h"

#include <cstdint>
#include <cstdlib>
#include <new>
#include <memory>
#include <utility>
#include <vector>

namespace transformable::internal {

// Asks the kernel to back the 2 MiB-aligned pages inside [p, p + bytes) with transparent
// huge pages (where it allows them on request, as Debian's default `madvise` setting does):
// one fault per 2 MiB instead of 512, and fewer TLB misses on the random reads of large
// tables. Advice only: where the kernel has no huge pages, nothing changes.
void adviseHugePages(const void* p, size_t bytes) noexcept;

// An allocator that leaves trivial elements uninitialized on resize, so that a parallel
// loop, not a serial memset, first touches (and page-faults) a large array.
template <class T>
struct UninitializedAllocator : std::allocator<T> {
    template <class U>
    struct rebind {
        using other = UninitializedAllocator<U>;
    };
    UninitializedAllocator() = default;
    template <class U>
    UninitializedAllocator(const UninitializedAllocator<U>&) noexcept {}
    T* allocate(size_t n) {
        T* p = std::allocator<T>::allocate(n);
        adviseHugePages(p, n * sizeof(T));
        return p;
    }
    template <class U>
    void construct(U* p) noexcept {
        ::new (static_cast<void*>(p)) U;
    }
    template <class U, class... A>
    void construct(U* p, A&&... a) {
        ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
    }
};
template <class T>
using RawVector = std::vector<T, UninitializedAllocator<T>>;

// An allocator of zeroed storage (calloc: fresh pages from the kernel are zero already, so
// nothing touches them until they are used) that, like UninitializedAllocator, leaves the
// elements as they are on resize: a ZeroVector's new elements are zero and cost nothing
// until first written. For tables of which a run touches only a part.
template <class T>
struct ZeroAllocator : UninitializedAllocator<T> {
    template <class U>
    struct rebind {
        using other = ZeroAllocator<U>;
    };
    ZeroAllocator() = default;
    template <class U>
    ZeroAllocator(const ZeroAllocator<U>&) noexcept {}
    T* allocate(size_t n) {
        void* p = std::calloc(n, sizeof(T));
        if (!p && n) throw std::bad_alloc();
        adviseHugePages(p, n * sizeof(T));
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t) noexcept { std::free(p); }
};
template <class T>
using ZeroVector = std::vector<T, ZeroAllocator<T>>;

class Incremental {
public:
    struct Config {
        const Solid* source = nullptr;
        const Solid* target = nullptr;  // the target model, for the parts' volume in it (may be null)
        size_t parts = 0;               // labels: one site per part
        bool cylinders = false;         // keep Q1's sums (per part inside its cylinder)
        bool transforms = false;        // keep Q2's pair sums and Q3's target sums
        bool surfaces = false;          // keep Q5's surface clouds and pair distances
    };
    explicit Incremental(const Config& config);
    ~Incremental();
    Incremental(const Incremental&) = delete;
    Incremental& operator=(const Incremental&) = delete;

    // Moves the state to these sites, cylinders and transforms (cylinders empty without
    // Config::cylinders, transforms empty without Config::transforms and Config::surfaces).
    // The first call builds everything and counts as accepted.
    void update(const std::vector<Site>& sites, const std::vector<Cylinder>& cylinders,
                const std::vector<RigidTransform>& transforms);
    void accept();  // keeps the last update

    const Labeling& labeling() const { return lab_; }
    // The labeling of these sites, taken out of the state (its last use): the accepted
    // state's when its sites are these, else made afresh (labelVoronoi) in its storage.
    Labeling takeLabeling(const std::vector<Site>& sites) &&;
    // measureParts' figures (exact mode) for the labeling, cylinders, transforms and target;
    // `probes` counts the probes of the parts and pairs this update recomputed.
    PartFigures figures() const;
    // Per pair i < j, in the order (0, 1), (0, 2), .., (1, 2), ..: the Hausdorff distance of
    // the two parts' surfaces moved by their transforms, or -1 when either part is empty.
    const std::vector<double>& pairDistances() const { return h_; }
    size_t bricks() const { return start_.size() - 1; }
    size_t bricksRelabelled() const { return lastBricks_; }  // by the last update
    size_t voxelsRelabelled() const { return lastRelabelled_; }

private:
    struct Relabel {
        uint32_t v;     // solid voxel
        uint32_t p;     // its brick-order position
        uint16_t from;  // old label
        uint16_t to;    // new label
    };
    struct Journal;
    struct PartCloud;
    struct CellBuilder;

    void build(const std::vector<Site>& sites, const std::vector<Cylinder>& cylinders,
               const std::vector<RigidTransform>& transforms);
    void rollback();
    void relabel(const FloatSites& sites, uint64_t moved, std::vector<Relabel>& changes);
    void brickSummary(size_t b, const float* dist);
    void updateBounds(uint64_t labels);
    void updateSums(uint64_t changed, const std::vector<Relabel>& changes);
    void recomputeSums(const std::vector<char>& part, const std::vector<char>& pair);
    void deltaSums(const std::vector<char>& part, const std::vector<char>& pair, const std::vector<Relabel>& changes);
    uint64_t preimageSum(size_t i, size_t j, const std::vector<uint32_t>& targets) const;
    void updateSurfaces(uint64_t moved, const std::vector<Relabel>& changes);
    void updateClouds(uint64_t moved, const std::vector<std::vector<uint32_t>>& dirty);
    void rebuildCloud(size_t part, bool moved, const std::vector<uint32_t>& dirty);
    void compactCloud(size_t part);
    void moveCloud(size_t part, const std::vector<uint32_t>& dirty);
    void scanBrick(size_t part, uint32_t brick, const RigidTransform& T, PartCloud& cloud, uint32_t cell) const;
    CloudView view(size_t part) const;
    double distance(size_t a, size_t b, size_t pair);  // pairDistances()' entry for parts a and b
    void updateDistances(uint64_t parts);
    void chooseSeeds(PartCloud& cloud);
    size_t brickOf(uint32_t p) const;
    int32_t positionAt(size_t idx) const { return int32_t(posAt_[idx]) - 1; }  // of a lattice voxel, or -1
    uint16_t oldLabel(uint32_t p) const;  // of the voxel at brick-order position p, before the pending update
    bool fartherEverywhere(size_t brick, const FloatSites& sites, size_t moved, size_t own) const;
    void nearestOf(size_t brick, const FloatSites& sites, FloatSites& near, std::vector<uint32_t>& index) const;
    // Brick b's labels (each voxel's nearest site, an index into `sites`) and squared distances.
    void labelBrick(size_t b, const FloatSites& sites, float* best, uint32_t* lab) const;

    Config c_;
    size_t n_ = 0;
    // Bricks: the solid's voxels sorted by 8^3 brick (lattice order inside one), with their
    // coordinates, weights and solid indices; per brick its voxel box.
    std::vector<uint32_t> start_;
    RawVector<uint32_t> bv_;
    RawVector<float> bx_, by_, bz_;
    RawVector<uint16_t> bw_;
    std::vector<float> blo_, bhi_;  // 3 per brick
    ZeroVector<uint32_t> posAt_;  // per lattice voxel: its solid voxel's brick-order position + 1, or 0
    RawVector<uint32_t> bidx_;  // per position: its lattice index
    RawVector<uint16_t> bloc_;  // per position: its place in its brick, x + 8 y + 64 z
    // Where the last update's changes of each re-labelled brick with a change (the journal's
    // `changed`, in order) start, and one more entry: the end.
    std::vector<uint32_t> changedStart_;
    RawVector<Relabel> found_;       // scratch: each re-labelled brick's changes, kBrickVoxels per slot
    RawVector<uint32_t> acrossScratch_;  // scratch: the changes' neighbours across brick faces, 3 per change
    std::vector<uint32_t> foundCount_;  // scratch: per re-labelled brick, its changes
    // The state: labels in brick order, per brick the labels present, the largest squared
    // site distance (or a bound of it) and each label's box (6 floats per label, n per brick).
    Labeling lab_;
    RawVector<uint16_t> bl_;
    std::vector<uint64_t> mask_;
    std::vector<float> maxd_, pbox_;
    FloatSites sites_;
    std::vector<Cylinder> cylinders_;
    std::vector<RigidTransform> transforms_;
    std::vector<uint64_t> inCyl_, inTarget_, pair_;  // occupancy units, pair row-major i < j
    std::vector<char> active_;                       // pair i < j: moved boxes overlap
    RawVector<uint8_t> surf_;  // per voxel (brick order): on its part's surface
    // Per part, its surface moved by its transform, one cell per brick; per (brick, part),
    // b * parts + i, the part's cell there or -1.
    std::vector<PartCloud> clouds_, spare_;
    std::vector<int32_t> cellOf_;
    std::vector<uint32_t> cellStamp_;  // per (brick, part): marked dirty by this update
    std::vector<double> h_;
    std::vector<int64_t> witness_;  // per pair, 2 per: the positions whose distances gave h_ in each direction, or -1
    // The pending update's undo record, and by brick-order position the old label + 1 of a
    // voxel the pending update relabelled, else 0 (reset from the journal's changes).
    std::unique_ptr<Journal> j_;
    ZeroVector<uint16_t> old_;
    ZeroVector<uint8_t> nearStamp_;  // per position: its surface flag checked by this update (claimEpoch_)
    uint32_t nearEpoch_ = 0;         // cellStamp_'s
    uint8_t claimEpoch_ = 0;
    bool built_ = false;
    size_t lastBricks_ = 0, lastRelabelled_ = 0;
    uint64_t probes_ = 0;
};

}  // namespace transformable::internal
