#include "transformable/io/SkeletonIO.h"

#include "../JsonUtil.h"
#include "transformable/Error.h"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <sys/stat.h>

namespace transformable::io {

using internal::json;
using internal::JsonObject;

namespace {

std::string lowercase(std::string s) {
    for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::string extensionOf(const std::string& path) {
    const size_t slash = path.find_last_of('/');
    const size_t dot = path.find_last_of('.');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
    return lowercase(path.substr(dot + 1));
}

void checkReadableFile(const std::string& path) {
    struct stat st {};
    if (stat(path.c_str(), &st) != 0) throw InputError(path, "no such file");
    if (S_ISDIR(st.st_mode)) throw InputError(path, "is a folder, not a skeleton file");
    if (st.st_size == 0) throw InputError(path, "file is empty");
}

// Names bones after their parent joint (Blender's convention: a bone is named after the
// joint at its head); a joint with several children names each bone "<joint>_<child>".
void nameBones(Skeleton& s) {
    std::set<std::string> used;
    for (auto& b : s.bones) {
        const size_t siblings = s.childBones(b.from).size();
        std::string name = s.joints[size_t(b.from)].name;
        if (siblings > 1) name += "_" + s.joints[size_t(b.to)].name;
        std::string unique = name;
        for (int k = 2; used.count(unique); ++k) unique = name + "." + std::to_string(k);
        used.insert(unique);
        b.name = unique;
    }
}

// Shared ending of the BVH and rigged importers.
SkeletonReadResult finishImported(Skeleton s, const std::string& format, const std::string& file) {
    if (s.joints.empty()) throw InputError(file, "skeleton has no joints");
    if (s.bones.empty()) throw InputError(file, "skeleton has no bones");
    for (const auto& j : s.joints)
        if (!isFinite(j.position)) throw InputError(file, "joint '" + j.name + "' has a non-finite position");
    const double diag = s.bounds().diagonal();
    if (!(diag > 0.0)) throw InputError(file, "all joints are at the same position");
    collapseZeroLengthBones(s, 1e-6 * diag);
    nameBones(s);
    SkeletonReadResult r;
    ClassifyOptions co;
    co.plane.point = s.joints[size_t(std::max(s.root, 0))].position;
    r.warnings = classifySymmetry(s, co).warnings;
    s.validate(file);
    r.skeleton = std::move(s);
    r.format = format;
    return r;
}

// ---------------------------------------------------------------------------------------
// BVH

class BvhTokens {
public:
    BvhTokens(std::istream& in, std::string file) : file_(std::move(file)) {
        std::string line;
        int n = 0;
        while (std::getline(in, line)) {
            ++n;
            std::istringstream ls(line);
            std::string w;
            while (ls >> w) tokens_.push_back({w, n});
        }
        if (in.bad()) throw InputError(file_, "cannot read");
    }
    bool done() const { return pos_ >= tokens_.size(); }
    size_t left() const { return tokens_.size() - pos_; }
    int line() const { return done() ? 0 : tokens_[pos_].line; }
    // Whether every token from here on is a finite number.
    bool restAreNumbers() const {
        double d;
        for (size_t i = pos_; i < tokens_.size(); ++i)
            if (!finiteNumber(tokens_[i].text, d)) return false;
        return true;
    }
    const std::string& peek() const {
        static const std::string none;
        return done() ? none : tokens_[pos_].text;
    }
    std::string next(const char* what) {
        if (done()) fail(std::string("unexpected end of file, expected ") + what);
        return tokens_[pos_++].text;
    }
    void expect(const char* word) {
        const std::string w = next(word);
        if (w != word) failBefore("expected '" + std::string(word) + "', got '" + w + "'");
    }
    double number(const char* what) {
        const std::string w = next(what);
        double d;
        if (!finiteNumber(w, d)) failBefore(std::string("expected ") + what + ", got '" + w + "'");
        return d;
    }
    // The whole of `w` as a finite number.
    static bool finiteNumber(const std::string& w, double& d) {
        char* end = nullptr;
        d = std::strtod(w.c_str(), &end);
        return end != w.c_str() && *end == '\0' && std::isfinite(d);
    }
    long long integer(const char* what, long long lo, long long hi) {
        const double d = number(what);
        if (d != std::floor(d) || d < double(lo) || d > double(hi))
            failBefore(std::string(what) + " must be a whole number from " + std::to_string(lo) + " to " + std::to_string(hi));
        return static_cast<long long>(d);
    }
    [[noreturn]] void fail(const std::string& what) const {
        const int line = tokens_.empty() ? 0 : done() ? tokens_.back().line : tokens_[pos_].line;
        throw InputError(file_, "line " + std::to_string(line) + ": " + what);
    }
    [[noreturn]] void failBefore(const std::string& what) const {
        const int line = pos_ > 0 ? tokens_[pos_ - 1].line : 0;
        throw InputError(file_, "line " + std::to_string(line) + ": " + what);
    }

private:
    struct Token {
        std::string text;
        int line;
    };
    std::vector<Token> tokens_;
    size_t pos_ = 0;
    std::string file_;
};

struct BvhParser {
    BvhTokens& t;
    Skeleton s;
    size_t channels = 0;
    std::set<std::string> names;

    int addJoint(const std::string& name, const Vec3& position, int parent) {
        if (!names.insert(name).second) t.failBefore("duplicate joint name '" + name + "'");
        if (s.joints.size() >= 100000) t.fail("more than 100000 joints");
        Joint j;
        j.name = name;
        j.position = position;
        s.joints.push_back(j);
        const int index = int(s.joints.size()) - 1;
        if (parent >= 0) {
            Bone b;
            b.from = parent;
            b.to = index;
            s.bones.push_back(b);
        }
        return index;
    }

    Vec3 offset() {
        t.expect("OFFSET");
        const double x = t.number("an OFFSET x"), y = t.number("an OFFSET y"), z = t.number("an OFFSET z");
        return Vec3(x, y, z);
    }

    void joint(const std::string& name, const Vec3& parentPosition, int parent, int depth) {
        if (depth > 1000) t.fail("joints nested deeper than 1000 levels");
        t.expect("{");
        const Vec3 position = parentPosition + offset();
        const int self = addJoint(name, position, parent);
        t.expect("CHANNELS");
        const long long n = t.integer("a channel count", 0, 6);
        static const std::set<std::string> known{"Xposition", "Yposition", "Zposition",
                                                 "Xrotation", "Yrotation", "Zrotation"};
        for (long long k = 0; k < n; ++k) {
            const std::string c = t.next("a channel name");
            if (!known.count(c)) t.failBefore("unknown channel '" + c + "'");
        }
        channels += size_t(n);
        int ends = 0;
        for (;;) {
            const std::string w = t.next("JOINT, End Site or '}'");
            if (w == "}") return;
            if (w == "JOINT") {
                joint(t.next("a joint name"), position, self, depth + 1);
            } else if (w == "End") {
                t.expect("Site");
                t.expect("{");
                const Vec3 end = position + offset();
                t.expect("}");
                addJoint(name + "_end" + (ends ? std::to_string(ends + 1) : ""), end, self);
                ++ends;
            } else {
                t.failBefore("expected JOINT, End Site or '}', got '" + w + "'");
            }
        }
    }
};

}  // namespace

SkeletonReadResult readBvh(std::istream& in, const std::string& name) {
    BvhTokens t(in, name);
    if (t.done()) throw InputError(name, "file is empty");
    t.expect("HIERARCHY");
    t.expect("ROOT");
    BvhParser p{t, {}, 0, {}};
    std::string extra;  // a warning about motion data past the last frame
    p.joint(t.next("the root joint's name"), Vec3(0.0), -1, 0);
    p.s.root = 0;
    if (!t.done()) {
        const std::string w = t.next("MOTION");
        if (w == "ROOT") t.failBefore("more than one ROOT: only one skeleton per file is supported");
        if (w != "MOTION") t.failBefore("expected MOTION, got '" + w + "'");
        t.expect("Frames:");
        const long long frames = t.integer("the frame count", 0, 100000000);
        t.expect("Frame");
        t.expect("Time:");
        const double frameTime = t.number("the frame time");
        if (!(frameTime > 0.0)) t.failBefore("frame time must be positive");
        const unsigned long long want = (unsigned long long)frames * p.channels;
        for (unsigned long long k = 0; k < want; ++k) {
            if (t.done())
                t.fail("motion data ends after " + std::to_string(k) + " of " + std::to_string(want) + " values");
            t.number("a motion value");
        }
        // More frames than the Frames: line says (Debian's Boxing_Toes.bvh has one): motion is
        // not used, so this is a warning; anything but numbers is still an error.
        if (!t.done() && !t.restAreNumbers()) t.fail("unexpected data after the last frame");
        if (!t.done())
            extra = "line " + std::to_string(t.line()) + ": " + std::to_string(t.left()) + " motion values after the last of the " +
                    std::to_string(frames) + " frames are ignored";
    }
    SkeletonReadResult r = finishImported(std::move(p.s), "bvh", name);
    if (!extra.empty()) r.warnings.insert(r.warnings.begin(), extra);
    return r;
}

// ---------------------------------------------------------------------------------------
// Rigged models through Assimp

SkeletonReadResult readRiggedSkeleton(const std::string& path) {
    checkReadableFile(path);
    Assimp::Importer importer;
    const aiScene* scene = importer.ReadFile(path, aiProcess_ValidateDataStructure);
    if (!scene || !scene->mRootNode) {
        std::string why = importer.GetErrorString();
        throw InputError(path, "cannot read rigged model: " + (why.empty() ? std::string("unknown format") : why));
    }
    std::set<std::string> boneNames;
    for (unsigned m = 0; m < scene->mNumMeshes; ++m)
        for (unsigned b = 0; b < scene->mMeshes[m]->mNumBones; ++b)
            boneNames.insert(scene->mMeshes[m]->mBones[b]->mName.C_Str());
    if (boneNames.empty()) throw InputError(path, "model has no skinned bones to read a skeleton from");

    // Global rest positions of every node, and the bone nodes' nearest bone ancestors.
    Skeleton s;
    std::map<const aiNode*, int> jointOf;
    std::vector<const aiNode*> topLevel;
    std::function<void(const aiNode*, const aiMatrix4x4&, int, int)> walk =
        [&](const aiNode* node, const aiMatrix4x4& parent, int boneAncestor, int depth) {
            if (depth > 1000) throw InputError(path, "node hierarchy is deeper than 1000 levels");
            const aiMatrix4x4 m = parent * node->mTransformation;
            int self = boneAncestor;
            if (boneNames.count(node->mName.C_Str()) && !jointOf.count(node)) {
                Joint j;
                j.name = node->mName.C_Str();
                j.position = Vec3(m.a4, m.b4, m.c4);
                if (s.jointIndex(j.name) >= 0) throw InputError(path, "duplicate bone name '" + j.name + "'");
                s.joints.push_back(j);
                self = int(s.joints.size()) - 1;
                jointOf[node] = self;
                if (boneAncestor >= 0) {
                    Bone b;
                    b.from = boneAncestor;
                    b.to = self;
                    s.bones.push_back(b);
                } else {
                    topLevel.push_back(node);
                }
            }
            for (unsigned c = 0; c < node->mNumChildren; ++c) walk(node->mChildren[c], m, self, depth + 1);
        };
    walk(scene->mRootNode, aiMatrix4x4(), -1, 0);
    if (topLevel.size() > 1) {
        // Several top-level bones: join them at their lowest common ancestor node.
        std::vector<const aiNode*> chain;
        for (const aiNode* n = topLevel[0]->mParent; n; n = n->mParent) chain.push_back(n);
        const aiNode* common = nullptr;
        for (const aiNode* c : chain) {
            bool all = true;
            for (const aiNode* top : topLevel) {
                bool found = false;
                for (const aiNode* n = top->mParent; n && !found; n = n->mParent) found = n == c;
                all = all && found;
            }
            if (all) {
                common = c;
                break;
            }
        }
        if (!common) throw InputError(path, "skinned bones do not share a common parent node");
        aiMatrix4x4 m = common->mTransformation;
        for (const aiNode* n = common->mParent; n; n = n->mParent) m = n->mTransformation * m;
        Joint j;
        j.name = common->mName.length ? common->mName.C_Str() : "root";
        while (s.jointIndex(j.name) >= 0) j.name += "_root";
        j.position = Vec3(m.a4, m.b4, m.c4);
        s.joints.push_back(j);
        const int root = int(s.joints.size()) - 1;
        for (const aiNode* top : topLevel) {
            Bone b;
            b.from = root;
            b.to = jointOf[top];
            s.bones.push_back(b);
        }
        s.root = root;
    } else {
        s.root = jointOf[topLevel[0]];
    }
    return finishImported(std::move(s), "rigged", path);
}

// ---------------------------------------------------------------------------------------
// JSON

SkeletonReadResult readSkeletonJson(std::istream& in, const std::string& name) {
    const json doc = internal::parseJson(in, name);
    const JsonObject top(doc, "", name);
    top.allowOnly({"root", "joints", "bones"});
    const json& joints = top.at("joints");
    const json& bones = top.at("bones");
    if (!joints.is_array()) top.fail("joints", std::string("expected an array, got ") + joints.type_name());
    if (!bones.is_array()) top.fail("bones", std::string("expected an array, got ") + bones.type_name());

    Skeleton s;
    std::vector<std::string> mirrors;
    size_t withSymmetry = 0;
    for (size_t i = 0; i < joints.size(); ++i) {
        const JsonObject j(joints[i], "joints[" + std::to_string(i) + "]", name);
        j.allowOnly({"name", "position", "symmetry", "mirror"});
        Joint joint;
        joint.name = j.string("name");
        if (s.jointIndex(joint.name) >= 0) j.fail(j.keyPath("name"), "duplicate joint name '" + joint.name + "'");
        joint.position = j.vec3("position");
        if (j.has("symmetry")) {
            ++withSymmetry;
            const std::string sym = j.string("symmetry");
            if (sym == "central") joint.symmetry = Symmetry::Central;
            else if (sym == "left") joint.symmetry = Symmetry::Left;
            else if (sym == "right") joint.symmetry = Symmetry::Right;
            else j.fail(j.keyPath("symmetry"), "must be \"central\", \"left\" or \"right\", got \"" + sym + "\"");
        }
        mirrors.push_back(j.string("mirror", ""));
        if (!mirrors.back().empty() && !j.has("symmetry"))
            j.fail(j.keyPath("mirror"), "a mirror needs \"symmetry\": \"left\" or \"right\" beside it");
        if (!mirrors.back().empty() && joint.symmetry == Symmetry::Central && j.has("symmetry"))
            j.fail(j.keyPath("mirror"), "a central joint has no mirror");
        if (mirrors.back().empty() && joint.symmetry != Symmetry::Central)
            j.fail(j.keyPath("mirror"), std::string("a ") + toString(joint.symmetry) + " joint must name its mirror");
        s.joints.push_back(joint);
    }
    if (withSymmetry != 0 && withSymmetry != joints.size())
        throw InputError(name, "joints: give \"symmetry\" for every joint or for none (then it is classified by name and position)");
    for (size_t i = 0; i < s.joints.size(); ++i) {
        if (mirrors[i].empty()) continue;
        const int m = s.jointIndex(mirrors[i]);
        if (m < 0) throw InputError(name, "joints[" + std::to_string(i) + "].mirror: unknown joint '" + mirrors[i] + "'");
        s.joints[i].mirror = m;
    }
    for (size_t i = 0; i < bones.size(); ++i) {
        const JsonObject b(bones[i], "bones[" + std::to_string(i) + "]", name);
        b.allowOnly({"name", "from", "to", "virtual"});
        Bone bone;
        const std::string from = b.string("from"), to = b.string("to");
        bone.from = s.jointIndex(from);
        bone.to = s.jointIndex(to);
        if (bone.from < 0) b.fail(b.keyPath("from"), "unknown joint '" + from + "'");
        if (bone.to < 0) b.fail(b.keyPath("to"), "unknown joint '" + to + "'");
        bone.name = b.string("name", from + "-" + to);
        bone.isVirtual = b.boolean("virtual", false);
        s.bones.push_back(bone);
    }
    if (top.has("root")) {
        const std::string root = top.string("root");
        s.root = s.jointIndex(root);
        if (s.root < 0) top.fail("root", "unknown joint '" + root + "'");
    }
    SkeletonReadResult r;
    if (withSymmetry == 0 && !s.joints.empty()) {
        ClassifyOptions co;
        co.plane.point = s.root >= 0 ? s.joints[size_t(s.root)].position : s.bounds().centre();
        r.warnings = classifySymmetry(s, co).warnings;
    }
    s.validate(name);
    r.skeleton = std::move(s);
    r.format = "json";
    return r;
}

SkeletonReadResult readSkeleton(const std::string& path) {
    const std::string ext = extensionOf(path);
    if (ext == "json" || ext == "bvh") {
        checkReadableFile(path);
        std::ifstream in(path, std::ios::binary);
        if (!in) throw InputError(path, "cannot open for reading");
        return ext == "json" ? readSkeletonJson(in, path) : readBvh(in, path);
    }
    return readRiggedSkeleton(path);
}

json skeletonToJson(const Skeleton& s) {
    json j;
    j["root"] = s.root >= 0 ? s.joints[size_t(s.root)].name : "";
    json joints = json::array();
    for (const auto& joint : s.joints) {
        json o;
        o["name"] = joint.name;
        o["position"] = {joint.position.x, joint.position.y, joint.position.z};
        o["symmetry"] = toString(joint.symmetry);
        if (joint.mirror >= 0) o["mirror"] = s.joints[size_t(joint.mirror)].name;
        joints.push_back(o);
    }
    json bones = json::array();
    for (const auto& bone : s.bones) {
        json o;
        o["name"] = bone.name;
        o["from"] = s.joints[size_t(bone.from)].name;
        o["to"] = s.joints[size_t(bone.to)].name;
        if (bone.isVirtual) o["virtual"] = true;
        bones.push_back(o);
    }
    j["joints"] = joints;
    j["bones"] = bones;
    return j;
}

}  // namespace transformable::io
