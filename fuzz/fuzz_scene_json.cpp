// Fuzzes io::readScene (the scene JSON): any input either parses or throws InputError.
#include "FuzzCommon.h"

#include "transformable/io/SceneIO.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::istringstream in(fuzz::text(data, size));
    try {
        const transformable::Scene scene = transformable::io::readScene(in, "fuzz.json", "/nonexistent");
        (void)transformable::io::sceneToJson(scene).dump();
    } catch (const transformable::InputError&) {
    }
    return 0;
}
