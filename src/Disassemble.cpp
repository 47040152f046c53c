#include "transformable/Disassemble.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace transformable {

namespace {

std::vector<Vec3> cubeDirections() {
    std::vector<Vec3> d;
    for (int z = -1; z <= 1; ++z)
        for (int y = -1; y <= 1; ++y)
            for (int x = -1; x <= 1; ++x)
                if (x || y || z) d.push_back(glm::normalize(Vec3(x, y, z)));
    return d;
}

// The distances s >= 0 for which box a moved by s d overlaps box b: [s0, s1]; false when none.
bool overlapInterval(const Box3& a, const Box3& b, const Vec3& d, double& s0, double& s1) {
    s0 = 0.0;
    s1 = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
        const double lo = b.min[k] - a.max[k], hi = b.max[k] - a.min[k];  // a + s d meets b where lo <= s d <= hi
        if (std::abs(d[k]) < 1e-12) {
            if (lo > 0.0 || hi < 0.0) return false;
            continue;
        }
        double t0 = lo / d[k], t1 = hi / d[k];
        if (t0 > t1) std::swap(t0, t1);
        s0 = std::max(s0, t0);
        s1 = std::min(s1, t1);
    }
    return s0 <= s1;
}

// The farthest corner of `b` from `c`.
double reach(const Box3& b, const Vec3& c) {
    double r = 0.0;
    for (int k = 0; k < 8; ++k)
        r = std::max(r, glm::length(Vec3(k & 1 ? b.max.x : b.min.x, k & 2 ? b.max.y : b.min.y, k & 4 ? b.max.z : b.min.z) - c));
    return r;
}

}  // namespace

int DisassembleResult::clearWay(int unit, const std::vector<char>& present) const {
    const auto& own = units[size_t(unit)].parts;
    for (size_t w = 0; w < blockers[size_t(unit)].size(); ++w) {
        bool clear = true;
        for (int b : blockers[size_t(unit)][w])
            clear = clear && !present[size_t(b)] && std::find(own.begin(), own.end(), b) == own.end();
        if (clear) return int(w);
    }
    return -1;
}

DisassembleResult disassemble(const CollisionChecker& checker, const std::vector<RigidTransform>& pose,
                              const std::vector<Box3>& partBoxes, const DisassembleOptions& o) {
    const size_t n = pose.size();
    if (partBoxes.size() != n || checker.parts() != n)
        throw std::invalid_argument("disassemble: one transform and box per part of the checker");
    if (!(o.step > 0.0) || !std::isfinite(o.step)) throw std::invalid_argument("disassemble: the step must be positive");
    if (!(o.maxTurnDeg >= 0.0 && o.maxTurnDeg <= 180.0)) throw std::invalid_argument("disassemble: maxTurnDeg from 0 to 180");
    if (!(o.maxDistance >= 0.0) || !std::isfinite(o.maxDistance)) throw std::invalid_argument("disassemble: maxDistance must be 0 or more");
    const auto t0 = std::chrono::steady_clock::now();
    DisassembleResult r;
    r.directions = cubeDirections();
    r.units = o.units;
    if (r.units.empty())
        for (size_t i = 0; i < n; ++i) r.units.push_back({{int(i)}, {}, {}});
    const size_t nu = r.units.size(), nd = r.directions.size();
    if (!o.fixed.empty() && o.fixed.size() != nu) throw std::invalid_argument("disassemble: one fixed flag per unit");
    std::vector<int> unitOf(n, -1);
    bool pivots = true;
    for (size_t u = 0; u < nu; ++u) {
        auto& unit = r.units[u];
        if (unit.reflect.empty()) unit.reflect.assign(unit.parts.size(), glm::dmat3(1.0));
        if (unit.reflect.size() != unit.parts.size() || (!unit.pivot.empty() && unit.pivot.size() != unit.parts.size()))
            throw std::invalid_argument("disassemble: one reflection and pivot per part of a unit");
        pivots = pivots && !unit.pivot.empty();
        for (int p : unit.parts) {
            if (p < 0 || size_t(p) >= n || unitOf[size_t(p)] >= 0)
                throw std::invalid_argument("disassemble: every part in exactly one unit");
            unitOf[size_t(p)] = int(u);
        }
    }
    for (size_t i = 0; i < n; ++i)
        if (unitOf[i] < 0) throw std::invalid_argument("disassemble: every part in exactly one unit");
    r.turns = pivots && o.maxTurnDeg > 0.0;
    const size_t nw = r.turns ? 2 * nd : nd;
    const double maxTurn = o.maxTurnDeg * std::acos(-1.0) / 180.0;
    std::vector<Box3> world(n);
    for (size_t i = 0; i < n; ++i) world[i] = transformedBox(partBoxes[i], pose[i]);
    r.blockers.assign(nu, std::vector<std::vector<int>>(nw));
    std::vector<size_t> queries(nu * nw, 0);
    // Every unit's every way: each of its parts tested against every part outside it, and
    // against the unit's other parts where they move apart or together. A straight way is
    // tested at whole multiples of the step where the boxes meet; a turn at angles whose
    // step moves no point of the part further than the step, wherever its sweep can meet the
    // other part.
    tbb::parallel_for(size_t(0), nu * nw, [&](size_t job) {
        const size_t u = job / nw, w = job % nw;
        const bool turning = w >= nd;
        const Vec3 d = r.directions[w % nd];
        const DisassemblyUnit& unit = r.units[u];
        // Part a of the unit at parameter s of the way (a distance, or an angle).
        auto moved = [&](size_t a, double s) {
            const RigidTransform& t = pose[size_t(unit.parts[a])];
            RigidTransform m = t;
            if (!turning) {
                m.translation += s * (unit.reflect[a] * d);
                return m;
            }
            const glm::dmat3 turn = unit.reflect[a] * glm::mat3_cast(glm::angleAxis(s, d)) * unit.reflect[a];
            const Vec3 c = unit.pivot[a];
            m.rotation = turn * t.rotation;
            m.translation = turn * (t.translation - c) + c;
            return m;
        };
        auto radius = [&](size_t a) { return std::max(o.step, reach(world[size_t(unit.parts[a])], unit.pivot[a])); };
        std::vector<char> hitPart(n, 0);
        for (size_t a = 0; a < unit.parts.size(); ++a) {
            const int i = unit.parts[a];
            if (world[size_t(i)].empty()) continue;
            for (size_t j = 0; j < n; ++j) {
                if (int(j) == i || world[j].empty() || hitPart[j]) continue;
                size_t b = unit.parts.size();  // j's place in the unit, when it moves with it
                if (unitOf[j] == int(u)) {
                    b = size_t(std::find(unit.parts.begin(), unit.parts.end(), int(j)) - unit.parts.begin());
                    if (b < a) continue;  // the pair was tested from its first part
                }
                const bool together = b < unit.parts.size();
                std::vector<double> at;
                if (!turning) {
                    const Vec3 dj = together ? unit.reflect[b] * d : Vec3(0.0);
                    const Vec3 rel = unit.reflect[a] * d - dj;
                    const double speed = glm::length(rel);
                    if (speed < 1e-9) continue;  // they move as one
                    double s0 = 0.0, s1 = 0.0;
                    if (!overlapInterval(world[size_t(i)], world[j], rel / speed, s0, s1)) continue;
                    s0 /= speed;  // distances along the relative way, as steps of the unit's own way
                    s1 /= speed;
                    if (o.maxDistance > 0.0) {
                        if (s0 > o.maxDistance) continue;
                        s1 = std::min(s1, o.maxDistance);
                    }
                    // The steps where the boxes meet; when they meet for less than a step, its middle.
                    const long long first = std::max(1ll, (long long)std::ceil(s0 / o.step));
                    const long long last = (long long)std::floor(s1 / o.step);
                    for (long long m = first; m <= last; ++m) at.push_back(double(m) * o.step);
                    if (at.empty() && s1 > 0.0) at.push_back(0.5 * (s0 + s1));
                } else {
                    double rad = radius(a);
                    if (together) {
                        rad = std::max(rad, radius(b));
                    } else {
                        Box3 sweep;  // the ball the part's turn stays in
                        sweep.extend(unit.pivot[a] - Vec3(rad));
                        sweep.extend(unit.pivot[a] + Vec3(rad));
                        if (!boxesOverlap(sweep, world[j])) continue;
                    }
                    const double dt = o.step / rad;
                    const long long steps = std::max(1ll, (long long)std::ceil(maxTurn / dt));
                    for (long long m = 1; m <= steps; ++m) at.push_back(maxTurn * double(m) / double(steps));
                }
                bool hit = false;
                for (size_t m = 0; m < at.size() && !hit; ++m) {
                    ++queries[job];
                    hit = checker.collide(i, moved(a, at[m]), int(j), together ? moved(b, at[m]) : pose[j]);
                }
                if (hit) hitPart[j] = 1;
            }
        }
        for (size_t j = 0; j < n; ++j)
            if (hitPart[j]) r.blockers[u][w].push_back(int(j));
    });
    for (size_t q : queries) r.queries += q;
    // Take out, pass after pass, the lowest-numbered unit that can leave: leaving only frees
    // the others, so the units left at the end are the same whichever goes first.
    std::vector<char> present(n, 1), gone(nu, 0);
    for (bool progress = true; progress;) {
        progress = false;
        for (size_t u = 0; u < nu; ++u) {
            if (gone[u] || (!o.fixed.empty() && o.fixed[u])) continue;
            const int w = r.clearWay(int(u), present);
            if (w < 0) continue;
            gone[u] = 1;
            for (int p : r.units[u].parts) present[size_t(p)] = 0;
            r.order.push_back(int(u));
            r.way.push_back(w);
            progress = true;
        }
    }
    for (size_t u = 0; u < nu; ++u)
        if (!gone[u] && (o.fixed.empty() || !o.fixed[u])) r.stuck.push_back(int(u));
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
}

DisassembleResult disassembleGroups(const KinematicTree& tree, const CollisionChecker& checker,
                                    const std::vector<Box3>& partBoxes, const Vec3& sagittalNormal,
                                    const DisassembleOptions& options) {
    const Vec3 n = glm::normalize(sagittalNormal);
    const glm::dmat3 mirror = glm::dmat3(1.0) - 2.0 * glm::outerProduct(n, n);
    const std::vector<RigidTransform> pose = tree.pose((1ull << tree.groups.size()) - 1);
    DisassembleOptions o = options;
    o.units.clear();
    o.fixed.clear();
    for (const JointGroup& g : tree.groups) {
        DisassemblyUnit u;
        u.parts = g.parts;
        for (int p : g.parts) {
            const bool partner = p != g.parts.front() && tree.parts[size_t(p)].mirror == g.parts.front();
            u.reflect.push_back(partner ? mirror : glm::dmat3(1.0));
            u.pivot.push_back(pose[size_t(p)].apply(tree.parts[size_t(p)].pivot));
        }
        o.units.push_back(u);
        o.fixed.push_back(std::find(g.parts.begin(), g.parts.end(), tree.basePart) != g.parts.end());
    }
    return disassemble(checker, pose, partBoxes, o);
}

DisassembleResult disassembleParts(const KinematicTree& tree, const CollisionChecker& checker,
                                   const std::vector<Box3>& partBoxes, const DisassembleOptions& options) {
    const std::vector<RigidTransform> rest = tree.pose(0);
    DisassembleOptions o = options;
    o.units.clear();
    o.fixed.clear();
    for (size_t p = 0; p < tree.parts.size(); ++p) {
        o.units.push_back({{int(p)}, {glm::dmat3(1.0)}, {rest[p].apply(tree.parts[p].pivot)}});
        o.fixed.push_back(int(p) == tree.basePart);
    }
    return disassemble(checker, rest, partBoxes, o);
}

}  // namespace transformable
