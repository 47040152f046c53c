// EmbreeScene.h (internal): one Embree device with one scene, released together, and a
// triangle mesh added to a scene as one geometry. Used by Render.cpp, Fidelity.cpp and the
// Embree collision checker (Collision.cpp, one scene per part on one device).
#pragma once

#include "transformable/Error.h"
#include "transformable/Geometry.h"
#include "transformable/Mesh.h"

#include <embree3/rtcore.h>

namespace transformable::internal {

struct EmbreeScene {
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    EmbreeScene() {
        device = rtcNewDevice(nullptr);
        if (!device) throw RuntimeFailure("embree", "cannot create a device");
        scene = rtcNewScene(device);
    }
    ~EmbreeScene() {
        if (scene) rtcReleaseScene(scene);
        if (device) rtcReleaseDevice(device);
    }
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;
};

// Adds `mesh`, each vertex moved by `pose`, as one committed triangle geometry of `scene`
// (made on `device`; the scene itself is not committed); returns its geometry id.
inline unsigned addTriangles(RTCDevice device, RTCScene scene, const TriangleMesh& mesh, const RigidTransform& pose = {}) {
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.vertices.size()));
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
        const Vec3 p = pose.apply(mesh.vertices[i]);
        v[3 * i] = float(p.x), v[3 * i + 1] = float(p.y), v[3 * i + 2] = float(p.z);
    }
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               3 * sizeof(unsigned), mesh.triangles.size()));
    for (size_t t = 0; t < mesh.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) idx[3 * t + size_t(k)] = mesh.triangles[t][size_t(k)];
    rtcCommitGeometry(g);
    const unsigned id = rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    return id;
}

inline unsigned addTriangles(const EmbreeScene& e, const TriangleMesh& mesh, const RigidTransform& pose = {}) {
    return addTriangles(e.device, e.scene, mesh, pose);
}

}  // namespace transformable::internal
