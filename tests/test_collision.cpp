#include "Shapes.h"
#include "transformable/Collision.h"
#include "transformable/ExtractParts.h"
#include "transformable/Objective.h"
#include "transformable/Pipeline.h"
#include "transformable/Segment.h"
#include "transformable/io/SceneIO.h"

#include <gtest/gtest.h>

#include <array>
#include <random>
#include <set>

using namespace transformable;

namespace {

RigidTransform shift(double x, double y = 0, double z = 0) { return RigidTransform::fromQuaternion(1, 0, 0, 0, Vec3(x, y, z)); }

// A random small motion about `c`: a turn of up to `turn` radians, then a move of up to
// `reach` along each axis (u draws from [-1, 1]).
template <class Draw>
RigidTransform nudge(const Vec3& c, double turn, double reach, Draw& u) {
    const Vec3 axis = glm::normalize(Vec3(u(), u(), u()) + Vec3(1e-9));
    const double angle = turn * u();
    const RigidTransform rot = RigidTransform::fromQuaternion(std::cos(angle / 2), std::sin(angle / 2) * axis.x,
                                                              std::sin(angle / 2) * axis.y, std::sin(angle / 2) * axis.z, Vec3(0.0));
    return shift(-c.x, -c.y, -c.z).then(rot).then(shift(c.x + reach * u(), c.y + reach * u(), c.z + reach * u()));
}

struct Split {
    Solid source;
    Labeling labeling;
    std::vector<TriangleMesh> meshes;
};

// Box [0,2]x[0,1]x[0,1] cut into two cubes at x = 1.
Split splitBox() {
    Split s;
    VoxelizeOptions o;
    o.resolution = 64;
    s.source = voxelize(shapes::box(Vec3(0.0), Vec3(2, 1, 1)), o).solid;
    const std::vector<Site> sites = {Site{Vec3(0.5, 0.5, 0.5), Vec3(0.5, 0.5, 0.5)}, Site{Vec3(1.5, 0.5, 0.5), Vec3(1.5, 0.5, 0.5)}};
    labelVoronoi(s.source, sites, s.labeling);
    s.meshes = extractParts(s.source, s.labeling, &sites).meshes;
    return s;
}

}  // namespace

TEST(Collision, TouchingPartsAKerfApartDoNotCollide) {
    const Split s = splitBox();
    const auto embree = makeEmbreeChecker(s.meshes);
    const auto voxel = makeVoxelChecker(s.source, s.labeling, 1);
    const RigidTransform id;
    EXPECT_FALSE(embree->collide(0, id, 1, id));
    EXPECT_FALSE(voxel->collide(0, id, 1, id));
    EXPECT_TRUE(embree->collide(0, id, 1, shift(-0.3)));  // pushed 0.3 into its neighbour
    EXPECT_TRUE(voxel->collide(0, id, 1, shift(-0.3)));
    EXPECT_FALSE(embree->collide(0, id, 1, shift(0.5)));
    EXPECT_FALSE(voxel->collide(0, id, 1, shift(0.5)));
    // Containment without any edge crossing: part 1 shrunk inside part 0 is impossible with
    // rigid parts, so use a small cube inside a big one.
    const auto nested = makeEmbreeChecker({shapes::box(Vec3(0.0), Vec3(1.0)), shapes::box(Vec3(0.4), Vec3(0.6))});
    EXPECT_TRUE(nested->collide(0, id, 1, id));
    EXPECT_TRUE(nested->collide(1, id, 0, id));
    EXPECT_FALSE(nested->collide(0, id, 1, shift(2.0)));
    EXPECT_EQ(collidingPairs(*embree, {id, shift(-0.3)}).size(), 1u);
}

TEST(Collision, EmbreeAndVoxelCheckersAgreeOnRandomPoses) {
    // The segmented car: ten parts, their meshes and the source voxels.
    Scene sc = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/car-robot/scene.json");
    sc.resolution = 64;
    const PreparedScene ps = prepareScene(sc);
    const Solid& source = ps.source.solid;
    const PrepareResult& p = ps.prepared;
    SegmentInput si = ps.segmentInput();
    si.target = nullptr;
    SegmentOptions so;
    so.maxIterations = 200;
    const SegmentResult r = segment(si, so);
    Objective obj(source, nullptr, p.target, p.plane, p.ds, {});
    const std::vector<Site> st = obj.sites(r.skeleton);
    const PartExtraction parts = extractParts(source, r.labeling, &st);
    const auto embree = makeEmbreeChecker(parts.meshes);
    const auto deep = makeVoxelChecker(source, r.labeling, 1);   // penetration beyond a voxel
    const auto near = makeNearContactChecker(source, r.labeling);  // within a voxel of contact
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    const int n = int(parts.meshes.size());
    const double h = source.lattice.h;
    int collisions = 0, decided = 0;
    for (int trial = 0; trial < 1000; ++trial) {
        int a = int((u(rng) + 1) * 0.5 * n) % n, b = int((u(rng) + 1) * 0.5 * n) % n;
        if (a == b) b = (a + 1) % n;
        // A small random motion of b about its own centre, up to 30 degrees and 6 voxels.
        auto draw = [&] { return u(rng); };
        const RigidTransform tb = nudge(r.labeling.bounds[size_t(b)].centre(), 0.5, 6 * h, draw);
        const RigidTransform ta;
        const bool e = embree->collide(a, ta, b, tb);
        const bool d = deep->collide(a, ta, b, tb) || deep->collide(b, tb, a, ta);
        const bool nr = near->collide(a, ta, b, tb) || near->collide(b, tb, a, ta);
        if (d) {
            EXPECT_TRUE(e) << "trial " << trial << ": deep penetration missed by Embree";
        }
        if (!nr) {
            EXPECT_FALSE(e) << "trial " << trial << ": Embree reports a collision the voxels do not see";
        }
        collisions += e;
        decided += d || !nr;  // a trial where one of the two expectations above applied
    }
    EXPECT_GT(decided, 500);  // most trials test Embree against the voxels
    EXPECT_GT(collisions, 50);  // the poses do test both answers
    EXPECT_LT(collisions, 950);
}

// The end pose measured with no pair excused: the right cube slid left by a quarter overlaps
// the left one in a quarter of a cube (an eighth of the part volume), a quarter deep.
TEST(Collision, PoseOverlapIsMeasuredOnTheEndPose) {
    const Split s = splitBox();
    const std::vector<Solid> parts = partSolids(s.source, s.labeling);
    ASSERT_EQ(parts.size(), 2u);
    const PoseOverlap rest = measurePoseOverlap(parts, {RigidTransform{}, RigidTransform{}});
    EXPECT_EQ(rest.overlapFraction, 0.0);
    EXPECT_EQ(rest.overlappingPairs, 0u);
    RigidTransform slide;
    slide.translation = Vec3(-0.25, 0.0, 0.0);
    const PoseOverlap o = measurePoseOverlap(parts, {RigidTransform{}, slide});
    EXPECT_NEAR(o.overlapFraction, 0.125, 0.01);
    EXPECT_EQ(o.overlappingPairs, 1u);
    const double h = s.source.lattice.h;
    EXPECT_NEAR(o.maxPenetrationVoxels, 0.25 / h - 0.5, 1.0);
}

namespace {

// A box voxelized on the lattice of voxel size 1/32 whose voxel faces lie on multiples of 1/32.
Solid boxSolid(const Vec3& lo, const Vec3& hi) {
    VoxelizeOptions o;
    o.voxelSize = 1.0 / 32;
    o.alignToGiven = true;
    o.alignTo = Vec3(0.5 / 32);
    return voxelize(shapes::box(lo, hi), o).solid;
}

}  // namespace

// The check's test: two sheets two voxels thick that cross collide, though neither has a
// voxel deeper than one below its surface (the peeled probes see nothing of either); two that
// only touch, or overlap by less than a voxel, do not.
TEST(Collision, SeparationCheckerSeesThinSheetsCross) {
    const double h = 1.0 / 32;
    const std::vector<Solid> parts = {
        boxSolid(Vec3(0, 0, 0.5 - h), Vec3(1, 1, 0.5 + h)),           // 0: a sheet across z = 0.5
        boxSolid(Vec3(0.5 - h, 0, -0.5), Vec3(0.5 + h, 1, 1.5)),      // 1: a sheet across x = 0.5, through 0
        boxSolid(Vec3(0, 0, 0.5 + h), Vec3(1, 1, 0.5 + 3 * h)),       // 2: a sheet lying on 0
        boxSolid(Vec3(2, 0, 0), Vec3(2.5, 0.5, 0.5)),                 // 3: a solid cube
        boxSolid(Vec3(2.5, 0, 0), Vec3(3, 0.5, 0.5)),                 // 4: the cube beside it
    };
    const auto separation = makeSeparationChecker(parts);
    const auto peeled = makeVoxelChecker(parts, 1);
    const RigidTransform id;
    EXPECT_TRUE(separation->collide(0, id, 1, id));
    EXPECT_TRUE(separation->collide(1, id, 0, id));
    EXPECT_FALSE(peeled->collide(0, id, 1, id) || peeled->collide(1, id, 0, id)) << "the peeled probes are blind to sheets";
    // Lying on it, pushed into it by 0.6 of a voxel: contact; by 1.6 voxels: a collision.
    EXPECT_FALSE(separation->collide(0, id, 2, id));
    EXPECT_FALSE(separation->collide(0, id, 2, shift(0, 0, -0.6 * h)));
    EXPECT_TRUE(separation->collide(0, id, 2, shift(0, 0, -1.6 * h)));
    EXPECT_TRUE(separation->collide(2, shift(0, 0, -1.6 * h), 0, id));
    // Crossed sheets a quarter of the way out of each other still cross.
    EXPECT_TRUE(separation->collide(0, id, 1, shift(0.25, 0, 0.3)));
    EXPECT_FALSE(separation->collide(0, id, 1, shift(0, 2, 0)));
    // Solid cubes: touching, then pushed in by 0.6 and by 3 voxels, and turned into each other.
    EXPECT_FALSE(separation->collide(3, id, 4, id));
    EXPECT_FALSE(separation->collide(3, id, 4, shift(-0.6 * h)));
    EXPECT_TRUE(separation->collide(3, id, 4, shift(-3 * h)));
    EXPECT_TRUE(peeled->collide(3, id, 4, shift(-3 * h)));
    const double a = 0.3;  // turned about the cubes' shared edge at (2.5, y, 0)
    const RigidTransform turn = shift(-2.5, 0, 0)
                                    .then(RigidTransform::fromQuaternion(std::cos(a / 2), 0, std::sin(a / 2), 0, Vec3(0.0)))
                                    .then(shift(2.5, 0, 0));
    EXPECT_TRUE(separation->collide(3, id, 4, turn) || separation->collide(3, id, 4, turn.inverse()));

    // The end pose: the crossed sheets are nowhere deeper than a voxel, and still collide.
    const std::vector<Solid> crossed = {parts[0], parts[1]};
    const PoseOverlap o = measurePoseOverlap(crossed, {id, id});
    EXPECT_EQ(o.overlappingPairs, 1u);
    EXPECT_LE(o.maxPenetrationVoxels, 1.0);
    EXPECT_EQ(o.inseparablePairs, 1u);
    EXPECT_FALSE(o.collisionFree());
    const std::vector<Solid> stacked = {parts[0], parts[2]};
    EXPECT_TRUE(measurePoseOverlap(stacked, {id, shift(0, 0, -0.6 * h)}).collisionFree());
}

namespace {

// Two walls, x in [0, 2] and [10, 12] voxels (1/32), as part 0; a slab between them that
// touches the second wall and lies a voxel inside the first (1); one two voxels inside (2).
std::vector<Solid> wedgedParts() {
    const double h = 1.0 / 32;
    Box3 all;
    all.extend(Vec3(-4 * h, 0, 0));
    all.extend(Vec3(14 * h, 0.5, 0.5));
    auto on = [&](const Vec3& lo, const Vec3& hi) {
        VoxelizeOptions o;
        o.voxelSize = h;
        o.alignToGiven = true;
        o.alignTo = Vec3(0.5 * h);
        o.domain = all;
        return voxelize(shapes::box(lo, hi), o).solid;
    };
    // The walls as one part: the second's voxels appended.
    Solid walls = on(Vec3(0, 0, 0), Vec3(2 * h, 0.5, 0.5));
    const Solid second = on(Vec3(10 * h, 0, 0), Vec3(12 * h, 0.5, 0.5));
    EXPECT_EQ(walls.lattice.count(), second.lattice.count());
    for (size_t v = 0; v < second.size(); ++v) {
        walls.x.push_back(second.x[v]);
        walls.y.push_back(second.y[v]);
        walls.z.push_back(second.z[v]);
        walls.weight.push_back(second.weight[v]);
        walls.voxel.push_back(second.voxel[v]);
    }
    return {
        walls,
        on(Vec3(1 * h, 0.1, 0.1), Vec3(10 * h, 0.4, 0.4)),  // touches the second wall, a voxel inside the first
        on(Vec3(0 * h, 0.1, 0.1), Vec3(10 * h, 0.4, 0.4)),  // two voxels inside the first
    };
}

}  // namespace

// A part wedged between two walls of another, inside one of them by a voxel, only touches it:
// no shift parts them as a whole, but one does about every point where they overlap. Inside
// by two voxels, it collides.
TEST(Collision, SeparationCheckerLetsAWedgedPartTouch) {
    const std::vector<Solid> parts = wedgedParts();
    const auto separation = makeSeparationChecker(parts);
    const RigidTransform id;
    EXPECT_FALSE(separation->collide(0, id, 1, id));
    EXPECT_FALSE(separation->collide(1, id, 0, id));
    EXPECT_TRUE(separation->collide(0, id, 2, id));
    EXPECT_TRUE(separation->collide(2, id, 0, id));
}

namespace {

// The check's test (docs/design.md decision 13) as it reads, without the checker's shortcuts:
// a point blocks a shift when the shift lands it inside the other part; two parts collide
// when A has points inside B, no shift is blocked by none of their points, and about some
// point of A inside B, every shift is blocked by a point within kWindow voxels. A is the part
// with fewer voxels (the lower index on ties), as in the checker.
class PlainSeparation {
public:
    explicit PlainSeparation(const std::vector<Solid>& parts) {
        for (const Solid& s : parts) {
            Part p;
            p.origin = s.lattice.origin;
            p.h = s.lattice.h;
            for (size_t v = 0; v < s.size(); ++v)
                if (s.weight[v] >= (kFullOccupancy + 1) / 2) {
                    p.voxels.insert(s.lattice.ijk(s.voxel[v]));
                    p.points.push_back(Vec3(s.x[v], s.y[v], s.z[v]));
                }
            parts_.push_back(std::move(p));
        }
        for (int z = -1; z <= 1; ++z)
            for (int y = -1; y <= 1; ++y)
                for (int x = -1; x <= 1; ++x)
                    if (x || y || z) shifts_.push_back(Vec3(x, y, z) * (1.0 / std::sqrt(double(x * x + y * y + z * z))));
    }
    // `decidedByWindows`: set when no shift parts the two as a whole (the windows decide).
    bool collide(int a, const RigidTransform& ta, int b, const RigidTransform& tb, bool& decidedByWindows) const {
        decidedByWindows = false;
        const size_t na = parts_[size_t(a)].points.size(), nb = parts_[size_t(b)].points.size();
        if (nb < na || (nb == na && b < a)) return collide(b, tb, a, ta, decidedByWindows);
        const Part& A = parts_[size_t(a)];
        const Part& B = parts_[size_t(b)];
        const RigidTransform aToB = ta.then(tb.inverse()), bToA = aToB.inverse();
        const double h = B.h;
        std::vector<Vec3> where;      // B's frame
        std::vector<uint32_t> masks;  // the shifts each point blocks
        std::vector<Vec3> inside;
        for (const Vec3& p : A.points) {
            const Vec3 q = aToB.apply(p);
            if (in(B, q)) inside.push_back(q);
            uint32_t m = 0;
            for (size_t k = 0; k < shifts_.size(); ++k) m |= uint32_t(in(B, q + shifts_[k] * h)) << k;
            where.push_back(q);
            masks.push_back(m);
        }
        if (inside.empty()) return false;
        for (const Vec3& p : B.points) {
            uint32_t m = 0;
            for (size_t k = 0; k < shifts_.size(); ++k) {
                const Vec3 dA = bToA.apply(shifts_[k] * h) - bToA.apply(Vec3(0.0));
                m |= uint32_t(in(A, bToA.apply(p) - dA)) << k;
            }
            where.push_back(p);
            masks.push_back(m);
        }
        const uint32_t every = (1u << shifts_.size()) - 1;
        uint32_t all = 0;
        for (uint32_t m : masks) all |= m;
        if (all != every) return false;
        decidedByWindows = true;
        for (const Vec3& c : inside) {
            Box3 window;
            window.extend(c - Vec3(2.5 * h));
            window.extend(c + Vec3(2.5 * h));
            uint32_t blocked = 0;
            for (size_t i = 0; i < where.size(); ++i)
                if (window.contains(where[i])) blocked |= masks[i];
            if (blocked == every) return true;
        }
        return false;
    }

private:
    struct Part {
        Vec3 origin{0.0};
        double h = 1.0;
        std::set<std::array<int, 3>> voxels;
        std::vector<Vec3> points;
    };
    static bool in(const Part& p, const Vec3& q) {
        const Vec3 f = glm::floor((q - p.origin) / p.h + Vec3(0.5));
        return p.voxels.count({int(f.x), int(f.y), int(f.z)}) > 0;
    }
    std::vector<Part> parts_;
    std::vector<Vec3> shifts_;
};

// Counts of random small motions of one part against another, each answered alike by the
// separation checker (both ways round) and the plain test.
struct Agreement {
    int trials = 0, collisions = 0, byWindows = 0, collisionsByWindows = 0;
};

// Part b of each trial (a random pair of `parts` other than `fixedPair`'s, or that pair) turned
// about its centre by up to `turn` radians and moved by up to `reach` voxels.
Agreement agreeOnRandomMotions(const std::vector<Solid>& parts, int trials, double turn, double reach,
                               std::array<int, 2> fixedPair = {-1, -1}) {
    const auto checker = makeSeparationChecker(parts);
    const PlainSeparation plain(parts);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    const int n = int(parts.size());
    const double h = parts[0].lattice.h;
    Agreement g;
    for (int trial = 0; trial < trials; ++trial) {
        int a = fixedPair[0], b = fixedPair[1];
        if (a < 0) {
            a = int((u(rng) + 1) * 0.5 * n) % n;
            b = int((u(rng) + 1) * 0.5 * n) % n;
            if (a == b) b = (a + 1) % n;
        }
        auto draw = [&] { return u(rng); };
        const RigidTransform tb = nudge(parts[size_t(b)].bounds.centre(), turn, reach * h, draw);
        const RigidTransform ta;
        bool windows = false;
        const bool expected = plain.collide(a, ta, b, tb, windows);
        EXPECT_EQ(checker->collide(a, ta, b, tb), expected) << "trial " << trial << ", parts " << a << " and " << b;
        EXPECT_EQ(checker->collide(b, tb, a, ta), expected) << "trial " << trial << ", swapped";
        ++g.trials;
        g.collisions += expected;
        g.byWindows += windows;
        g.collisionsByWindows += windows && expected;
    }
    return g;
}

}  // namespace

// The separation checker against the test as it reads, on the car's parts moved out of their
// places and pushed into each other, and on a part wedged between two walls of another moved
// a little (where the windows decide both ways).
TEST(Collision, SeparationCheckerAnswersAsThePlainTest) {
    Scene sc = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/car-robot/scene.json");
    sc.resolution = 40;
    const PreparedScene ps = prepareScene(sc);
    SegmentInput si = ps.segmentInput();
    si.target = nullptr;
    SegmentOptions so;
    so.maxIterations = 100;
    const SegmentResult r = segment(si, so);
    const Agreement car = agreeOnRandomMotions(partSolids(ps.source.solid, r.labeling), 400, 0.1, 4.0);
    EXPECT_GT(car.collisions, 30);
    EXPECT_LT(car.collisions, 370);
    const Agreement wedged = agreeOnRandomMotions(wedgedParts(), 300, 0.02, 1.2, {0, 1});
    EXPECT_GT(wedged.collisionsByWindows, 20);
    EXPECT_GT(wedged.byWindows - wedged.collisionsByWindows, 20);
    // Two sheets two voxels thick crossing: nowhere a voxel deeper than one inside the other.
    const double h = 1.0 / 32;
    const std::vector<Solid> sheets = {boxSolid(Vec3(0, 0, 0.5 - h), Vec3(1, 1, 0.5 + h)), boxSolid(Vec3(0.5 - h, 0, -0.5), Vec3(0.5 + h, 1, 1.5))};
    const Agreement crossed = agreeOnRandomMotions(sheets, 300, 0.6, 1.5, {0, 1});
    EXPECT_GT(crossed.collisionsByWindows, 20);
}
