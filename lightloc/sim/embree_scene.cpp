// Embree setup. Scenes are static (built once, queried many times) with high-quality BVHs for the
// big drive world; the per-frame traffic scene is tiny, so its build cost is negligible.
#include "lightloc/sim/embree_scene.h"

#include "base/error.h"

#include <cstring>
#include <string>

namespace lightloc::data::sim {

namespace {

const char* errorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE: return "no error";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
    default: return "unknown error";
  }
}

}  // namespace

EmbreeDevice::EmbreeDevice(int build_threads) {
  const std::string config = build_threads > 0 ? "threads=" + std::to_string(build_threads) : "";
  device_ = rtcNewDevice(config.c_str());
  if (!device_) throw Error(std::string("Embree: cannot create a device: ") + errorName(rtcGetDeviceError(nullptr)));
}

EmbreeDevice::~EmbreeDevice() { rtcReleaseDevice(device_); }

void EmbreeDevice::check(const char* what) const {
  const RTCError code = rtcGetDeviceError(device_);
  if (code != RTC_ERROR_NONE) throw Error(std::string("Embree: ") + what + ": " + errorName(code));
}

static_assert(sizeof(std::array<uint32_t, 3>) == 3 * sizeof(unsigned), "triangles are copied as packed uint3");

EmbreeScene::EmbreeScene(const EmbreeDevice& device, const TriangleMesh& mesh) : surfaces_(mesh.surfaces()) {
  scene_ = rtcNewScene(device.handle());
  device.check("rtcNewScene");
  rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_NONE);
  rtcSetSceneBuildQuality(scene_, mesh.triangleCount() > 10000 ? RTC_BUILD_QUALITY_HIGH : RTC_BUILD_QUALITY_MEDIUM);
  if (mesh.triangleCount() > 0) {
    RTCGeometry geometry = rtcNewGeometry(device.handle(), RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                                 3 * sizeof(float), mesh.vertices().size()));
    auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                   3 * sizeof(unsigned), mesh.triangleCount()));
    device.check("rtcSetNewGeometryBuffer");
    // Coordinate by coordinate: Eigen::Vector3f is not trivially copyable, so a memcpy of the
    // vertex array is undefined behaviour (clang-tidy bugprone-undefined-memory-manipulation).
    for (const Eigen::Vector3f& v : mesh.vertices()) {
      *vertices++ = v.x();
      *vertices++ = v.y();
      *vertices++ = v.z();
    }
    std::memcpy(indices, mesh.triangles().data(), mesh.triangleCount() * 3 * sizeof(unsigned));
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene_, geometry);
    rtcReleaseGeometry(geometry);
  }
  rtcCommitScene(scene_);
  device.check("rtcCommitScene");
}

EmbreeScene::~EmbreeScene() { rtcReleaseScene(scene_); }

void EmbreeScene::intersect(std::vector<RTCRayHit>& rays) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;  // rays of one column share an origin
  rtcIntersect1M(scene_, &context, rays.data(), static_cast<unsigned>(rays.size()), sizeof(RTCRayHit));
}

}  // namespace lightloc::data::sim
