#include "transformable/PlanMotion.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <random>

namespace transformable {

const char* toString(PlanStatus s) {
    switch (s) {
        case PlanStatus::Solved: return "solved";
        case PlanStatus::Approximate: return "approximate";
        case PlanStatus::Timeout: return "timeout";
        default: return "failed";
    }
}

namespace {

// Blossom actions, in order: 0-5 turns, 6 towards the sample, 7-8 l; with a slide, 9-14 the
// slide along the axes, kPull the pull, then the push.
constexpr int kRodActions = 9;
constexpr int kPull = 15;
constexpr int kSlideActions = 17;

double angleBetween(const glm::dquat& a, const glm::dquat& b) {
    const double d = std::min(1.0, std::abs(glm::dot(a, b)));
    return 2.0 * std::acos(d);
}

double uniform(std::mt19937_64& rng) { return double(rng() >> 11) * (1.0 / 9007199254740992.0); }

glm::dquat axisAngle(const Vec3& axis, double angle) {
    return glm::dquat(std::cos(angle / 2), std::sin(angle / 2) * axis.x, std::sin(angle / 2) * axis.y, std::sin(angle / 2) * axis.z);
}

struct Tree {
    std::vector<JointState> states;
    std::vector<int> parent;
    int nearest(const JointState& s, const JointProblem& p) const {
        int best = 0;
        double bd = std::numeric_limits<double>::infinity();
        for (size_t i = 0; i < states.size(); ++i) {
            const double d = stateDistance(states[i], s, p);
            if (d < bd) {
                bd = d;
                best = int(i);
            }
        }
        return best;
    }
    std::vector<JointState> branch(int node) const {  // root ... node
        std::vector<JointState> r;
        for (int i = node; i >= 0; i = parent[size_t(i)]) r.insert(r.begin(), states[size_t(i)]);
        return r;
    }
};

}  // namespace

double stateDistance(const JointState& a, const JointState& b, const JointProblem& p) {
    return angleBetween(a.rotation, b.rotation) +
           (std::abs(a.length - b.length) + glm::length(a.slide - b.slide)) / p.epsLength * p.epsRotation;
}

JointState interpolate(const JointState& a, const JointState& b, double u) {
    glm::dquat qb = b.rotation;
    if (glm::dot(a.rotation, qb) < 0) qb = -qb;
    JointState r;
    r.rotation = glm::normalize(glm::slerp(a.rotation, qb, u));
    r.length = a.length + u * (b.length - a.length);
    r.slide = a.slide + u * (b.slide - a.slide);
    return r;
}

namespace {

// One planJoint search: a bidirectional RRT from both ends, with the figures it keeps.
class JointPlanner {
public:
    JointPlanner(const JointProblem& p, const PlannerOptions& o)
        : start_(std::chrono::steady_clock::now()), p_(p), o_(o) {}

    // The search, its shortcuts and its figures.
    JointPlan run() {
        if (edgeValid(p_.start, p_.goal)) return finish(PlanStatus::Solved, {p_.start, p_.goal});
        if (!valid(p_.start) || !valid(p_.goal)) return finish(PlanStatus::Failed, straight());

        std::mt19937_64 rng(o_.seed);
        Tree trees[2];
        trees[0].states.push_back(p_.start);
        trees[0].parent.push_back(-1);
        trees[1].states.push_back(p_.goal);
        trees[1].parent.push_back(-1);
        const bool timed = o_.timeLimitSeconds > 0.0;
        for (long long it = 0;
             it < o_.maxIterations && !(timed && elapsed() >= o_.timeLimitSeconds) && !(o_.cancelled && o_.cancelled()); ++it) {
            plan_.iterations = it + 1;
            Tree& grow = trees[it % 2];
            const Tree& other = trees[1 - it % 2];
            const JointState sample = sampleState(rng, other);
            const std::vector<int> added = blossom(grow, sample);
            std::vector<JointState> path;
            if (connect(grow, other, added, it % 2 == 1, path)) {
                plan_.nodes = trees[0].states.size() + trees[1].states.size();
                return finish(PlanStatus::Solved, path);
            }
        }
        plan_.nodes = trees[0].states.size() + trees[1].states.size();
        if (trees[0].states.size() <= 1) return finish(PlanStatus::Failed, straight());
        std::vector<JointState> path = trees[0].branch(trees[0].nearest(p_.goal, p_));
        path.push_back(p_.goal);
        return finish(PlanStatus::Approximate, path);
    }

private:
    // Seconds since the search began.
    double elapsed() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }

    // The problem's validity test, counted.
    bool valid(const JointState& s) {
        ++plan_.checks;
        return p_.valid(s);
    }

    // An edge is valid when its states are, checked at the fine resolution.
    bool edgeValid(const JointState& a, const JointState& b) {
        const double rot = angleBetween(a.rotation, b.rotation),
                     len = std::max(std::abs(a.length - b.length), glm::length(a.slide - b.slide));
        const int steps = std::max(1, int(std::ceil(std::max(rot / p_.checkRotation, len / p_.checkLength))));
        for (int k = 1; k <= steps; ++k)
            if (!valid(interpolate(a, b, double(k) / steps))) return false;
        return true;
    }

    // The straight path from start to goal, in steps of a quarter of epsRotation.
    std::vector<JointState> straight() const {
        const double d = stateDistance(p_.start, p_.goal, p_);
        const int steps = std::max(1, int(std::ceil(d / p_.epsRotation * 4)));
        std::vector<JointState> r;
        for (int k = 0; k <= steps; ++k) r.push_back(interpolate(p_.start, p_.goal, double(k) / steps));
        return r;
    }

    // Shortcuts (a solved path) and consistent quaternion signs, then the plan with `path`.
    JointPlan finish(PlanStatus status, std::vector<JointState> path) {
        if (status == PlanStatus::Solved && path.size() > 2) shortcut(path);
        for (size_t i = 1; i < path.size(); ++i)
            if (glm::dot(path[i - 1].rotation, path[i].rotation) < 0) path[i].rotation = -path[i].rotation;
        plan_.status = status;
        plan_.path = std::move(path);
        plan_.seconds = elapsed();
        return plan_;
    }

    // Shortcuts: replace a stretch by a straight edge when that edge is valid.
    void shortcut(std::vector<JointState>& path) {
        std::mt19937_64 rng(o_.seed ^ 0x9e3779b97f4a7c15ull);
        for (int k = 0; k < o_.shortcutAttempts && path.size() > 2; ++k) {
            size_t i = size_t(uniform(rng) * double(path.size())), j = size_t(uniform(rng) * double(path.size()));
            if (i > j) std::swap(i, j);
            if (j >= path.size() || j < i + 2) continue;
            if (edgeValid(path[i], path[j])) path.erase(path.begin() + long(i) + 1, path.begin() + long(j));
        }
    }

    // Sample: the other tree's root now and then, else a uniform rotation and length.
    JointState sampleState(std::mt19937_64& rng, const Tree& other) const {
        JointState sample;
        if (uniform(rng) < o_.goalBias) {
            sample = other.states[0];
        } else {
            const double u1 = uniform(rng), u2 = uniform(rng), u3 = uniform(rng);
            const double pi2 = 2.0 * std::acos(-1.0);
            sample.rotation = glm::dquat(std::sqrt(u1) * std::cos(pi2 * u3), std::sqrt(1 - u1) * std::sin(pi2 * u2),
                                         std::sqrt(1 - u1) * std::cos(pi2 * u2), std::sqrt(u1) * std::sin(pi2 * u3));
            sample.length = uniform(rng) * p_.maxLength;
            if (p_.maxSlide > 0.0) {  // uniform in the ball
                Vec3 v;
                do v = Vec3(2 * uniform(rng) - 1, 2 * uniform(rng) - 1, 2 * uniform(rng) - 1);
                while (glm::dot(v, v) > 1.0);
                sample.slide = p_.maxSlide * v;
            }
        }
        return sample;
    }

    // Blossom: every action at once from the node of `grow` nearest the sample; an action
    // that collides is retried at half and a quarter of its step, so that a tree can leave
    // tight spots (parts a kerf apart). Returns the nodes added.
    std::vector<int> blossom(Tree& grow, const JointState& sample) {
        const int from = grow.nearest(sample, p_);
        const JointState x = grow.states[size_t(from)];
        const Vec3 axes[3] = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
        const double toSample = stateDistance(x, sample, p_);
        auto action = [&](int k, double scale) {
            JointState c = x;
            if (k < 6) {
                c.rotation = glm::normalize(axisAngle(axes[k / 2], (k % 2 ? -1.0 : 1.0) * scale * p_.epsRotation) * x.rotation);
            } else if (k == 6) {
                c = toSample <= scale * p_.epsRotation ? sample : interpolate(x, sample, scale * p_.epsRotation / toSample);
            } else if (k < kRodActions) {
                c.length = std::clamp(x.length + (k == 7 ? 1.0 : -1.0) * scale * p_.epsLength, 0.0, p_.maxLength);
            } else if (k < kPull) {  // slide along an axis of the parent's rest frame, kept in the ball
                c.slide += axes[(k - kRodActions) / 2] * ((k % 2 ? 1.0 : -1.0) * scale * p_.epsLength);
                const double r = glm::length(c.slide);
                if (r > p_.maxSlide) c.slide *= p_.maxSlide / r;
            } else if (k == kPull) {  // slide alone towards the sample's slide: a pull in a drawn direction
                const Vec3 d = sample.slide - x.slide;
                const double n = glm::length(d);
                if (n > 1e-12) c.slide += d * (std::min(n, scale * p_.epsLength) / n);
            } else {  // slide alone further the way it points: a pull that has begun goes on straight
                const double r = glm::length(x.slide);
                if (r > 1e-12) c.slide *= std::min(r + scale * p_.epsLength, p_.maxSlide) / r;
            }
            return c;
        };
        std::vector<int> added;
        for (int k = 0; k < (p_.maxSlide > 0.0 ? kSlideActions : kRodActions); ++k) {
            for (double scale : {1.0, 0.5, 0.25}) {
                const JointState c = action(k, scale);
                const double dParent = stateDistance(c, x, p_);
                if (dParent < 1e-9) break;
                // No regression: the child must be nearer its parent than any other node.
                const int near = grow.nearest(c, p_);
                if (near != from && stateDistance(c, grow.states[size_t(near)], p_) < dParent) break;
                if (!edgeValid(x, c)) continue;
                grow.states.push_back(c);
                grow.parent.push_back(from);
                added.push_back(int(grow.states.size()) - 1);
                break;
            }
        }
        return added;
    }

    // Try to connect each new node to the other tree; on success, the path start ... goal
    // (`growIsGoal`: grow is the goal tree).
    bool connect(const Tree& grow, const Tree& other, const std::vector<int>& added, bool growIsGoal,
                 std::vector<JointState>& path) {
        for (int c : added) {
            const int m = other.nearest(grow.states[size_t(c)], p_);
            if (stateDistance(grow.states[size_t(c)], other.states[size_t(m)], p_) > 4.0 * p_.epsRotation) continue;
            if (!edgeValid(grow.states[size_t(c)], other.states[size_t(m)])) continue;
            std::vector<JointState> a = grow.branch(c), b = other.branch(m);
            std::reverse(b.begin(), b.end());
            if (growIsGoal) {
                std::swap(a, b);
                std::reverse(a.begin(), a.end());
                std::reverse(b.begin(), b.end());
            }
            a.insert(a.end(), b.begin(), b.end());
            path = std::move(a);
            return true;
        }
        return false;
    }

    const std::chrono::steady_clock::time_point start_;
    const JointProblem& p_;
    const PlannerOptions& o_;
    JointPlan plan_;
};

}  // namespace

JointPlan planJoint(const JointProblem& p, const PlannerOptions& o) { return JointPlanner(p, o).run(); }

}  // namespace transformable
