#include "transformable/ExtractParts.h"

#include "transformable/Error.h"

#include "DistanceTransform.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetRebuild.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

namespace transformable {

struct PartFields {
    std::vector<openvdb::FloatGrid::Ptr> grids;
};

namespace {

openvdb::math::Transform::Ptr latticeTransform(const VoxelLattice& l) {
    auto x = openvdb::math::Transform::createLinearTransform(l.h);
    x->postTranslate(openvdb::Vec3d(l.origin.x, l.origin.y, l.origin.z));
    return x;
}

// Signed distance to the solid's surface, from the occupancies: 0.5 - occupancy, in voxel
// sizes, is a field whose zero level is the surface; OpenVDB rebuilds a distance from it.
openvdb::FloatGrid::Ptr solidDistance(const Solid& s, int band) {
    const VoxelLattice& l = s.lattice;
    const float h = float(l.h);
    auto field = openvdb::FloatGrid::create(0.5f * h);
    field->setTransform(latticeTransform(l));
    auto acc = field->getAccessor();
    for (size_t v = 0; v < s.size(); ++v) {
        const auto c = l.ijk(s.voxel[v]);
        acc.setValue(openvdb::Coord(c[0], c[1], c[2]), (0.5f - float(s.weight[v]) / float(kFullOccupancy)) * h);
    }
    return openvdb::tools::levelSetRebuild(*field, 0.0f, float(band), float(band));
}

// The zero level of a distance grid as one of our meshes (outward, counter-clockwise).
TriangleMesh zeroLevel(const openvdb::FloatGrid& grid) {
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(grid, points, tris, quads, 0.0, 0.0, true);
    TriangleMesh m;
    for (const auto& v : points) m.vertices.emplace_back(v.x(), v.y(), v.z());
    // OpenVDB winds its polygons the other way round from ours (outward, counter-clockwise).
    for (const auto& t : tris) m.triangles.push_back({t[0], t[2], t[1]});
    for (const auto& q : quads) {
        m.triangles.push_back({q[0], q[2], q[1]});
        m.triangles.push_back({q[0], q[3], q[2]});
    }
    if (diagnose(m).signedVolume < 0)
        for (auto& t : m.triangles) std::swap(t[1], t[2]);
    return m;
}

openvdb::BoolGrid::Ptr interiorMask(const Solid& s) {
    const VoxelLattice& l = s.lattice;
    auto mask = openvdb::BoolGrid::create(false);
    mask->setTransform(latticeTransform(l));
    mask->setGridClass(openvdb::GRID_UNKNOWN);
    auto acc = mask->getAccessor();
    for (size_t v = 0; v < s.size(); ++v) {
        if (s.weight[v] < (kFullOccupancy + 1) / 2) continue;
        const auto c = l.ijk(s.voxel[v]);
        acc.setValueOn(openvdb::Coord(c[0], c[1], c[2]), true);
    }
    openvdb::tools::prune(mask->tree());  // uniform, fully active nodes become tiles
    return mask;
}

}  // namespace

SolidGridStats solidGridStats(const Solid& s) {
    openvdb::initialize();
    SolidGridStats r;
    r.levelSetActiveVoxels = size_t(solidDistance(s, 3)->activeVoxelCount());
    const auto mask = interiorMask(s);
    r.interiorActiveVoxels = size_t(mask->activeVoxelCount());
    r.interiorLeafVoxels = size_t(mask->tree().activeLeafVoxelCount());
    r.interiorTiles = size_t(mask->tree().activeTileCount());
    return r;
}

TriangleMesh solidSurface(const Solid& s) {
    openvdb::initialize();
    if (s.size() == 0) return {};
    return zeroLevel(*solidDistance(s, 3));
}

PartExtraction extractParts(const Solid& s, const Labeling& lab, const ExtractOptions& o) {
    return extractParts(s, lab, nullptr, o);
}

namespace {

// A box of lattice voxels, bounds included.
struct VoxelBox {
    int i0, j0, k0, i1, j1, k1;
};

// The voxels of box b, wider by pad voxels, within lattice l.
VoxelBox paddedBox(const VoxelLattice& l, const Box3& b, int pad) {
    const double h = l.h;
    VoxelBox r;
    r.i0 = std::max(0, int(std::floor((b.min.x - l.origin.x) / h)) - pad);
    r.j0 = std::max(0, int(std::floor((b.min.y - l.origin.y) / h)) - pad);
    r.k0 = std::max(0, int(std::floor((b.min.z - l.origin.z) / h)) - pad);
    r.i1 = std::min(l.nx - 1, int(std::ceil((b.max.x - l.origin.x) / h)) + pad);
    r.j1 = std::min(l.ny - 1, int(std::ceil((b.max.y - l.origin.y) / h)) + pad);
    r.k1 = std::min(l.nz - 1, int(std::ceil((b.max.z - l.origin.z) / h)) + pad);
    return r;
}

// Voronoi labels: part p's field over box from the solid's distance and the exact bisector
// planes of the sites (segments: half the difference of the distances), pulled back by kerf/2.
void cutAtBisectors(openvdb::FloatGrid& grid, const openvdb::FloatGrid& solid, const Solid& s, const Labeling& lab,
                    const std::vector<Site>& sites, size_t p, const VoxelBox& box, const ExtractOptions& o, float background) {
    const VoxelLattice& l = s.lattice;
    const size_t n = lab.labels();
    const double h = l.h;
    auto in = solid.getConstAccessor();
    auto acc = grid.getAccessor();
    const Site& me = sites[p];
    const double halfKerf = 0.5 * o.kerfVoxels * h;
    const bool point = me.a == me.b;
    for (int k = box.k0; k <= box.k1; ++k)
        for (int j = box.j0; j <= box.j1; ++j)
            for (int i = box.i0; i <= box.i1; ++i) {
                const Vec3 x = l.centre(i, j, k);
                float d = in.getValue(openvdb::Coord(i, j, k));
                // Distance past the bisector towards each other site.
                for (size_t q = 0; q < n && d < background; ++q) {
                    if (q == p || lab.weight[q] == 0) continue;
                    const Site& other = sites[q];
                    double cut;
                    if (point && other.a == other.b) {
                        const Vec3 e = other.a - me.a;
                        const double len = glm::length(e);
                        if (len <= 0.0) continue;
                        cut = (glm::dot(x - me.a, x - me.a) - glm::dot(x - other.a, x - other.a)) / (2.0 * len);
                    } else {
                        auto dist = [&](const Site& st) {
                            const Vec3 dd = st.b - st.a;
                            const double L2 = glm::dot(dd, dd);
                            const double t = L2 > 0 ? std::clamp(glm::dot(x - st.a, dd) / L2, 0.0, 1.0) : 0.0;
                            return glm::length(x - st.a - t * dd);
                        };
                        cut = 0.5 * (dist(me) - dist(other));
                    }
                    d = std::max(d, float(cut + halfKerf));
                }
                if (d < background) acc.setValue(openvdb::Coord(i, j, k), std::max(d, -background));
            }
}

// Any labels: part p's field over box from the solid's distance, cut kerf/2 short of the
// faces between its voxels and the other parts' (exact distances on the box).
void cutAtLabels(openvdb::FloatGrid& grid, const openvdb::FloatGrid& solid, const Solid& s, const Labeling& lab, size_t p,
                 const VoxelBox& box, const ExtractOptions& o, float background) {
    const VoxelLattice& l = s.lattice;
    const double h = l.h;
    const int i0 = box.i0, j0 = box.j0, k0 = box.k0, i1 = box.i1, j1 = box.j1, k1 = box.k1;
    const int bx = i1 - i0 + 1, by = j1 - j0 + 1, bz = k1 - k0 + 1;
    std::vector<float> other(size_t(bx) * size_t(by) * size_t(bz), internal::kFarSquared), own(other);
    const uint16_t me = uint16_t(p + 1);
    for (int k = k0; k <= k1; ++k)
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) {
                const uint16_t m = lab.dense[l.index(i, j, k)];
                const size_t at = (size_t(k - k0) * size_t(by) + size_t(j - j0)) * size_t(bx) + size_t(i - i0);
                if (m && m != me) other[at] = 0.0f;
                if (m == me) own[at] = 0.0f;
            }
    internal::squaredDistanceTransform(other, bx, by, bz);
    internal::squaredDistanceTransform(own, bx, by, bz);
    auto in = solid.getConstAccessor();
    auto acc = grid.getAccessor();
    // Two neighbouring voxels of different parts are one voxel apart; each part's surface
    // is pulled back by kerf/2 from the face between them (decision 8).
    // (A hair inside, so that no lattice point lies exactly on the zero level.)
    const double cutAt = (0.5 + 0.5 * o.kerfVoxels - 1e-3) * h;
    for (int k = k0; k <= k1; ++k)
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) {
                float d = in.getValue(openvdb::Coord(i, j, k));
                if (d >= background) continue;
                const size_t at = (size_t(k - k0) * size_t(by) + size_t(j - j0)) * size_t(bx) + size_t(i - i0);
                const float sq = other[at];
                if (sq < internal::kFarSquared) d = std::max(d, float(cutAt - std::sqrt(double(sq)) * h));
                // Never past the faces of the part's own voxels (where the solid's distance,
                // rebuilt from thin, open or nested shells, may claim empty space: a hollow
                // part's shell would otherwise grow half a voxel into its hollow).
                d = std::max(d, float((std::sqrt(double(std::min(own[at], 1e6f))) - 0.5) * h));
                if (d < background) acc.setValue(openvdb::Coord(i, j, k), std::max(d, -background));
            }
}

// The outer faces of part p's voxels: two triangles for each face that no voxel of the part
// shares, counter-clockwise seen from outside, the corners shared.
TriangleMesh voxelFaces(const Labeling& lab, const VoxelLattice& l, size_t p, const VoxelBox& box) {
    const uint16_t me = uint16_t(p + 1);
    auto own = [&](int i, int j, int k) {
        return i >= 0 && j >= 0 && k >= 0 && i < l.nx && j < l.ny && k < l.nz && lab.dense[l.index(i, j, k)] == me;
    };
    TriangleMesh m;
    std::map<std::array<int, 3>, uint32_t> corners;  // corner (2i + 1, ...) -> vertex
    auto corner = [&](const std::array<int, 3>& c) {
        const auto [it, added] = corners.emplace(c, uint32_t(m.vertices.size()));
        if (added) m.vertices.push_back(l.origin + 0.5 * l.h * Vec3(c[0] - 1, c[1] - 1, c[2] - 1));
        return it->second;
    };
    static const int sq[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
    for (int k = box.k0; k <= box.k1; ++k)
        for (int j = box.j0; j <= box.j1; ++j)
            for (int i = box.i0; i <= box.i1; ++i) {
                if (!own(i, j, k)) continue;
                const int at[3] = {i, j, k};
                for (int a = 0; a < 3; ++a)
                    for (int side = -1; side <= 1; side += 2) {
                        int n[3] = {i, j, k};
                        n[a] += side;
                        if (own(n[0], n[1], n[2])) continue;
                        const int b = (a + 1) % 3, c = (a + 2) % 3;
                        uint32_t q[4];
                        for (int r = 0; r < 4; ++r) {
                            std::array<int, 3> x;
                            x[size_t(a)] = 2 * at[a] + 1 + side;
                            x[size_t(b)] = 2 * at[b] + 1 + sq[r][0];
                            x[size_t(c)] = 2 * at[c] + 1 + sq[r][1];
                            q[r] = corner(x);
                        }
                        if (side > 0) {
                            m.triangles.push_back({q[0], q[1], q[2]});
                            m.triangles.push_back({q[0], q[2], q[3]});
                        } else {
                            m.triangles.push_back({q[0], q[2], q[1]});
                            m.triangles.push_back({q[0], q[3], q[2]});
                        }
                    }
            }
    return m;
}

// Part p's field for its voxels' cubes (the mesh is voxelFaces): -h/2 at their centres, +h/2
// at the centres of the voxels around them, so that the zero level passes half way between.
void voxelCubes(openvdb::FloatGrid& grid, const Labeling& lab, const VoxelLattice& l, size_t p, const VoxelBox& box,
                float background) {
    const uint16_t me = uint16_t(p + 1);
    const float half = float(0.5 * l.h);
    auto acc = grid.getAccessor();
    for (int k = box.k0; k <= box.k1; ++k)
        for (int j = box.j0; j <= box.j1; ++j)
            for (int i = box.i0; i <= box.i1; ++i) {
                if (lab.dense[l.index(i, j, k)] != me) continue;
                for (int dk = -1; dk <= 1; ++dk)
                    for (int dj = -1; dj <= 1; ++dj)
                        for (int di = -1; di <= 1; ++di) {
                            const openvdb::Coord c(i + di, j + dj, k + dk);
                            if (acc.getValue(c) >= background) acc.setValue(c, half);
                        }
            }
    for (int k = box.k0; k <= box.k1; ++k)
        for (int j = box.j0; j <= box.j1; ++j)
            for (int i = box.i0; i <= box.i1; ++i)
                if (lab.dense[l.index(i, j, k)] == me) acc.setValue(openvdb::Coord(i, j, k), -half);
}

}  // namespace

PartExtraction extractParts(const Solid& s, const Labeling& lab, const std::vector<Site>* sites, const ExtractOptions& o) {
    if (sites && sites->size() != lab.labels()) throw std::invalid_argument("extractParts: one site per part");
    openvdb::initialize();
    const size_t n = lab.labels();
    const VoxelLattice& l = s.lattice;
    const double h = l.h;
    const float background = float(o.bandVoxels * h);
    const openvdb::FloatGrid::Ptr solid = solidDistance(s, o.bandVoxels);

    auto fields = std::make_shared<PartFields>();
    fields->grids.resize(n);
    PartExtraction out;
    out.meshes.resize(n);
    tbb::parallel_for(size_t(0), n, [&](size_t p) {
        auto grid = openvdb::FloatGrid::create(background);
        grid->setTransform(latticeTransform(l));
        grid->setGridClass(openvdb::GRID_LEVEL_SET);
        fields->grids[p] = grid;
        if (lab.weight[p] == 0) return;
        // Every voxel of the part's box, wider by the band: the distance to the other parts'
        // voxels there (exact, on the box) places the cuts.
        const int pad = sites ? 2 : o.bandVoxels + 2;
        const VoxelBox box = paddedBox(l, lab.bounds[p], pad);
        if (sites) cutAtBisectors(*grid, *solid, s, lab, *sites, p, box, o, background);
        else cutAtLabels(*grid, *solid, s, lab, p, box, o, background);
        out.meshes[p] = zeroLevel(*grid);
        if (signedVolume(out.meshes[p]) < 0.05 * l.voxelVolume()) {
            // A part thinner than the kerf everywhere, or a voxel the solid's surface passes
            // by (a few partial voxels between others), would vanish or be a sliver of no
            // volume: it is meshed as its voxels' cubes instead, touching its neighbours.
            const VoxelBox cubes = paddedBox(l, lab.bounds[p], 1);
            grid->clear();
            voxelCubes(*grid, lab, l, p, cubes, background);
            out.meshes[p] = voxelFaces(lab, l, p, cubes);
        }
    });
    out.fields = fields;
    return out;
}

namespace io {

void writeSolidVdb(const std::string& path, const Solid& solid, const std::string& name,
                   const std::vector<std::pair<std::string, std::string>>& metadata) {
    openvdb::initialize();
    auto ls = solidDistance(solid, 3);
    ls->setName(name + "_level_set");
    ls->setGridClass(openvdb::GRID_LEVEL_SET);
    auto mask = interiorMask(solid);
    mask->setName(name + "_interior");
    openvdb::MetaMap meta;
    for (const auto& kv : metadata) meta.insertMeta(kv.first, openvdb::StringMetadata(kv.second));
    try {
        openvdb::io::File file(path);
        file.write({ls, mask}, meta);
        file.close();
    } catch (const openvdb::Exception& e) {
        throw RuntimeFailure(path, std::string("cannot write VDB: ") + e.what());
    }
}

void writePartsVdb(const std::string& path, const PartExtraction& parts, const std::vector<std::string>& names,
                   const std::vector<std::pair<std::string, std::string>>& metadata) {
    openvdb::initialize();
    openvdb::GridPtrVec grids;
    for (size_t i = 0; i < parts.fields->grids.size(); ++i) {
        openvdb::FloatGrid::Ptr g = parts.fields->grids[i]->deepCopy();
        g->setName(i < names.size() ? names[i] : "part" + std::to_string(i));
        grids.push_back(g);
    }
    openvdb::MetaMap meta;
    for (const auto& kv : metadata) meta.insertMeta(kv.first, openvdb::StringMetadata(kv.second));
    try {
        openvdb::io::File file(path);
        file.write(grids, meta);
        file.close();
    } catch (const openvdb::Exception& e) {
        throw RuntimeFailure(path, std::string("cannot write VDB: ") + e.what());
    }
}

}  // namespace io

}  // namespace transformable
