// Volume engine on the car-robot source at resolutions 64, 128 and 256: voxelization,
// Voronoi labeling of 10 parts, and all Q1-Q3 figures for 10 parts (exact and bbox),
// beside the same intersections through OpenVDB's CSG tools (csgIntersectionCopy and
// csgDifferenceCopy on level sets, counted with sdfInteriorMask), the peer.
//
// Run: build/benchmarks/bench_volume   (add --benchmark_filter=/128 for one resolution)
#include "Scenes.h"

#include "transformable/BoneTransform.h"
#include "transformable/Fidelity.h"
#include "transformable/Volume.h"
#include "transformable/Voxelize.h"

#include <benchmark/benchmark.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/GridTransformer.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/TopologyToLevelSet.h>

#include <algorithm>
#include <map>
#include <memory>

using namespace transformable;

namespace {

struct Fixture {
    io::SceneInputs inputs;
    PrepareResult prepared;
    Solid source, target;
    std::vector<Site> sites;
    std::vector<Cylinder> cylinders;
    std::vector<RigidTransform> transforms;
    Labeling labeling;
};

const Fixture& fixture(int resolution) {
    static std::map<int, std::unique_ptr<Fixture>> cache;
    auto& f = cache[resolution];
    if (f) return *f;
    f = std::make_unique<Fixture>();
    const PreparedScene ps = bench::loadScene("car-robot", resolution);
    f->inputs = ps.inputs;
    f->prepared = ps.prepared;
    f->source = ps.source.solid;
    f->target = ps.target.solid;
    const Skeleton& s = f->prepared.embedded;
    for (int b : realBones(s)) {
        const Vec3 a = s.joints[size_t(s.bones[size_t(b)].from)].position, c = s.joints[size_t(s.bones[size_t(b)].to)].position;
        f->sites.push_back(Site{0.5 * (a + c), 0.5 * (a + c)});
        f->cylinders.push_back(boneCylinder(a, c));
    }
    f->transforms = partTransforms(s, f->prepared.target, f->prepared.plane.normal);
    labelVoronoi(f->source, f->sites, f->labeling);
    return *f;
}

void BM_Voxelize(benchmark::State& state) {
    const Fixture& f = fixture(int(state.range(0)));
    VoxelizeOptions o;
    o.resolution = state.range(0);
    for (auto _ : state) benchmark::DoNotOptimize(voxelize(f.inputs.source, o).solid.weightSum);
    state.counters["voxels"] = double(f.source.size());
}

// Fidelity.h on the car (source) and the robot (target model on the car's lattice).
void BM_Fidelity(benchmark::State& state) {
    const Fixture& f = fixture(int(state.range(0)));
    FidelityResult r;
    for (auto _ : state) {
        r = measureFidelity(f.inputs.source, f.source);
        benchmark::DoNotOptimize(r.meanDistanceVoxels);
        benchmark::DoNotOptimize(measureFidelity(f.prepared.targetModel, f.target).meanDistanceVoxels);
    }
    state.counters["samples"] = double(r.samples);
    state.counters["area_lost"] = r.areaLostFraction;
}

void BM_Label(benchmark::State& state) {
    const Fixture& f = fixture(int(state.range(0)));
    Labeling lab;
    for (auto _ : state) {
        labelVoronoi(f.source, f.sites, lab);
        benchmark::DoNotOptimize(lab.weight.data());
    }
    state.counters["voxels"] = double(f.source.size());
    state.counters["sites"] = double(f.sites.size());
}

void queries(benchmark::State& state, VolumeMode mode, bool label) {
    const Fixture& f = fixture(int(state.range(0)));
    Labeling lab = f.labeling;
    PartQuery q;
    q.source = &f.source;
    q.labeling = &lab;
    q.cylinders = f.cylinders;
    q.transforms = f.transforms;
    q.target = &f.target;
    q.mode = mode;
    size_t probes = 0;
    for (auto _ : state) {
        if (label) labelVoronoi(f.source, f.sites, lab);
        const PartFigures r = measureParts(q);
        probes = r.probes;
        benchmark::DoNotOptimize(r.overlap.data());
    }
    state.counters["parts"] = double(f.sites.size());
    state.counters["probes"] = double(probes);
}

void BM_Q123_Exact(benchmark::State& state) { queries(state, VolumeMode::Exact, false); }
void BM_Q123_BBox(benchmark::State& state) { queries(state, VolumeMode::BoundingBox, false); }
void BM_LabelAndQ123_Exact(benchmark::State& state) { queries(state, VolumeMode::Exact, true); }

// ---- The peer: the same figures through OpenVDB's CSG tools.

openvdb::math::Transform::Ptr latticeTransform(const VoxelLattice& l) {
    auto x = openvdb::math::Transform::createLinearTransform(l.h);
    x->postTranslate(openvdb::Vec3d(l.origin.x, l.origin.y, l.origin.z));
    return x;
}

openvdb::FloatGrid::Ptr meshLevelSet(const TriangleMesh& m, const VoxelLattice& l) {
    std::vector<openvdb::Vec3s> p;
    for (const auto& v : m.vertices) p.emplace_back(float(v.x), float(v.y), float(v.z));
    std::vector<openvdb::Vec3I> t;
    for (const auto& tri : m.triangles) t.emplace_back(tri[0], tri[1], tri[2]);
    return openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*latticeTransform(l), p, t, 3.0f);
}

TriangleMesh cylinderMesh(const Cylinder& c, int n = 32) {
    const Vec3 d = glm::normalize(c.b - c.a);
    const Vec3 e = glm::normalize(glm::cross(d, std::abs(d.x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0)));
    const Vec3 g = glm::cross(d, e);
    TriangleMesh m;
    for (int k = 0; k < n; ++k) {
        const double a = 2 * M_PI * k / n;
        const Vec3 r = c.radius * (std::cos(a) * e + std::sin(a) * g);
        m.vertices.push_back(c.a + r);
        m.vertices.push_back(c.b + r);
    }
    m.vertices.push_back(c.a);
    m.vertices.push_back(c.b);
    const uint32_t b = uint32_t(2 * n), t = b + 1;
    for (int k = 0; k < n; ++k) {
        const uint32_t a0 = uint32_t(2 * k), a1 = a0 + 1, c0 = uint32_t(2 * ((k + 1) % n)), c1 = c0 + 1;
        m.triangles.push_back({a0, c0, c1});
        m.triangles.push_back({a0, c1, a1});
        m.triangles.push_back({b, c0, a0});
        m.triangles.push_back({t, a1, c1});
    }
    return m;
}

// Part i's voxels at least half inside, as a pruned interior mask on the source lattice.
openvdb::BoolGrid::Ptr partMask(const Fixture& f, size_t i) {
    const VoxelLattice& l = f.source.lattice;
    openvdb::BoolGrid::Ptr m = openvdb::BoolGrid::create(false);
    m->setTransform(latticeTransform(l));
    auto acc = m->getAccessor();
    for (size_t v = 0; v < f.source.size(); ++v) {
        if (f.labeling.label[v] != i || f.source.weight[v] < (kFullOccupancy + 1) / 2) continue;
        const auto c = l.ijk(f.source.voxel[v]);
        acc.setValueOn(openvdb::Coord(c[0], c[1], c[2]), true);
    }
    openvdb::tools::prune(m->tree());
    return m;
}

// The lattice's index-to-world transform followed by T: a part's grid under it is Ti(Pi).
openvdb::math::Transform::Ptr movedLattice(const VoxelLattice& l, const RigidTransform& T) {
    auto xf = latticeTransform(l);
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m(r, c) = T.rotation[r][c];
        m(3, r) = T.translation[r];
    }
    xf->postMult(m);
    return xf;
}

// The ordered pairs our engine probes (their transformed bounding boxes overlap), as i < j.
std::vector<std::pair<size_t, size_t>> touchingPairs(const PartFigures& ours, size_t n) {
    std::vector<std::pair<size_t, size_t>> pairs;
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 1; j < n; ++j)
            if (ours.overlap[i * n + j] > 0 || ours.overlap[j * n + i] > 0) pairs.emplace_back(i, j);
    return pairs;
}

double interiorVolume(const openvdb::FloatGrid& g) {
    return double(openvdb::tools::sdfInteriorMask(g)->activeVoxelCount()) * std::pow(g.voxelSize()[0], 3);
}

void BM_Q123_OpenVdbCsg(benchmark::State& state) {
    openvdb::initialize();
    const Fixture& f = fixture(int(state.range(0)));
    const VoxelLattice& l = f.source.lattice;
    const size_t n = f.sites.size();
    // Part level sets from the labeling, cylinders and target: built once, outside the timing.
    std::vector<openvdb::FloatGrid::Ptr> parts, cylinders;
    for (size_t i = 0; i < n; ++i) {
        parts.push_back(openvdb::tools::topologyToLevelSet(*partMask(f, i), 3, 0));
        cylinders.push_back(meshLevelSet(cylinderMesh(f.cylinders[i]), l));
    }
    const openvdb::FloatGrid::Ptr target = meshLevelSet(f.prepared.targetModel, l);
    // The same ordered pairs our engine probes (transformed bounding boxes overlap).
    PartQuery q;
    q.source = &f.source;
    q.labeling = &f.labeling;
    q.transforms = f.transforms;
    const PartFigures ours = measureParts(q);
    const std::vector<std::pair<size_t, size_t>> pairs = touchingPairs(ours, n);
    double sink = 0.0;
    for (auto _ : state) {
        std::vector<openvdb::FloatGrid::Ptr> moved(n);
        for (size_t i = 0; i < n; ++i) {
            // Q1: V(Pi ∩ Ci) and V(Pi − Ci).
            sink += interiorVolume(*openvdb::tools::csgIntersectionCopy(*parts[i], *cylinders[i]));
            sink += interiorVolume(*openvdb::tools::csgDifferenceCopy(*parts[i], *cylinders[i]));
            // Ti(Pi), resampled onto the lattice.
            openvdb::FloatGrid::Ptr src = parts[i]->copy();
            src->setTransform(movedLattice(l, f.transforms[i]));
            moved[i] = openvdb::FloatGrid::create(parts[i]->background());
            moved[i]->setTransform(latticeTransform(l));
            moved[i]->setGridClass(openvdb::GRID_LEVEL_SET);
            openvdb::tools::resampleToMatch<openvdb::tools::BoxSampler>(*src, *moved[i]);
            // Q3: V(Ti(Pi) ∩ Mt).
            sink += interiorVolume(*openvdb::tools::csgIntersectionCopy(*moved[i], *target));
        }
        // Q2: V(Ti(Pi) ∩ Tj(Pj)) for the pairs that can touch.
        for (const auto& p : pairs)
            sink += interiorVolume(*openvdb::tools::csgIntersectionCopy(*moved[p.first], *moved[p.second]));
        benchmark::DoNotOptimize(sink);
    }
    state.counters["parts"] = double(n);
    state.counters["pairs"] = double(pairs.size());
}

// The idiomatic OpenVDB route for the same counts: interior masks (BoolGrid) of the parts,
// the cylinders and the target built once; per evaluation each part's mask is moved by
// resampleToMatch (nearest voxel) onto the lattice and intersected by topology
// (topologyIntersection / topologyDifference), counted with activeVoxelCount (tiles too).
// Our engine counts fractional occupancy, the masks whole voxels: the diff_* counters are the
// relative differences of the summed figures, a check that both compute the same thing.
openvdb::BoolGrid::Ptr mask(const openvdb::FloatGrid& ls) {
    openvdb::BoolGrid::Ptr m = openvdb::tools::sdfInteriorMask(ls);
    m->setTransform(ls.transform().copy());
    return m;
}

double count(const openvdb::BoolGrid& g, double voxel) { return double(g.activeVoxelCount()) * voxel; }

void BM_Q123_OpenVdbMask(benchmark::State& state) {
    openvdb::initialize();
    const Fixture& f = fixture(int(state.range(0)));
    const VoxelLattice& l = f.source.lattice;
    const size_t n = f.sites.size();
    const double voxel = l.voxelVolume();
    std::vector<openvdb::BoolGrid::Ptr> parts, cylinders;
    for (size_t i = 0; i < n; ++i) {
        parts.push_back(partMask(f, i));
        cylinders.push_back(mask(*meshLevelSet(cylinderMesh(f.cylinders[i]), l)));
    }
    const openvdb::BoolGrid::Ptr target = mask(*meshLevelSet(f.prepared.targetModel, l));
    PartQuery q;
    q.source = &f.source;
    q.labeling = &f.labeling;
    q.transforms = f.transforms;
    q.target = &f.target;
    for (const Cylinder& c : f.cylinders) q.cylinders.push_back(c);
    const PartFigures ours = measureParts(q);
    const std::vector<std::pair<size_t, size_t>> pairs = touchingPairs(ours, n);
    double in = 0, out = 0, tgt = 0, ovl = 0;
    for (auto _ : state) {
        in = out = tgt = ovl = 0;
        std::vector<openvdb::BoolGrid::Ptr> moved(n);
        for (size_t i = 0; i < n; ++i) {
            openvdb::BoolGrid::Ptr a = parts[i]->deepCopy(), b = parts[i]->deepCopy();
            a->topologyIntersection(*cylinders[i]);
            b->topologyDifference(*cylinders[i]);
            in += count(*a, voxel);
            out += count(*b, voxel);
            openvdb::BoolGrid::Ptr src = parts[i]->copy();  // shares the tree; only the transform differs
            src->setTransform(movedLattice(l, f.transforms[i]));
            moved[i] = openvdb::BoolGrid::create(false);
            moved[i]->setTransform(latticeTransform(l));
            openvdb::tools::resampleToMatch<openvdb::tools::PointSampler>(*src, *moved[i]);
            openvdb::BoolGrid::Ptr t = moved[i]->deepCopy();
            t->topologyIntersection(*target);
            tgt += count(*t, voxel);
        }
        for (const auto& p : pairs) {
            openvdb::BoolGrid::Ptr o = moved[p.first]->deepCopy();
            o->topologyIntersection(*moved[p.second]);
            ovl += 2.0 * count(*o, voxel);  // ours counts both orders
        }
        benchmark::DoNotOptimize(ovl);
    }
    double oin = 0, oout = 0, otgt = 0, oovl = 0;
    for (size_t i = 0; i < n; ++i) {
        oin += ours.inCylinder[i];
        oout += ours.outCylinder[i];
        otgt += ours.inTarget[i];
        for (size_t j = 0; j < n; ++j) oovl += ours.overlap[i * n + j];
    }
    auto rel = [](double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-30); };
    state.counters["parts"] = double(n);
    state.counters["pairs"] = double(pairs.size());
    state.counters["diff_q1_in"] = rel(in, oin);
    state.counters["diff_q1_out"] = rel(out, oout);
    state.counters["diff_q3"] = rel(tgt, otgt);
    state.counters["diff_q2"] = rel(ovl, oovl);
    state.counters["q2_share"] = oovl / std::max(oin + oout, 1e-30);
}

}  // namespace

BENCHMARK(BM_Voxelize)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Fidelity)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Label)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Q123_Exact)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LabelAndQ123_Exact)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Q123_BBox)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Q123_OpenVdbCsg)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Q123_OpenVdbMask)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
