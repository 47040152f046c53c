// Animate.h: the whole transformation animation (paper 3.3, docs/design.md decisions 10-12).
//
// In: the kinematic tree of a segmentation, a collision checker for its part meshes, the
// source solid and labeling (for level 1's self-collision costs), and the planning options.
// Out: the level-1 order of the joint groups; per group, in that order (a group whose first
// plan is not solved while others wait is planned again after them, once, and one whose
// plan still fails moves its parts one after the other, each planned alone, and such a part
// that fails while other moves wait is planned again after them, once) and with the other
// groups frozen (earlier ones at their targets, later ones at rest), a level-2 RRT-Blossom
// path of the group's leading part (its mirror partner follows mirrored, other parts of the
// group follow at the same fraction of their way); keyframes of every part's world transform
// at `fps`, and per group its status and its start and end time. Pairs that overlap both at
// the start and at the end of a group's move are unavoidable contacts and are not checked
// along that move; nor are pairs that overlap at either end (the transformed pose itself may
// overlap), as `check` counts only collisions at neither end of a move; but with the check's
// tests given (AnimateOptions::peeled, touching), a pair that `checker` finds touching at an
// end and `touching` does not is tested along the move by `peeled`.
#pragma once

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
    double timeLimitSeconds = 0.0; // level 2 in all (0: none); groups not reached move straight, status timeout
    // Per group: a budget of expansions and no clock, so a seed plans alike on any machine and
    // thread count (only timeLimitSeconds, when set, depends on the clock).
    PlannerOptions planner{1, 1000, 0.0, 0.1, 200, {}};
    // The level-2 planner of one joint problem; empty: planJoint (RRT-Blossom). Benchmarks put
    // another planner here to compare them on the same problems with the same checker.
    std::function<JointPlan(const JointProblem&, const PlannerOptions&)> planJointWith;
    // The check's tests (optional, both or neither): a pair that the planner's checker finds
    // touching at an end of a move but `touching` does not is tested along the move by
    // `peeled` instead of being let off, so the planner tests every pair that `check` tests.
    const CollisionChecker* peeled = nullptr;    // e.g. CheckCheckers::peeled
    const CollisionChecker* touching = nullptr;  // e.g. CheckCheckers::whole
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
    std::vector<std::pair<int, int>> unavoidable;  // part pairs touching at both ends
    std::vector<std::pair<int, int>> endContacts;  // pairs touching at either end: not checked along the move
    int attempts = 1;                  // 2 when it was deferred once (see Animation::deferred)
    int part = -1;                     // the one part that moves, when its group was split
};

struct Animation {
    OrderResult level1;
    std::vector<GroupMotion> groups;   // in the order they move
    std::vector<int> deferred;         // groups whose first plan failed and that moved after the others
    std::vector<int> split;            // groups whose last plan failed: their parts moved one by one
    std::vector<double> times;         // keyframe times
    std::vector<std::vector<RigidTransform>> poses;  // [keyframe][part]: world transforms
    double level1Seconds = 0.0, level2Seconds = 0.0;
    bool cancelled = false;            // planner.cancelled() stopped it; the animation is incomplete
    bool timeLimitReached = false;     // timeLimitSeconds cut level 2 short (see the groups' statuses)
};

struct CheckResult {
    bool collisionFree = true;
    size_t inPathCollisions = 0;   // (time, pair) samples colliding inside a move but at neither end
    size_t framesChecked = 0;
    std::vector<std::pair<double, std::pair<int, int>>> first;  // the first few: time and pair
};

// The parts' world transforms at time `t`, interpolated as glTF players do (each pivot's
// position linearly, the rotation by slerp); clamped to the first and last keyframes.
std::vector<RigidTransform> sampleAnimation(const std::vector<double>& times,
                                            const std::vector<std::vector<RigidTransform>>& poses,
                                            const std::vector<Vec3>& pivots, double t);

// Re-samples the animation `factor` times finer than its keyframes, interpolating each
// part's node as glTF players do (its pivot's position linearly, its rotation by slerp), and
// tests every pair with `checker`. A pair colliding at a sample inside a segment (a group's
// move, from `segments`) but at neither end of it, by `endChecker` (a test at least as
// sensitive; default: `checker`), is an in-path collision.
CheckResult checkAnimation(const std::vector<double>& times, const std::vector<std::vector<RigidTransform>>& poses,
                           const std::vector<Vec3>& pivots, const std::vector<std::pair<double, double>>& segments,
                           const CollisionChecker& checker, int factor = 4, const CollisionChecker* endChecker = nullptr);

// The check's settings, in one place (docs/design.md decision 13): along a move each part is
// probed with one voxel layer peeled off (a contact within the kerf is not a collision), at
// a move's ends whole; the animation is sampled 4 times finer than its keyframes.
struct CheckSettings {
    int peeledLayers = 1;    // voxel layers peeled off each part along a move
    int endLayers = 0;       // at a move's ends
    int resampleFactor = 4;  // samples per keyframe interval
};
inline constexpr CheckSettings kCheckSettings{};

// The check's two voxel checkers, built with kCheckSettings: `peeled` along a move, `whole`
// at its ends (AnimateOptions::peeled and ::touching take the same).
struct CheckCheckers {
    std::unique_ptr<CollisionChecker> peeled, whole;
};
CheckCheckers makeCheckCheckers(const Solid& source, const Labeling& labeling);
CheckCheckers makeCheckCheckers(const std::vector<Solid>& parts);  // one solid per part
// checkAnimation with those checkers and kCheckSettings.resampleFactor.
CheckResult checkAnimation(const std::vector<double>& times, const std::vector<std::vector<RigidTransform>>& poses,
                           const std::vector<Vec3>& pivots, const std::vector<std::pair<double, double>>& segments,
                           const CheckCheckers& checkers);

Animation animate(const KinematicTree& tree, const CollisionChecker& checker, const Solid& source,
                  const Labeling& labeling, const AnimateOptions& options);

}  // namespace transformable
