// The outputs of `run` on the three paper scenes and the three real-asset scenes, as made by ctest's
// web_outputs fixture (web/run-scenes.sh): masks.exr read back with OpenEXR against an
// independent rasterization with the file's own camera, the Cryptomatte manifest against the
// part names, and the pictures. The web tests check the .glb files and the viewer.
#include "MasksCheck.h"
#include "TestUtil.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;
using nlohmann::json;

class Outputs : public ::testing::TestWithParam<const char*> {};

TEST_P(Outputs, MasksMatchAnIndependentRasterizationAndNameTheParts) {
    const fs::path dir = fs::path(TRANSFORMABLE_WEB_OUT) / GetParam();
    testutil::expectMasksMatchTheParts(dir, json::parse(testutil::readFile(dir / "report.json")));
}

INSTANTIATE_TEST_SUITE_P(Scenes, Outputs, ::testing::Values("board-chair", "cylinder-toy", "car-robot", "truck-humanoid", "jeep-humanoid", "wuson-boxer"),
                         [](const ::testing::TestParamInfo<const char*>& i) {
                             std::string n = i.param;
                             for (char& c : n)
                                 if (c == '-') c = '_';
                             return n;
                         });
