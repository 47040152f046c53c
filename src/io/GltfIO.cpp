#include "transformable/io/GltfIO.h"

#include "transformable/Error.h"

#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

namespace transformable::io {

std::array<float, 4> partColour(size_t i) {
    // Hues a golden angle apart, moderate saturation and value.
    const double h = std::fmod(double(i) * 0.618033988749895, 1.0) * 6.0, s = 0.6, v = 0.9;
    const int k = int(h);
    const double f = h - k, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
    double r = v, g = t, b = p;
    switch (k % 6) {
        case 1: r = q, g = v, b = p; break;
        case 2: r = p, g = v, b = t; break;
        case 3: r = p, g = q, b = v; break;
        case 4: r = t, g = p, b = v; break;
        case 5: r = v, g = p, b = q; break;
        default: break;
    }
    // sRGB-ish values to linear.
    auto lin = [](double c) { return float(std::pow(c, 2.2)); };
    return {lin(r), lin(g), lin(b), 1.0f};
}

namespace {

struct Writer {
    tinygltf::Model model;
    std::vector<unsigned char>& bytes() { return model.buffers[0].data; }

    Writer() { model.buffers.emplace_back(); }

    int view(const void* data, size_t size, int target) {
        while (bytes().size() % 4) bytes().push_back(0);
        tinygltf::BufferView v;
        v.buffer = 0;
        v.byteOffset = bytes().size();
        v.byteLength = size;
        if (target) v.target = target;
        const auto* c = static_cast<const unsigned char*>(data);
        bytes().insert(bytes().end(), c, c + size);
        model.bufferViews.push_back(v);
        return int(model.bufferViews.size()) - 1;
    }

    int accessor(int bufferView, int componentType, size_t count, int type, std::vector<double> mn = {},
                 std::vector<double> mx = {}) {
        tinygltf::Accessor a;
        a.bufferView = bufferView;
        a.componentType = componentType;
        a.count = count;
        a.type = type;
        a.minValues = std::move(mn);
        a.maxValues = std::move(mx);
        model.accessors.push_back(a);
        return int(model.accessors.size()) - 1;
    }

    int floats(const std::vector<float>& v, int type, int comps, int target, bool bounds) {
        const int bv = view(v.data(), v.size() * sizeof(float), target);
        std::vector<double> mn, mx;
        if (bounds) {
            mn.assign(size_t(comps), 1e300);
            mx.assign(size_t(comps), -1e300);
            for (size_t i = 0; i < v.size(); ++i) {
                mn[i % size_t(comps)] = std::min(mn[i % size_t(comps)], double(v[i]));
                mx[i % size_t(comps)] = std::max(mx[i % size_t(comps)], double(v[i]));
            }
        }
        return accessor(bv, TINYGLTF_COMPONENT_TYPE_FLOAT, v.size() / size_t(comps), type, mn, mx);
    }
};

tinygltf::Value toValue(const nlohmann::json& j) {
    if (j.is_object()) {
        tinygltf::Value::Object o;
        for (auto it = j.begin(); it != j.end(); ++it) o[it.key()] = toValue(it.value());
        return tinygltf::Value(o);
    }
    if (j.is_array()) {
        tinygltf::Value::Array a;
        for (const auto& e : j) a.push_back(toValue(e));
        return tinygltf::Value(a);
    }
    if (j.is_string()) return tinygltf::Value(j.get<std::string>());
    if (j.is_boolean()) return tinygltf::Value(j.get<bool>());
    if (j.is_number_integer()) return tinygltf::Value(int(j.get<long long>()));
    if (j.is_number()) return tinygltf::Value(j.get<double>());
    return tinygltf::Value();
}

}  // namespace

namespace {

// The rotation in extras["source_to_gltf"], or none.
bool frameOf(const nlohmann::json& extras, glm::dmat3& c) {
    if (!extras.is_object() || !extras.contains("source_to_gltf")) return false;
    const nlohmann::json& m = extras["source_to_gltf"];
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) c[k][r] = m.at(size_t(r)).at(size_t(k)).get<double>();  // glm: [column][row]
    return true;
}

}  // namespace

std::array<std::array<double, 3>, 3> sourceToGltf(const std::string& up) {
    if (up == "z") return {{{1, 0, 0}, {0, 0, 1}, {0, -1, 0}}};  // (x, y, z) -> (x, z, -y)
    return {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
}

glm::dmat3 sourceToGltfMatrix(const std::string& up) {
    const auto rows = sourceToGltf(up);
    glm::dmat3 c(1.0);
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) c[k][r] = rows[size_t(r)][size_t(k)];  // glm: [column][row]
    return c;
}

RigidTransform inFrame(const RigidTransform& pose, const glm::dmat3& C) {
    RigidTransform r;
    r.rotation = C * pose.rotation * glm::transpose(C);
    r.translation = C * pose.translation;
    return r;
}

namespace {

// The parts and poses into glTF's frame: x -> C x everywhere, so a pose P becomes C P C^T.
void toFrame(const glm::dmat3& C, std::vector<GltfPart>& parts, std::vector<std::vector<RigidTransform>>& poses) {
    for (GltfPart& p : parts) {
        for (Vec3& v : p.mesh.vertices) v = C * v;
        p.pivot = C * p.pivot;
    }
    for (auto& frame : poses)
        for (RigidTransform& P : frame) P = inFrame(P, C);
}

// Part p's mesh (material `material`) into the model: positions about its pivot, vertex
// normals (the sum of the faces' around each vertex) and indices. Returns the mesh's index.
int addPartMesh(Writer& w, const GltfPart& p, int material) {
    tinygltf::Model& m = w.model;
    std::vector<float> pos, nrm(p.mesh.vertices.size() * 3, 0.0f);
    for (const auto& v : p.mesh.vertices) {
        pos.push_back(float(v.x - p.pivot.x));
        pos.push_back(float(v.y - p.pivot.y));
        pos.push_back(float(v.z - p.pivot.z));
    }
    std::vector<uint32_t> idx;
    for (const auto& t : p.mesh.triangles) {
        const Vec3 c = glm::cross(p.mesh.vertices[t[1]] - p.mesh.vertices[t[0]], p.mesh.vertices[t[2]] - p.mesh.vertices[t[0]]);
        for (uint32_t k : t) {
            idx.push_back(k);
            for (int a = 0; a < 3; ++a) nrm[3 * k + size_t(a)] += float(c[a]);
        }
    }
    for (size_t v = 0; v < p.mesh.vertices.size(); ++v) {
        const float l = std::sqrt(nrm[3 * v] * nrm[3 * v] + nrm[3 * v + 1] * nrm[3 * v + 1] + nrm[3 * v + 2] * nrm[3 * v + 2]);
        for (int a = 0; a < 3; ++a) nrm[3 * v + size_t(a)] = l > 0 ? nrm[3 * v + size_t(a)] / l : (a == 1 ? 1.0f : 0.0f);
    }
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.material = material;
    prim.attributes["POSITION"] = w.floats(pos, TINYGLTF_TYPE_VEC3, 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    prim.attributes["NORMAL"] = w.floats(nrm, TINYGLTF_TYPE_VEC3, 3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
    const int iv = w.view(idx.data(), idx.size() * sizeof(uint32_t), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    prim.indices = w.accessor(iv, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, idx.size(), TINYGLTF_TYPE_SCALAR);
    tinygltf::Mesh mesh;
    mesh.name = p.name;
    mesh.primitives.push_back(prim);
    m.meshes.push_back(mesh);
    return int(m.meshes.size()) - 1;
}

// Part i into the model: its material, its mesh (when it has triangles) and its node at
// its pivot, which joins the scene.
void addPart(Writer& w, const GltfPart& p, size_t i, tinygltf::Scene& scene) {
    tinygltf::Model& m = w.model;
    tinygltf::Material mat;
    mat.name = p.name;
    mat.pbrMetallicRoughness.baseColorFactor = {p.colour[0], p.colour[1], p.colour[2], p.colour[3]};
    mat.pbrMetallicRoughness.metallicFactor = 0.0;
    mat.pbrMetallicRoughness.roughnessFactor = 0.8;
    mat.doubleSided = false;
    m.materials.push_back(mat);

    tinygltf::Node node;
    node.name = p.name;
    node.translation = {p.pivot.x, p.pivot.y, p.pivot.z};
    if (!p.mesh.triangles.empty()) node.mesh = addPartMesh(w, p, int(i));
    m.nodes.push_back(node);
    scene.nodes.push_back(int(i));
}

// The animation "transform" into the model: per part, its pivot's path and its rotation
// (quaternion signs kept consistent) at `times`, linearly interpolated.
void addAnimation(Writer& w, const std::vector<GltfPart>& parts, const std::vector<double>& times,
                  const std::vector<std::vector<RigidTransform>>& poses) {
    tinygltf::Animation anim;
    anim.name = "transform";
    std::vector<float> t(times.begin(), times.end());
    const int input = w.floats(t, TINYGLTF_TYPE_SCALAR, 1, 0, true);
    for (size_t i = 0; i < parts.size(); ++i) {
        std::vector<float> tr, rot;
        glm::dquat prev(1, 0, 0, 0);
        for (size_t k = 0; k < times.size(); ++k) {
            const RigidTransform& W = poses[k][i];
            const Vec3 o = W.apply(parts[i].pivot);
            tr.insert(tr.end(), {float(o.x), float(o.y), float(o.z)});
            glm::dquat q = glm::normalize(glm::quat_cast(W.rotation));
            if (glm::dot(q, prev) < 0) q = -q;
            prev = q;
            rot.insert(rot.end(), {float(q.x), float(q.y), float(q.z), float(q.w)});
        }
        const int trOut = w.floats(tr, TINYGLTF_TYPE_VEC3, 3, 0, false);
        const int rotOut = w.floats(rot, TINYGLTF_TYPE_VEC4, 4, 0, false);
        for (const auto& ch : {std::make_pair(std::string("translation"), trOut), std::make_pair(std::string("rotation"), rotOut)}) {
            tinygltf::AnimationSampler s;
            s.input = input;
            s.output = ch.second;
            s.interpolation = "LINEAR";
            anim.samplers.push_back(s);
            tinygltf::AnimationChannel c;
            c.sampler = int(anim.samplers.size()) - 1;
            c.target_node = int(i);
            c.target_path = ch.first;
            anim.channels.push_back(c);
        }
    }
    w.model.animations.push_back(anim);
}

}  // namespace

void writeGlb(const std::string& path, const std::vector<GltfPart>& sourceParts, const std::vector<double>& times,
              const std::vector<std::vector<RigidTransform>>& sourcePoses, const nlohmann::json& extras) {
    // Into glTF's frame: x -> C x everywhere, so a pose P becomes C P C^T.
    glm::dmat3 C(1.0);
    const bool convert = frameOf(extras, C);
    std::vector<GltfPart> parts = sourceParts;
    std::vector<std::vector<RigidTransform>> poses = sourcePoses;
    if (convert) toFrame(C, parts, poses);
    Writer w;
    tinygltf::Model& m = w.model;
    m.asset.version = "2.0";
    m.asset.generator = "transformable";
    m.asset.extras = toValue(extras);
    tinygltf::Scene scene;
    for (size_t i = 0; i < parts.size(); ++i) addPart(w, parts[i], i, scene);
    m.scenes.push_back(scene);
    m.defaultScene = 0;

    if (!times.empty()) addAnimation(w, parts, times, poses);
    tinygltf::TinyGLTF gltf;
    if (!gltf.WriteGltfSceneToFile(&m, path, true, true, false, true))
        throw RuntimeFailure(path, "cannot write glTF");
}

namespace {

std::vector<float> readFloats(const tinygltf::Model& m, int accessor, int comps, const std::string& path) {
    if (accessor < 0 || size_t(accessor) >= m.accessors.size()) throw InputError(path, "animation refers to a missing accessor");
    const tinygltf::Accessor& a = m.accessors[size_t(accessor)];
    if (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) throw InputError(path, "animation data is not float");
    const tinygltf::BufferView& v = m.bufferViews.at(size_t(a.bufferView));
    const auto& data = m.buffers.at(size_t(v.buffer)).data;
    const size_t stride = v.byteStride ? v.byteStride : size_t(comps) * sizeof(float);
    std::vector<float> out(a.count * size_t(comps));
    for (size_t i = 0; i < a.count; ++i) {
        const size_t at = v.byteOffset + a.byteOffset + i * stride;
        if (at + size_t(comps) * sizeof(float) > data.size()) throw InputError(path, "animation data runs past its buffer");
        std::memcpy(&out[i * size_t(comps)], &data[at], size_t(comps) * sizeof(float));
    }
    return out;
}

}  // namespace

GltfAnimation readGlbAnimation(const std::string& path) {
    // Read through our own stream: Debian's libtinygltf leaves some file callbacks unset.
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, "no such file");
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    tinygltf::Model m;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    if (!loader.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                     unsigned(bytes.size())))
        throw InputError(path, "cannot read glTF: " + err);
    GltfAnimation r;
    for (const auto& n : m.nodes) {
        // Node names name the part files (parts/<name>.obj): nothing that leaves that folder.
        if (n.name.empty() || n.name == "." || n.name == ".." || n.name.find_first_of("/\\") != std::string::npos)
            throw InputError(path, "node name '" + n.name + "' cannot be a part file name");
        r.names.push_back(n.name);
        r.pivots.push_back(n.translation.size() == 3 ? Vec3(n.translation[0], n.translation[1], n.translation[2]) : Vec3(0.0));
    }
    if (m.animations.empty()) throw InputError(path, "has no animation");
    const tinygltf::Animation& anim = m.animations[0];
    const size_t n = m.nodes.size();
    std::vector<std::vector<float>> tr(n), rot(n);
    for (const auto& ch : anim.channels) {
        const tinygltf::AnimationSampler& s = anim.samplers.at(size_t(ch.sampler));
        const std::vector<float> t = readFloats(m, s.input, 1, path);
        if (r.times.empty()) r.times.assign(t.begin(), t.end());
        else if (t.size() != r.times.size()) throw InputError(path, "channels do not share their keyframe times");
        if (ch.target_node < 0 || size_t(ch.target_node) >= n) throw InputError(path, "a channel targets a missing node");
        if (ch.target_path == "translation") tr[size_t(ch.target_node)] = readFloats(m, s.output, 3, path);
        else if (ch.target_path == "rotation") rot[size_t(ch.target_node)] = readFloats(m, s.output, 4, path);
    }
    r.poses.assign(r.times.size(), std::vector<RigidTransform>(n));
    for (size_t k = 0; k < r.times.size(); ++k)
        for (size_t i = 0; i < n; ++i) {
            glm::dquat q(1, 0, 0, 0);
            if (rot[i].size() >= 4 * (k + 1)) q = glm::dquat(rot[i][4 * k + 3], rot[i][4 * k], rot[i][4 * k + 1], rot[i][4 * k + 2]);
            Vec3 t = r.pivots[i];
            if (tr[i].size() >= 3 * (k + 1)) t = Vec3(tr[i][3 * k], tr[i][3 * k + 1], tr[i][3 * k + 2]);
            RigidTransform w;
            w.rotation = glm::mat3_cast(glm::normalize(q));
            w.translation = t - w.rotation * r.pivots[i];
            r.poses[k][i] = w;
        }
    // Back to source coordinates when writeGlb converted them.
    const bool converted = m.asset.extras.IsObject() && m.asset.extras.Has("source_to_gltf");
    if (converted) {
        const tinygltf::Value& frame = m.asset.extras.Get("source_to_gltf");
        glm::dmat3 C(1.0);
        if (!frame.IsArray() || frame.ArrayLen() != 3) throw InputError(path, "asset.extras.source_to_gltf: expected a 3x3 matrix");
        for (int row = 0; row < 3; ++row) {
            const tinygltf::Value& v = frame.Get(row);
            if (!v.IsArray() || v.ArrayLen() != 3) throw InputError(path, "asset.extras.source_to_gltf: expected a 3x3 matrix");
            for (int col = 0; col < 3; ++col) {
                if (!v.Get(col).IsNumber()) throw InputError(path, "asset.extras.source_to_gltf: expected numbers");
                C[col][row] = v.Get(col).GetNumberAsDouble();
            }
        }
        const glm::dmat3 Ct = glm::transpose(C);
        const glm::dmat3 I = Ct * C;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                if (std::abs(I[a][b] - (a == b ? 1.0 : 0.0)) > 1e-6 || glm::determinant(C) < 0.0)
                    throw InputError(path, "asset.extras.source_to_gltf: not a rotation");
        for (Vec3& p : r.pivots) p = Ct * p;
        for (auto& keyframe : r.poses)
            for (RigidTransform& P : keyframe) P = inFrame(P, Ct);
    }
    return r;
}

}  // namespace transformable::io
