#include "transformable/io/MeshIO.h"

#include "transformable/Error.h"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <sys/stat.h>
#include <unordered_map>

namespace transformable::io {

namespace {

constexpr unsigned kImportFlags = aiProcess_Triangulate | aiProcess_SortByPType | aiProcess_ValidateDataStructure;

void collect(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent, TriangleMesh& out,
             const std::string& name, int depth) {
    if (depth > 1000) throw InputError(name, "node hierarchy is deeper than 1000 levels (recursive nodes?)");
    const aiMatrix4x4 m = parent * node->mTransformation;
    for (unsigned k = 0; k < node->mNumMeshes; ++k) {
        if (node->mMeshes[k] >= scene->mNumMeshes) throw InputError(name, "a node refers to a missing mesh");
        const aiMesh* mesh = scene->mMeshes[node->mMeshes[k]];
        const auto base = static_cast<uint32_t>(out.vertices.size());
        for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
            const aiVector3D p = m * mesh->mVertices[v];
            out.vertices.emplace_back(p.x, p.y, p.z);
        }
        for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
            const aiFace& face = mesh->mFaces[f];
            if (face.mNumIndices != 3) continue;  // points and lines
            std::array<uint32_t, 3> t{};
            for (int c = 0; c < 3; ++c) {
                if (face.mIndices[c] >= mesh->mNumVertices) throw InputError(name, "a face refers to a missing vertex");
                t[size_t(c)] = base + face.mIndices[c];
            }
            out.triangles.push_back(t);
        }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) collect(scene, node->mChildren[c], m, out, name, depth + 1);
}

MeshReadResult finish(Assimp::Importer& importer, const aiScene* scene, const std::string& name) {
    if (!scene || !scene->mRootNode) {
        std::string why = importer.GetErrorString();
        if (why.empty()) why = "unknown format or unreadable file";
        throw InputError(name, "cannot read mesh: " + why);
    }
    MeshReadResult r;
    r.meshesInFile = scene->mNumMeshes;
    collect(scene, scene->mRootNode, aiMatrix4x4(), r.mesh, name, 0);
    if (r.mesh.triangles.empty()) throw InputError(name, "mesh has no triangles");
    for (const auto& v : r.mesh.vertices)
        if (!isFinite(v)) throw InputError(name, "mesh has NaN or infinite vertex coordinates");
    r.duplicateVerticesWelded = weldVertices(r.mesh);
    return r;
}

}  // namespace

size_t weldVertices(TriangleMesh& mesh) {
    struct Hash {
        size_t operator()(const Vec3& v) const {
            uint64_t h = 1469598103934665603ull;
            for (double d : {v.x + 0.0, v.y + 0.0, v.z + 0.0}) {
                uint64_t bits;
                std::memcpy(&bits, &d, sizeof bits);
                h = (h ^ bits) * 1099511628211ull;
            }
            return size_t(h);
        }
    };
    std::unordered_map<Vec3, uint32_t, Hash> index;
    index.reserve(mesh.vertices.size());
    std::vector<uint32_t> remap(mesh.vertices.size());
    std::vector<Vec3> unique;
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
        const Vec3 key = mesh.vertices[i] + Vec3(0.0);  // -0 and +0 alike
        auto it = index.find(key);
        if (it == index.end()) {
            it = index.emplace(key, uint32_t(unique.size())).first;
            unique.push_back(key);
        }
        remap[i] = it->second;
    }
    const size_t removed = mesh.vertices.size() - unique.size();
    for (auto& t : mesh.triangles)
        for (auto& i : t) i = remap[i];
    mesh.vertices = std::move(unique);
    return removed;
}

MeshReadResult readMesh(const std::string& path) {
    struct stat st {};
    if (stat(path.c_str(), &st) != 0) throw InputError(path, "no such file");
    if (S_ISDIR(st.st_mode)) throw InputError(path, "is a folder, not a mesh file");
    if (st.st_size == 0) throw InputError(path, "file is empty");
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw InputError(path, "cannot open for reading");
    Assimp::Importer importer;
    const aiScene* scene = importer.ReadFile(path, kImportFlags);
    return finish(importer, scene, path);
}

MeshReadResult readMesh(std::istream& in, const std::string& extension, const std::string& name) {
    const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (data.empty()) throw InputError(name, "file is empty");
    Assimp::Importer importer;
    const aiScene* scene = importer.ReadFileFromMemory(data.data(), data.size(), kImportFlags, extension.c_str());
    return finish(importer, scene, name);
}

void writeObj(std::ostream& out, const TriangleMesh& mesh, const std::string& comment) {
    if (!comment.empty()) out << "# " << comment << "\n";
    out << std::setprecision(9);
    for (const auto& v : mesh.vertices) out << "v " << v.x << ' ' << v.y << ' ' << v.z << '\n';
    for (const auto& t : mesh.triangles) out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
}

void writeObj(const std::string& path, const TriangleMesh& mesh, const std::string& comment) {
    std::ofstream out(path);
    if (!out) throw RuntimeFailure(path, "cannot open for writing");
    writeObj(out, mesh, comment);
    if (!out) throw RuntimeFailure(path, "write failed");
}

}  // namespace transformable::io
