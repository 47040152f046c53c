#include "transformable/Error.h"
#include "transformable/Skeleton.h"

#include <gtest/gtest.h>

using namespace transformable;

namespace {

int addJoint(Skeleton& s, const std::string& name, Vec3 p, Symmetry sym = Symmetry::Central) {
    Joint j;
    j.name = name;
    j.position = p;
    j.symmetry = sym;
    s.joints.push_back(j);
    return int(s.joints.size()) - 1;
}

void addBone(Skeleton& s, const std::string& name, int from, int to, bool isVirtual = false) {
    Bone b;
    b.name = name;
    b.from = from;
    b.to = to;
    b.isVirtual = isVirtual;
    s.bones.push_back(b);
}

void pair(Skeleton& s, int l, int r) {
    s.joints[size_t(l)].symmetry = Symmetry::Left;
    s.joints[size_t(r)].symmetry = Symmetry::Right;
    s.joints[size_t(l)].mirror = r;
    s.joints[size_t(r)].mirror = l;
}

// pelvis with two legs (virtual hips, thighs, shins) and a spine.
Skeleton legs() {
    Skeleton s;
    const int pelvis = addJoint(s, "pelvis", Vec3(0, 1, 0));
    const int hl = addJoint(s, "hip.L", Vec3(0.1, 0.95, 0)), hr = addJoint(s, "hip.R", Vec3(-0.1, 0.95, 0));
    const int kl = addJoint(s, "knee.L", Vec3(0.1, 0.5, 0)), kr = addJoint(s, "knee.R", Vec3(-0.1, 0.5, 0));
    const int fl = addJoint(s, "foot.L", Vec3(0.1, 0.05, 0)), fr = addJoint(s, "foot.R", Vec3(-0.1, 0.05, 0));
    const int chest = addJoint(s, "chest", Vec3(0, 1.5, 0));
    pair(s, hl, hr);
    pair(s, kl, kr);
    pair(s, fl, fr);
    addBone(s, "hips.L", pelvis, hl, true);
    addBone(s, "hips.R", pelvis, hr, true);
    addBone(s, "thigh.L", hl, kl);
    addBone(s, "thigh.R", hr, kr);
    addBone(s, "shin.L", kl, fl);
    addBone(s, "shin.R", kr, fr);
    addBone(s, "spine", pelvis, chest);
    return s;
}

std::string validateMessage(Skeleton s) {
    try {
        s.validate("sk.json");
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "sk.json");
        return e.what();
    }
    return "";
}

}  // namespace

TEST(Skeleton, ValidTreeGetsRootAndOrientation) {
    Skeleton s = legs();
    std::swap(s.bones[2].from, s.bones[2].to);  // given child -> parent
    s.validate("sk.json");
    EXPECT_EQ(s.joints[size_t(s.root)].name, "pelvis");
    EXPECT_EQ(s.joints[size_t(s.bones[2].from)].name, "hip.L");
    EXPECT_EQ(s.realBoneCount(), 5u);
    EXPECT_EQ(s.virtualBoneCount(), 2u);
    EXPECT_EQ(s.pairCount(), 3u);
    EXPECT_EQ(s.bones[size_t(s.mirrorBone(2))].name, "thigh.R");
    EXPECT_EQ(s.mirrorBone(6), 6);
}

TEST(Skeleton, ImpossibleSkeletonsAreRejected) {
    {
        Skeleton s = legs();
        addBone(s, "loop", s.jointIndex("chest"), s.jointIndex("foot.L"));
        EXPECT_NE(validateMessage(s).find("cycle"), std::string::npos);
    }
    {
        Skeleton s = legs();
        addJoint(s, "floating", Vec3(1, 1, 1));
        EXPECT_NE(validateMessage(s).find("not connected"), std::string::npos);
    }
    {
        Skeleton s = legs();
        s.joints[size_t(s.jointIndex("chest"))].position = Vec3(0, 1, 0);
        EXPECT_NE(validateMessage(s).find("zero length"), std::string::npos);
    }
    {
        Skeleton s = legs();
        s.joints[size_t(s.jointIndex("knee.L"))].mirror = -1;
        EXPECT_NE(validateMessage(s).find("has no mirror"), std::string::npos);
    }
    {
        Skeleton s = legs();
        s.joints[size_t(s.jointIndex("knee.R"))].symmetry = Symmetry::Left;
        EXPECT_NE(validateMessage(s).find("not a right joint"), std::string::npos);
    }
    {
        Skeleton s = legs();
        s.joints[size_t(s.jointIndex("chest"))].name = "pelvis";
        EXPECT_NE(validateMessage(s).find("duplicate joint name"), std::string::npos);
    }
    {
        Skeleton s = legs();
        for (auto& b : s.bones) b.isVirtual = true;
        EXPECT_NE(validateMessage(s).find("no real"), std::string::npos);
    }
    {
        Skeleton s = legs();
        s.bones[2].isVirtual = true;  // thigh.L virtual, thigh.R real
        EXPECT_NE(validateMessage(s).find("differ in being virtual"), std::string::npos);
    }
    {
        Skeleton s = legs();
        s.joints[1].position.x = std::nan("");
        EXPECT_NE(validateMessage(s).find("non-finite"), std::string::npos);
    }
}

TEST(SkeletonNames, CmuBlenderMixamoAndBvhNames) {
    struct Case {
        const char* name;
        Symmetry side;
        const char* counterpart;
    };
    const Case cases[] = {
        {"lhumerus", Symmetry::Left, "rhumerus"},        // CMU ASF
        {"rfemur", Symmetry::Right, "lfemur"},           // CMU ASF
        {"LHipJoint", Symmetry::Left, "RHipJoint"},      // CMU BVH
        {"LeftUpLeg", Symmetry::Left, "RightUpLeg"},     // CMU BVH / Mixamo
        {"mixamorig:RightHand", Symmetry::Right, "mixamorig:LeftHand"},
        {"upper_arm.L", Symmetry::Left, "upper_arm.R"},  // Blender
        {"thigh.r", Symmetry::Right, "thigh.l"},
        {"calf_l", Symmetry::Left, "calf_r"},            // Unreal
        {"Bip01 L Thigh", Symmetry::Left, "Bip01 R Thigh"},  // 3ds Max biped
        {"L_Wrist", Symmetry::Left, "R_Wrist"},
        {"hand_left", Symmetry::Left, "hand_right"},
    };
    for (const Case& c : cases) {
        const NameSide ns = sideFromName(c.name);
        EXPECT_EQ(ns.side, c.side) << c.name;
        EXPECT_EQ(ns.counterpart, c.counterpart) << c.name;
    }
    for (const char* central : {"Hips", "Spine1", "Neck", "Head", "pelvis", "LowerBack", "Root"})
        EXPECT_EQ(sideFromName(central).side, Symmetry::Central) << central;
    EXPECT_TRUE(sideFromName("lowerback").lowercasePrefix);  // trusted only with a counterpart
}

TEST(SkeletonNames, ClassificationConfirmedByPosition) {
    Skeleton s;
    const int root = addJoint(s, "root", Vec3(0, 1, 0));
    const int lb = addJoint(s, "lowerback", Vec3(0, 1.2, 0));       // CMU: central, no "rowerback"
    const int lh = addJoint(s, "lhumerus", Vec3(0.3, 1.5, 0.01));   // CMU pair
    const int rh = addJoint(s, "rhumerus", Vec3(-0.31, 1.5, 0.0));
    const int a = addJoint(s, "ArmLeft", Vec3(0.2, 0.5, 0));        // named a pair, but not mirrored
    const int b = addJoint(s, "ArmRight", Vec3(0.25, 0.4, 0.3));
    const int p = addJoint(s, "ear1", Vec3(0.1, 1.9, 0));           // unnamed, mirrored by position
    const int q = addJoint(s, "ear2", Vec3(-0.1, 1.9, 0.001));
    s.root = root;
    ClassifyOptions o;
    o.pairTolerance = 0.1;
    const ClassifyResult r = classifySymmetry(s, o);
    EXPECT_EQ(s.joints[size_t(lb)].symmetry, Symmetry::Central);
    EXPECT_EQ(s.joints[size_t(lh)].symmetry, Symmetry::Left);
    EXPECT_EQ(s.joints[size_t(rh)].symmetry, Symmetry::Right);
    EXPECT_EQ(s.joints[size_t(lh)].mirror, rh);
    EXPECT_EQ(s.joints[size_t(a)].symmetry, Symmetry::Central);
    EXPECT_EQ(s.joints[size_t(b)].symmetry, Symmetry::Central);
    EXPECT_EQ(r.warnings.size(), 1u);
    EXPECT_EQ(s.joints[size_t(p)].symmetry, Symmetry::Left);  // positive side is left
    EXPECT_EQ(s.joints[size_t(q)].mirror, p);
}

TEST(Skeleton, CollapseAndPrune) {
    Skeleton s = legs();
    // A zero-length joint between pelvis and chest, as CMU's LowerBack.
    const int lower = addJoint(s, "lowerback", Vec3(0, 1, 0));
    s.bones.back().from = lower;
    addBone(s, "pelvis_lowerback", s.jointIndex("pelvis"), lower);
    collapseZeroLengthBones(s, 1e-9);
    EXPECT_EQ(s.jointIndex("lowerback"), -1);
    EXPECT_EQ(s.joints[size_t(s.bones[size_t(s.boneIndex("spine"))].from)].name, "pelvis");
    s.validate("sk");

    Skeleton t = legs();
    t.bones[size_t(t.boneIndex("spine"))].isVirtual = true;
    pruneVirtualLeaves(t);
    EXPECT_EQ(t.boneIndex("spine"), -1);
    EXPECT_EQ(t.jointIndex("chest"), -1);
    t.validate("sk");
}

TEST(Skeleton, SimplifyMergesShortestKeepingSymmetry) {
    Skeleton s = legs();
    // Toes: short leaf bones that should go first.
    const int tl = addJoint(s, "toe.L", Vec3(0.1, 0.05, 0.08)), tr = addJoint(s, "toe.R", Vec3(-0.1, 0.05, 0.08));
    pair(s, tl, tr);
    addBone(s, "foot.L", s.jointIndex("foot.L"), tl);
    addBone(s, "foot.R", s.jointIndex("foot.R"), tr);
    s.validate("sk");
    ASSERT_EQ(s.realBoneCount(), 7u);
    simplify(s, 5);
    s.validate("sk");
    EXPECT_EQ(s.realBoneCount(), 5u);
    EXPECT_EQ(s.boneIndex("foot.L"), -1);
    EXPECT_EQ(s.boneIndex("foot.R"), -1);
    // The shins now reach the toes (merged into their parents), mirrored.
    const Bone& shinL = s.bones[size_t(s.boneIndex("shin.L"))];
    const Bone& shinR = s.bones[size_t(s.boneIndex("shin.R"))];
    EXPECT_EQ(s.joints[size_t(shinL.to)].name, "toe.L");
    EXPECT_EQ(s.joints[size_t(shinR.to)].name, "toe.R");
    simplify(s, 3);
    s.validate("sk");
    EXPECT_LE(s.realBoneCount(), 3u);
    for (size_t i = 0; i < s.bones.size(); ++i) EXPECT_GE(s.mirrorBone(int(i)), 0);
}

TEST(Skeleton, IncludeMakesOtherBonesVirtual) {
    Skeleton s = legs();
    s.validate("sk");
    applyInclude(s, {"hip.L"}, "scene.json");  // the thighs (mirror added), nothing else
    s.validate("sk");
    EXPECT_EQ(s.realBoneCount(), 2u);
    EXPECT_FALSE(s.bones[size_t(s.boneIndex("thigh.R"))].isVirtual);
    EXPECT_EQ(s.boneIndex("spine"), -1);   // a virtual leaf chain is dropped
    EXPECT_EQ(s.boneIndex("shin.L"), -1);
    EXPECT_THROW(applyInclude(s, {"nose"}, "scene.json"), InputError);
}
