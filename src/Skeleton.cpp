#include "transformable/Skeleton.h"

#include "transformable/Error.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <queue>
#include <set>

namespace transformable {

const char* toString(Symmetry s) {
    switch (s) {
        case Symmetry::Left: return "left";
        case Symmetry::Right: return "right";
        default: return "central";
    }
}

int Skeleton::jointIndex(const std::string& name) const {
    for (size_t i = 0; i < joints.size(); ++i)
        if (joints[i].name == name) return int(i);
    return -1;
}

int Skeleton::boneIndex(const std::string& name) const {
    for (size_t i = 0; i < bones.size(); ++i)
        if (bones[i].name == name) return int(i);
    return -1;
}

size_t Skeleton::realBoneCount() const {
    return size_t(std::count_if(bones.begin(), bones.end(), [](const Bone& b) { return !b.isVirtual; }));
}

size_t Skeleton::virtualBoneCount() const { return bones.size() - realBoneCount(); }

size_t Skeleton::pairCount() const {
    return size_t(std::count_if(joints.begin(), joints.end(),
                                [](const Joint& j) { return j.symmetry == Symmetry::Left; }));
}

Box3 Skeleton::bounds() const {
    Box3 b;
    for (const auto& j : joints) b.extend(j.position);
    return b;
}

int Skeleton::parentBone(int joint) const {
    for (size_t i = 0; i < bones.size(); ++i)
        if (bones[i].to == joint) return int(i);
    return -1;
}

std::vector<int> Skeleton::childBones(int joint) const {
    std::vector<int> r;
    for (size_t i = 0; i < bones.size(); ++i)
        if (bones[i].from == joint) r.push_back(int(i));
    return r;
}

namespace {
int mirrorJoint(const Skeleton& s, int j) {
    return s.joints[size_t(j)].symmetry == Symmetry::Central ? j : s.joints[size_t(j)].mirror;
}
}  // namespace

int Skeleton::mirrorBone(int bone) const {
    const Bone& b = bones[size_t(bone)];
    const int f = mirrorJoint(*this, b.from), t = mirrorJoint(*this, b.to);
    for (size_t i = 0; i < bones.size(); ++i)
        if ((bones[i].from == f && bones[i].to == t) || (bones[i].from == t && bones[i].to == f))
            return int(i);
    return -1;
}

double Skeleton::boneLength(int bone) const {
    const Bone& b = bones[size_t(bone)];
    return glm::length(joints[size_t(b.to)].position - joints[size_t(b.from)].position);
}

namespace {

// Valid UTF-8 (shortest forms, no surrogates, at most U+10FFFF) without C0 or C1 control
// characters: names go into JSON, glTF and EXR headers, which reject anything else.
bool printableUtf8(const std::string& s) {
    auto byte = [&](size_t i) { return static_cast<unsigned char>(s[i]); };
    for (size_t i = 0; i < s.size();) {
        const unsigned char c = byte(i);
        if (c < 0x80) {
            if (c < 0x20 || c == 0x7f) return false;
            ++i;
            continue;
        }
        size_t n;
        unsigned char lo = 0x80, hi = 0xbf;  // the second byte's range
        if (c >= 0xc2 && c <= 0xdf) n = 2;
        else if (c == 0xe0) n = 3, lo = 0xa0;
        else if (c >= 0xe1 && c <= 0xef) n = 3, hi = c == 0xed ? 0x9f : 0xbf;
        else if (c == 0xf0) n = 4, lo = 0x90;
        else if (c >= 0xf1 && c <= 0xf3) n = 4;
        else if (c == 0xf4) n = 4, hi = 0x8f;
        else return false;
        if (i + n > s.size() || byte(i + 1) < lo || byte(i + 1) > hi) return false;
        for (size_t k = 2; k < n; ++k)
            if (byte(i + k) < 0x80 || byte(i + k) > 0xbf) return false;
        if (c == 0xc2 && byte(i + 1) <= 0x9f) return false;  // U+0080..U+009F: C1 controls
        i += n;
    }
    return true;
}

}  // namespace

void Skeleton::validate(const std::string& file) {
    auto fail = [&](const std::string& what) { throw InputError(file, what); };
    if (joints.empty()) fail("skeleton has no joints");
    std::set<std::string> names;
    // Bone names become file names (parts/<bone>.obj): no folders, no control characters.
    auto checkName = [&](const std::string& kind, const std::string& n) {
        if (!printableUtf8(n)) fail("a " + kind + " name is not printable UTF-8");
        if (n.find_first_of("/\\") != std::string::npos || n == "." || n == "..")
            fail(kind + " name '" + n + "' cannot be a file name (no '/', '\\', '.' or '..')");
    };
    for (const auto& j : joints) {
        if (j.name.empty()) fail("a joint has an empty name");
        checkName("joint", j.name);
        if (!names.insert(j.name).second) fail("duplicate joint name '" + j.name + "'");
        if (!isFinite(j.position)) fail("joint '" + j.name + "' has a non-finite position");
    }
    names.clear();
    for (const auto& b : bones) {
        if (b.name.empty()) fail("a bone has an empty name");
        checkName("bone", b.name);
        if (!names.insert(b.name).second) fail("duplicate bone name '" + b.name + "'");
        if (b.from < 0 || b.to < 0 || size_t(b.from) >= joints.size() || size_t(b.to) >= joints.size())
            fail("bone '" + b.name + "' refers to an unknown joint");
        if (b.from == b.to) fail("bone '" + b.name + "' starts and ends at the same joint");
    }
    for (size_t i = 0; i < joints.size(); ++i) {
        const Joint& j = joints[i];
        if (j.symmetry == Symmetry::Central) {
            if (j.mirror >= 0) fail("central joint '" + j.name + "' must not name a mirror");
            continue;
        }
        if (j.mirror < 0 || size_t(j.mirror) >= joints.size())
            fail(std::string(toString(j.symmetry)) + " joint '" + j.name + "' has no mirror joint");
        const Joint& m = joints[size_t(j.mirror)];
        const Symmetry want = j.symmetry == Symmetry::Left ? Symmetry::Right : Symmetry::Left;
        if (m.symmetry != want)
            fail(std::string(toString(j.symmetry)) + " joint '" + j.name + "' has mirror '" + m.name +
                 "', which is not a " + toString(want) + " joint");
        if (m.mirror != int(i))
            fail("joint '" + m.name + "' does not name '" + j.name + "' as its mirror");
    }
    if (bones.empty()) fail("skeleton has no bones");
    if (realBoneCount() == 0) fail("skeleton has no real (non-virtual) bone");

    // Root: given, or the central joint with the most bones.
    std::vector<int> degree(joints.size(), 0);
    for (const auto& b : bones) {
        ++degree[size_t(b.from)];
        ++degree[size_t(b.to)];
    }
    if (root < 0) {
        int best = -1;
        for (size_t i = 0; i < joints.size(); ++i) {
            if (joints[i].symmetry != Symmetry::Central) continue;
            if (best < 0 || degree[i] > degree[size_t(best)]) best = int(i);
        }
        if (best < 0) fail("skeleton has no central joint to be its root");
        root = best;
    }
    if (size_t(root) >= joints.size()) fail("root joint is unknown");

    // Tree: connected and acyclic; reorient every bone away from the root.
    std::vector<std::vector<int>> adjacent(joints.size());
    for (size_t i = 0; i < bones.size(); ++i) {
        adjacent[size_t(bones[i].from)].push_back(int(i));
        adjacent[size_t(bones[i].to)].push_back(int(i));
    }
    std::vector<char> seen(joints.size(), 0), boneSeen(bones.size(), 0);
    std::queue<int> q;
    q.push(root);
    seen[size_t(root)] = 1;
    while (!q.empty()) {
        const int j = q.front();
        q.pop();
        for (int bi : adjacent[size_t(j)]) {
            if (boneSeen[size_t(bi)]) continue;
            boneSeen[size_t(bi)] = 1;
            Bone& b = bones[size_t(bi)];
            if (b.to == j) std::swap(b.from, b.to);
            if (seen[size_t(b.to)]) fail("bones form a cycle through joint '" + joints[size_t(b.to)].name + "'");
            seen[size_t(b.to)] = 1;
            q.push(b.to);
        }
    }
    for (size_t i = 0; i < joints.size(); ++i)
        if (!seen[i]) fail("joint '" + joints[i].name + "' is not connected to the root '" + joints[size_t(root)].name + "'");

    const double diag = bounds().diagonal();
    if (!(diag > 0.0)) fail("all joints are at the same position");
    for (size_t i = 0; i < bones.size(); ++i)
        if (boneLength(int(i)) <= 1e-9 * diag) fail("bone '" + bones[i].name + "' has zero length");
    for (size_t i = 0; i < bones.size(); ++i) {
        const int m = mirrorBone(int(i));
        if (m < 0) fail("bone '" + bones[i].name + "' has no mirror bone between the mirrors of its joints");
        if (bones[size_t(m)].isVirtual != bones[i].isVirtual)
            fail("bone '" + bones[i].name + "' and its mirror '" + bones[size_t(m)].name + "' differ in being virtual");
    }
}

// ---------------------------------------------------------------------------------------
// Names

namespace {

bool isUpper(char c) { return std::isupper(static_cast<unsigned char>(c)) != 0; }
bool isLower(char c) { return std::islower(static_cast<unsigned char>(c)) != 0; }

}  // namespace

NameSide sideFromName(const std::string& full) {
    NameSide r;
    const size_t ns = full.find_last_of(":|");
    const size_t start = ns == std::string::npos ? 0 : ns + 1;
    const std::string name = full.substr(start);
    const std::string prefix = full.substr(0, start);
    auto make = [&](Symmetry s, const std::string& other, bool lower = false) {
        r.side = s;
        r.counterpart = prefix + other;
        r.lowercasePrefix = lower;
        return r;
    };
    // Whole words: Left/Right in any of three cases.
    static const std::pair<const char*, const char*> words[] = {
        {"Left", "Right"}, {"left", "right"}, {"LEFT", "RIGHT"}};
    for (const auto& w : words) {
        for (int side = 0; side < 2; ++side) {
            const std::string a = side == 0 ? w.first : w.second, b = side == 0 ? w.second : w.first;
            const size_t p = name.find(a);
            if (p == std::string::npos) continue;
            std::string other = name;
            other.replace(p, a.size(), b);
            return make(side == 0 ? Symmetry::Left : Symmetry::Right, other);
        }
    }
    if (name.size() >= 3) {
        // Suffixes: .L _L -L " L" and lowercase forms.
        const char sep = name[name.size() - 2], s = name.back();
        if ((sep == '.' || sep == '_' || sep == '-' || sep == ' ') &&
            (s == 'L' || s == 'R' || s == 'l' || s == 'r')) {
            const bool left = s == 'L' || s == 'l';
            const char o = s == 'L' ? 'R' : s == 'R' ? 'L' : s == 'l' ? 'r' : 'l';
            return make(left ? Symmetry::Left : Symmetry::Right, name.substr(0, name.size() - 1) + o);
        }
        // A middle token: "Bip01 L Thigh", "arm_l_upper".
        auto isSep = [](char c) { return c == '.' || c == '_' || c == '-' || c == ' '; };
        for (size_t k = 1; k + 1 < name.size(); ++k) {
            const char c = name[k];
            if (isSep(name[k - 1]) && isSep(name[k + 1]) && (c == 'L' || c == 'R' || c == 'l' || c == 'r')) {
                const bool left = c == 'L' || c == 'l';
                const char o = c == 'L' ? 'R' : c == 'R' ? 'L' : c == 'l' ? 'r' : 'l';
                std::string other = name;
                other[k] = o;
                return make(left ? Symmetry::Left : Symmetry::Right, other);
            }
        }
        // Prefixes: L_ L. L- "L " and lowercase forms.
        const char p = name[0], psep = name[1];
        if ((p == 'L' || p == 'R' || p == 'l' || p == 'r') &&
            (psep == '.' || psep == '_' || psep == '-' || psep == ' ')) {
            const bool left = p == 'L' || p == 'l';
            const char o = p == 'L' ? 'R' : p == 'R' ? 'L' : p == 'l' ? 'r' : 'l';
            return make(left ? Symmetry::Left : Symmetry::Right, std::string(1, o) + name.substr(1));
        }
        // "LHipJoint", "RHand": a capital L/R before another capital.
        if ((p == 'L' || p == 'R') && isUpper(psep) && isLower(name[2]))
            return make(p == 'L' ? Symmetry::Left : Symmetry::Right, std::string(1, p == 'L' ? 'R' : 'L') + name.substr(1));
        // CMU "lhumerus", "rfemur": trusted only when the counterpart exists.
        if ((p == 'l' || p == 'r') && isLower(psep))
            return make(p == 'l' ? Symmetry::Left : Symmetry::Right, std::string(1, p == 'l' ? 'r' : 'l') + name.substr(1), true);
    }
    return r;
}

ClassifyResult classifySymmetry(Skeleton& s, const ClassifyOptions& o) {
    ClassifyResult result;
    const size_t n = s.joints.size();
    const double diag = std::max(s.bounds().diagonal(), 1e-300);
    std::vector<char> done(n, 0);
    for (auto& j : s.joints) {
        j.symmetry = Symmetry::Central;
        j.mirror = -1;
    }
    // By name, confirmed by position.
    for (size_t i = 0; i < n; ++i) {
        if (done[i]) continue;
        const NameSide ns = sideFromName(s.joints[i].name);
        if (ns.side == Symmetry::Central) continue;
        const int k = s.jointIndex(ns.counterpart);
        if (k >= 0 && ns.side == Symmetry::Right && sideFromName(s.joints[size_t(k)].name).side == Symmetry::Left)
            continue;  // the pair is judged once, from its left joint
        if (k < 0 || done[size_t(k)]) {
            if (!ns.lowercasePrefix)
                result.warnings.push_back("joint '" + s.joints[i].name + "' is named as a " + toString(ns.side) +
                                          " joint but '" + ns.counterpart + "' does not exist; treated as central");
            continue;
        }
        const size_t l = ns.side == Symmetry::Left ? i : size_t(k), r = ns.side == Symmetry::Left ? size_t(k) : i;
        const double err = glm::length(o.plane.mirror(s.joints[l].position) - s.joints[r].position) / diag;
        if (err > o.pairTolerance) {
            result.warnings.push_back("joints '" + s.joints[l].name + "' and '" + s.joints[r].name +
                                      "' are named as a pair but are not mirror images; treated as central");
            continue;
        }
        s.joints[l].symmetry = Symmetry::Left;
        s.joints[r].symmetry = Symmetry::Right;
        s.joints[l].mirror = int(r);
        s.joints[r].mirror = int(l);
        done[l] = done[r] = 1;
    }
    // By position: off-plane joints whose mirror image is another unclassified joint.
    const double offPlane = 0.02 * diag, match = 0.05 * diag;
    for (size_t i = 0; i < n; ++i) {
        if (done[i]) continue;
        const double di = o.plane.signedDistance(s.joints[i].position);
        if (std::abs(di) <= offPlane) continue;
        int best = -1;
        double bestErr = match;
        for (size_t k = 0; k < n; ++k) {
            if (k == i || done[k]) continue;
            if (o.plane.signedDistance(s.joints[k].position) * di >= 0.0) continue;
            const double err = glm::length(o.plane.mirror(s.joints[i].position) - s.joints[k].position);
            if (err < bestErr) {
                bestErr = err;
                best = int(k);
            }
        }
        if (best < 0) continue;
        const size_t l = di > 0 ? i : size_t(best), r = di > 0 ? size_t(best) : i;
        s.joints[l].symmetry = Symmetry::Left;
        s.joints[r].symmetry = Symmetry::Right;
        s.joints[l].mirror = int(r);
        s.joints[r].mirror = int(l);
        done[l] = done[r] = 1;
    }
    return result;
}

// ---------------------------------------------------------------------------------------
// Editing

namespace {

// Drops the marked joints (whose bones the caller has already moved or marked) and the
// marked bones, remapping every index.
void rebuild(Skeleton& s, const std::vector<char>& dropJoint, const std::vector<char>& dropBone) {
    std::vector<int> remap(s.joints.size(), -1);
    std::vector<Joint> joints;
    for (size_t i = 0; i < s.joints.size(); ++i)
        if (!dropJoint[i]) {
            remap[i] = int(joints.size());
            joints.push_back(s.joints[i]);
        }
    for (auto& j : joints) {
        if (j.mirror >= 0) j.mirror = remap[size_t(j.mirror)];
        if (j.mirror < 0) j.symmetry = Symmetry::Central;
    }
    std::vector<Bone> bones;
    for (size_t i = 0; i < s.bones.size(); ++i) {
        if (dropBone[i]) continue;
        Bone b = s.bones[i];
        b.from = remap[size_t(b.from)];
        b.to = remap[size_t(b.to)];
        if (b.from >= 0 && b.to >= 0) bones.push_back(b);
    }
    s.root = s.root >= 0 ? remap[size_t(s.root)] : -1;
    s.joints = std::move(joints);
    s.bones = std::move(bones);
}

}  // namespace

void collapseZeroLengthBones(Skeleton& s, double tolerance) {
    for (;;) {
        int found = -1;
        for (size_t i = 0; i < s.bones.size() && found < 0; ++i)
            if (s.boneLength(int(i)) <= tolerance) found = int(i);
        if (found < 0) return;
        const Bone b = s.bones[size_t(found)];
        for (auto& c : s.bones)
            if (c.from == b.to) c.from = b.from;
        std::vector<char> dropJoint(s.joints.size(), 0), dropBone(s.bones.size(), 0);
        dropJoint[size_t(b.to)] = 1;
        dropBone[size_t(found)] = 1;
        rebuild(s, dropJoint, dropBone);
    }
}

void pruneVirtualLeaves(Skeleton& s) {
    for (;;) {
        std::vector<char> dropJoint(s.joints.size(), 0), dropBone(s.bones.size(), 0);
        bool any = false;
        for (size_t i = 0; i < s.bones.size(); ++i) {
            const Bone& b = s.bones[i];
            if (b.isVirtual && s.childBones(b.to).empty()) {
                dropBone[i] = 1;
                dropJoint[size_t(b.to)] = 1;
                any = true;
            }
        }
        if (!any) return;
        rebuild(s, dropJoint, dropBone);
    }
}

void applyInclude(Skeleton& s, const std::vector<std::string>& names, const std::string& file) {
    std::vector<char> realJoint(s.joints.size(), 0), realBone(s.bones.size(), 0);
    for (const auto& n : names) {
        const int j = s.jointIndex(n), b = s.boneIndex(n);
        if (j < 0 && b < 0) throw InputError(file, "target.include: no joint or bone named '" + n + "'");
        if (j >= 0) {
            realJoint[size_t(j)] = 1;
            if (s.joints[size_t(j)].mirror >= 0) realJoint[size_t(s.joints[size_t(j)].mirror)] = 1;
        }
        if (b >= 0) {
            realBone[size_t(b)] = 1;
            const int m = s.mirrorBone(b);
            if (m >= 0) realBone[size_t(m)] = 1;
        }
    }
    for (size_t i = 0; i < s.bones.size(); ++i)
        s.bones[i].isVirtual = !(realBone[i] || realJoint[size_t(s.bones[i].from)]);
    pruneVirtualLeaves(s);
}

void simplify(Skeleton& s, size_t maxBones) {
    if (maxBones == 0) return;
    while (s.realBoneCount() > maxBones) {
        int shortest = -1;
        for (size_t i = 0; i < s.bones.size(); ++i) {
            if (s.bones[i].isVirtual) continue;
            if (shortest < 0 || s.boneLength(int(i)) < s.boneLength(shortest) - 1e-12) shortest = int(i);
        }
        std::vector<std::string> group{s.bones[size_t(shortest)].name};
        const int m = s.mirrorBone(shortest);
        if (m >= 0 && m != shortest) group.push_back(s.bones[size_t(m)].name);
        for (const auto& name : group) {
            const int bi = s.boneIndex(name);
            if (bi < 0) continue;
            const Bone b = s.bones[size_t(bi)];
            std::vector<char> dropJoint(s.joints.size(), 0), dropBone(s.bones.size(), 0);
            const int parent = s.parentBone(b.from);
            if (parent >= 0 && s.childBones(b.from).size() == 1) {
                // A chain: the parent bone now reaches b's end; it is real if either was.
                Bone& a = s.bones[size_t(parent)];
                if (a.isVirtual) a.name = b.name;
                a.isVirtual = a.isVirtual && b.isVirtual;
                a.to = b.to;
                dropBone[size_t(bi)] = 1;
                dropJoint[size_t(b.from)] = 1;
            } else if (s.childBones(b.to).empty()) {
                dropBone[size_t(bi)] = 1;  // a leaf at a branch: its end joint goes with it
                dropJoint[size_t(b.to)] = 1;
            } else {
                s.bones[size_t(bi)].isVirtual = true;  // a branch: keep the joint, drop the part
                continue;
            }
            rebuild(s, dropJoint, dropBone);
        }
        pruneVirtualLeaves(s);
    }
}

}  // namespace transformable
