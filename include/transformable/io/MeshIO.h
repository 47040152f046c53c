// io/MeshIO.h: reading and writing triangle meshes.
//
// Reading goes through Assimp, so any format it knows works (OBJ, PLY, STL, OFF, glTF/GLB,
// FBX, DAE, 3DS, MS3D, ...): faces are triangulated, node transforms applied, all meshes
// merged, and coincident vertices welded. Points and lines are dropped. A file that cannot
// be read, holds no triangles or has non-finite coordinates throws InputError.
#pragma once

#include "transformable/Mesh.h"

#include <iosfwd>
#include <string>

namespace transformable::io {

struct MeshReadResult {
    TriangleMesh mesh;       // merged, triangulated, welded
    size_t meshesInFile = 0; // meshes Assimp found
    size_t duplicateVerticesWelded = 0;
};

MeshReadResult readMesh(const std::string& path);
// `extension` (such as "obj" or "glb") tells Assimp the format; `name` is for messages.
MeshReadResult readMesh(std::istream& in, const std::string& extension, const std::string& name);

// Welds vertices with identical positions; returns how many were removed.
size_t weldVertices(TriangleMesh& mesh);

void writeObj(std::ostream& out, const TriangleMesh& mesh, const std::string& comment = "");
void writeObj(const std::string& path, const TriangleMesh& mesh, const std::string& comment = "");

}  // namespace transformable::io
