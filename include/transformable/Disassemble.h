// Disassemble.h: can a pose of the parts be taken apart, one unit of parts at a time?
// (assembly by disassembly; docs/design.md decision 19)
//
// In: a collision checker over the parts, the pose to take apart (one world transform per
// part, usually the transformed pose), each part's box in its own frame (where the checker
// finds its material), the units that leave together (a joint group) and which stay. Out: for
// every unit and each of its ways out, the parts that way runs into; then an order that takes
// out, again and again, a unit with a way clear of the parts still there, and the units left
// when none can leave. The ways are 26 straight lines (the faces, edges and corners of a
// cube), followed until the unit's boxes are clear of the others', and, when every unit has
// pivots, 26 turns (about those 26 axes, through each part's pivot, its joint) up to
// maxTurnDeg: the rod's two motions (docs/design.md decision 10). Read backwards, the order
// puts every unit in along a clear way; a unit left over is locked in by the parts around it
// in any order, which is where the planner fails.
//
// Preconditions: the pose itself is free (no pair collides where it is), since a pair that
// collides at the start blocks every way. The checker is const and thread-safe, so the ways
// are tested in parallel; the result does not depend on the thread count.
#pragma once

#include "transformable/Collision.h"
#include "transformable/Geometry.h"
#include "transformable/Kinematics.h"

#include <vector>

namespace transformable {

// Parts that leave together: part k moves by the unit's motion reflected by `reflect[k]` (a
// mirror pair: one of them mirrored) and turns about `pivot[k]`.
struct DisassemblyUnit {
    std::vector<int> parts;
    std::vector<glm::dmat3> reflect;  // one per part (empty: the identity for every part)
    std::vector<Vec3> pivot;          // one per part, in the pose's world frame (empty: no turning ways)
};

struct DisassembleOptions {
    double step = 0.0;                   // how far one step moves a point of a part, at most; > 0 (the voxel size)
    double maxTurnDeg = 90.0;            // a turning way is clear when it turns this far without a collision (0: no turns)
    double maxDistance = 0.0;            // a straight way is clear when it goes this far without a collision (0: until the boxes part)
    std::vector<DisassemblyUnit> units;  // what leaves together (empty: each part alone, no pivots); every part in one unit
    std::vector<char> fixed;             // per unit (or empty: none): units that stay, never taken out
};

struct DisassembleResult {
    std::vector<Vec3> directions;  // the 26 unit directions: of the straight ways, then the turns' axes
    bool turns = false;            // the turning ways were tested (every unit had pivots)
    std::vector<DisassemblyUnit> units;  // the options' units, or one per part
    // [unit][way]: the parts on that way out, ascending, a unit's own part where two of its
    // parts run into each other. Way k < 26 is straight along directions[k]; way 26 + k turns
    // about directions[k] (right-handed).
    std::vector<std::vector<std::vector<int>>> blockers;
    std::vector<int> order;  // units in the order they are taken out
    std::vector<int> way;    // per entry of `order`: the way it leaves by
    std::vector<int> stuck;  // units (not fixed) that cannot leave, ascending
    size_t queries = 0;      // pair tests made
    double seconds = 0.0;

    bool free() const { return stuck.empty(); }
    // The first way by which `unit` leaves while the parts marked in `present` are there (its
    // own parts count as there), or -1.
    int clearWay(int unit, const std::vector<char>& present) const;
    bool leaves(int unit, const std::vector<char>& present) const { return clearWay(unit, present) >= 0; }
};

// Throws std::invalid_argument when the sizes do not match, a part is in no unit or in two,
// the step is not positive or maxTurnDeg is outside 0 to 180.
DisassembleResult disassemble(const CollisionChecker& checker, const std::vector<RigidTransform>& pose,
                              const std::vector<Box3>& partBoxes, const DisassembleOptions& options);

// The joint groups of `tree` as units, taken out of its transformed pose (every group at its
// goal): a group's parts leave together, a mirror partner of the group's first part mirrored
// about the plane of `sagittalNormal`, each part turning about its joint; the base part's
// group stays, since every other part is carried by it. `partBoxes` are the parts' boxes in
// the source pose.
// `options` gives the step and the ways' lengths; its units and fixed flags are replaced.
DisassembleResult disassembleGroups(const KinematicTree& tree, const CollisionChecker& checker,
                                    const std::vector<Box3>& partBoxes, const Vec3& sagittalNormal,
                                    const DisassembleOptions& options);

// The parts of `tree` one at a time, taken out of its rest pose (the source, every group at
// rest), each turning about its joint; the base part stays. The planner's first moves start
// here, and it moves a group's parts one at a time when they fail together, so a part stuck
// here (two arms whose cut interlocks) is where its planning fails. `partBoxes` and
// `options` as for disassembleGroups.
DisassembleResult disassembleParts(const KinematicTree& tree, const CollisionChecker& checker,
                                   const std::vector<Box3>& partBoxes, const DisassembleOptions& options);

}  // namespace transformable
