#include "transformable/io/MeshIO.h"

#include "transformable/Error.h"

#include <assimp/DefaultLogger.hpp>
#include <assimp/Importer.hpp>
#include <assimp/LogStream.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <cerrno>
#include <csignal>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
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

// Assimp's error messages about geometry during one import: Assimp skips bad faces and
// vertices and goes on, but a mesh with parts of its surface dropped is bad input. Errors
// about materials, textures, cameras or animation tracks are not.
std::vector<std::string>& importErrors() {
    static thread_local std::vector<std::string> errors;
    return errors;
}

struct ErrorStream : Assimp::LogStream {
    void write(const char* message) override {
        std::string m(message);
        while (!m.empty() && (m.back() == '\n' || m.back() == '\r')) m.pop_back();
        const size_t colon = m.find(": ");
        if (colon != std::string::npos && m.rfind("Error", 0) == 0) m = m.substr(colon + 2);
        std::string lower = m;
        for (auto& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
        for (const char* word : {"face", "vertex", "vertices", "index", "indices", "polygon", "triangle"})
            if (lower.find(word) != std::string::npos) {
                importErrors().push_back(m);
                return;
            }
    }
};

void listenToAssimp() {
    static const bool once = [] {
        Assimp::DefaultLogger::create("", Assimp::Logger::NORMAL, 0);
        Assimp::DefaultLogger::get()->attachStream(new ErrorStream, Assimp::Logger::Err);
        return true;
    }();
    (void)once;
    importErrors().clear();
}

MeshReadResult finish(Assimp::Importer& importer, const aiScene* scene, const std::string& name) {
    if (!scene || !scene->mRootNode) {
        std::string why = importer.GetErrorString();
        if (why.empty()) why = "unknown format or unreadable file";
        throw InputError(name, "cannot read mesh: " + why);
    }
    if (!importErrors().empty()) throw InputError(name, "malformed mesh: " + importErrors().front());
    MeshReadResult r;
    r.meshesInFile = scene->mNumMeshes;
    collect(scene, scene->mRootNode, aiMatrix4x4(), r.mesh, name, 0);
    if (r.mesh.triangles.empty()) throw InputError(name, "mesh has no triangles");
    for (const auto& v : r.mesh.vertices)
        if (!isFinite(v)) throw InputError(name, "mesh has NaN or infinite vertex coordinates");
    r.duplicateVerticesWelded = weldVertices(r.mesh);
    return r;
}

MeshReadResult readMeshDirect(const std::string& path) {
    listenToAssimp();
    Assimp::Importer importer;
    const aiScene* scene = importer.ReadFile(path, kImportFlags);
    return finish(importer, scene, path);
}

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

bool writeAll(int fd, const void* data, size_t n) {
    const char* p = static_cast<const char*>(data);
    while (n > 0) {
        const ssize_t w = ::write(fd, p, n);
        if (w <= 0) return false;
        p += w;
        n -= size_t(w);
    }
    return true;
}

// Imports in a child process with memory and time limits, so that an importer crash or a
// runaway allocation on a hostile file is reported as bad input, not as a dead process.
// Under AddressSanitizer it imports in this process instead: its allocator's locks are not
// reset in a forked child, so a child forked while another thread allocates (log4cplus,
// which OpenVDB loads, starts a thread pool at load time) waits on them for ever. It hung
// about 1 run in 100 of a test that reads the truck. The sanitizer build makes a runaway
// allocation a std::bad_alloc instead (tools/sanitize.sh: allocator_may_return_null).
MeshReadResult readMeshIsolated(const std::string& path) {
    if (kAddressSanitizer) return readMeshDirect(path);
    int fds[2];
    if (::pipe(fds) != 0) return readMeshDirect(path);
    const pid_t pid = ::fork();
    if (pid < 0) {
        ::close(fds[0]);
        ::close(fds[1]);
        return readMeshDirect(path);
    }
    if (pid == 0) {
        ::close(fds[0]);
        const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
        const rlim_t half = pages > 0 && page > 0 ? rlim_t(pages) * rlim_t(page) / 2 : rlim_t(8) << 30;
        const rlimit mem{half, half};
        ::setrlimit(RLIMIT_AS, &mem);
        ::alarm(120);
        std::string error;
        MeshReadResult r;
        try {
            r = readMeshDirect(path);
        } catch (const std::exception& e) {
            error = e.what();
            if (error.empty()) error = "cannot read mesh";
        } catch (...) {
            error = "the importer failed";
        }
        const uint64_t head[4] = {error.size(), r.mesh.vertices.size(), r.mesh.triangles.size(), r.meshesInFile};
        bool ok = writeAll(fds[1], head, sizeof head) && writeAll(fds[1], error.data(), error.size());
        ok = ok && writeAll(fds[1], r.mesh.vertices.data(), r.mesh.vertices.size() * sizeof(Vec3));
        ok = ok && writeAll(fds[1], r.mesh.triangles.data(), r.mesh.triangles.size() * sizeof(std::array<uint32_t, 3>));
        const uint64_t welded = r.duplicateVerticesWelded;
        ok = ok && writeAll(fds[1], &welded, sizeof welded);
        ::_exit(ok ? 0 : 3);
    }
    ::close(fds[1]);
    std::string data;
    char buffer[1 << 16];
    for (;;) {
        const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
        if (n > 0) data.append(buffer, size_t(n));
        else if (n == 0 || errno != EINTR) break;
    }
    ::close(fds[0]);
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
    if (WIFSIGNALED(status)) {
        const int sig = WTERMSIG(status);
        throw InputError(path, sig == SIGALRM ? "the importer took too long on this file (over 120 s)"
                                              : sig == SIGKILL ? "the importer ran out of memory on this file"
                                                               : "the importer crashed on this file (signal " + std::to_string(sig) + ")");
    }
    uint64_t head[4];
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || data.size() < sizeof head)
        throw InputError(path, "the importer failed on this file (it may need more memory than allowed)");
    std::memcpy(head, data.data(), sizeof head);
    size_t at = sizeof head;
    const size_t need = at + head[0] + head[1] * sizeof(Vec3) + head[2] * sizeof(std::array<uint32_t, 3>) + sizeof(uint64_t);
    if (data.size() != need) throw InputError(path, "the importer failed on this file");
    if (head[0] > 0) throw InputError(path, data.substr(at, head[0]));
    at += head[0];
    MeshReadResult r;
    r.mesh.vertices.resize(head[1]);
    std::memcpy(r.mesh.vertices.data(), data.data() + at, head[1] * sizeof(Vec3));
    at += head[1] * sizeof(Vec3);
    r.mesh.triangles.resize(head[2]);
    std::memcpy(r.mesh.triangles.data(), data.data() + at, head[2] * sizeof(std::array<uint32_t, 3>));
    at += head[2] * sizeof(std::array<uint32_t, 3>);
    r.meshesInFile = head[3];
    uint64_t welded = 0;
    std::memcpy(&welded, data.data() + at, sizeof welded);
    r.duplicateVerticesWelded = welded;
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
    return readMeshIsolated(path);
}

MeshReadResult readMesh(std::istream& in, const std::string& extension, const std::string& name) {
    const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (data.empty()) throw InputError(name, "file is empty");
    listenToAssimp();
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
