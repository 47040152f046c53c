// Animate.h: the whole transformation animation (paper 3.3, docs/design.md decisions 10-13).
//
// In: the kinematic tree of a segmentation, a collision checker for its parts (the pipeline
// passes the check's own voxel test, CheckAnimation.h, so that the planner and the check test
// the same thing), the source solid and labeling (for level 1's self-collision costs), and
// the planning options.
// Out: the level-1 order of the joint groups; per group, in that order (a group whose first
// plan is not solved while others wait is planned again after them, once, and one whose
// plan still fails moves its parts one after the other, each planned alone, and such a part
// that fails while other moves wait is planned again after them, once) and with the other
// groups frozen (earlier ones at their targets, later ones at rest), a level-2 RRT-Blossom
// path of the group's leading part (its mirror partner follows mirrored, other parts of the
// group follow at the same fraction of their way); keyframes of every part's world transform
// at `fps`, and per group its status and its start and end time.
// The allowed contacts: a pair that `checker` finds colliding at the start or the end of a
// move cannot be kept apart by planning that move, so it is not tested along it; each move
// lists such pairs with the reason (GroupMotion::allowedContacts). The check excuses none of
// them: a design whose poses overlap is not collision-free.
// Parking: two moves that block each other, each one's goal overlapping a part of the other
// at rest (neither part carrying the other), are not merged when one of them moves a single
// part: that part first moves out of the way, to a seeded state of its joint free of every
// part where it is and of the other move's parts at their goals, then the other move, then
// the part on to its goal (GroupMotion::parked marks the first of its two moves).
// The free slide: a move whose plan with the joint's rod alone (a turn about the joint and a
// slide along t) is not solved is planned again, with its budget, in a larger space: the
// joint may also shift in any direction (JointState::slide, zero at both ends, so the move
// still starts and ends where the rod's would), by up to 0.1 ds, and when that fails too, by
// up to three times as much, until maxSlide (internal::slideSchedule). Parts that leave a
// tight pocket (a shell between shells) need it; a move the rod solves is unchanged. A
// group's move of several parts is not slid: one that the rod does not solve is put off or
// split into its parts at once (above), and each part's move may slide (the parts of a
// mirror pair mostly run into each other where they move together).
// Detaching (docs/design.md decision 20): a part's move that is still unsolved when nothing
// more waits for it (not put off, not split), and whose baked keyframes collide, is made as a
// toy designer makes a "partsformed" piece, when AnimateOptions::detach is set and the parts'
// boxes are known. The part, with the parts it carries, comes off its joint along the
// shortest straight way that takes its boxes clear of every other part's box (each step
// checked; from where it is, after a checked turn about its joint, from the states its plan
// reached, or by a plan with a slide as wide as it takes), goes on along that line out of
// the ball around the other parts, round that ball to where the same kind of way into its
// goal begins, and in along it. Once the boxes are clear a straight line keeps them clear,
// and outside the ball nothing can be hit; the baked move is checked as any other. A part
// that no way takes out (shut in by its neighbours) is planned again once one of the parts
// its ways run into has been taken off the model that way, up to three times; that part
// comes back to its goal right after. Two moves that block each other with no free parking
// state park one part off the model (when no detached way takes it there, it stays, and its
// move home is planned on its joint after the other move). GroupMotion::detached marks every
// such move.
// Attempts: the whole level 2 is planned again with another planner seed, up to
// AnimateOptions::attempts times, while the check (checkAnimation with `checker`) finds
// colliding samples; the first attempt it finds none in is kept, else the one with the
// fewest (the first on ties); none after an attempt whose transformed pose itself collides,
// which no plan can part. The seeds are fixed by planner.seed, so a seed plans alike.
#pragma once

#include "transformable/CheckAnimation.h"
#include "transformable/Collision.h"
#include "transformable/Kinematics.h"
#include "transformable/PlanMotion.h"
#include "transformable/PlanOrder.h"

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace transformable {

struct AnimateOptions {
    double epsRotationDeg = 30.0;  // RRT-Blossom rotation step
    double epsLength = 0.05;       // telescopic step, as a fraction of Ds
    double fps = 30.0;             // keyframe rate
    double ds = 1.0;               // source bounding-box diagonal
    double voxelSize = 0.01;       // sets the edge-check resolution
    Vec3 sagittalNormal{1.0, 0.0, 0.0};  // mirror partners move mirrored about this normal
    double angularSpeed = 1.5;     // radians per second of the animation
    double linearSpeed = 0.5;      // Ds per second of the animation
    double timeLimitSeconds = 0.0; // level 2 in all, every attempt included (0: none); groups not reached move straight, status timeout
    // Per group: a budget of expansions and no clock, so a seed plans alike on any machine and
    // thread count (only timeLimitSeconds, when set, depends on the clock).
    PlannerOptions planner{1, 1000, 0.0, 0.1, 200, {}};
    int attempts = 4;              // whole level-2 plans at most, each with its own seed, until the check finds no collision
    double maxSlide = 0.3;         // widest free slide of a joint, as a fraction of ds, for a move the rod alone does not solve (0: none; passes: internal::slideSchedule)
    bool detach = true;            // a part whose joint's every plan fails comes off its joint instead (GroupMotion::detached; needs partBoxes)
    std::vector<Box3> partBoxes;   // each part's box in the source pose, where the checker finds its material (empty: no part detaches)
    // The level-2 planner of one joint problem; empty: planJoint (RRT-Blossom). Benchmarks put
    // another planner here to compare them on the same problems with the same checker.
    std::function<JointPlan(const JointProblem&, const PlannerOptions&)> planJointWith;
    std::function<void(const std::string&)> log;  // a line per move planned and per attempt checked (none: silent)
};

// A pair of parts the planner does not test along one move: `checker` finds it colliding at
// the move's start, its end, or both, so no path of that move can keep it apart there.
struct AllowedContact {
    int a = -1, b = -1;         // parts, a < b
    bool atStart = false;       // colliding in the pose the move starts from
    bool atEnd = false;         // colliding in the pose the move ends in
    const char* reason() const;  // in words, for report.json
};

struct GroupMotion {
    int group = -1;
    std::string name;
    PlanStatus status = PlanStatus::Failed;
    double start = 0.0, end = 0.0;     // seconds in the animation
    long long iterations = 0;
    size_t checks = 0, nodes = 0;
    double seconds = 0.0;
    size_t waypoints = 0;
    std::vector<AllowedContact> allowedContacts;  // pairs not tested along this move, and why
    int attempts = 1;                  // 2 when it was deferred once (see Animation::deferred)
    int part = -1;                     // the one part that moves, when its group was split
    int replans = 0;                   // solved paths planned again: their keyframes collided between checked states
    bool slid = false;                 // the rod alone did not solve it, so it was planned again with the free slide
    bool parked = false;               // a move out of the way: its part goes on to its goal in a later move
    bool detached = false;             // its joint's plans failed, so the part (with what it carries) came off its joint (header: detaching)
};

// One whole level-2 plan of animate(): its planner seed and what the check found in it.
struct AnimationAttempt {
    uint64_t seed = 0;                 // the planner seed of its moves
    size_t collidingSamples = 0;       // CheckResult::collisions of its animation
    size_t unsolvedMoves = 0;          // moves whose status is not solved
    double seconds = 0.0;              // its level-2 time
};

struct Animation {
    OrderResult level1;
    std::vector<GroupMotion> groups;   // in the order they move
    std::vector<int> deferred;         // groups whose first plan failed and that moved after the others
    std::vector<int> split;            // groups whose last plan failed: their parts moved one by one
    std::vector<double> times;         // keyframe times
    std::vector<std::vector<RigidTransform>> poses;  // [keyframe][part]: world transforms
    double level1Seconds = 0.0, level2Seconds = 0.0;  // level 2: every attempt's time
    std::vector<AnimationAttempt> attempts;  // in the order planned; the kept one is `kept`
    int kept = 0;                      // index into attempts of the animation returned
    CheckResult check;                 // checkAnimation of the animation returned, with the planner's checker
    bool cancelled = false;            // planner.cancelled() stopped it; the animation is incomplete
    bool timeLimitReached = false;     // timeLimitSeconds cut level 2 short (see the groups' statuses)
};

Animation animate(const KinematicTree& tree, const CollisionChecker& checker, const Solid& source,
                  const Labeling& labeling, const AnimateOptions& options);

namespace internal {
// The slides of the passes after the rod's, as fractions of ds: 0.1 (or maxSlide, when
// smaller), then three times the last, at most maxSlide, until maxSlide is reached.
// maxSlide 0: none; 0.1: {0.1}; 0.3: {0.1, 0.3}; 1: {0.1, 0.3, 0.9, 1}.
std::vector<double> slideSchedule(double maxSlide);
}  // namespace internal

}  // namespace transformable
