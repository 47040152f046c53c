// Skeleton.h: the target skeleton (joints, bones, symmetry) and the operations on it
// that do not depend on a file format.
//
// A skeleton is a tree of bones rooted at `root`. Every bone goes from its parent-side
// joint (`from`) to its child-side joint (`to`); real bones carry a part, virtual bones
// only pass the chain on. Joints are central (on the sagittal plane) or one of a mirrored
// left/right pair. `validate` throws InputError for anything a later stage cannot use.
#pragma once

#include "transformable/Geometry.h"

#include <string>
#include <vector>

namespace transformable {

enum class Symmetry { Central, Left, Right };

const char* toString(Symmetry s);

struct Joint {
    std::string name;                  // unique
    Vec3 position{0.0};                // in the skeleton's coordinates
    Symmetry symmetry = Symmetry::Central;  // central, or one side of a pair
    int mirror = -1;                   // index of the mirror joint (left/right only)
};

struct Bone {
    std::string name;     // unique
    int from = -1;        // parent-side joint
    int to = -1;          // child-side joint
    bool isVirtual = false;  // a virtual bone carries no part
};

struct Skeleton {
    std::vector<Joint> joints;
    std::vector<Bone> bones;
    int root = -1;  // root joint

    int jointIndex(const std::string& name) const;  // -1 when absent
    int boneIndex(const std::string& name) const;   // -1 when absent
    size_t realBoneCount() const;
    size_t virtualBoneCount() const;
    size_t pairCount() const;     // mirrored joint pairs
    Box3 bounds() const;          // of the joint positions
    int parentBone(int joint) const;             // bone ending at `joint`, or -1 for the root
    std::vector<int> childBones(int joint) const;  // bones starting at `joint`
    int mirrorBone(int bone) const;  // bone whose ends mirror this one's (itself if central)
    double boneLength(int bone) const;

    // Checks names, references, mirrors, tree shape and bone lengths; throws InputError
    // naming `file`. Reorients bones so that `from` is the parent side.
    void validate(const std::string& file);
};

// Side of a joint read from its name (Left/Right words, L/R prefixes and suffixes,
// .L/.R, _l/_r, CMU's l/r prefixes such as "lhumerus"). `counterpart` receives the name
// with the side swapped. `lowercasePrefix` tells that the side came from a single
// lowercase letter (CMU style), which is only trusted when the counterpart exists.
struct NameSide {
    Symmetry side = Symmetry::Central;
    std::string counterpart;
    bool lowercasePrefix = false;
};
NameSide sideFromName(const std::string& name);

struct ClassifyOptions {
    Plane plane;                 // sagittal plane in the skeleton's coordinates
    double pairTolerance = 0.2;  // max |mirror(left) - right| / skeleton diagonal for a pair
};

struct ClassifyResult {
    std::vector<std::string> warnings;  // joints whose name and position disagree
};

// Assigns symmetry and mirrors to every joint: by name first (a name pair is kept when
// the two positions mirror each other within the tolerance), then by position (an
// unclassified off-plane joint with an unclassified mirror image becomes a pair, its
// positive side left). The rest is central.
ClassifyResult classifySymmetry(Skeleton& skeleton, const ClassifyOptions& options = {});

// Removes joints that coincide with their parent (zero-length bones in BVH files).
void collapseZeroLengthBones(Skeleton& skeleton, double tolerance);

// Makes real only the bones that start at one of `joints` (or are named in it), with the
// mirrors of those joints; drops virtual chains that lead to no real bone. Unknown names
// throw InputError naming `file`.
void applyInclude(Skeleton& skeleton, const std::vector<std::string>& joints,
                  const std::string& file);

// Reduces the number of real bones to at most `maxBones` by merging the shortest bones
// into their parents, a mirrored pair at a time so that the skeleton stays symmetric:
// a bone whose parent joint has no other child is merged into its parent bone (which then
// reaches the bone's end); a leaf bone at a branch is removed with its end joint; any
// other bone becomes virtual.
void simplify(Skeleton& skeleton, size_t maxBones);

// Drops virtual bones that lead to no real bone.
void pruneVirtualLeaves(Skeleton& skeleton);

}  // namespace transformable
