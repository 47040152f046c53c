// scenes/<name>/scene.json at a resolution, loaded, preprocessed and voxelized: the start of
// every benchmark and of paper_tables.
#pragma once

#include "transformable/Pipeline.h"
#include "transformable/io/SceneIO.h"

#include <string>

namespace bench {

inline transformable::PreparedScene loadScene(const std::string& name, long long resolution) {
    transformable::Scene scene =
        transformable::io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/" + name + "/scene.json");
    scene.resolution = resolution;
    transformable::PrepareSceneOptions o;
    o.fidelity = false;  // measured by bench_volume BM_Fidelity, not in every setup
    return transformable::prepareScene(scene, o);
}

}  // namespace bench
