#include "transformable/Animate.h"

#include "transformable/CheckAnimation.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <cmath>
#include <map>
#include <stdexcept>

namespace transformable {

namespace {

constexpr int kReplans = 3;  // plans again of a solved move that collides between checked states

double angleBetween(const glm::dquat& a, const glm::dquat& b) {
    return 2.0 * std::acos(std::min(1.0, std::abs(glm::dot(a, b))));
}

// A planned move baked into keyframes at `fps`: each edge of the path takes as long as its
// turn or its slide needs; `poseOf` gives every part's world transform for a leader state.
struct Baked {
    std::vector<double> times;  // from the move's start
    std::vector<std::vector<RigidTransform>> poses;
    double total = 0.0;
};

Baked bake(const std::vector<JointState>& path, const JointState& goal, const AnimateOptions& o, double fps,
           const std::function<std::vector<RigidTransform>(const JointState&)>& poseOf) {
    Baked b;
    std::vector<double> edgeTime;
    for (size_t i = 0; i + 1 < path.size(); ++i) {
        const double turn = angleBetween(path[i].rotation, path[i + 1].rotation) / o.angularSpeed;
        const double slide = std::abs(path[i + 1].length - path[i].length) / (o.linearSpeed * o.ds);
        edgeTime.push_back(std::max({turn, slide, 1e-6}));
        b.total += edgeTime.back();
    }
    b.total = std::max(b.total, 0.2);
    const int frames = std::max(1, int(std::ceil(b.total * fps)));
    for (int f = 1; f <= frames; ++f) {
        const double t = b.total * f / frames;
        double acc = 0.0;
        size_t e = 0;
        while (e + 1 < edgeTime.size() && acc + edgeTime[e] < t) acc += edgeTime[e++];
        const JointState x =
            edgeTime.empty() ? goal : interpolate(path[e], path[e + 1], std::clamp((t - acc) / edgeTime[e], 0.0, 1.0));
        b.times.push_back(t);
        b.poses.push_back(poseOf(f == frames ? goal : x));
    }
    return b;
}

// Does a tested pair collide where the check will look: the baked move sampled as a glTF
// player interpolates it, kCheckSettings.resampleFactor times per keyframe interval, from
// the pose it starts in?
bool bakedMoveCollides(const Baked& b, const std::vector<RigidTransform>& startPose, const KinematicTree& tree,
                       const std::vector<std::pair<int, int>>& tested, const CollisionChecker& checker) {
    std::vector<double> times{0.0};
    std::vector<std::vector<RigidTransform>> poses{startPose};
    times.insert(times.end(), b.times.begin(), b.times.end());
    poses.insert(poses.end(), b.poses.begin(), b.poses.end());
    std::vector<Vec3> pivots;
    for (const auto& p : tree.parts) pivots.push_back(p.pivot);
    const int factor = kCheckSettings.resampleFactor;
    std::atomic<bool> hit{false};
    tbb::parallel_for(size_t(0), (times.size() - 1) * size_t(factor), [&](size_t k) {
        if (hit.load(std::memory_order_relaxed)) return;
        const size_t i = k / size_t(factor);
        const double t = times[i] + (times[i + 1] - times[i]) * double(k % size_t(factor) + 1) / factor;
        const std::vector<RigidTransform> pose = sampleAnimation(times, poses, pivots, t);
        for (const auto& [a, c] : tested)
            if (checker.collide(a, pose[size_t(a)], c, pose[size_t(c)])) {
                hit = true;
                return;
            }
    });
    return hit.load();
}

}  // namespace

const char* AllowedContact::reason() const {
    if (atStart && atEnd) return "colliding at both ends of the move";
    return atStart ? "colliding where the move starts" : "colliding where the move ends";
}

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
        bool waited = false;       // it waited once for a later move whose part its goal overlaps
        std::vector<int> merged;   // later groups whose moves joined this one
    };
    std::deque<Move> queue;
    for (int g : anim.level1.order) queue.push_back({g, tree.groups[size_t(g)].parts, false, false, {}});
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
        std::vector<int> named{g};
        for (int m : move.merged)
            if (std::find(named.begin(), named.end(), m) == named.end()) {
                named.push_back(m);
                gm.name += "&" + tree.groups[size_t(m)].name;
            }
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
        // The allowed contacts: pairs colliding at the move's start or end.
        const auto atStart = collidingPairs(checker, tree.forward(statesAt(problem.start)), &moving);
        const auto atEnd = collidingPairs(checker, tree.forward(statesAt(problem.goal)), &moving);
        std::map<std::pair<int, int>, AllowedContact> allowed;
        for (const auto& pr : atStart) allowed[pr] = {pr.first, pr.second, true, false};
        for (const auto& pr : atEnd) {
            auto it = allowed.emplace(pr, AllowedContact{pr.first, pr.second, false, false}).first;
            it->second.atEnd = true;
        }
        // A move whose goal makes a pair overlap that a later move will part (it moves one of
        // them) waits for that move, once; if it is still so blocked, the two moves become one,
        // the later move's parts following at the same fraction of their way (a leg unfolds at
        // hip and knee together). The check allows no overlap between moves either.
        auto blocker = [&]() -> std::deque<Move>::iterator {
            for (auto it = queue.begin(); it != queue.end(); ++it)
                for (const auto& pr : atEnd) {
                    for (int p : it->members)
                        if (carried[size_t(p)][size_t(pr.first)] || carried[size_t(p)][size_t(pr.second)]) return it;
                }
            return queue.end();
        };
        if (const auto it = blocker(); it != queue.end()) {
            Move next = move;
            if (!move.waited) {
                next.waited = true;
                queue.push_back(next);
            } else {
                for (int p : it->members)
                    if (std::find(next.members.begin(), next.members.end(), p) == next.members.end()) next.members.push_back(p);
                next.merged.push_back(it->group);
                queue.erase(it);
                queue.push_front(next);
            }
            if (!move.split) --attempts[size_t(g)];
            continue;
        }
        for (const auto& [pr, c] : allowed) gm.allowedContacts.push_back(c);
        // The pairs to test along the move: one moving part at least, not allowed to touch;
        // tested in parallel, stopping at the first hit.
        std::vector<std::pair<int, int>> tested;
        for (size_t a = 0; a < nParts; ++a)
            for (size_t b = a + 1; b < nParts; ++b)
                if ((moving[a] || moving[b]) && !allowed.count({int(a), int(b)})) tested.emplace_back(int(a), int(b));
        problem.valid = [&](const JointState& x) {
            const std::vector<RigidTransform> pose = tree.forward(statesAt(x));
            std::atomic<bool> hit{false};
            tbb::parallel_for(size_t(0), tested.size(), [&](size_t k) {
                if (hit.load(std::memory_order_relaxed)) return;
                const auto [a, b] = tested[k];
                if (checker.collide(a, pose[size_t(a)], b, pose[size_t(b)])) hit = true;
            });
            return !hit.load();
        };
        const std::vector<RigidTransform> startPose = tree.forward(statesAt(problem.start));
        auto poseOf = [&](const JointState& x) { return tree.forward(statesAt(x)); };
        JointPlan plan;
        Baked baked;
        // A solved path whose baked keyframes collide where the check samples them is baked
        // denser, then planned again with the next seed (kReplans times at most).
        for (int replan = 0; replan <= kReplans; ++replan) {
            PlannerOptions po = o.planner;
            po.seed = (o.planner.seed * 1000003ull + uint64_t(g)) * 7919ull + uint64_t(attempts[size_t(g)] - 1) +
                      104729ull * uint64_t(replan);
            const double left = o.timeLimitSeconds - std::chrono::duration<double>(clock::now() - t2).count();
            if (o.timeLimitSeconds > 0.0 && left <= 0.0) {
                plan.status = PlanStatus::Timeout;  // the straight move, unchecked
                plan.path = {problem.start, problem.goal};
                anim.timeLimitReached = true;
            } else {
                const bool cut = o.timeLimitSeconds > 0.0 && (po.timeLimitSeconds <= 0.0 || left < po.timeLimitSeconds);
                if (cut) po.timeLimitSeconds = left;
                const JointPlan again = o.planJointWith ? o.planJointWith(problem, po) : planJoint(problem, po);
                const long long spent = plan.iterations;
                const size_t checks = plan.checks;
                const double seconds = plan.seconds;
                plan = again;
                plan.iterations += spent;
                plan.checks += checks;
                plan.seconds += seconds;
                // The clock stopped it, not the expansion budget.
                if (cut && plan.status != PlanStatus::Solved && again.iterations < po.maxIterations &&
                    again.seconds >= 0.99 * left)
                    anim.timeLimitReached = true;
            }
            gm.replans = replan;
            if (plan.status != PlanStatus::Solved) break;
            // A player's interpolation between keyframes strays from the path (a carried part
            // turns about its own pivot): keyframes twice and four times as dense stray less.
            bool clear = false;
            for (double dense : {1.0, 2.0, 4.0}) {
                baked = bake(plan.path, problem.goal, o, o.fps * dense, poseOf);
                if ((clear = !bakedMoveCollides(baked, startPose, tree, tested, checker))) break;
            }
            if (clear) break;
            // Then finer checks along the next plan's edges.
            problem.checkRotation *= 0.5;
            problem.checkLength *= 0.5;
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
            for (auto it = members.rbegin(); it != members.rend(); ++it) queue.push_front({g, {*it}, true, false, move.merged});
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
        if (plan.status != PlanStatus::Solved) baked = bake(plan.path, problem.goal, o, o.fps, poseOf);
        for (size_t f = 0; f < baked.times.size(); ++f) {
            anim.times.push_back(now + baked.times[f]);
            anim.poses.push_back(baked.poses[f]);
        }
        const double total = baked.total;
        now += total;
        gm.end = now;
        current = statesAt(problem.goal);
        anim.groups.push_back(gm);
    }
    anim.level2Seconds = std::chrono::duration<double>(clock::now() - t2).count();
    return anim;
}

}  // namespace transformable
