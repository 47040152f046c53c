#include "transformable/Animate.h"

#include "transformable/CheckAnimation.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <iomanip>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>

namespace transformable {

std::vector<double> internal::slideSchedule(double maxSlide) {
    std::vector<double> r;
    if (!(maxSlide > 0.0)) return r;
    for (double s = std::min(0.1, maxSlide);; s = std::min(3.0 * s, maxSlide)) {
        r.push_back(s);
        if (s >= maxSlide) break;
    }
    return r;
}

namespace {

constexpr int kReplans = 3;  // plans again of a solved move that collides between checked states
constexpr int kParkCandidates = 512;  // draws for a parking state (Animator::parks)
constexpr int kClears = 3;  // parts parked off the model, one after another, to free one part's way out (Animator::clearsTheWay)

// The 26 unit directions of a cube's faces, edges and corners, x outermost: the straight ways
// and the turning axes that detaching tries, in this order (the first of equals is taken).
// (Disassemble.cpp lists the same directions z outermost.)
const std::vector<Vec3>& cubeWays() {
    static const std::vector<Vec3> ways = [] {
        std::vector<Vec3> d;
        for (int dx = -1; dx <= 1; ++dx)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dz = -1; dz <= 1; ++dz)
                    if (dx || dy || dz) d.push_back(glm::normalize(Vec3(dx, dy, dz)));
        return d;
    }();
    return ways;
}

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
        const double slide = (std::abs(path[i + 1].length - path[i].length) + glm::length(path[i + 1].slide - path[i].slide)) /
                             (o.linearSpeed * o.ds);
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

// Does a tested pair collide where the check will look: the baked move, from the pose it
// starts in, sampled at checkSampleTimes as a glTF player interpolates it?
bool bakedMoveCollides(const Baked& b, const std::vector<RigidTransform>& startPose, const KinematicTree& tree,
                       const std::vector<std::pair<int, int>>& tested, const CollisionChecker& checker) {
    std::vector<double> times{0.0};
    std::vector<std::vector<RigidTransform>> poses{startPose};
    times.insert(times.end(), b.times.begin(), b.times.end());
    poses.insert(poses.end(), b.poses.begin(), b.poses.end());
    std::vector<Vec3> pivots;
    for (const auto& p : tree.parts) pivots.push_back(p.pivot);
    const std::vector<double> samples = checkSampleTimes(times);
    std::atomic<bool> hit{false};
    tbb::parallel_for(size_t(0), samples.size(), [&](size_t k) {
        if (hit.load(std::memory_order_relaxed)) return;
        const std::vector<RigidTransform> pose = sampleAnimation(times, poses, pivots, samples[k]);
        for (const auto& [a, c] : tested)
            if (checker.collide(a, pose[size_t(a)], c, pose[size_t(c)])) {
                hit = true;
                return;
            }
    });
    return hit.load();
}

// One move of the queue: a group (or a part of one, or groups merged) and its parts.
struct Move {
    int group;
    std::vector<int> members;  // the parts that move; the first leads
    bool split;                // one part of a split group
    bool waited = false;       // it waited once for a later move whose part its goal overlaps
    std::vector<int> merged;   // later groups whose moves joined this one
    bool park = false;         // a move out of the way, to parkState, not to the goal
    JointState parkState;      // the leader's state where a park move ends
    bool offModel = false;     // to or from a parking state off the model: detached, not planned on the joint
    int cleared = 0;           // times planned again after a part in its way out was parked off the model (kClears at most)
};

// A move set up for planning: the leader's joint problem, every part's state along it, the
// parts it moves, and the pairs it tests and those it cannot keep apart.
struct MoveSetup {
    JointProblem problem;
    std::function<std::vector<JointState>(const JointState&)> statesAt;
    std::vector<char> moving;
    std::vector<std::pair<int, int>> atEnd;              // colliding where the move ends
    std::map<std::pair<int, int>, AllowedContact> allowed;
    std::vector<std::pair<int, int>> tested;             // the rest, with a moving part
};

// The level-1 order, then each move planned in turn (the header says the rules), as steps.
class Animator {
public:
    using clock = std::chrono::steady_clock;

    Animator(const KinematicTree& tree, const CollisionChecker& checker, const AnimateOptions& o)
        : tree_(tree), checker_(checker), o_(o), nParts_(tree.parts.size()) {
        const Vec3 n = glm::normalize(o.sagittalNormal);
        mirror_ = glm::dmat3(1.0) - 2.0 * glm::outerProduct(n, n);
        // Parts that move when a part's joint moves: the part and its descendants.
        carried_.assign(nParts_, std::vector<char>(nParts_, 0));
        for (size_t p = 0; p < nParts_; ++p)
            for (size_t q = 0; q < nParts_; ++q)
                for (int a = int(q); a >= 0; a = tree.parts[size_t(a)].parent)
                    if (a == int(p)) carried_[p][q] = 1;
        current_.resize(nParts_);
        for (size_t p = 0; p < nParts_; ++p) current_[p] = tree.stateFor(int(p), 0.0);
    }

    // Level 2 over the level-1 order in `anim.level1`.
    void run(Animation& anim) {
        anim.times.push_back(0.0);
        anim.poses.push_back(tree_.forward(current_));
        start_ = clock::now();
        for (int g : anim.level1.order) queue_.push_back({g, tree_.groups[size_t(g)].parts, false, false, {}, false, {}});
        attempts_.assign(tree_.groups.size(), 0);
        partDeferred_.assign(nParts_, 0);
        parked_.assign(nParts_, 0);
        while (!queue_.empty()) {
            const Move move = queue_.front();
            queue_.pop_front();
            const int g = move.group;
            if (!move.split) ++attempts_[size_t(g)];
            if (o_.planner.cancelled && o_.planner.cancelled()) {
                anim.cancelled = true;
                break;
            }
            MoveSetup m = setUp(move);
            if (waitsOrMerges(move, m)) continue;
            GroupMotion gm = motionOf(move);
            Baked baked;
            JointPlan plan = planMove(move, m, gm, baked, anim);
            if (move.offModel && !anim.timeLimitReached) detach(move, m, gm, plan, baked);
            if (o_.log) {
                std::ostringstream line;
                line << "plan: " << logName(move, gm)
                     << (move.park ? (move.offModel ? " off the model" : " out of the way") : "") << ": " << toString(plan.status) << ", " << plan.iterations
                     << " expansions, " << plan.checks << " checks, " << std::fixed << std::setprecision(1) << plan.seconds << " s"
                     << (gm.slid ? ", with the free slide" : "");
                o_.log(line.str());
            }
            if (move.offModel && move.park && !gm.detached) {
                // No detached way off the model: the part stays where it is, and its move home
                // becomes one on its joint, after the move it made way for.
                for (Move& later : queue_)
                    if (later.offModel && !later.park && later.members == move.members) later.offModel = false;
                continue;
            }
            if (rescheduled(move, plan, anim)) continue;
            if (!move.offModel && !anim.timeLimitReached && plan.status != PlanStatus::Solved &&
                plan.status != PlanStatus::Timeout) {
                std::vector<int> blockers;
                detach(move, m, gm, plan, baked, &blockers);
                if (!gm.detached && move.cleared < kClears && clearsTheWay(move, blockers, anim)) continue;
            }
            record(gm, plan, m, baked, anim);
        }
        anim.level2Seconds = std::chrono::duration<double>(clock::now() - start_).count();
    }

private:
    // Every part's state when the move's leader is at x: its mirror partner mirrored, the
    // other parts of the move at the same fraction of their way (a parked part's from where it
    // was parked), the rest where they are.
    std::vector<JointState> statesAt(const std::vector<int>& members, const JointProblem& problem, double whole,
                                     const JointState& x) const {
        std::vector<JointState> st = current_;
        const double s = whole > 0 ? std::clamp(1.0 - stateDistance(x, problem.goal, problem) / whole, 0.0, 1.0) : 1.0;
        const int leader = members.front();
        for (int p : members) {
            if (p == leader) {
                st[size_t(p)] = x;
            } else if (parked_[size_t(p)]) {  // from where it was parked, not from rest
                st[size_t(p)] = interpolate(current_[size_t(p)], tree_.stateFor(p, 1.0), s);
            } else if (tree_.parts[size_t(p)].mirror == leader) {
                st[size_t(p)] = mirroredState(p, leader, x, s);
            } else {
                st[size_t(p)] = tree_.stateFor(p, s);
            }
        }
        return st;
    }

    // The mirror partner's state when its leader is at x, at fraction s of its way: the
    // leader's state mirrored about the sagittal plane, carried the rest of the way to the
    // partner's own goal. A pair's transforms need not be exact mirror images (whole-voxel
    // moves about a plane through a row of voxel centres, decision 16), and the animation
    // must end at the design's transformed pose; for an exact pair this is the mirror alone.
    JointState mirroredState(int part, int leader, const JointState& x, double s) const {
        auto mirrored = [this](const glm::dquat& q) {
            return glm::normalize(glm::quat_cast(mirror_ * glm::mat3_cast(q) * mirror_));
        };
        const PartJoint& f = tree_.parts[size_t(part)];
        const PartJoint& l = tree_.parts[size_t(leader)];
        JointState m;
        m.rotation = mirrored(x.rotation);
        m.length = x.length;
        m.slide = mirror_ * x.slide;
        glm::dquat toOwn = glm::inverse(mirrored(l.target)) * f.target;
        if (toOwn.w < 0) toOwn = -toOwn;
        const bool sameTurn = 1.0 - toOwn.w < 1e-12;
        const bool sameLength = std::abs(f.targetLength - l.targetLength) <= 1e-12 * std::max(1.0, l.targetLength);
        if (!sameTurn) m.rotation = glm::normalize(m.rotation * glm::slerp(glm::dquat(1, 0, 0, 0), toOwn, s));
        if (!sameLength)
            m.length = l.targetLength > 0.0 ? x.length * f.targetLength / l.targetLength : s * f.targetLength;
        return m;
    }

    // The planner's rotation and length steps, which also weigh its distance (stateDistance).
    void setSteps(JointProblem& p) const {
        p.epsRotation = o_.epsRotationDeg * std::acos(-1.0) / 180.0;
        p.epsLength = std::max(o_.epsLength * o_.ds, 1e-9);
    }

    MoveSetup setUp(const Move& move) const {
        MoveSetup m;
        const int leader = move.members.front();
        JointProblem& problem = m.problem;
        problem.start = current_[size_t(leader)];  // at rest, or where a park move left it
        problem.goal = move.park ? move.parkState : tree_.stateFor(leader, 1.0);
        problem.maxLength = tree_.parts[size_t(leader)].targetLength;
        setSteps(problem);
        // Checked states at most two voxels apart for a part reaching Ds/2 from its joint.
        problem.checkRotation = std::max(1e-4, 4.0 * o_.voxelSize / o_.ds);
        problem.checkLength = std::max(1e-6, o_.voxelSize);
        const double whole = stateDistance(problem.start, problem.goal, problem);
        m.statesAt = [this, members = move.members, problem, whole](const JointState& x) {
            return statesAt(members, problem, whole, x);
        };
        m.moving.assign(nParts_, 0);
        for (int p : move.members)
            for (size_t q = 0; q < nParts_; ++q) m.moving[q] = m.moving[q] || carried_[size_t(p)][q];
        // The allowed contacts: pairs colliding at the move's start or end.
        const auto atStart = collidingPairs(checker_, tree_.forward(m.statesAt(problem.start)), &m.moving);
        m.atEnd = collidingPairs(checker_, tree_.forward(m.statesAt(problem.goal)), &m.moving);
        for (const auto& pr : atStart) m.allowed[pr] = {pr.first, pr.second, true, false};
        for (const auto& pr : m.atEnd) {
            auto it = m.allowed.emplace(pr, AllowedContact{pr.first, pr.second, false, false}).first;
            it->second.atEnd = true;
        }
        // The pairs to test along the move: one moving part at least, not allowed to touch.
        for (size_t a = 0; a < nParts_; ++a)
            for (size_t b = a + 1; b < nParts_; ++b)
                if ((m.moving[a] || m.moving[b]) && !m.allowed.count({int(a), int(b)})) m.tested.emplace_back(int(a), int(b));
        return m;
    }

    // A move whose goal makes a pair overlap that a later move will part (it moves one of
    // them) waits for that move, once; if it is still so blocked, the two moves become one,
    // the later move's parts following at the same fraction of their way (a leg unfolds at
    // hip and knee together). The check allows no overlap between moves either.
    bool waitsOrMerges(const Move& move, const MoveSetup& m) {
        auto blocker = [&]() -> std::deque<Move>::iterator {
            for (auto it = queue_.begin(); it != queue_.end(); ++it)
                for (const auto& pr : m.atEnd)
                    for (int p : it->members)
                        if (carried_[size_t(p)][size_t(pr.first)] || carried_[size_t(p)][size_t(pr.second)]) return it;
            return queue_.end();
        };
        const auto it = blocker();
        if (it == queue_.end()) return false;
        if (move.offModel && !move.park) {  // a part coming back from off the model waits there, unmerged
            queue_.push_back(move);
            return true;
        }
        Move next = move;
        if (!move.waited) {
            next.waited = true;
            queue_.push_back(next);
        } else if (!parks(move, it)) {
            for (int p : it->members)
                if (std::find(next.members.begin(), next.members.end(), p) == next.members.end()) next.members.push_back(p);
            next.merged.push_back(it->group);
            queue_.erase(it);
            queue_.push_front(next);
        }
        if (!move.split) --attempts_[size_t(move.group)];
        return true;
    }

    // Two moves that block each other (each one's goal overlaps a part of the other at rest,
    // as a head that ends where the arms were): when one of them moves a single part that
    // has not been parked yet, that part first moves out of the way, to a state of its joint
    // free of every part where it is and of the other move's parts at their goals; then the
    // other move; then the part from there to its goal. The parking state is the one of
    // kParkCandidates seeded draws (a turn and l between rest and the goal, turned up to
    // 90 degrees more) with the shortest way through it.
    bool parks(const Move& move, std::deque<Move>::iterator blocker) {
        if (!blocker->waited) return false;  // not blocked both ways
        for (int a : move.members)  // a part and its own child unfold together instead (merged)
            for (int b : blocker->members)
                if (carried_[size_t(a)][size_t(b)] || carried_[size_t(b)][size_t(a)]) return false;
        const bool blockerSingle = blocker->members.size() == 1 && !parked_[size_t(blocker->members.front())];
        const bool selfSingle = move.members.size() == 1 && !parked_[size_t(move.members.front())];
        if (!blockerSingle && !selfSingle) return false;
        const Move single = blockerSingle ? *blocker : move;
        const Move other = blockerSingle ? move : *blocker;
        const int q = single.members.front();
        JointState park;
        bool off = false;
        if (!parkingState(q, single.group, other.members, park)) {
            if (!canDetach(q)) return false;
            park = offModelState(q);  // no joint state is free: off the model, detached
            off = true;
        }
        parked_[size_t(q)] = 1;
        Move out = single, back = single;
        out.park = true;
        out.waited = true;
        out.parkState = park;
        out.offModel = back.offModel = off;
        back.waited = false;
        Move then = other;
        then.waited = true;
        queue_.erase(blocker);
        queue_.push_front(back);
        queue_.push_front(then);
        queue_.push_front(out);
        return true;
    }

    // A parking state for part q: of kParkCandidates seeded draws (a turn and l between rest
    // and the goal, turned up to 90 degrees more), the one with the shortest way from where q
    // is through it to q's goal that is free of every part where it is and of `others` at
    // their goals; false when no draw is free.
    bool parkingState(int q, int seedGroup, const std::vector<int>& others, JointState& park) const {
        std::vector<JointState> otherAtGoal = current_;
        for (int p : others) otherAtGoal[size_t(p)] = tree_.stateFor(p, 1.0);
        const JointState start = current_[size_t(q)], goal = tree_.stateFor(q, 1.0);
        JointProblem metric;
        setSteps(metric);
        auto freeAt = [&](std::vector<JointState> states, const JointState& x) {
            states[size_t(q)] = x;
            return collidingPairs(checker_, tree_.forward(states), &carried_[size_t(q)]).empty();
        };
        std::mt19937_64 rng((o_.planner.seed * 1000003ull + uint64_t(seedGroup)) * 2654435761ull + 12345ull);
        auto unit = [&rng]() { return double(rng() >> 11) * (1.0 / 9007199254740992.0); };
        double best = std::numeric_limits<double>::infinity();
        for (int k = 0; k < kParkCandidates; ++k) {
            const double u = unit();
            JointState x = tree_.stateFor(q, u);
            Vec3 axis(unit() - 0.5, unit() - 0.5, unit() - 0.5);
            const double turn = unit() * std::acos(-1.0) / 2.0;
            x.length = unit() * tree_.parts[size_t(q)].targetLength;
            if (glm::length(axis) < 1e-6) continue;
            x.rotation = glm::normalize(glm::angleAxis(turn, glm::normalize(axis)) * x.rotation);
            const double way = stateDistance(start, x, metric) + stateDistance(x, goal, metric);
            if (way >= best || !freeAt(current_, x) || !freeAt(otherAtGoal, x)) continue;
            best = way;
            park = x;
        }
        return std::isfinite(best);
    }

    // A part that no way takes out of where it is (shut in by its neighbours, as a forearm
    // in a pocket of the thigh) is tried again once one of the parts its ways run into is out
    // of its way, up to kClears times: the first such part that a detached way takes off the
    // model goes there now (recorded), then the move is planned again, then that part comes
    // back to its goal, no longer moving with its group. True when it was so.
    bool clearsTheWay(const Move& move, const std::vector<int>& blockers, Animation& anim) {
        const int q = move.members.front();
        for (int b : blockers) {
            if (parked_[size_t(b)] || !canDetach(b) || carried_[size_t(b)][size_t(q)] || carried_[size_t(q)][size_t(b)]) continue;
            Move out{};
            out.group = tree_.parts[size_t(b)].group;
            out.members = {b};
            out.split = true;
            out.waited = true;
            out.park = true;
            out.parkState = offModelState(b);
            out.offModel = true;
            MoveSetup m = setUp(out);
            GroupMotion gm = motionOf(out);
            Baked baked;
            JointPlan plan = planMove(out, m, gm, baked, anim);
            detach(out, m, gm, plan, baked);
            if (!gm.detached) continue;
            if (o_.log) o_.log("plan: " + logName(out, gm) + ": off the model, out of the way of part " + std::to_string(q) + ", detached");
            record(gm, plan, m, baked, anim);
            parked_[size_t(b)] = 1;
            // It comes home on its own: out of every move still queued.
            for (auto it = queue_.begin(); it != queue_.end();) {
                it->members.erase(std::remove(it->members.begin(), it->members.end(), b), it->members.end());
                it = it->members.empty() ? queue_.erase(it) : std::next(it);
            }
            Move back = out;  // from there to its goal
            back.waited = back.park = false;
            back.parkState = {};
            Move again = move;
            ++again.cleared;
            queue_.push_front(back);
            queue_.push_front(again);
            return true;
        }
        return false;
    }

    // A move's group as the log names it, with the part when it moves alone.
    static std::string logName(const Move& move, const GroupMotion& gm) {
        return gm.name + (move.split ? " (part " + std::to_string(move.members.front()) + " alone)" : "");
    }

    bool canDetach(int q) const {
        return o_.detach && o_.partBoxes.size() == nParts_ && tree_.parts[size_t(q)].parent >= 0;
    }

    // Part q's state off the model: its turn and rod where it is, slid straight away from the
    // centre of every part's box (where it is, at rest and at its goal) until the ball around
    // them all, wider by the joints' widest free slide, leaves room for it.
    JointState offModelState(int q) const {
        const int parent = tree_.parts[size_t(q)].parent;
        const std::vector<RigidTransform> now = tree_.forward(current_), end = tree_.pose(~0ull), rest = tree_.pose(0);
        Box3 all, unit;
        for (size_t p = 0; p < nParts_; ++p)
            for (const auto* pose : {&now, &end, &rest}) {
                const Box3 b = transformedBox(o_.partBoxes[p], (*pose)[p]);
                if (b.empty()) continue;
                all.extend(b.min);
                all.extend(b.max);
                if (carried_[size_t(q)][p] && pose == &now) {
                    unit.extend(b.min);
                    unit.extend(b.max);
                }
            }
        const Vec3 c = all.centre();
        Vec3 away = unit.centre() - c;
        if (glm::length(away) < 1e-9) away = Vec3(0.0, 0.0, 1.0);
        away = glm::normalize(away);
        const double reach = 0.5 * all.diagonal() + 0.5 * unit.diagonal() + o_.maxSlide * o_.ds + 2.0 * o_.voxelSize;
        const RigidTransform pw = now[size_t(parent)];
        JointState x = current_[size_t(q)];
        x.slide += glm::transpose(pw.rotation) * ((reach - glm::dot(unit.centre() - c, away)) * away);
        return x;
    }

    GroupMotion motionOf(const Move& move) const {
        GroupMotion gm;
        gm.group = move.group;
        gm.name = tree_.groups[size_t(move.group)].name;
        std::vector<int> named{move.group};
        for (int m : move.merged)
            if (std::find(named.begin(), named.end(), m) == named.end()) {
                named.push_back(m);
                gm.name += "&" + tree_.groups[size_t(m)].name;
            }
        if (move.split) gm.part = move.members.front();
        gm.parked = move.park;
        gm.start = now_;
        return gm;
    }

    // The leader's path: a solved path whose baked keyframes collide where the check samples
    // them is baked denser, then planned again with the next seed (kReplans times at most).
    JointPlan planMove(const Move& move, MoveSetup& m, GroupMotion& gm, Baked& baked, Animation& anim) const {
        JointProblem& problem = m.problem;
        problem.valid = [&](const JointState& x) {
            const std::vector<RigidTransform> pose = tree_.forward(m.statesAt(x));
            std::atomic<bool> hit{false};
            tbb::parallel_for(size_t(0), m.tested.size(), [&](size_t k) {
                if (hit.load(std::memory_order_relaxed)) return;
                const auto [a, b] = m.tested[k];
                if (checker_.collide(a, pose[size_t(a)], b, pose[size_t(b)])) hit = true;
            });
            return !hit.load();
        };
        const std::vector<RigidTransform> startPose = tree_.forward(m.statesAt(problem.start));
        auto poseOf = [&](const JointState& x) { return tree_.forward(m.statesAt(x)); };
        JointPlan plan;
        if (move.offModel) {  // no joint plan reaches off the model or back: detach() makes the way
            plan.path = {problem.start, problem.goal};
            baked = bake(plan.path, problem.goal, o_, o_.fps, poseOf);
            return plan;
        }
        // The rod alone first; a move it does not solve is planned again with the free slide,
        // wider each pass (internal::slideSchedule).
        const double checkRotation = problem.checkRotation, checkLength = problem.checkLength;
        const std::vector<double> slides = internal::slideSchedule(o_.maxSlide);
        // A group's move of several parts that the rod does not solve gets no slide: it is put
        // off or split into its parts (rescheduled), since its parts, a mirror pair most
        // often, run into each other where they move together, and alone the rod or the
        // slide solves each (docs/results.md, session 25: the same answers in half the time).
        const bool splits = !move.split && move.members.size() > 1;
        for (size_t pass = 0; pass <= slides.size(); ++pass) {
            if (pass > 0) {
                if (plan.status == PlanStatus::Solved || plan.status == PlanStatus::Timeout || anim.timeLimitReached ||
                    splits || (o_.planner.cancelled && o_.planner.cancelled()))
                    break;
                problem.maxSlide = slides[pass - 1] * o_.ds;
                problem.checkRotation = checkRotation;
                problem.checkLength = checkLength;
                gm.slid = true;
            }
            for (int replan = 0; replan <= kReplans; ++replan) {
                PlannerOptions po = o_.planner;
                po.seed = (o_.planner.seed * 1000003ull + uint64_t(move.group)) * 7919ull +
                          uint64_t(attempts_[size_t(move.group)] - 1) + 104729ull * uint64_t(replan) +
                          15485863ull * uint64_t(pass);
                const double left = o_.timeLimitSeconds - std::chrono::duration<double>(clock::now() - start_).count();
                if (o_.timeLimitSeconds > 0.0 && left <= 0.0) {
                    plan.status = PlanStatus::Timeout;  // the straight move, unchecked
                    plan.path = {problem.start, problem.goal};
                    anim.timeLimitReached = true;
                } else {
                    const bool cut = o_.timeLimitSeconds > 0.0 && (po.timeLimitSeconds <= 0.0 || left < po.timeLimitSeconds);
                    if (cut) po.timeLimitSeconds = left;
                    const JointPlan again = o_.planJointWith ? o_.planJointWith(problem, po) : planJoint(problem, po);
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
                    baked = bake(plan.path, problem.goal, o_, o_.fps * dense, poseOf);
                    if ((clear = !bakedMoveCollides(baked, startPose, tree_, m.tested, checker_))) break;
                }
                if (clear) break;
                // Then finer checks along the next plan's edges.
                problem.checkRotation *= 0.5;
                problem.checkLength *= 0.5;
            }
        }
        if (plan.status != PlanStatus::Solved) baked = bake(plan.path, problem.goal, o_, o_.fps, poseOf);
        return plan;
    }

    // The detached way of a single part's unsolved move (the header says the rule): replaces
    // `plan` and `baked` with it when it is found and its baked keyframes are free.
    void detach(const Move& move, MoveSetup& m, GroupMotion& gm, JointPlan& plan, Baked& baked,
                std::vector<int>* blockers = nullptr) const {
        if (move.members.size() != 1 || !canDetach(move.members.front())) return;
        if (o_.planner.cancelled && o_.planner.cancelled()) return;
        const int q = move.members.front();
        const int parent = tree_.parts[size_t(q)].parent;  // there is one: canDetach
        const auto t0 = clock::now();
        const JointProblem& problem = m.problem;
        const std::vector<RigidTransform> startPose = tree_.forward(m.statesAt(problem.start));
        // An unsolved plan whose baked keyframes are free where the check samples them is kept
        // on its joint (its last straight piece happens to be free).
        if (!move.offModel && !bakedMoveCollides(baked, startPose, tree_, m.tested, checker_)) return;
        const std::vector<char>& unit = carried_[size_t(q)];
        const RigidTransform pw = tree_.forward(current_)[size_t(parent)];  // still during the move
        const double h = o_.voxelSize;
        size_t checks = 0;
        auto boxesAt = [&](const JointState& x) {
            const std::vector<RigidTransform> pose = tree_.forward(m.statesAt(x));
            std::vector<Box3> b(nParts_);
            for (size_t p = 0; p < nParts_; ++p) b[p] = transformedBox(o_.partBoxes[p], pose[p]);
            return b;
        };
        // The other parts' boxes, a voxel wider, and the ball around them all.
        const std::vector<Box3> still = boxesAt(problem.start);
        Box3 all;
        std::vector<Box3> others;
        for (size_t p = 0; p < nParts_; ++p)
            if (!unit[p] && !still[p].empty()) {
                Box3 b = still[p];
                b.min -= Vec3(h);
                b.max += Vec3(h);
                others.push_back(b);
                all.extend(b.min);
                all.extend(b.max);
            }
        // The unit's centre where it starts (world) and its radius about that centre, whatever
        // its turn; centreOwn is the same point in q's own frame.
        Box3 unitBox;
        for (size_t p = 0; p < nParts_; ++p)
            if (unit[p] && !still[p].empty()) {
                unitBox.extend(still[p].min);
                unitBox.extend(still[p].max);
            }
        const Vec3 centreWorld = unitBox.centre();
        const double unitRadius = 0.5 * unitBox.diagonal() + h;
        const RigidTransform relStart = tree_.relative(q, problem.start);
        const Vec3 centreOwn = relStart.inverse().apply(pw.inverse().apply(centreWorld));
        const Vec3 ballCentre = all.empty() ? centreWorld : all.centre();
        const double ballRadius = (all.empty() ? 0.0 : 0.5 * all.diagonal()) + unitRadius + 2.0 * h;
        const glm::dmat3 toParent = glm::transpose(pw.rotation);
        auto shifted = [&](const JointState& x, const Vec3& world) {
            JointState y = x;
            y.slide += toParent * world;
            return y;
        };
        // The state at x's turn and rod whose unit centre is at `world`.
        auto centredAt = [&](const JointState& x, const Vec3& world) {
            JointState y = x;
            y.slide = Vec3(0.0);
            const Vec3 at = tree_.relative(q, y).apply(centreOwn);
            y.slide = pw.inverse().apply(world) - at;
            return y;
        };
        auto clearOfOthers = [&](const JointState& x) {
            const std::vector<Box3> b = boxesAt(x);
            for (size_t p = 0; p < nParts_; ++p)
                if (unit[p])
                    for (const Box3& o : others)
                        if (boxesOverlap(b[p], o)) return false;
            return true;
        };
        // The shortest checked straight way from x until the unit's boxes are clear: the
        // distance along `direction`, or -1 (a step collides, or none is clear within maxGo).
        const double maxGo = 2.0 * ballRadius;
        const double step = 0.5 * h;
        auto clearAlong = [&](const JointState& x, const Vec3& direction) {
            for (double go = step; go <= maxGo; go += step) {
                const JointState y = shifted(x, go * direction);
                if (clearOfOthers(y)) return go;
                ++checks;
                if (!problem.valid(y)) {
                    if (blockers && go <= 4.0 * h) {  // what it runs into near where it is
                        const auto pose = tree_.forward(m.statesAt(y));
                        for (const auto& [pa, pb] : m.tested)
                            if (checker_.collide(pa, pose[size_t(pa)], pb, pose[size_t(pb)]))
                                for (int other : {pa, pb})
                                    if (!unit[size_t(other)] &&
                                        std::find(blockers->begin(), blockers->end(), other) == blockers->end())
                                        blockers->push_back(other);
                    }
                    return -1.0;
                }
            }
            return -1.0;
        };
        // Of the 26 ways (the faces, edges and corners of a cube), the shortest clear one.
        auto bestWay = [&](const JointState& x, Vec3& direction) {
            double best = std::numeric_limits<double>::infinity();
            for (const Vec3& d : cubeWays()) {
                const double g = clearAlong(x, d);
                if (g >= 0.0 && g < best) {
                    best = g;
                    direction = d;
                }
            }
            return best;
        };
        // Where a ray from p along d leaves the ball (p itself when outside it).
        auto leaveBall = [&](const Vec3& p, const Vec3& d) {
            const Vec3 r = p - ballCentre;
            const double b2 = glm::dot(r, d), c = glm::dot(r, r) - ballRadius * ballRadius;
            if (c >= 0.0) return 0.0;
            return -b2 + std::sqrt(b2 * b2 - c);
        };
        auto fail = [&](const char* why) {
            if (o_.log)
                o_.log("plan: " + logName(move, gm) + ": not detached: " + why);
        };
        // The unit's material stays within unitRadius of its own centre, whatever its turn.
        auto centreAt = [&](const JointState& x) { return pw.apply(tree_.relative(q, x).apply(centreOwn)); };
        // A lead: states from which a straight way may be clear, each reached from the first
        // along the ones before it, checked (the start and an approximate plan's states up to
        // the one nearest the goal; the goal and those of a plan from the goal back).
        auto leadOf = [&](const JointPlan& p, const JointState& from) {
            std::vector<JointState> lead{from};
            if (p.status == PlanStatus::Approximate && p.path.size() > 2)
                lead.insert(lead.end(), p.path.begin() + 1, p.path.end() - 1);
            return lead;
        };
        // The way from x: 0 and straight away from the ball's centre when x is clear already,
        // else bestWay's (infinite when none is clear).
        auto wayAt = [&](const JointState& x, Vec3& direction) {
            if (!clearOfOthers(x)) return bestWay(x, direction);
            direction = glm::normalize(centreAt(x) - ballCentre + Vec3(0.0, 0.0, 1e-9));
            return 0.0;
        };
        // The first state of a lead with a clear straight way, the lead up to it, the way.
        auto wayFrom = [&](const std::vector<JointState>& lead, std::vector<JointState>& upTo, Vec3& direction) {
            for (size_t k = 0; k < lead.size(); ++k) {
                const double go = wayAt(lead[k], direction);
                if (!std::isfinite(go)) continue;
                upTo.assign(lead.begin(), lead.begin() + std::ptrdiff_t(k) + 1);
                return go;
            }
            return std::numeric_limits<double>::infinity();
        };
        // From x turned about the joint (the 26 axes, every 10 degrees up to 90, each turn
        // checked in steps that move no point more than a voxel): the first turned state with
        // a clear straight way, the lead [x, it], the way.
        auto turnedWay = [&](const JointState& x, std::vector<JointState>& upTo, Vec3& direction) {
            const double pi = std::acos(-1.0), stop = 10.0 * pi / 180.0;
            const double turnStep = std::max(1e-4, 0.5 * problem.checkRotation);
            struct Axis {
                Vec3 axis;
                double reached = 0.0;
                bool blocked = false;
            };
            std::vector<Axis> axes;
            for (const Vec3& d : cubeWays()) axes.push_back({toParent * d});
            auto turned = [&](const Vec3& axis, double angle) {
                JointState y = x;
                y.rotation = glm::normalize(glm::angleAxis(angle, axis) * x.rotation);
                return y;
            };
            for (int k = 1; k <= 9; ++k)
                for (Axis& ax : axes) {
                    if (ax.blocked) continue;
                    for (double t = ax.reached + turnStep; t < k * stop + 0.5 * turnStep && !ax.blocked; t += turnStep) {
                        ++checks;
                        if (!problem.valid(turned(ax.axis, std::min(t, k * stop)))) ax.blocked = true;
                    }
                    if (ax.blocked) continue;
                    ax.reached = k * stop;
                    const JointState y = turned(ax.axis, ax.reached);
                    const double go = wayAt(y, direction);
                    if (!std::isfinite(go)) continue;
                    upTo = {x, y};
                    return go;
                }
            return std::numeric_limits<double>::infinity();
        };
        // A plan from x to the state of its turn and rod whose centre is just outside the
        // ball, straight away from the ball's centre (the joint's slide as wide as it takes):
        // the lead, clear at its end, for a part that neither a straight way nor a turn frees.
        auto plannedWay = [&](const JointState& x, std::vector<JointState>& upTo, Vec3& direction, uint64_t salt) {
            Vec3 away = centreAt(x) - ballCentre;
            away = glm::length(away) > 1e-9 ? glm::normalize(away) : Vec3(0.0, 0.0, 1.0);
            JointProblem p = problem;
            p.start = x;
            p.goal = centredAt(x, ballCentre + (ballRadius + 2.0 * h) * away);
            p.maxSlide = std::max(glm::length(p.goal.slide), glm::length(x.slide)) + o_.maxSlide * o_.ds;
            PlannerOptions po = o_.planner;
            po.seed = (o_.planner.seed * 1000003ull + uint64_t(q)) * 31337ull + salt;
            const JointPlan r = o_.planJointWith ? o_.planJointWith(p, po) : planJoint(p, po);
            plan.iterations += r.iterations;
            checks += r.checks;
            if (r.status != PlanStatus::Solved) return std::numeric_limits<double>::infinity();
            upTo = r.path;
            direction = away;
            return 0.0;
        };
        // From a state clear of the others' boxes, a straight way out of the ball along which
        // every step of a voxel keeps the unit's boxes clear of them (boxes a voxel wider, so the
        // steps between are clear too): `preferred` first, then straight away from the ball's
        // centre, then the 26 ways.
        auto offTheModel = [&](const JointState& x, const Vec3& preferred, Vec3& direction) {
            std::vector<Vec3> ways{preferred};
            const Vec3 r = centreAt(x) - ballCentre;
            if (glm::length(r) > 1e-9) ways.push_back(glm::normalize(r));
            for (const Vec3& d : cubeWays()) ways.push_back(d);
            for (const Vec3& d : ways) {
                const double far = leaveBall(centreAt(x), d);
                bool clear = true;
                for (double go = h; go < far + h && clear; go += h) clear = clearOfOthers(shifted(x, std::min(go, far) * d));
                if (clear) {
                    direction = d;
                    return true;
                }
            }
            return false;
        };
        Vec3 out(0.0), in(0.0);
        std::vector<JointState> leadOut, leadIn;
        double goOut = wayFrom({problem.start}, leadOut, out);
        if (!std::isfinite(goOut)) goOut = turnedWay(problem.start, leadOut, out);
        if (!std::isfinite(goOut)) goOut = wayFrom(leadOf(plan, problem.start), leadOut, out);
        if (!std::isfinite(goOut)) goOut = plannedWay(problem.start, leadOut, out, 1);
        if (!std::isfinite(goOut)) return fail("no way out is clear");
        double goIn = wayFrom({problem.goal}, leadIn, in);
        if (!std::isfinite(goIn)) goIn = turnedWay(problem.goal, leadIn, in);
        if (!std::isfinite(goIn)) goIn = plannedWay(problem.goal, leadIn, in, 2);
        if (!std::isfinite(goIn)) return fail("no way into its goal is clear");
        std::reverse(leadIn.begin(), leadIn.end());
        // The way: out to clear, on out of the ball, round it, into the goal's line, in.
        const JointState& offOut = leadOut.back();
        const JointState& offIn = leadIn.front();
        std::vector<JointState> path = leadOut;
        // Once clear, on out of the ball along a way that stays clear of the others' boxes (the
        // way out goes on only where nothing lies further along it).
        const JointState outClear = shifted(offOut, goOut * out);
        const JointState inClear = shifted(offIn, goIn * in);
        Vec3 outOn(0.0), inOn(0.0);
        if (!offTheModel(outClear, out, outOn) || !offTheModel(inClear, in, inOn))
            return fail("no straight way off the model is clear");
        const Vec3 a = centreAt(outClear), b = centreAt(inClear);
        const Vec3 aFar = a + leaveBall(a, outOn) * outOn, bFar = b + leaveBall(b, inOn) * inOn;
        const JointState outFar = shifted(outClear, glm::length(aFar - a) * outOn);
        const JointState inFar = shifted(inClear, glm::length(bFar - b) * inOn);
        if (goOut > 0.0) path.push_back(outClear);
        path.push_back(outFar);
        // Round the ball: the direction from its centre turned from aFar's to bFar's (by way
        // of a perpendicular when they are opposite), the distance from it and the part's
        // turn and rod interpolated, in steps of at most 5 degrees of either.
        const Vec3 ra = aFar - ballCentre, rb = bFar - ballCentre;
        const double la = glm::length(ra), lb = glm::length(rb);
        std::vector<Vec3> dirs{ra / la};
        if (glm::dot(ra, rb) / (la * lb) < -0.9) {
            Vec3 side = glm::cross(ra / la, Vec3(0.0, 0.0, 1.0));
            if (glm::length(side) < 0.1) side = glm::cross(ra / la, Vec3(1.0, 0.0, 0.0));
            dirs.push_back(glm::normalize(side));
        }
        dirs.push_back(rb / lb);
        const double pi = std::acos(-1.0), stepAngle = 5.0 * pi / 180.0;
        double arc = 0.0;
        for (size_t k = 0; k + 1 < dirs.size(); ++k) arc += std::acos(std::clamp(glm::dot(dirs[k], dirs[k + 1]), -1.0, 1.0));
        const double turn = angleBetween(outFar.rotation, inFar.rotation);
        const int n = std::max(2, int(std::ceil(std::max(arc, turn) / stepAngle)));
        for (int i = 1; i < n; ++i) {
            const double u = double(i) / n;
            // Along the chain of directions, by angle.
            double want = u * arc, acc = 0.0;
            Vec3 d = dirs.back();
            for (size_t k = 0; k + 1 < dirs.size(); ++k) {
                const double seg = std::acos(std::clamp(glm::dot(dirs[k], dirs[k + 1]), -1.0, 1.0));
                if (want <= acc + seg || k + 2 == dirs.size()) {
                    const double f = seg > 1e-12 ? std::clamp((want - acc) / seg, 0.0, 1.0) : 1.0;
                    const double sa = std::sin((1.0 - f) * seg), sb = std::sin(f * seg), ss = std::sin(seg);
                    d = ss > 1e-9 ? glm::normalize(sa / ss * dirs[k] + sb / ss * dirs[k + 1]) : dirs[k + 1];
                    break;
                }
                acc += seg;
            }
            JointState x = interpolate(outFar, inFar, u);
            path.push_back(centredAt(x, ballCentre + (la + u * (lb - la)) * d));
        }
        path.push_back(inFar);
        if (goIn > 0.0) path.push_back(inClear);
        path.insert(path.end(), leadIn.begin(), leadIn.end());
        // Every state of the way checked, then the baked move as the check samples it.
        for (const JointState& x : path) {
            ++checks;
            if (!problem.valid(x)) return fail("a state round the others collides");
        }
        auto poseOf = [&](const JointState& x) { return tree_.forward(m.statesAt(x)); };
        Baked way;
        bool clear = false;
        for (double dense : {1.0, 2.0, 4.0}) {
            way = bake(path, problem.goal, o_, o_.fps * dense, poseOf);
            if ((clear = !bakedMoveCollides(way, startPose, tree_, m.tested, checker_))) break;
        }
        if (!clear) return fail("its baked keyframes collide");
        plan.status = PlanStatus::Solved;
        plan.path = path;
        plan.checks += checks;
        plan.seconds += std::chrono::duration<double>(clock::now() - t0).count();
        baked = std::move(way);
        gm.detached = true;
        if (o_.log) {
            std::ostringstream line;
            line << std::fixed << std::setprecision(2) << "plan: " << logName(move, gm) << ": detached, out " << goOut / o_.ds
                 << " Ds along (" << out.x << ", " << out.y << ", " << out.z << "), in " << goIn / o_.ds << " Ds along (" << -in.x << ", " << -in.y << ", " << -in.z << ")";
            o_.log(line.str());
        }
    }

    // An unsolved move while others wait goes after them, once; a group's that still fails
    // is split into its parts; true when the move was put back in the queue.
    bool rescheduled(const Move& move, const JointPlan& plan, Animation& anim) {
        const bool unsolved = plan.status != PlanStatus::Solved && plan.status != PlanStatus::Timeout;
        if (!unsolved || move.park) return false;  // a park move is not put off: the others wait for it
        const int g = move.group, leader = move.members.front();
        if (!move.split && !queue_.empty() && attempts_[size_t(g)] == 1) {
            queue_.push_back(move);  // later, from wherever the other groups leave their parts
            anim.deferred.push_back(g);
            return true;
        }
        if (move.split && !queue_.empty() && !partDeferred_[size_t(leader)]) {
            partDeferred_[size_t(leader)] = 1;
            queue_.push_back(move);
            return true;
        }
        if (!move.split && move.members.size() > 1) {
            for (auto it = move.members.rbegin(); it != move.members.rend(); ++it)
                queue_.push_front({g, {*it}, true, false, move.merged, false, {}});
            anim.split.push_back(g);
            return true;
        }
        return false;
    }

    void record(GroupMotion& gm, const JointPlan& plan, const MoveSetup& m, const Baked& baked, Animation& anim) {
        for (const auto& [pr, c] : m.allowed) gm.allowedContacts.push_back(c);
        gm.status = plan.status;
        gm.attempts = attempts_[size_t(gm.group)];
        gm.iterations = plan.iterations;
        gm.checks = plan.checks;
        gm.nodes = plan.nodes;
        gm.seconds = plan.seconds;
        gm.waypoints = plan.path.size();
        for (size_t f = 0; f < baked.times.size(); ++f) {
            anim.times.push_back(now_ + baked.times[f]);
            anim.poses.push_back(baked.poses[f]);
        }
        now_ += baked.total;
        gm.end = now_;
        current_ = m.statesAt(m.problem.goal);
        anim.groups.push_back(gm);
    }

    const KinematicTree& tree_;
    const CollisionChecker& checker_;
    const AnimateOptions& o_;
    size_t nParts_;
    glm::dmat3 mirror_{1.0};
    std::vector<std::vector<char>> carried_;  // [p][q]: q moves when p's joint moves
    std::vector<JointState> current_;         // every part's state between moves
    std::deque<Move> queue_;
    std::vector<int> attempts_;               // per group
    std::vector<char> partDeferred_;          // per part of a split group
    std::vector<char> parked_;                // per part: it was moved out of the way once
    double now_ = 0.0;                        // animation time
    clock::time_point start_;
};

}  // namespace

const char* AllowedContact::reason() const {
    if (atStart && atEnd) return "colliding at both ends of the move";
    return atStart ? "colliding where the move starts" : "colliding where the move ends";
}

Animation animate(const KinematicTree& tree, const CollisionChecker& checker, const Solid& source,
                  const Labeling& labeling, const AnimateOptions& o) {
    using clock = std::chrono::steady_clock;
    const auto t1 = clock::now();
    const OrderResult level1 = planOrder(
        int(tree.groups.size()), [&](unsigned long long bits) { return selfCollisionCost(source, labeling, tree, bits); });
    const double level1Seconds = std::chrono::duration<double>(clock::now() - t1).count();
    std::vector<Vec3> pivots;
    for (const auto& p : tree.parts) pivots.push_back(p.pivot);
    Animation best;
    std::vector<AnimationAttempt> attempts;
    double level2 = 0.0;
    const auto t2 = clock::now();
    for (int k = 0; k < std::max(1, o.attempts); ++k) {
        AnimateOptions ok = o;
        // Attempt 0 keeps the options' seed; each later one a seed of its own.
        ok.planner.seed = o.planner.seed + 0x9E3779B97F4A7C15ull * uint64_t(k);
        if (o.timeLimitSeconds > 0.0) {  // the limit covers every attempt
            const double left = o.timeLimitSeconds - std::chrono::duration<double>(clock::now() - t2).count();
            if (k > 0 && left <= 0.0) break;
            ok.timeLimitSeconds = std::max(left, 1e-3);
        }
        Animation anim;
        anim.level1 = level1;
        anim.level1Seconds = level1Seconds;
        Animator(tree, checker, ok).run(anim);
        level2 += anim.level2Seconds;
        AnimationAttempt at;
        at.seed = ok.planner.seed;
        at.seconds = anim.level2Seconds;
        for (const auto& gm : anim.groups) at.unsolvedMoves += gm.status != PlanStatus::Solved;
        if (!anim.cancelled) {
            std::vector<std::pair<double, double>> windows;
            for (const auto& gm : anim.groups) windows.push_back({gm.start, gm.end});
            anim.check = checkAnimation(anim.times, anim.poses, pivots, windows, checker);
            at.collidingSamples = anim.check.collisions;
        }
        attempts.push_back(at);
        if (o.log && !anim.cancelled)
            o.log("plan: attempt " + std::to_string(k + 1) + " of " + std::to_string(std::max(1, o.attempts)) + ": " +
                  std::to_string(at.collidingSamples) + " colliding samples, " + std::to_string(at.unsolvedMoves) +
                  " moves not solved");
        // Cut short by the clock or the caller: no attempt after it.
        const bool stop = anim.cancelled || anim.timeLimitReached;
        if (k == 0 || anim.cancelled || at.collidingSamples < attempts[size_t(best.kept)].collidingSamples) {
            best = std::move(anim);
            best.kept = k;
        }
        if (stop || attempts[size_t(best.kept)].collidingSamples == 0) break;
        // No plan parts a pair that overlaps in the transformed pose, the same in every attempt.
        if (k == 0 && !best.poses.empty() && !collidingPairs(checker, best.poses.back()).empty()) break;
    }
    best.attempts = std::move(attempts);
    best.level2Seconds = level2;
    return best;
}

}  // namespace transformable
