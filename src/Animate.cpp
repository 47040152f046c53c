#include "transformable/Animate.h"

#include <tbb/parallel_for.h>

#include <atomic>
#include <chrono>
#include <deque>
#include <cmath>
#include <set>
#include <stdexcept>

namespace transformable {

namespace {

double angleBetween(const glm::dquat& a, const glm::dquat& b) {
    return 2.0 * std::acos(std::min(1.0, std::abs(glm::dot(a, b))));
}

}  // namespace

Animation animate(const KinematicTree& tree, const CollisionChecker& checker, const Solid& source,
                  const Labeling& labeling, const AnimateOptions& o) {
    using clock = std::chrono::steady_clock;
    Animation anim;
    const size_t nParts = tree.parts.size();
    const int nGroups = int(tree.groups.size());

    const auto t1 = clock::now();
    anim.level1 = planOrder(nGroups, [&](unsigned long long bits) { return selfCollisionCost(source, labeling, tree, bits); });
    anim.level1Seconds = std::chrono::duration<double>(clock::now() - t1).count();

    const Vec3 n = glm::normalize(o.sagittalNormal);
    const glm::dmat3 M = glm::dmat3(1.0) - 2.0 * glm::outerProduct(n, n);
    // Parts that move when a part's joint moves: the part and its descendants.
    std::vector<std::vector<char>> carried(nParts, std::vector<char>(nParts, 0));
    for (size_t p = 0; p < nParts; ++p)
        for (size_t q = 0; q < nParts; ++q)
            for (int a = int(q); a >= 0; a = tree.parts[size_t(a)].parent)
                if (a == int(p)) carried[p][q] = 1;

    std::vector<JointState> current(nParts);
    for (size_t p = 0; p < nParts; ++p) current[p] = tree.stateFor(int(p), 0.0);
    anim.times.push_back(0.0);
    anim.poses.push_back(tree.forward(current));
    double now = 0.0;
    const auto t2 = clock::now();
    // The level-1 order, except that a group whose plan is not solved while others still wait
    // is tried again after them, once (the parts in its way may have moved off by then).
    // A group whose last plan still fails is split: its parts move one after the other, each
    // planned on its own (mirrored partners that meet at the sagittal plane cannot always
    // pass each other moving together); a split part that fails while other moves wait is
    // tried again after them, once.
    struct Move {
        int group;
        std::vector<int> members;  // the parts that move; the first leads
        bool split;                // one part of a split group
    };
    std::deque<Move> queue;
    for (int g : anim.level1.order) queue.push_back({g, tree.groups[size_t(g)].parts, false});
    std::vector<int> attempts(size_t(nGroups), 0);
    std::vector<char> partDeferred(nParts, 0);
    while (!queue.empty()) {
        const Move move = queue.front();
        queue.pop_front();
        const int g = move.group;
        if (!move.split) ++attempts[size_t(g)];
        if (o.planner.cancelled && o.planner.cancelled()) {
            anim.cancelled = true;
            break;
        }
        GroupMotion gm;
        gm.group = g;
        gm.name = tree.groups[size_t(g)].name;
        if (move.split) gm.part = move.members.front();
        gm.start = now;
        const std::vector<int>& members = move.members;
        const int leader = members.front();
        JointProblem problem;
        problem.start = tree.stateFor(leader, 0.0);
        problem.goal = tree.stateFor(leader, 1.0);
        problem.maxLength = tree.parts[size_t(leader)].targetLength;
        problem.epsRotation = o.epsRotationDeg * std::acos(-1.0) / 180.0;
        problem.epsLength = std::max(o.epsLength * o.ds, 1e-9);
        // Checked states at most two voxels apart for a part reaching Ds/2 from its joint: the
        // deepest penetration missed between them is about a voxel, which `check` tolerates.
        problem.checkRotation = std::max(1e-4, 4.0 * o.voxelSize / o.ds);
        problem.checkLength = std::max(1e-6, o.voxelSize);
        const double whole = stateDistance(problem.start, problem.goal, problem);
        // Every part's state when the leader is at x.
        auto statesAt = [&](const JointState& x) {
            std::vector<JointState> st = current;
            const double s = whole > 0 ? std::clamp(1.0 - stateDistance(x, problem.goal, problem) / whole, 0.0, 1.0) : 1.0;
            for (int p : members) {
                if (p == leader) {
                    st[size_t(p)] = x;
                } else if (tree.parts[size_t(p)].mirror == leader) {
                    JointState m;
                    m.rotation = glm::normalize(glm::quat_cast(M * glm::mat3_cast(x.rotation) * M));
                    m.length = x.length;
                    st[size_t(p)] = m;
                } else {
                    st[size_t(p)] = tree.stateFor(p, s);
                }
            }
            return st;
        };
        std::vector<char> moving(nParts, 0);
        for (int p : members)
            for (size_t q = 0; q < nParts; ++q) moving[q] = moving[q] || carried[size_t(p)][q];
        // Unavoidable contacts: touching at both ends of this move.
        const auto atStart = collidingPairs(checker, tree.forward(statesAt(problem.start)), &moving);
        const auto atEnd = collidingPairs(checker, tree.forward(statesAt(problem.goal)), &moving);
        std::set<std::pair<int, int>> both, ends(atStart.begin(), atStart.end());
        for (const auto& pr : atEnd) {
            if (ends.count(pr)) both.insert(pr);
            ends.insert(pr);
        }
        gm.unavoidable.assign(both.begin(), both.end());
        gm.endContacts.assign(ends.begin(), ends.end());
        // The pairs to test along the move: one moving part at least, not touching at an end
        // (those cannot be avoided there); tested in parallel, stopping at the first hit.
        // Pairs let off by the planner's checker but not by the check's touching test are
        // tested along the move by the check's own test (AnimateOptions::peeled).
        const bool checkTests = o.peeled && o.touching;
        std::set<std::pair<int, int>> checkEnds;
        if (checkTests) {
            for (const auto& pr : collidingPairs(*o.touching, tree.forward(statesAt(problem.start)), &moving)) checkEnds.insert(pr);
            for (const auto& pr : collidingPairs(*o.touching, tree.forward(statesAt(problem.goal)), &moving)) checkEnds.insert(pr);
        }
        std::vector<std::pair<int, int>> tested;
        std::vector<char> byPeeled;
        for (size_t a = 0; a < nParts; ++a)
            for (size_t b = a + 1; b < nParts; ++b) {
                if (!moving[a] && !moving[b]) continue;
                const std::pair<int, int> pr{int(a), int(b)};
                if (!ends.count(pr)) {
                    tested.push_back(pr);
                    byPeeled.push_back(0);
                } else if (checkTests && !checkEnds.count(pr)) {
                    tested.push_back(pr);
                    byPeeled.push_back(1);
                }
            }
        problem.valid = [&](const JointState& x) {
            const std::vector<RigidTransform> pose = tree.forward(statesAt(x));
            std::atomic<bool> hit{false};
            tbb::parallel_for(size_t(0), tested.size(), [&](size_t k) {
                if (hit.load(std::memory_order_relaxed)) return;
                const auto [a, b] = tested[k];
                const CollisionChecker& c = byPeeled[k] ? *o.peeled : checker;
                if (c.collide(a, pose[size_t(a)], b, pose[size_t(b)])) hit = true;
            });
            return !hit.load();
        };
        PlannerOptions po = o.planner;
        po.seed = (o.planner.seed * 1000003ull + uint64_t(g)) * 7919ull + uint64_t(attempts[size_t(g)] - 1);
        const double left = o.timeLimitSeconds - std::chrono::duration<double>(clock::now() - t2).count();
        JointPlan plan;
        if (o.timeLimitSeconds > 0.0 && left <= 0.0) {
            plan.status = PlanStatus::Timeout;  // the straight move, unchecked
            plan.path = {problem.start, problem.goal};
            anim.timeLimitReached = true;
        } else {
            const bool cut = o.timeLimitSeconds > 0.0 && (po.timeLimitSeconds <= 0.0 || left < po.timeLimitSeconds);
            if (cut) po.timeLimitSeconds = left;
            plan = o.planJointWith ? o.planJointWith(problem, po) : planJoint(problem, po);
            // The clock stopped it, not the expansion budget.
            if (cut && plan.status != PlanStatus::Solved && plan.iterations < po.maxIterations && plan.seconds >= 0.99 * left)
                anim.timeLimitReached = true;
        }
        const bool unsolved = plan.status != PlanStatus::Solved && plan.status != PlanStatus::Timeout;
        if (unsolved && !move.split && !queue.empty() && attempts[size_t(g)] == 1) {
            queue.push_back(move);  // later, from wherever the other groups leave their parts
            anim.deferred.push_back(g);
            continue;
        }
        // A part of a split group that fails while moves still wait is tried again after them, once.
        if (unsolved && move.split && !queue.empty() && !partDeferred[size_t(leader)]) {
            partDeferred[size_t(leader)] = 1;
            queue.push_back(move);
            continue;
        }
        if (unsolved && !move.split && members.size() > 1) {
            for (auto it = members.rbegin(); it != members.rend(); ++it) queue.push_front({g, {*it}, true});
            anim.split.push_back(g);
            continue;
        }
        gm.status = plan.status;
        gm.attempts = attempts[size_t(g)];
        gm.iterations = plan.iterations;
        gm.checks = plan.checks;
        gm.nodes = plan.nodes;
        gm.seconds = plan.seconds;
        gm.waypoints = plan.path.size();
        // Bake: each edge takes as long as its turn or its slide needs.
        std::vector<double> edgeTime;
        double total = 0.0;
        for (size_t i = 0; i + 1 < plan.path.size(); ++i) {
            const double turn = angleBetween(plan.path[i].rotation, plan.path[i + 1].rotation) / o.angularSpeed;
            const double slide = std::abs(plan.path[i + 1].length - plan.path[i].length) / (o.linearSpeed * o.ds);
            edgeTime.push_back(std::max({turn, slide, 1e-6}));
            total += edgeTime.back();
        }
        total = std::max(total, 0.2);
        const int frames = std::max(1, int(std::ceil(total * o.fps)));
        for (int f = 1; f <= frames; ++f) {
            const double t = total * f / frames;
            double acc = 0.0;
            size_t e = 0;
            while (e + 1 < edgeTime.size() && acc + edgeTime[e] < t) acc += edgeTime[e++];
            const JointState x = edgeTime.empty() ? problem.goal
                                                  : interpolate(plan.path[e], plan.path[e + 1], std::clamp((t - acc) / edgeTime[e], 0.0, 1.0));
            anim.times.push_back(now + t);
            anim.poses.push_back(tree.forward(statesAt(f == frames ? problem.goal : x)));
        }
        now += total;
        gm.end = now;
        current = statesAt(problem.goal);
        anim.groups.push_back(gm);
    }
    anim.level2Seconds = std::chrono::duration<double>(clock::now() - t2).count();
    return anim;
}

}  // namespace transformable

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

CheckCheckers makeCheckCheckers(const Solid& source, const Labeling& labeling) {
    return {makeVoxelChecker(source, labeling, kCheckSettings.peeledLayers),
            makeVoxelChecker(source, labeling, kCheckSettings.endLayers)};
}

CheckCheckers makeCheckCheckers(const std::vector<Solid>& parts) {
    return {makeVoxelChecker(parts, kCheckSettings.peeledLayers), makeVoxelChecker(parts, kCheckSettings.endLayers)};
}

CheckResult checkAnimation(const std::vector<double>& times, const std::vector<std::vector<RigidTransform>>& poses,
                           const std::vector<Vec3>& pivots, const std::vector<std::pair<double, double>>& segments,
                           const CheckCheckers& c) {
    return checkAnimation(times, poses, pivots, segments, *c.peeled, kCheckSettings.resampleFactor, c.whole.get());
}

CheckResult checkAnimation(const std::vector<double>& times, const std::vector<std::vector<RigidTransform>>& poses,
                           const std::vector<Vec3>& pivots, const std::vector<std::pair<double, double>>& segments,
                           const CollisionChecker& checker, int factor, const CollisionChecker* endChecker) {
    CheckResult r;
    if (times.empty()) return r;
    auto poseAt = [&](double t) { return sampleAnimation(times, poses, pivots, t); };
    auto pairsAt = [&](double t, const CollisionChecker& c) {
        const auto v = collidingPairs(c, poseAt(t));
        return std::set<std::pair<int, int>>(v.begin(), v.end());
    };
    const CollisionChecker& ends = endChecker ? *endChecker : checker;
    for (const auto& seg : segments) {
        const auto atStart = pairsAt(seg.first, ends), atEnd = pairsAt(seg.second, ends);
        std::vector<double> samples;
        for (size_t k = 0; k + 1 < times.size(); ++k) {
            if (times[k + 1] <= seg.first || times[k] >= seg.second) continue;
            for (int f = 0; f < factor; ++f) {
                const double t = times[k] + (times[k + 1] - times[k]) * f / factor;
                if (t > seg.first && t < seg.second) samples.push_back(t);
            }
        }
        for (double t : samples) {
            ++r.framesChecked;
            for (const auto& pr : pairsAt(t, checker)) {
                if (atStart.count(pr) || atEnd.count(pr)) continue;
                ++r.inPathCollisions;
                if (r.first.size() < 10) r.first.push_back({t, pr});
            }
        }
        r.framesChecked += 2;
    }
    r.collisionFree = r.inPathCollisions == 0;
    return r;
}

}  // namespace transformable
