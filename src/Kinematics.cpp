#include "transformable/Kinematics.h"

#include <map>
#include <queue>
#include <stdexcept>

namespace transformable {

namespace {

glm::dquat toQuat(const glm::dmat3& r) { return glm::normalize(glm::quat_cast(r)); }

}  // namespace

RigidTransform jointTransform(const Vec3& pivot, const Vec3& direction, const JointState& st) {
    RigidTransform r;
    r.rotation = glm::mat3_cast(glm::normalize(st.rotation));
    r.translation = pivot - r.rotation * pivot + st.length * direction + st.slide;
    return r;
}

RigidTransform KinematicTree::relative(int part, const JointState& st) const {
    const PartJoint& j = parts[size_t(part)];
    return jointTransform(j.pivot, j.direction, st);
}

JointState KinematicTree::stateFor(int part, double s) const {
    const PartJoint& j = parts[size_t(part)];
    JointState st;
    glm::dquat q = j.target;
    if (q.w < 0) q = -q;  // the short way round
    st.rotation = glm::normalize(glm::slerp(glm::dquat(1, 0, 0, 0), q, s));
    st.length = s * j.targetLength;
    return st;
}

std::vector<RigidTransform> KinematicTree::forward(const std::vector<JointState>& states) const {
    if (states.size() != parts.size()) throw std::invalid_argument("forward: one state per part");
    std::vector<RigidTransform> world(parts.size());
    for (int p : order) {
        const RigidTransform local = relative(p, states[size_t(p)]);
        const int parent = parts[size_t(p)].parent;
        world[size_t(p)] = parent < 0 ? local : local.then(world[size_t(parent)]);
    }
    return world;
}

std::vector<RigidTransform> KinematicTree::pose(unsigned long long bits) const {
    std::vector<JointState> states(parts.size());
    for (size_t p = 0; p < parts.size(); ++p)
        states[p] = stateFor(int(p), (bits >> parts[p].group) & 1ull ? 1.0 : 0.0);
    return forward(states);
}

KinematicTree buildKinematics(const Skeleton& s, const std::vector<int>& bones, const std::vector<RigidTransform>& T) {
    if (bones.size() != T.size() || bones.empty()) throw std::invalid_argument("buildKinematics: one transform per part");
    const size_t n = bones.size();
    std::vector<int> partOfBone(s.bones.size(), -1);
    for (size_t i = 0; i < n; ++i) partOfBone[size_t(bones[i])] = int(i);
    KinematicTree k;
    k.parts.resize(n);

    // Base part: the first real bone met walking the tree from the root, breadth first.
    std::queue<int> q;
    q.push(s.root);
    std::vector<int> bfs;
    while (!q.empty()) {
        const int j = q.front();
        q.pop();
        for (int b : s.childBones(j)) {
            bfs.push_back(b);
            q.push(s.bones[size_t(b)].to);
        }
    }
    for (int b : bfs)
        if (partOfBone[size_t(b)] >= 0) {
            k.basePart = partOfBone[size_t(b)];
            break;
        }

    // Parent part: the nearest real ancestor bone (through virtual bones), else the base.
    for (size_t i = 0; i < n; ++i) {
        PartJoint& pj = k.parts[i];
        pj.part = int(i);
        const Bone& bone = s.bones[size_t(bones[i])];
        pj.pivot = s.joints[size_t(bone.from)].position;
        int parent = -1;
        for (int j = bone.from; parent < 0;) {
            const int pb = s.parentBone(j);
            if (pb < 0) break;
            if (partOfBone[size_t(pb)] >= 0) parent = partOfBone[size_t(pb)];
            j = s.bones[size_t(pb)].from;
        }
        if (int(i) == k.basePart) parent = -1;
        else if (parent < 0) parent = k.basePart;
        pj.parent = parent;
        // D = Tp^-1 Tc; D(x) = R (x - J) + J + t.
        const RigidTransform D = parent < 0 ? T[i] : T[i].then(T[size_t(parent)].inverse());
        pj.target = toQuat(D.rotation);
        const Vec3 t = D.apply(pj.pivot) - pj.pivot;
        pj.targetLength = glm::length(t);
        pj.direction = pj.targetLength > 0 ? t / pj.targetLength : Vec3(0.0);
    }
    for (size_t i = 0; i < n; ++i) {
        const int m = s.mirrorBone(bones[i]);
        k.parts[i].mirror = m >= 0 ? partOfBone[size_t(m)] : int(i);
    }
    // Groups: by joint (a central joint, or a mirrored pair); the base part's group is the root.
    std::map<int, int> groupOfJoint;
    for (size_t i = 0; i < n; ++i) {
        const Bone& bone = s.bones[size_t(bones[i])];
        int j = int(i) == k.basePart ? s.root : bone.from;
        if (s.joints[size_t(j)].symmetry == Symmetry::Right) j = s.joints[size_t(j)].mirror;
        auto it = groupOfJoint.find(j);
        if (it == groupOfJoint.end()) {
            JointGroup g;
            const Joint& joint = s.joints[size_t(j)];
            g.name = joint.symmetry == Symmetry::Left ? joint.name + "+" + s.joints[size_t(joint.mirror)].name : joint.name;
            k.groups.push_back(g);
            it = groupOfJoint.emplace(j, int(k.groups.size()) - 1).first;
        }
        k.parts[i].group = it->second;
        k.groups[size_t(it->second)].parts.push_back(int(i));
    }
    // Parents before children.
    std::vector<char> placed(n, 0);
    while (k.order.size() < n) {
        const size_t before = k.order.size();
        for (size_t i = 0; i < n; ++i)
            if (!placed[i] && (k.parts[i].parent < 0 || placed[size_t(k.parts[i].parent)])) {
                placed[i] = 1;
                k.order.push_back(int(i));
            }
        if (k.order.size() == before) throw std::logic_error("buildKinematics: parts form a cycle");
    }
    return k;
}

}  // namespace transformable
