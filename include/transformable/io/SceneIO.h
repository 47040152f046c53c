// io/SceneIO.h: reading scene.json and the files it names.
//
// readScene checks every key (unknown keys and wrong types are InputErrors naming the key
// path) and resolves relative paths against the scene file's folder. loadSceneInputs reads
// the source model, the target skeleton (applying target.include and target.max_bones)
// and the optional target model.
#pragma once

#include "transformable/Mesh.h"
#include "transformable/Scene.h"
#include "transformable/Skeleton.h"

#include <nlohmann/json_fwd.hpp>

#include <iosfwd>
#include <string>
#include <vector>

namespace transformable::io {

Scene readScene(const std::string& path);
// `file` names the scene in messages; relative paths resolve against `baseDir`.
Scene readScene(std::istream& in, const std::string& file, const std::string& baseDir);

nlohmann::json sceneToJson(const Scene& scene);

struct SceneInputs {
    TriangleMesh source;
    size_t sourceMeshesInFile = 0;
    Skeleton target;
    std::string targetFormat;          // "json", "bvh" or "rigged"
    size_t importedRealBones = 0;      // real bones before max_bones / include
    bool hasTargetModel = false;
    TriangleMesh targetModel;
    std::vector<std::string> warnings;
};

SceneInputs loadSceneInputs(const Scene& scene);

}  // namespace transformable::io
