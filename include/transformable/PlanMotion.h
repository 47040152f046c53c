// PlanMotion.h: level 2 of the motion planning, bidirectional RRT-Blossom for one joint
// (Kalisiak and van de Panne, ICRA 2006; docs/design.md decision 11).
//
// In: a joint's start and goal states (unit quaternion, telescopic length l in [0, lMax],
// and, when JointProblem::maxSlide > 0, a free slide within that ball, with eight more
// actions: a step of epsLength along each axis of the parent's rest frame, both ways; the
// slide alone a step towards the sample's slide (a pull in a drawn direction); and the slide
// alone a step further the way it points, so that a pull once begun goes on straight),
// a thread-safe validity test of a state, and the step sizes. Out: a path of states from
// start to goal whose every edge was checked at a fine resolution, a status (solved;
// approximate: the start tree's branch nearest the goal, then straight to the goal; failed:
// no tree grew, straight interpolation), and statistics. Blossoming: a chosen node tries all
// its actions at once (rotate by eps about each of the three world axes both ways, step
// towards the sample, change l by +-eps_l; an action that collides is retried at half and a
// quarter of its step); a child is kept only if its edge is valid and it is not closer to
// another node of its tree than to its parent (no regression). The trees try
// to connect after each expansion. q and -q are one rotation; paths are shortcut-smoothed
// and quaternions kept in one hemisphere along the path.
#pragma once

#include "transformable/Kinematics.h"

#include <cstdint>
#include <functional>
#include <vector>

namespace transformable {

enum class PlanStatus { Solved, Approximate, Failed, Timeout };  // Timeout: not planned within the time limit
const char* toString(PlanStatus s);

struct JointProblem {
    JointState start;                 // usually (1, 0)
    JointState goal;                  // (q, |t|)
    double maxLength = 0.0;           // l stays in [0, maxLength]
    double maxSlide = 0.0;            // |slide| stays within this (0: the rod's one sliding freedom only)
    double epsRotation = 0.5235987755982988;  // radians (30 degrees)
    double epsLength = 0.05;          // step of l
    double checkRotation = 0.01;      // largest turn between checked states along an edge (radians)
    double checkLength = 0.002;       // largest change of l between checked states
    std::function<bool(const JointState&)> valid;  // thread-safe
};

struct PlannerOptions {
    uint64_t seed = 1;
    long long maxIterations = 4000;   // expansions (both trees together): the budget, the same on any machine
    double timeLimitSeconds = 0.0;    // wall-clock limit as well (0: none); a limit makes results machine-dependent
    double goalBias = 0.1;            // chance of sampling the other tree's root
    int shortcutAttempts = 200;
    std::function<bool()> cancelled;  // polled every iteration; true stops the search (status failed)
};

struct JointPlan {
    PlanStatus status = PlanStatus::Failed;
    std::vector<JointState> path;     // start ... goal
    long long iterations = 0;
    size_t checks = 0;                // validity tests
    size_t nodes = 0;                 // in both trees
    double seconds = 0.0;
};

JointPlan planJoint(const JointProblem& problem, const PlannerOptions& options = {});

// Distance used by the planner: the rotation angle between the states plus the change of l
// counted in rotation steps (epsLength of l weighs as much as epsRotation of turning).
double stateDistance(const JointState& a, const JointState& b, const JointProblem& p);
// The state a fraction u of the way from a to b (slerp, the short way round; linear l).
JointState interpolate(const JointState& a, const JointState& b, double u);

}  // namespace transformable
