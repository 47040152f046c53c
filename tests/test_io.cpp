#include "TestUtil.h"
#include "transformable/Error.h"
#include "transformable/io/MeshIO.h"
#include "transformable/io/SceneIO.h"
#include "transformable/io/SkeletonIO.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <sstream>

using namespace transformable;

namespace {

const char* kDesignSkeleton = R"({
  "root": "pelvis",
  "joints": [
    {"name": "pelvis", "position": [0.0, 1.0, 0.0], "symmetry": "central"},
    {"name": "hip.L",  "position": [0.12, 0.95, 0.0], "symmetry": "left",  "mirror": "hip.R"},
    {"name": "hip.R",  "position": [-0.1, 0.93, 0.0], "symmetry": "right", "mirror": "hip.L"},
    {"name": "knee.L", "position": [0.12, 0.5, 0.0],  "symmetry": "left",  "mirror": "knee.R"},
    {"name": "knee.R", "position": [-0.12, 0.5, 0.0], "symmetry": "right", "mirror": "knee.L"}
  ],
  "bones": [
    {"name": "hips.L",  "from": "pelvis", "to": "hip.L", "virtual": true},
    {"name": "hips.R",  "from": "pelvis", "to": "hip.R", "virtual": true},
    {"name": "thigh.L", "from": "hip.L",  "to": "knee.L"},
    {"name": "thigh.R", "from": "hip.R",  "to": "knee.R"}
  ]
})";

std::string skeletonError(const std::string& text) {
    std::istringstream in(text);
    try {
        io::readSkeletonJson(in, "sk.json");
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "sk.json");
        return e.what();
    }
    return "";
}

std::string bvhError(const std::string& text) {
    std::istringstream in(text);
    try {
        io::readBvh(in, "a.bvh");
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "a.bvh");
        return e.what();
    }
    return "";
}

const char* kBvh = R"(HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT LHipJoint
  {
    OFFSET 0 0 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT LeftUpLeg
    {
      OFFSET 1 -1 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      End Site
      {
        OFFSET 0 -4 0
      }
    }
  }
  JOINT RHipJoint
  {
    OFFSET 0 0 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT RightUpLeg
    {
      OFFSET -1.05 -1 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      End Site
      {
        OFFSET 0 -4 0
      }
    }
  }
  JOINT Spine
  {
    OFFSET 0 2 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 0 2 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333
)";

std::string motion(int values) {
    std::string m;
    for (int i = 0; i < values; ++i) m += (i % 18 == 17) ? "0.5\n" : "0.5 ";
    return m;
}

}  // namespace

TEST(SkeletonJson, ReadsTheDesignExample) {
    std::istringstream in(kDesignSkeleton);
    const io::SkeletonReadResult r = io::readSkeletonJson(in, "sk.json");
    const Skeleton& s = r.skeleton;
    EXPECT_EQ(r.format, "json");
    EXPECT_EQ(s.joints.size(), 5u);
    EXPECT_EQ(s.realBoneCount(), 2u);
    EXPECT_EQ(s.virtualBoneCount(), 2u);
    EXPECT_EQ(s.joints[size_t(s.root)].name, "pelvis");
    EXPECT_EQ(s.joints[size_t(s.jointIndex("hip.L"))].mirror, s.jointIndex("hip.R"));
    EXPECT_DOUBLE_EQ(s.joints[size_t(s.jointIndex("hip.R"))].position.y, 0.93);
    // Round trip through the writer.
    std::istringstream again(io::skeletonToJson(s).dump());
    const Skeleton t = io::readSkeletonJson(again, "again.json").skeleton;
    ASSERT_EQ(t.joints.size(), s.joints.size());
    for (size_t i = 0; i < s.joints.size(); ++i) {
        EXPECT_EQ(t.joints[i].name, s.joints[i].name);
        EXPECT_EQ(t.joints[i].position, s.joints[i].position);
        EXPECT_EQ(t.joints[i].symmetry, s.joints[i].symmetry);
    }
    EXPECT_EQ(t.bones.size(), s.bones.size());
}

TEST(SkeletonJson, WithoutSymmetryJointsAreClassifiedByName) {
    auto j = nlohmann::json::parse(kDesignSkeleton);
    for (auto& joint : j["joints"]) {
        joint.erase("symmetry");
        joint.erase("mirror");
    }
    std::istringstream in(j.dump());
    const Skeleton s = io::readSkeletonJson(in, "sk.json").skeleton;
    EXPECT_EQ(s.joints[size_t(s.jointIndex("knee.L"))].symmetry, Symmetry::Left);
    EXPECT_EQ(s.joints[size_t(s.jointIndex("knee.L"))].mirror, s.jointIndex("knee.R"));
    EXPECT_EQ(s.joints[size_t(s.jointIndex("pelvis"))].symmetry, Symmetry::Central);
}

TEST(SkeletonJson, ClearErrorsForBadJsonAndBadKeys) {
    const std::string syntax = skeletonError("{\n  \"root\": \"pelvis\",\n  \"joints\": [\n    {\"name\": }\n]}");
    EXPECT_NE(syntax.find("line 4, column"), std::string::npos) << syntax;
    EXPECT_NE(skeletonError("").find("empty"), std::string::npos);

    auto j = nlohmann::json::parse(kDesignSkeleton);
    j["joints"][1]["postion"] = {0, 0, 0};
    EXPECT_NE(skeletonError(j.dump()).find("joints[1].postion: unknown key"), std::string::npos);

    j = nlohmann::json::parse(kDesignSkeleton);
    j["joints"][3]["position"] = "up";
    EXPECT_NE(skeletonError(j.dump()).find("joints[3].position: expected an array of 3 numbers, got string"),
              std::string::npos);

    j = nlohmann::json::parse(kDesignSkeleton);
    j["bones"][2]["to"] = "ankle.L";
    EXPECT_NE(skeletonError(j.dump()).find("bones[2].to: unknown joint 'ankle.L'"), std::string::npos);

    j = nlohmann::json::parse(kDesignSkeleton);
    j["bones"][0]["virtual"] = "yes";
    EXPECT_NE(skeletonError(j.dump()).find("bones[0].virtual: expected true or false"), std::string::npos);

    j = nlohmann::json::parse(kDesignSkeleton);
    j["joints"][4]["mirror"] = "hip.L";  // knee.R -> hip.L, whose mirror is hip.R
    EXPECT_NE(skeletonError(j.dump()).find("mirror"), std::string::npos);

    j = nlohmann::json::parse(kDesignSkeleton);
    j["joints"][3]["symmetry"] = "middle";
    EXPECT_NE(skeletonError(j.dump()).find("joints[3].symmetry"), std::string::npos);
}

TEST(Bvh, RestPoseFromOffsetsEndSitesAndZeroLengthCollapse) {
    std::istringstream in(std::string(kBvh) + motion(2 * 21));
    const io::SkeletonReadResult r = io::readBvh(in, "a.bvh");
    const Skeleton& s = r.skeleton;
    EXPECT_EQ(r.format, "bvh");
    // LHipJoint/RHipJoint coincide with Hips and are collapsed.
    EXPECT_EQ(s.jointIndex("LHipJoint"), -1);
    EXPECT_EQ(s.joints.size(), 7u);  // Hips, LeftUpLeg, its end, RightUpLeg, its end, Spine, its end
    const int endL = s.jointIndex("LeftUpLeg_end");
    ASSERT_GE(endL, 0);
    EXPECT_EQ(s.joints[size_t(endL)].position, Vec3(1, -5, 0));
    EXPECT_EQ(s.joints[size_t(s.jointIndex("Spine_end"))].position, Vec3(0, 4, 0));
    EXPECT_EQ(s.joints[size_t(s.root)].name, "Hips");
    EXPECT_EQ(s.joints[size_t(s.jointIndex("LeftUpLeg"))].symmetry, Symmetry::Left);
    EXPECT_EQ(s.joints[size_t(s.jointIndex("LeftUpLeg_end"))].mirror, s.jointIndex("RightUpLeg_end"));
    EXPECT_EQ(s.joints[size_t(s.jointIndex("Spine"))].symmetry, Symmetry::Central);
    EXPECT_GE(s.boneIndex("LeftUpLeg"), 0);  // bones are named after their head joint
    EXPECT_GE(s.boneIndex("Hips_LeftUpLeg"), 0);
}

TEST(Bvh, MalformedFilesNameTheLine) {
    EXPECT_NE(bvhError("").find("empty"), std::string::npos);
    EXPECT_NE(bvhError(std::string(kBvh) + motion(20)).find("motion data ends after 20 of 42 values"),
              std::string::npos);
    const std::string truncated = std::string(kBvh).substr(0, std::string(kBvh).find("End Site"));
    EXPECT_NE(bvhError(truncated).find("unexpected end of file"), std::string::npos) << bvhError(truncated);
    std::string badOffset = kBvh;
    badOffset.replace(badOffset.find("OFFSET 1 -1 0"), 13, "OFFSET 1 x 0");
    EXPECT_NE(bvhError(badOffset + motion(42)).find("line 12: expected an OFFSET y, got 'x'"), std::string::npos);
    std::string badChannels = kBvh;
    badChannels.replace(badChannels.find("CHANNELS 6"), 10, "CHANNELS 9");
    EXPECT_NE(bvhError(badChannels).find("channel count"), std::string::npos);
    EXPECT_NE(bvhError("HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 0\n}\n").find("no bones"), std::string::npos);
}

TEST(Bvh, ReadsCmuFileFromAssimpTestModels) {
    const std::string path = "/usr/share/assimp/models/BVH/01_01.bvh";
    if (!std::filesystem::exists(path)) GTEST_SKIP() << "assimp-testmodels not installed";
    const io::SkeletonReadResult r = io::readSkeleton(path);
    const Skeleton& s = r.skeleton;
    EXPECT_EQ(s.joints[size_t(s.root)].name, "Hips");
    EXPECT_GE(s.pairCount(), 8u);
    for (const auto& j : s.joints) {
        if (j.name.rfind("Left", 0) == 0) {
            EXPECT_EQ(j.symmetry, Symmetry::Left) << j.name;
        }
    }
    EXPECT_TRUE(r.warnings.empty());
}

TEST(Rigged, ReadsSkinnedGltfWrittenInTheTest) {
    // A minimal glTF 2.0: one skinned triangle; joints Hips -> {LeftUpLeg -> LeftLeg,
    // RightUpLeg -> RightLeg, Spine} under an "Armature" node.
    std::vector<unsigned char> buffer;
    auto put = [&](const void* p, size_t n) {
        const auto* c = static_cast<const unsigned char*>(p);
        buffer.insert(buffer.end(), c, c + n);
    };
    const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const unsigned char joints[12] = {0, 1, 2, 3, 4, 5, 0, 1, 2, 3, 4, 5};
    const float weights[12] = {0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f};
    put(positions, sizeof positions);
    put(joints, sizeof joints);
    put(weights, sizeof weights);
    // Inverse bind matrices (column-major): the inverse of each joint's global rest transform.
    const float rest[6][3] = {{0, 1, 0}, {0.1f, 0.9f, 0}, {-0.1f, 0.9f, 0}, {0, 1.4f, 0}, {0.1f, 0.45f, 0}, {-0.1f, 0.45f, 0}};
    for (const auto& t : rest) {
        const float m[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -t[0], -t[1], -t[2], 1};
        put(m, sizeof m);
    }
    static const char* b64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string enc;
    for (size_t i = 0; i < buffer.size(); i += 3) {
        uint32_t v = uint32_t(buffer[i]) << 16;
        if (i + 1 < buffer.size()) v |= uint32_t(buffer[i + 1]) << 8;
        if (i + 2 < buffer.size()) v |= buffer[i + 2];
        enc += b64[(v >> 18) & 63];
        enc += b64[(v >> 12) & 63];
        enc += i + 1 < buffer.size() ? b64[(v >> 6) & 63] : '=';
        enc += i + 2 < buffer.size() ? b64[v & 63] : '=';
    }
    using nlohmann::json;
    json g;
    g["asset"] = {{"version", "2.0"}};
    g["scene"] = 0;
    g["scenes"] = json::array({{{"nodes", {0, 7}}}});
    g["nodes"] = json::array({
        {{"name", "Armature"}, {"children", {1}}},
        {{"name", "Hips"}, {"translation", {0, 1, 0}}, {"children", {2, 3, 4}}},
        {{"name", "LeftUpLeg"}, {"translation", {0.1, -0.1, 0}}, {"children", {5}}},
        {{"name", "RightUpLeg"}, {"translation", {-0.1, -0.1, 0}}, {"children", {6}}},
        {{"name", "Spine"}, {"translation", {0, 0.4, 0}}},
        {{"name", "LeftLeg"}, {"translation", {0, -0.45, 0}}},
        {{"name", "RightLeg"}, {"translation", {0, -0.45, 0}}},
        {{"name", "Body"}, {"mesh", 0}, {"skin", 0}},
    });
    g["skins"] = json::array({{{"joints", {1, 2, 3, 4, 5, 6}}, {"inverseBindMatrices", 3}}});
    g["meshes"] = json::array({{{"primitives", json::array({{{"attributes",
                                                               {{"POSITION", 0}, {"JOINTS_0", 1}, {"WEIGHTS_0", 2}}}}})}}});
    g["buffers"] = json::array({{{"byteLength", buffer.size()}, {"uri", "data:application/octet-stream;base64," + enc}}});
    g["bufferViews"] = json::array({{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 36}},
                                    {{"buffer", 0}, {"byteOffset", 36}, {"byteLength", 12}},
                                    {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 48}},
                                    {{"buffer", 0}, {"byteOffset", 96}, {"byteLength", 384}}});
    g["accessors"] = json::array({{{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"},
                                   {"min", {0, 0, 0}}, {"max", {1, 1, 0}}},
                                  {{"bufferView", 1}, {"componentType", 5121}, {"count", 3}, {"type", "VEC4"}},
                                  {{"bufferView", 2}, {"componentType", 5126}, {"count", 3}, {"type", "VEC4"}},
                                  {{"bufferView", 3}, {"componentType", 5126}, {"count", 6}, {"type", "MAT4"}}});
    const auto dir = testutil::tempDir("rigged");
    testutil::writeFile(dir / "rig.gltf", g.dump());
    const io::SkeletonReadResult r = io::readSkeleton((dir / "rig.gltf").string());
    std::filesystem::remove_all(dir);
    const Skeleton& s = r.skeleton;
    EXPECT_EQ(r.format, "rigged");
    EXPECT_EQ(s.joints.size(), 6u);
    EXPECT_EQ(s.joints[size_t(s.root)].name, "Hips");
    const int ll = s.jointIndex("LeftLeg");
    ASSERT_GE(ll, 0);
    EXPECT_NEAR(s.joints[size_t(ll)].position.x, 0.1, 1e-6);
    EXPECT_NEAR(s.joints[size_t(ll)].position.y, 0.45, 1e-6);
    EXPECT_EQ(s.joints[size_t(ll)].symmetry, Symmetry::Left);
    EXPECT_EQ(s.joints[size_t(ll)].mirror, s.jointIndex("RightLeg"));
    EXPECT_EQ(s.bones.size(), 5u);
}

TEST(MeshIO, BadFilesAreInputErrors) {
    const auto dir = testutil::tempDir("badmesh");
    testutil::writeFile(dir / "empty.obj", "");
    testutil::writeFile(dir / "noise.stl", std::string("\x01\x02garbage\xff\xfe", 12));
    testutil::writeFile(dir / "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    testutil::writeFile(dir / "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    for (const char* f : {"empty.obj", "noise.stl", "points.obj", "nan.obj", "missing.obj"}) {
        const std::string p = (dir / f).string();
        try {
            io::readMesh(p);
            ADD_FAILURE() << f << " was accepted";
        } catch (const InputError& e) {
            EXPECT_EQ(e.file(), p);
            EXPECT_FALSE(std::string(e.what()).empty());
        }
    }
    EXPECT_THROW(io::readMesh(dir.string()), InputError);  // a folder
    std::filesystem::remove_all(dir);
}

TEST(MeshIO, ReadsRealAssetsMergingMeshes) {
    const std::string truck = "/usr/share/assimp/models/glTF/CesiumMilkTruck/CesiumMilkTruck.gltf";
    const std::string jeep = "/usr/share/assimp/models/MS3D/jeep1.ms3d";
    if (!std::filesystem::exists(truck)) GTEST_SKIP() << "assimp-testmodels not installed";
    const io::MeshReadResult t = io::readMesh(truck);
    EXPECT_EQ(t.meshesInFile, 4u);
    EXPECT_GT(t.mesh.triangles.size(), 1000u);
    const io::MeshReadResult j = io::readMesh(jeep);
    EXPECT_EQ(j.meshesInFile, 7u);
    EXPECT_GT(diagnose(j.mesh).bounds.diagonal(), 0.0);
}

// The fuzzers' seed corpus and every input a fuzzer ever crashed on (tests/fuzz/regressions/,
// one folder per target): each is read without a crash, accepted or refused with InputError.
TEST(Fuzz, CorpusAndRegressionsAreReadOrRefusedCleanly) {
    namespace fs = std::filesystem;
    const fs::path root = fs::path(TRANSFORMABLE_SOURCE_DIR) / "tests" / "fuzz";
    size_t files = 0;
    for (const fs::path& base : {root, root / "regressions"}) {
        for (const char* target : {"scene_json", "skeleton_json", "bvh"}) {
            if (!fs::is_directory(base / target)) continue;
            for (const auto& e : fs::directory_iterator(base / target)) {
                if (!e.is_regular_file()) continue;
                SCOPED_TRACE(e.path().string());
                std::istringstream in(testutil::readFile(e.path()));
                try {
                    if (std::string(target) == "scene_json") {
                        (void)io::readScene(in, e.path().string(), e.path().parent_path().string());
                    } else if (std::string(target) == "skeleton_json") {
                        (void)io::readSkeletonJson(in, e.path().string());
                    } else {
                        (void)io::readBvh(in, e.path().string());
                    }
                } catch (const InputError&) {
                }
                ++files;
            }
        }
    }
    EXPECT_GE(files, 9u);
}

TEST(SkeletonIO, NamesMustBeUtf8ThatJsonAccepts) {
    // Surrogates, overlong forms and C1 controls are not names: nlohmann's dump() rejects them.
    for (const char* bad : {"Hip\xed\xa0\x80", "Hip\xe0\x80\xaf", "Hip\xc2\x85", "Hip\xf5\x80\x80\x80"}) {
        std::istringstream in(std::string("HIERARCHY\nROOT ") + bad +
                              "\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n End Site\n {\n  OFFSET 0 1 0\n }\n}\n");
        EXPECT_THROW(io::readBvh(in, "bad.bvh"), InputError) << bad;
    }
    std::istringstream good("HIERARCHY\nROOT H\xc3\xbc" "fte\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n End Site\n {\n  OFFSET 0 1 0\n }\n}\n");
    EXPECT_NO_THROW(io::readBvh(good, "good.bvh"));
}
