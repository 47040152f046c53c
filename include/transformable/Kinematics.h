// Kinematics.h: the kinematic tree of a segmentation and its forward kinematics
// (docs/design.md decision 9).
//
// In: the optimized skeleton S (source pose), the target skeleton T and each part's final
// transform Ti (Segment.h). Out: for every part its parent part and joint, grouped into
// joint groups (a central joint, or a mirrored pair, moving together); each part's motion
// relative to its parent, D = Tp^-1 Tc, split into a rotation q about the source joint
// position and a translation t (the telescopic rod, l from 0 to |t|). The first real bone
// reached from the root is the base part: the root group moves it, and with it the whole
// model; every other part without a real ancestor hangs from the base. Forward kinematics
// gives every part's world transform for any group state; all 0 is the source pose and all
// 1 is exactly the segmentation's transformed pose.
#pragma once

#include "transformable/Geometry.h"
#include "transformable/Skeleton.h"

#include <glm/gtc/quaternion.hpp>

#include <string>
#include <vector>

namespace transformable {

// A joint state: a rotation about the joint and a slide of l along the joint's direction.
struct JointState {
    glm::dquat rotation{1.0, 0.0, 0.0, 0.0};  // unit quaternion (w, x, y, z)
    double length = 0.0;                       // l, from 0 to |t|
    Vec3 slide{0.0};                           // a free slide on top of the rod, in the parent's rest frame (zero but in a move planned with one)
};

// The motion x -> R (x - pivot) + pivot + l * direction + slide of a joint in state `s`.
RigidTransform jointTransform(const Vec3& pivot, const Vec3& direction, const JointState& s);

struct PartJoint {
    int part = -1;             // this part
    int parent = -1;           // parent part (-1: the base part, moved relative to the world)
    int group = -1;            // its joint group
    int mirror = -1;           // the part of the mirror bone (itself for a central bone)
    Vec3 pivot{0.0};           // joint position in the source pose
    glm::dquat target{1.0, 0.0, 0.0, 0.0};  // q: the final relative rotation
    Vec3 direction{0.0};       // unit direction of t (zero when t is zero)
    double targetLength = 0.0;  // |t|
};

struct JointGroup {
    std::string name;          // the central joint's name, or "<left>+<right>"
    std::vector<int> parts;    // parts whose joints belong to this group (they move together)
};

struct KinematicTree {
    std::vector<PartJoint> parts;   // one per part, in part order
    std::vector<JointGroup> groups;
    std::vector<int> order;         // parts, parents before children
    int basePart = -1;

    // Relative motion of a part at `state`: x -> R (x - pivot) + pivot + l * direction.
    RigidTransform relative(int part, const JointState& state) const;
    // World transforms of every part, given each part's joint state.
    std::vector<RigidTransform> forward(const std::vector<JointState>& partStates) const;
    // A part's joint at fraction s of its way: slerp(1, q, s) and l = s |t|.
    JointState stateFor(int part, double s) const;
    // World transforms with every group at 0 or 1 (bit g of `bits` for group g).
    std::vector<RigidTransform> pose(unsigned long long bits) const;
};

// `parts` lists the real bone of each part (Objective::bones()); `transforms` their Ti.
KinematicTree buildKinematics(const Skeleton& s, const std::vector<int>& parts,
                              const std::vector<RigidTransform>& transforms);

}  // namespace transformable
