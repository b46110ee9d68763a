#include "raytrace/raytracer.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <mutex>

#include "util/error.h"

namespace pbgi {
namespace {

// One Embree device per process, created on first use and never released.
RTCDevice shared_device() {
    static RTCDevice device = [] {
        RTCDevice d = rtcNewDevice("threads=0");
        if (!d) throw Error("embree", "", "rtcNewDevice failed");
        return d;
    }();
    return device;
}

}  // namespace

struct RayTracer::Impl {
    RTCScene scene = nullptr;
};

RayTracer::RayTracer(const Scene& scene) : scene_(scene), impl_(std::make_unique<Impl>()) {
    scene_scale_ = std::max(scene.bounds.diagonal(), 1e-30f);
    RTCDevice device = shared_device();
    impl_->scene = rtcNewScene(device);
    rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
    if (!scene.triangles.empty()) {
        RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
        // Copy into Embree-owned buffers: Embree reads 16 bytes past the last vertex.
        auto* verts = static_cast<float*>(
            rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                    3 * sizeof(float), scene.positions.size()));
        for (size_t i = 0; i < scene.positions.size(); ++i) {
            verts[3 * i + 0] = scene.positions[i].x;
            verts[3 * i + 1] = scene.positions[i].y;
            verts[3 * i + 2] = scene.positions[i].z;
        }
        auto* idx = static_cast<unsigned*>(
            rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                    3 * sizeof(unsigned), scene.triangles.size()));
        for (size_t i = 0; i < scene.triangles.size(); ++i) {
            idx[3 * i + 0] = scene.triangles[i].x;
            idx[3 * i + 1] = scene.triangles[i].y;
            idx[3 * i + 2] = scene.triangles[i].z;
        }
        rtcCommitGeometry(geom);
        rtcAttachGeometry(impl_->scene, geom);
        rtcReleaseGeometry(geom);
    }
    rtcCommitScene(impl_->scene);
}

RayTracer::~RayTracer() {
    if (impl_->scene) rtcReleaseScene(impl_->scene);
}

float RayTracer::offset_at(const Vec3& p) const {
    float mag = std::max(std::abs(p.x), std::max(std::abs(p.y), std::abs(p.z)));
    // 1e-5 of the scene keeps scaled scenes identical; 3e-6 of |p| covers float spacing far from
    // the origin (about 128 ulps at 1e6).
    return std::max(1e-5f * scene_scale_, 3e-6f * mag);
}

Vec3 RayTracer::spawn_point(const Vec3& p, const Vec3& n, const Vec3& dir) const {
    float side = glm::dot(n, dir) >= 0.0f ? 1.0f : -1.0f;
    return p + (side * offset_at(p)) * n;
}

bool RayTracer::intersect(const Ray& ray, SurfaceHit& hit) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh;
    rh.ray.org_x = ray.origin.x;
    rh.ray.org_y = ray.origin.y;
    rh.ray.org_z = ray.origin.z;
    rh.ray.dir_x = ray.direction.x;
    rh.ray.dir_y = ray.direction.y;
    rh.ray.dir_z = ray.direction.z;
    rh.ray.tnear = ray.tmin;
    rh.ray.tfar = ray.tmax;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.flags = 0;
    rh.ray.time = 0.0f;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->scene, &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;

    const uint32_t tri = rh.hit.primID;
    const glm::uvec3& t = scene_.triangles[tri];
    const float u = rh.hit.u, v = rh.hit.v, w = 1.0f - u - v;
    hit.triangle = tri;
    hit.t = rh.ray.tfar;
    // Interpolate on the triangle rather than o + t d: exact plane, no drift far from the origin.
    hit.position =
        w * scene_.positions[t.x] + u * scene_.positions[t.y] + v * scene_.positions[t.z];
    Vec3 ng = glm::normalize(scene_.triangle_cross(tri));
    hit.front_face = glm::dot(ng, ray.direction) < 0.0f;
    if (!hit.front_face) ng = -ng;
    hit.geometric_normal = ng;
    Vec3 ns = w * scene_.normals[t.x] + u * scene_.normals[t.y] + v * scene_.normals[t.z];
    float len = glm::length(ns);
    ns = len > 0.0f ? ns / len : ng;
    if (glm::dot(ns, ng) < 0.0f) ns = -ns;
    hit.shading_normal = ns;
    hit.uv = w * scene_.uvs[t.x] + u * scene_.uvs[t.y] + v * scene_.uvs[t.z];
    return true;
}

bool RayTracer::occluded(const Vec3& from, const Vec3& from_normal, const Vec3& to) const {
    Vec3 d = to - from;
    float dist = glm::length(d);
    if (!(dist > 0.0f)) return false;
    d /= dist;
    Vec3 o = spawn_point(from, from_normal, d);
    d = to - o;
    float tfar = glm::length(d);
    if (!(tfar > 0.0f)) return false;
    d /= tfar;
    tfar -= 2.0f * offset_at(to);  // stop short of the surface `to` lies on
    if (!(tfar > 0.0f)) return false;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay r;
    r.org_x = o.x;
    r.org_y = o.y;
    r.org_z = o.z;
    r.dir_x = d.x;
    r.dir_y = d.y;
    r.dir_z = d.z;
    r.tnear = 0.0f;
    r.tfar = tfar;
    r.mask = 0xFFFFFFFFu;
    r.flags = 0;
    r.time = 0.0f;
    rtcOccluded1(impl_->scene, &ctx, &r);
    return r.tfar < 0.0f;  // Embree sets tfar to -inf on a hit
}

}  // namespace pbgi
