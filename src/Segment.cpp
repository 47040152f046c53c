#include "transformable/Segment.h"

#include "transformable/BoneTransform.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace transformable {

const char* toString(SegmentStatus s) {
    switch (s) {
        case SegmentStatus::EnergyThreshold: return "energy_threshold";
        case SegmentStatus::Stale: return "stale";
        case SegmentStatus::TimeLimit: return "time_limit";
        case SegmentStatus::Cancelled: return "cancelled";
        default: return "max_iterations";
    }
}

namespace internal {

double nextTemperature(double t, bool newMinimum, long long imax) {
    t -= 7.0 / double(imax);
    if (newMinimum) t += 70.0 / double(imax);
    return std::max(t, 0.0);
}

double acceptanceProbability(double e, double emin, double t) {
    const double delta = std::min((e - emin) / std::max(std::abs(emin), 1e-12), 1.0);
    if (delta < 0.0) return 1.0;
    if (t <= 0.0) return 0.0;
    return std::exp(-delta / t);
}

double uniform01(uint64_t draw) { return double(draw >> 11) * (1.0 / 9007199254740992.0); }

}  // namespace internal

namespace {

struct Engine {
    std::mt19937_64 rng;
    explicit Engine(uint64_t seed) : rng(seed) {}
    double uniform() { return internal::uniform01(rng()); }
    // A point uniformly in the unit ball (rejection sampling: the same draws on any machine).
    Vec3 ball() {
        for (;;) {
            const Vec3 p(2 * uniform() - 1, 2 * uniform() - 1, 2 * uniform() - 1);
            if (glm::dot(p, p) <= 1.0) return p;
        }
    }
};

// Joint groups of S: a central joint, or a left joint with its mirror.
std::vector<int> groupsOf(const Skeleton& s) {
    std::vector<int> g;
    for (size_t i = 0; i < s.joints.size(); ++i)
        if (s.joints[i].symmetry != Symmetry::Right) g.push_back(int(i));
    return g;
}

Vec3 clampTo(const Box3& b, const Vec3& p) { return glm::clamp(p, b.min, b.max); }

// Moves one joint group; returns false when the move would shorten a bone below minLength.
bool move(Skeleton& s, int joint, const Vec3& offset, const Plane& plane, const Box3& box, double minLength) {
    std::vector<double> before(s.bones.size());
    for (size_t b = 0; b < s.bones.size(); ++b) before[b] = s.boneLength(int(b));
    Joint& j = s.joints[size_t(joint)];
    if (j.symmetry == Symmetry::Central) {
        const Vec3 inPlane = offset - plane.signedDistance(plane.point + offset) * plane.normal;
        j.position = plane.project(clampTo(box, j.position + inPlane));
    } else {
        Joint& m = s.joints[size_t(j.mirror)];
        j.position = clampTo(box, j.position + offset);
        m.position = plane.mirror(j.position);
        if (!box.contains(m.position)) {
            m.position = clampTo(box, m.position);
            j.position = plane.mirror(m.position);
        }
    }
    for (size_t b = 0; b < s.bones.size(); ++b) {
        const double after = s.boneLength(int(b));
        if (after < minLength && after < before[b]) return false;
    }
    return true;
}

// Paper 5.2: the source's bounding box cut into regular blocks, as many as there are real
// bones, shaped as close to cubes as the box allows; each bone takes the nearest free block
// (by block centre and bone centre of S0), nearest pairs first.
void naiveLabeling(const Solid& source, const Skeleton& s, const std::vector<int>& bones, const Box3& box, Labeling& out) {
    const size_t n = bones.size();
    const Vec3 size = box.size();
    int g[3] = {1, 1, int(n)};
    double bestAspect = 1e300;
    for (int a = 1; a <= int(n); ++a)
        for (int b = 1; a * b <= int(n); ++b) {
            if (int(n) % (a * b) != 0) continue;
            const int c = int(n) / (a * b);
            const double e[3] = {size.x / a, size.y / b, size.z / c};
            const double aspect = std::max({e[0], e[1], e[2]}) / std::max(1e-300, std::min({e[0], e[1], e[2]}));
            if (aspect < bestAspect) {
                bestAspect = aspect;
                g[0] = a;
                g[1] = b;
                g[2] = c;
            }
        }
    std::vector<Vec3> boneCentre, blockCentre;
    for (int b : bones)
        boneCentre.push_back(0.5 * (s.joints[size_t(s.bones[size_t(b)].from)].position + s.joints[size_t(s.bones[size_t(b)].to)].position));
    for (int k = 0; k < g[2]; ++k)
        for (int j = 0; j < g[1]; ++j)
            for (int i = 0; i < g[0]; ++i)
                blockCentre.push_back(box.min + size * Vec3((i + 0.5) / g[0], (j + 0.5) / g[1], (k + 0.5) / g[2]));
    struct Candidate {
        double d;
        size_t block, bone;
    };
    std::vector<Candidate> all;
    for (size_t k = 0; k < blockCentre.size(); ++k)
        for (size_t p = 0; p < n; ++p) all.push_back({glm::length(blockCentre[k] - boneCentre[p]), k, p});
    std::stable_sort(all.begin(), all.end(), [](const Candidate& x, const Candidate& y) { return x.d < y.d; });
    std::vector<int> blockBone(blockCentre.size(), -1);
    std::vector<char> boneTaken(n, 0);
    for (const Candidate& c : all) {
        if (blockBone[c.block] >= 0 || boneTaken[c.bone]) continue;
        blockBone[c.block] = int(c.bone);
        boneTaken[c.bone] = 1;
    }
    out.label.resize(source.size());
    out.dense.assign(source.lattice.count(), 0);
    out.weight.assign(n, 0);
    out.bounds.assign(n, Box3());
    const double hh = 0.5 * source.lattice.h;
    for (size_t v = 0; v < source.size(); ++v) {
        const Vec3 p(source.x[v], source.y[v], source.z[v]);
        int idx[3];
        for (int a = 0; a < 3; ++a) idx[a] = std::clamp(int((p[a] - box.min[a]) / size[a] * g[a]), 0, g[a] - 1);
        const uint16_t l = uint16_t(blockBone[size_t((idx[2] * g[1] + idx[1]) * g[0] + idx[0])]);
        out.label[v] = l;
        out.dense[source.voxel[v]] = uint16_t(l + 1);
        out.weight[l] += source.weight[v];
        out.bounds[l].extend(p - Vec3(hh));
        out.bounds[l].extend(p + Vec3(hh));
    }
}

std::vector<RigidTransform> naiveTransforms(const Solid& source, const Labeling& lab, const Skeleton& s, const Skeleton& t,
                                            const std::vector<int>& bones, const Vec3& normal) {
    const size_t n = bones.size();
    std::vector<Vec3> sum(n, Vec3(0.0));
    std::vector<double> weight(n, 0.0);
    for (size_t v = 0; v < source.size(); ++v) {
        sum[lab.label[v]] += double(source.weight[v]) * Vec3(source.x[v], source.y[v], source.z[v]);
        weight[lab.label[v]] += source.weight[v];
    }
    std::vector<RigidTransform> r;
    for (size_t i = 0; i < n; ++i) {
        const Bone& b = s.bones[size_t(bones[i])];
        const Vec3 a = s.joints[size_t(b.from)].position, c = s.joints[size_t(b.to)].position;
        const Vec3 centre = weight[i] > 0 ? sum[i] / weight[i] : 0.5 * (a + c);
        const Bone& bt = t.bones[size_t(bones[i])];
        r.push_back(boneTransform(centre - 0.5 * (c - a), centre + 0.5 * (c - a), t.joints[size_t(bt.from)].position,
                                  t.joints[size_t(bt.to)].position, normal));
    }
    return r;
}

}  // namespace

SegmentResult segment(const SegmentInput& in, const SegmentOptions& o) {
    if (!in.source) throw std::invalid_argument("segment: no source solid");
    if (o.maxIterations < 1) throw std::invalid_argument("segment: maxIterations must be positive");
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    Objective objective(*in.source, in.target, in.target_skeleton, in.plane, in.ds, o.objective);
    SegmentResult r;
    r.bones = objective.bones();

    Skeleton current = in.embedded;
    ObjectiveTerms currentTerms = objective.evaluate(current);
    double energy = currentTerms.total();
    r.initialEnergy = energy;
    r.history.push_back(EnergyRow{0, energy, energy, o.startTemperature, true, energy});
    Skeleton best = current;
    ObjectiveTerms bestTerms = currentTerms;
    double emin = energy;

    if (o.method == SegmentMethod::Naive) {
        naiveLabeling(*in.source, current, r.bones, in.sourceBounds, r.labeling);
        // The skeleton is stretched to the pieces: each bone keeps its direction and length
        // but is centred on its piece, so the piece lands on the target bone's centre.
        r.transforms = naiveTransforms(*in.source, r.labeling, current, in.target_skeleton, r.bones, in.plane.normal);
        bestTerms = objective.evaluate(current, r.labeling, &r.transforms);
        r.initialEnergy = bestTerms.total();
        r.history.front().energy = r.history.front().best = r.history.front().candidate = r.initialEnergy;
    } else {
        Engine engine(o.seed);
        const std::vector<int> groups = groupsOf(current);
        const double minLength = 2.0 * in.source->lattice.h;
        double temperature = o.startTemperature;
        long long stale = 0;
        const long long staleLimit = std::max<long long>(1, o.maxIterations / 10);
        r.status = SegmentStatus::MaxIterations;
        for (long long it = 1; it <= o.maxIterations; ++it) {
            if (emin < o.energyThreshold) {
                r.status = SegmentStatus::EnergyThreshold;
                break;
            }
            // The move radius shrinks linearly to a tenth over the run.
            const double radius = o.moveRadius * in.ds * (1.0 - 0.9 * double(it - 1) / double(o.maxIterations));
            Skeleton candidate = current;
            const int g = groups[size_t(engine.uniform() * double(groups.size())) % groups.size()];
            const Vec3 offset = radius * engine.ball();
            const double u = engine.uniform();  // drawn every iteration, so the sequence never depends on the path
            bool accepted = false, newMinimum = false;
            double e = std::numeric_limits<double>::quiet_NaN();
            if (move(candidate, g, offset, in.plane, in.sourceBounds, minLength)) {
                const ObjectiveTerms terms = objective.evaluate(candidate);
                e = terms.total();
                if (u < internal::acceptanceProbability(e, emin, temperature)) {
                    accepted = true;
                    objective.accept();
                    current = candidate;
                    currentTerms = terms;
                    energy = e;
                }
                if (e < emin) {
                    newMinimum = true;
                    emin = e;
                    best = candidate;
                    bestTerms = terms;
                }
            }
            temperature = internal::nextTemperature(temperature, newMinimum, o.maxIterations);
            stale = newMinimum ? 0 : stale + 1;
            r.history.push_back(EnergyRow{it, energy, emin, temperature, accepted, e});
            r.iterations = it;
            if (stale >= staleLimit) {
                r.status = SegmentStatus::Stale;
                break;
            }
            if (o.progress) {
                SegmentProgress p{it, o.maxIterations, energy, emin, temperature, elapsed()};
                if (!o.progress(p)) {
                    r.status = SegmentStatus::Cancelled;
                    break;
                }
            }
            if (o.timeLimitSeconds > 0 && elapsed() > o.timeLimitSeconds) {
                r.status = SegmentStatus::TimeLimit;
                break;
            }
        }
        // The best state's labeling, from scratch: equal to what evaluate(best) would leave
        // (the incremental state is exact), without journaling a move back across the run.
        r.labeling = objective.takeLabeling(best);
    }
    r.skeleton = best;
    r.terms = bestTerms;
    if (o.method != SegmentMethod::Naive) r.transforms = partTransforms(r.skeleton, in.target_skeleton, in.plane.normal);
    r.seconds = elapsed();
    r.secondsPerIteration = r.iterations > 0 ? r.seconds / double(r.iterations) : 0.0;
    r.quality = measureQuality(*in.source, r.labeling, r.transforms, in.target);
    return r;
}

}  // namespace transformable
