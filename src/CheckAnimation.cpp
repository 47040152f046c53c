#include "transformable/CheckAnimation.h"

#include "transformable/Error.h"

#include <cmath>
#include <stdexcept>

namespace transformable {

namespace {

RigidTransform blend(const RigidTransform& a, const RigidTransform& b, const Vec3& pivot, double u) {
    glm::dquat qa = glm::normalize(glm::quat_cast(a.rotation)), qb = glm::normalize(glm::quat_cast(b.rotation));
    if (glm::dot(qa, qb) < 0) qb = -qb;
    const glm::dquat q = glm::normalize(glm::slerp(qa, qb, u));
    const Vec3 o = (1 - u) * a.apply(pivot) + u * b.apply(pivot);
    RigidTransform r;
    r.rotation = glm::mat3_cast(q);
    r.translation = o - r.rotation * pivot;
    return r;
}

}  // namespace

std::vector<RigidTransform> sampleAnimation(const std::vector<double>& times,
                                            const std::vector<std::vector<RigidTransform>>& poses,
                                            const std::vector<Vec3>& pivots, double t) {
    if (times.empty()) throw std::invalid_argument("sampleAnimation: no keyframes");
    size_t k = 0;
    while (k + 1 < times.size() && times[k + 1] < t) ++k;
    if (k + 1 >= times.size() || t <= times.front()) return t <= times.front() ? poses.front() : poses.back();
    const double u = std::clamp((t - times[k]) / std::max(1e-12, times[k + 1] - times[k]), 0.0, 1.0);
    std::vector<RigidTransform> p(pivots.size());
    for (size_t i = 0; i < pivots.size(); ++i) p[i] = blend(poses[k][i], poses[k + 1][i], pivots[i], u);
    return p;
}

CheckSolids voxelizeParts(const std::vector<TriangleMesh>& meshes, const VoxelLattice& lattice, bool hollow,
                          const std::vector<std::string>& names) {
    if (names.size() != meshes.size()) throw std::invalid_argument("voxelizeParts: one name per mesh");
    CheckSolids r;
    for (size_t i = 0; i < meshes.size(); ++i) {
        VoxelizeOptions o;
        o.voxelSize = lattice.h;
        o.alignToGiven = true;
        o.alignTo = lattice.origin;
        if (hollow) o.insideTest = InsideTest::ParityVote;
        try {
            r.solids.push_back(voxelize(meshes[i], o, names[i]).solid);
        } catch (const InputError& e) {
            // A sliver thinner than a voxel is below what the probes resolve; any other problem
            // with the part is bad input.
            if (std::string(e.what()).find("encloses no volume") == std::string::npos) throw;
            Solid empty;
            empty.lattice.h = lattice.h;
            r.solids.push_back(empty);
            r.thin.push_back(int(i));
        }
    }
    return r;
}

std::unique_ptr<CollisionChecker> makeCheckChecker(const Solid& source, const Labeling& labeling) {
    return makeSeparationChecker(partSolids(source, labeling));
}

std::unique_ptr<CollisionChecker> makeCheckChecker(const std::vector<Solid>& parts) {
    return makeSeparationChecker(parts);
}

std::vector<double> checkSampleTimes(const std::vector<double>& times, int factor) {
    if (factor < 1) throw std::invalid_argument("the check's resample factor must be at least 1");
    std::vector<double> samples;
    if (times.empty()) return samples;
    for (size_t k = 0; k + 1 < times.size(); ++k)
        for (int f = 0; f < factor; ++f) samples.push_back(times[k] + (times[k + 1] - times[k]) * f / factor);
    samples.push_back(times.back());
    return samples;
}

CheckResult checkAnimation(const std::vector<double>& times, const std::vector<std::vector<RigidTransform>>& poses,
                           const std::vector<Vec3>& pivots, const std::vector<std::pair<double, double>>& segments,
                           const CollisionChecker& checker, int factor) {
    const std::vector<double> samples = checkSampleTimes(times, factor);
    CheckResult r;
    // Keyframe times read back from glTF are floats: a move's end is matched within 1e-4 s.
    auto atMoveEnd = [&](double t) {
        for (const auto& seg : segments)
            if (std::abs(t - seg.first) <= 1e-4 || std::abs(t - seg.second) <= 1e-4) return true;
        return segments.empty();
    };
    for (double t : samples) {
        ++r.framesChecked;
        const auto hits = collidingPairs(checker, sampleAnimation(times, poses, pivots, t));
        if (hits.empty()) continue;
        const bool end = atMoveEnd(t);
        for (const auto& pr : hits) {
            ++r.collisions;
            ++(end ? r.endCollisions : r.inPathCollisions);
            if (r.first.size() < 10) r.first.push_back({t, pr});
        }
    }
    r.collisionFree = r.collisions == 0;
    return r;
}

DesignCheck checkDesign(const std::vector<TriangleMesh>& meshes, const VoxelLattice& lattice, bool hollow,
                        const std::vector<std::string>& names, const std::vector<double>& times,
                        const std::vector<std::vector<RigidTransform>>& poses, const std::vector<Vec3>& pivots,
                        const std::vector<std::pair<double, double>>& segments) {
    DesignCheck d;
    d.parts = voxelizeParts(meshes, lattice, hollow, names);
    const auto checker = makeCheckChecker(d.parts.solids);
    d.check = checkAnimation(times, poses, pivots, segments, *checker);
    if (!poses.empty()) d.endPose = measurePoseOverlap(d.parts.solids, poses.back());
    return d;
}

}  // namespace transformable
