// The ray caster behind RenderWorld: the only file that includes Embree.
#include <embree3/rtcore.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/error.h"
#include "core/parallel.h"
#include "sim/sensor/projector_visibility.h"
#include "sim/sensor/render_world.h"
#include "sim/sensor/render_world_internal.h"
#include "sim/sensor/sensor_model.h"
#include "sim/sensor/shading.h"

namespace posebench::sim {
namespace {

using internal::BeyondEdge;
using internal::BoxCornersInCam;
using internal::kShadowRayShortening;

constexpr int kPacketSide = 4;  // rays go in 4 x 4 pixel packets (rtcIntersect16)
constexpr int kBandRows = 8;     // a thread takes bands of 8 full rows at a time
constexpr int kStripWidth = 32;  // the full pass shades strips of 32 x 4 pixels (8 packets)
constexpr int kSensorRowsPerTask = 8;  // rows of the sensor model's tasks
constexpr int kAloneRowsPerTask = 16;
constexpr std::uint16_t kMaxObjects = std::numeric_limits<std::uint16_t>::max();

void ThrowOnDeviceError(RTCDevice device, const char* what) {
  const RTCError error = rtcGetDeviceError(device);
  if (error != RTC_ERROR_NONE)
    throw CheckError(std::string("Embree failed in ") + what + " (RTCError " +
                     std::to_string(static_cast<int>(error)) + ")");
}

// Embree's 3x4 column-major float layout of world_from_object.
std::array<float, 12> ToEmbreeTransform(const Pose& world_from_object) {
  const Eigen::Matrix<double, 3, 4> m = world_from_object.ToMatrix3x4();
  std::array<float, 12> out;
  for (int col = 0; col < 4; ++col)
    for (int row = 0; row < 3; ++row) out[col * 3 + row] = static_cast<float>(m(row, col));
  return out;
}

struct MaterialRecord {
  cv::Vec3f factor_bgr;                  // base_color_factor's RGB, reordered
  const cv::Mat* texture_bgr = nullptr;  // null when untextured (or the mesh has no UVs)
};

// What shading needs of one triangle, its corners' attributes included, in one cache line: a
// hit reads one line, which the full pass prefetches while it traces the strip's other packets.
struct alignas(64) ShadingTriangle {
  float normal[3][3];  // [corner][axis], in the object frame
  float uv[3][2];      // [corner][u, v]
  std::uint32_t material = 0;
};
static_assert(sizeof(ShadingTriangle) == 64);

struct MeshRecord {
  std::shared_ptr<const Mesh> mesh;
  RTCScene scene = nullptr;
  Eigen::AlignedBox3f box;
  std::vector<cv::Vec3f> vertex_bgr;  // vertex colors, reordered; empty when the mesh has none
  std::vector<ShadingTriangle> triangles;
  std::vector<MaterialRecord> materials;
  bool vertex_colors = false;
};

struct ObjectRecord {
  int mesh_id = 0;
  Pose world_from_object;
  bool render_alone = true;
  RTCGeometry instance = nullptr;
};

// What a frame needs of one object, in float for the inner loops.
struct FrameObject {
  const MeshRecord* mesh = nullptr;
  Eigen::Matrix3f cam_from_object_rotation;
  Eigen::Matrix3f object_from_cam_rotation;
  Eigen::Vector3f cam_center_in_object;
#if defined(__SSE2__)
  __m128 rotation_columns[3];  // cam_from_object_rotation's columns (fourth lane 0)

  void SetColumns() {
    for (int c = 0; c < 3; ++c)
      rotation_columns[c] =
          _mm_setr_ps(cam_from_object_rotation(0, c), cam_from_object_rotation(1, c),
                      cam_from_object_rotation(2, c), 0.0f);
  }
  // cam_from_object_rotation * (x, y, z) of p, summed as Eigen's 3 x 3 product sums a row:
  // r0 x + (r1 y + r2 z).
  __m128 RotateToCam(__m128 p) const {
    const __m128 x = _mm_shuffle_ps(p, p, _MM_SHUFFLE(0, 0, 0, 0));
    const __m128 y = _mm_shuffle_ps(p, p, _MM_SHUFFLE(1, 1, 1, 1));
    const __m128 z = _mm_shuffle_ps(p, p, _MM_SHUFFLE(2, 2, 2, 2));
    return _mm_add_ps(_mm_mul_ps(rotation_columns[0], x),
                      _mm_add_ps(_mm_mul_ps(rotation_columns[1], y),
                                 _mm_mul_ps(rotation_columns[2], z)));
  }
#else
  void SetColumns() {}
#endif
};

// A frame's pixel grid and camera pose, for the passes over it.
struct FrameSetup : internal::PixelGrid {
  Eigen::Vector3f cam_center_in_world;
  Eigen::Matrix3f world_from_cam_rotation;
  int num_bands = 0;

  FrameSetup(const Pose& world_from_cam, const CameraIntrinsics& k)
      : PixelGrid(k),
        cam_center_in_world(world_from_cam.translation().cast<float>()),
        world_from_cam_rotation(world_from_cam.RotationMatrix().cast<float>()),
        num_bands((k.height_px + kBandRows - 1) / kBandRows) {}

  cv::Rect Band(int band) const {
    const int y0 = band * kBandRows;
    return {0, y0, width, std::min(kBandRows, height - y0)};
  }
};

// Fills a packet of primary rays for the 4 x 4 block at (block_x, block_y); lanes outside the
// image are inactive. Lane i is pixel (block_x + i % 4, block_y + i / 4).
void FillPrimaryPacket(const FrameSetup& f, int block_x, int block_y, int valid[16],
                       RTCRayHit16& packet) {
  const Eigen::Matrix3f& r = f.world_from_cam_rotation;
  const float r00 = r(0, 0), r01 = r(0, 1), r02 = r(0, 2), r10 = r(1, 0), r11 = r(1, 1),
              r12 = r(1, 2), r20 = r(2, 0), r21 = r(2, 1), r22 = r(2, 2);
  // Plain loops over the lanes, so that they compile to vector code.
  for (int lane = 0; lane < 16; ++lane) {
    const int x = block_x + (lane & 3), y = block_y + (lane >> 2);
    valid[lane] = (x < f.width && y < f.height) ? -1 : 0;
    const float dx = f.ImageX(x), dy = f.ImageY(y);
    packet.ray.dir_x[lane] = r00 * dx + r01 * dy + r02;
    packet.ray.dir_y[lane] = r10 * dx + r11 * dy + r12;
    packet.ray.dir_z[lane] = r20 * dx + r21 * dy + r22;
  }
  for (int lane = 0; lane < 16; ++lane) {
    packet.ray.org_x[lane] = f.cam_center_in_world.x();
    packet.ray.org_y[lane] = f.cam_center_in_world.y();
    packet.ray.org_z[lane] = f.cam_center_in_world.z();
    packet.ray.tnear[lane] = 0.0f;
    packet.ray.tfar[lane] = std::numeric_limits<float>::infinity();
    packet.ray.time[lane] = 0.0f;
    packet.ray.mask[lane] = 0xffffffffu;
    packet.ray.id[lane] = static_cast<unsigned>(lane);
    packet.ray.flags[lane] = 0;
    packet.hit.geomID[lane] = RTC_INVALID_GEOMETRY_ID;
    packet.hit.instID[0][lane] = RTC_INVALID_GEOMETRY_ID;
  }
}

// Gives every lane of a projector packet harmless finite values: Embree's packet traversal
// reads the inactive lanes too.
void InitInactiveRays(const Eigen::Vector3f& origin, RTCRay16& rays) {
  for (int lane = 0; lane < 16; ++lane) {
    rays.org_x[lane] = origin.x();
    rays.org_y[lane] = origin.y();
    rays.org_z[lane] = origin.z();
    rays.dir_x[lane] = 0.0f;
    rays.dir_y[lane] = 0.0f;
    rays.dir_z[lane] = 1.0f;
    rays.tnear[lane] = 0.0f;
    rays.tfar[lane] = 0.0f;
    rays.time[lane] = 0.0f;
    rays.mask[lane] = 0xffffffffu;
    rays.id[lane] = static_cast<unsigned>(lane);
    rays.flags[lane] = 0;
  }
}

// n pixels' normals from three arrays into one x y z row; 4 pixels by 4 with SSE shuffles.
inline void InterleaveNormals(const float* x, const float* y, const float* z, int n, float* out) {
  int i = 0;
#if defined(__SSE2__)
  for (; i + 4 <= n; i += 4) {
    const __m128 vx = _mm_loadu_ps(x + i), vy = _mm_loadu_ps(y + i), vz = _mm_loadu_ps(z + i);
    const __m128 xy_low = _mm_unpacklo_ps(vx, vy);   // x0 y0 x1 y1
    const __m128 xy_high = _mm_unpackhi_ps(vx, vy);  // x2 y2 x3 y3
    const __m128 z0x1 = _mm_shuffle_ps(vz, xy_low, _MM_SHUFFLE(2, 2, 0, 0));   // z0 z0 x1 x1
    const __m128 y1z1 = _mm_shuffle_ps(xy_low, vz, _MM_SHUFFLE(1, 1, 3, 3));   // y1 y1 z1 z1
    const __m128 z2x3 = _mm_shuffle_ps(vz, xy_high, _MM_SHUFFLE(2, 2, 2, 2));  // z2 z2 x3 x3
    const __m128 y3z3 = _mm_shuffle_ps(xy_high, vz, _MM_SHUFFLE(3, 3, 3, 3));  // y3 y3 z3 z3
    _mm_storeu_ps(out + 3 * i, _mm_shuffle_ps(xy_low, z0x1, _MM_SHUFFLE(2, 0, 1, 0)));
    _mm_storeu_ps(out + 3 * i + 4, _mm_shuffle_ps(y1z1, xy_high, _MM_SHUFFLE(1, 0, 2, 0)));
    _mm_storeu_ps(out + 3 * i + 8, _mm_shuffle_ps(z2x3, y3z3, _MM_SHUFFLE(2, 0, 2, 0)));
  }
#endif
  for (; i < n; ++i) {
    out[3 * i] = x[i];
    out[3 * i + 1] = y[i];
    out[3 * i + 2] = z[i];
  }
}

// n pixels' colors (b | g << 8 | r << 16) into one BGR row of bytes; 4 pixels as three 32-bit
// little-endian words.
inline void InterleaveColors(const std::uint32_t* bgr, int n, std::uint8_t* out) {
  int i = 0;
  if constexpr (std::endian::native == std::endian::little) {
    for (; i + 4 <= n; i += 4) {
      const std::uint32_t p0 = bgr[i], p1 = bgr[i + 1], p2 = bgr[i + 2], p3 = bgr[i + 3];
      const std::uint32_t words[3] = {p0 | p1 << 24, p1 >> 8 | p2 << 16, p2 >> 16 | p3 << 8};
      std::memcpy(out + 3 * i, words, sizeof(words));
    }
  }
  for (; i < n; ++i) {
    out[3 * i] = static_cast<std::uint8_t>(bgr[i]);
    out[3 * i + 1] = static_cast<std::uint8_t>(bgr[i] >> 8);
    out[3 * i + 2] = static_cast<std::uint8_t>(bgr[i] >> 16);
  }
}

// Asks for the cache lines of [begin, begin + bytes) ahead of writing them.
inline void PrefetchForWriting(const void* begin, std::size_t bytes) {
  const char* p = static_cast<const char*>(begin);
  for (std::size_t offset = 0; offset < bytes; offset += 64) __builtin_prefetch(p + offset, 1, 3);
  __builtin_prefetch(p + bytes - 1, 1, 3);
}

// Allocates m unless it already has this size and type and nobody else holds its data.
void Reuse(cv::Mat& m, const cv::Size& size, int type) {
  if (m.u != nullptr && m.u->refcount > 1) m.release();
  m.create(size, type);
}

RTCIntersectContext CoherentContext() {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  return context;
}

// The images of one frame that the tracing passes write.
struct FrameImages {
  cv::Mat depth_m, instance_ids, normals_in_cam, cos_incidence, color_bgr, projector_visible;
};

struct ShadingSetup {
  std::vector<Eigen::Vector3f> light_in_cam;  // unit, pointing from the surface to the light
  std::vector<float> light_intensity;
  float ambient = 0;
  cv::Vec3b background_bgr;
  bool projector_rays = false;
  Eigen::Vector3f projector_in_cam;
  Eigen::Vector3f projector_in_world;
};

}  // namespace

std::vector<Light> DefaultLights() {
  return {Light{Eigen::Vector3d(0.4, 0.3, -1.0), 0.6},
          Light{Eigen::Vector3d(-0.7, -0.2, -0.3), 0.25}};
}

void RenderOptions::Check() const {
  if (threads < 0)
    throw InputError("threads: must be >= 0 (0 = one per core), got " + std::to_string(threads));
  if (!std::isfinite(ambient) || ambient < 0)
    throw InputError("ambient: must be finite and >= 0, got " + std::to_string(ambient));
  for (size_t i = 0; i < lights.size(); ++i) {
    const std::string name = "lights[" + std::to_string(i) + "]";
    if (!lights[i].direction_in_world.allFinite() || lights[i].direction_in_world.norm() == 0)
      throw InputError(name + ".direction_in_world: must be finite and nonzero");
    if (!std::isfinite(lights[i].intensity) || lights[i].intensity < 0)
      throw InputError(name + ".intensity: must be finite and >= 0, got " +
                       std::to_string(lights[i].intensity));
  }
}

std::string EmbreeVersionString() { return RTC_VERSION_STRING; }

class RenderWorld::Impl {
 public:
  Impl() {
    device_ = rtcNewDevice(nullptr);
    if (device_ == nullptr) throw CheckError("Embree: rtcNewDevice failed");
    scene_ = rtcNewScene(device_);
    // Objects move between frames: a fast rebuild of the top level is worth more than its
    // quality (it holds only instance boxes).
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_LOW);
    rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_DYNAMIC);
    rtcCommitScene(scene_);  // an empty world is ready to render
    ThrowOnDeviceError(device_, "creating the scene");
  }
  ~Impl() {
    for (auto& object : objects_) rtcReleaseGeometry(object.instance);
    rtcReleaseScene(scene_);
    for (auto& mesh : meshes_) rtcReleaseScene(mesh.scene);
    rtcReleaseDevice(device_);
  }

  int AddMesh(std::shared_ptr<const Mesh> mesh_ptr) {
    POSEBENCH_CHECK(mesh_ptr != nullptr);
    const Mesh& mesh = *mesh_ptr;
    mesh.CheckConsistent();
    POSEBENCH_CHECK(!mesh.triangles.empty()) << "a mesh to render needs triangles";
    MeshRecord record;
    record.mesh = mesh_ptr;
    record.box = mesh.BoundingBox();
    record.vertex_colors = !mesh.vertex_colors.empty();
    if (record.vertex_colors) {
      for (const Eigen::Vector3f& rgb : mesh.vertex_colors)
        record.vertex_bgr.emplace_back(rgb.z(), rgb.y(), rgb.x());
    }
    record.triangles.resize(mesh.triangles.size());
    for (size_t i = 0; i < mesh.triangles.size(); ++i) {
      ShadingTriangle& t = record.triangles[i];
      t.material = mesh.triangle_materials[i];
      for (int corner = 0; corner < 3; ++corner) {
        const std::uint32_t v = mesh.triangles[i][corner];
        for (int c = 0; c < 3; ++c) t.normal[corner][c] = mesh.normals[v][c];
        t.uv[corner][0] = mesh.uvs.empty() ? 0.0f : mesh.uvs[v].x();
        t.uv[corner][1] = mesh.uvs.empty() ? 0.0f : mesh.uvs[v].y();
      }
    }
    for (const Material& material : mesh.materials) {
      MaterialRecord m;
      m.factor_bgr = cv::Vec3f(material.base_color_factor[2], material.base_color_factor[1],
                               material.base_color_factor[0]);
      if (!mesh.uvs.empty() && !material.base_color_bgr.empty()) {
        POSEBENCH_CHECK(material.base_color_bgr.type() == CV_8UC3)
            << "material '" << material.name << "': textures must be CV_8UC3";
        m.texture_bgr = &material.base_color_bgr;
      }
      record.materials.push_back(m);
    }

    RTCGeometry geometry = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    // Embree's own buffers: it pads them for its vector loads, which Mesh's arrays are not.
    auto* vertices = static_cast<float*>(
        rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                3 * sizeof(float), mesh.positions_m.size()));
    for (size_t i = 0; i < mesh.positions_m.size(); ++i)
      for (int c = 0; c < 3; ++c) vertices[3 * i + c] = mesh.positions_m[i][c];
    auto* indices = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                3 * sizeof(unsigned), mesh.triangles.size()));
    for (size_t i = 0; i < mesh.triangles.size(); ++i)
      for (int c = 0; c < 3; ++c) indices[3 * i + c] = mesh.triangles[i][c];
    rtcCommitGeometry(geometry);
    record.scene = rtcNewScene(device_);
    // Robust traversal is watertight: no ray slips between two triangles sharing an edge.
    rtcSetSceneFlags(record.scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(record.scene, RTC_BUILD_QUALITY_HIGH);
    rtcAttachGeometry(record.scene, geometry);
    rtcReleaseGeometry(geometry);
    rtcCommitScene(record.scene);
    ThrowOnDeviceError(device_, "building a mesh");
    meshes_.push_back(std::move(record));
    return static_cast<int>(meshes_.size()) - 1;
  }

  int AddObject(int mesh_id, const Pose& world_from_object, bool render_alone) {
    POSEBENCH_CHECK(mesh_id >= 0 && mesh_id < static_cast<int>(meshes_.size()))
        << "no mesh " << mesh_id;
    POSEBENCH_CHECK(objects_.size() < kMaxObjects) << "at most " << kMaxObjects << " objects";
    ObjectRecord object;
    object.mesh_id = mesh_id;
    object.world_from_object = world_from_object;
    object.render_alone = render_alone;
    object.instance = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(object.instance, meshes_[mesh_id].scene);
    rtcSetGeometryTimeStepCount(object.instance, 1);
    const auto transform = ToEmbreeTransform(world_from_object);
    rtcSetGeometryTransform(object.instance, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, transform.data());
    rtcCommitGeometry(object.instance);
    // The geometry id in the world's scene is the object's index: instance id - 1.
    rtcAttachGeometryByID(scene_, object.instance, static_cast<unsigned>(objects_.size()));
    ThrowOnDeviceError(device_, "adding an object");
    objects_.push_back(object);
    committed_ = false;
    return static_cast<int>(objects_.size());
  }

  void SetObjectPose(int instance_id, const Pose& world_from_object) {
    ObjectRecord& object = objects_.at(CheckedIndex(instance_id));
    object.world_from_object = world_from_object;
    const auto transform = ToEmbreeTransform(world_from_object);
    rtcSetGeometryTransform(object.instance, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, transform.data());
    rtcCommitGeometry(object.instance);
    committed_ = false;
  }

  void Commit() {
    rtcCommitScene(scene_);
    ThrowOnDeviceError(device_, "committing the scene");
    committed_ = true;
  }

  size_t CheckedIndex(int instance_id) const {
    POSEBENCH_CHECK(instance_id >= 1 && instance_id <= static_cast<int>(objects_.size()))
        << "no object with instance id " << instance_id;
    return static_cast<size_t>(instance_id - 1);
  }

  std::vector<FrameObject> SetUpObjects(const Pose& world_from_cam) const {
    std::vector<FrameObject> frame_objects(objects_.size());
    const Pose cam_from_world = world_from_cam.Inverse();
    for (size_t i = 0; i < objects_.size(); ++i) {
      const Pose cam_from_object = cam_from_world * objects_[i].world_from_object;
      const Pose object_from_cam = cam_from_object.Inverse();
      frame_objects[i].mesh = &meshes_[objects_[i].mesh_id];
      frame_objects[i].cam_from_object_rotation = cam_from_object.RotationMatrix().cast<float>();
      frame_objects[i].SetColumns();
      frame_objects[i].object_from_cam_rotation = object_from_cam.RotationMatrix().cast<float>();
      frame_objects[i].cam_center_in_object = object_from_cam.translation().cast<float>();
    }
    return frame_objects;
  }

  // The bare pass: primary packets, Z only.
  void TraceDepthBand(const FrameSetup& f, int band, cv::Mat& depth_m) const {
    RTCIntersectContext context = CoherentContext();
    const cv::Rect r = f.Band(band);
    alignas(64) int valid[16];
    RTCRayHit16 packet;
    for (int by = r.y; by < r.y + r.height; by += kPacketSide)
      for (int bx = r.x; bx < r.x + r.width; bx += kPacketSide) {
        FillPrimaryPacket(f, bx, by, valid, packet);
        rtcIntersect16(valid, scene_, &context, &packet);
        for (int lane = 0; lane < 16; ++lane) {
          if (!valid[lane]) continue;
          const bool hit = packet.hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID;
          depth_m.ptr<float>(by + lane / kPacketSide)[bx + lane % kPacketSide] =
              hit ? packet.ray.tfar[lane] : kNoDepth;
        }
      }
  }

  // The full pass over a block of at most 32 columns of a band, a strip of 32 x 4 pixels (a row
  // of 8 packets) at a time: primary packets; their hits copied into the strip's arrays (index
  // row * 32 + column); per hit its normal and base color (lookups, pixel by pixel); the shading
  // arithmetic in plain loops over the strip, which the compiler turns into vector code; the
  // strip's rows written out contiguously. Where the sensor has a projector, the hits that face
  // it are marked; TraceProjectorRows then decides which of them it sees.
  void TraceFullBlock(const FrameSetup& f, const std::vector<FrameObject>& frame_objects,
                      const ShadingSetup& s, const cv::Rect& r, FrameImages& out) const {
    constexpr int kStripRows = kPacketSide;
    constexpr int kStrip = kStripWidth * kStripRows;
    RTCIntersectContext context = CoherentContext();
    alignas(64) int valid[16];
    RTCRayHit16 packet;
    // Per strip pixel: the hit's Z (0 where none) and instance id, the camera-frame ray direction
    // (x, y; z = 1), the smoothed and the geometric normal in the camera frame (not yet
    // normalized or turned toward the camera), the base color.
    alignas(64) float z_hit[kStrip], dir_x[kStrip], dir_y[kStrip];
    alignas(64) float n_x[kStrip], n_y[kStrip], n_z[kStrip], g_x[kStrip], g_y[kStrip],
        g_z[kStrip];
    alignas(64) float base_b[kStrip], base_g[kStrip], base_r[kStrip];
    alignas(64) float hit[kStrip], cos_out[kStrip], light[kStrip], facing[kStrip];
    alignas(64) std::uint32_t bgr[kStrip];  // b | g << 8 | r << 16
    alignas(64) std::uint16_t id[kStrip];
    alignas(64) unsigned geom[kStrip], inst[kStrip], prim[kStrip];  // Embree's ids
    alignas(64) float t_far[kStrip], hit_u[kStrip], hit_v[kStrip];
    const int num_lights = static_cast<int>(s.light_in_cam.size());
    const int width = r.width;
    for (int sy = r.y; sy < r.y + r.height; sy += kStripRows) {
      const int rows = std::min(kStripRows, r.y + r.height - sy);
      if (rows < kStripRows || width < kStripWidth) {
        // At the image's edge: pixels no packet lane covers are misses, computed and not written.
        std::fill(std::begin(geom), std::end(geom), RTC_INVALID_GEOMETRY_ID);
      }
      // The strip's output lines, fetched for writing while its packets are traced: the
      // frame's images do not stay in the cache from one frame to the next (the scene's BVH
      // passes through it), and writes to lines not in the cache stall the strip's last step.
      for (int row = 0; row < rows; ++row) {
        const int y = sy + row;
        PrefetchForWriting(out.depth_m.ptr<float>(y) + r.x, sizeof(float) * width);
        PrefetchForWriting(out.instance_ids.ptr<std::uint16_t>(y) + r.x, 2 * width);
        PrefetchForWriting(out.cos_incidence.ptr<float>(y) + r.x, sizeof(float) * width);
        PrefetchForWriting(out.normals_in_cam.ptr<float>(y) + 3 * r.x, 3 * sizeof(float) * width);
        PrefetchForWriting(out.color_bgr.ptr<std::uint8_t>(y) + 3 * r.x, 3 * width);
        if (s.projector_rays)
          PrefetchForWriting(out.projector_visible.ptr<std::uint8_t>(y) + r.x, width);
      }
      for (int bx = r.x; bx < r.x + width; bx += kPacketSide) {
        FillPrimaryPacket(f, bx, sy, valid, packet);
        rtcIntersect16(valid, scene_, &context, &packet);
        // Each packet row is 4 neighbouring pixels of a strip row: plain copies. Lanes outside
        // the image come back as misses (FillPrimaryPacket marks every lane so, and Embree
        // leaves inactive lanes alone).
        for (int row = 0; row < kPacketSide; ++row) {
          const int i = row * kStripWidth + (bx - r.x), lane = row * kPacketSide;
          constexpr std::size_t kBytes = kPacketSide * 4;
          std::memcpy(t_far + i, packet.ray.tfar + lane, kBytes);
          std::memcpy(geom + i, packet.hit.geomID + lane, kBytes);
          std::memcpy(inst + i, packet.hit.instID[0] + lane, kBytes);
          std::memcpy(prim + i, packet.hit.primID + lane, kBytes);
          std::memcpy(hit_u + i, packet.hit.u + lane, kBytes);
          std::memcpy(hit_v + i, packet.hit.v + lane, kBytes);
          std::memcpy(g_x + i, packet.hit.Ng_x + lane, kBytes);
          std::memcpy(g_y + i, packet.hit.Ng_y + lane, kBytes);
          std::memcpy(g_z + i, packet.hit.Ng_z + lane, kBytes);
        }
      }
      for (int i = 0; i < kStrip; ++i) {
        const bool is_hit =
            (geom[i] != RTC_INVALID_GEOMETRY_ID) & (inst[i] != RTC_INVALID_GEOMETRY_ID);
        z_hit[i] = is_hit ? t_far[i] : kNoDepth;
        id[i] = is_hit ? static_cast<std::uint16_t>(inst[i] + 1) : 0;
      }
      for (int i = 0; i < kStrip; ++i)
        if (id[i] != 0) __builtin_prefetch(&frame_objects[id[i] - 1].mesh->triangles[prim[i]]);

      for (int row = 0; row < kStripRows; ++row)
        for (int col = 0; col < kStripWidth; ++col) {
          const int i = row * kStripWidth + col;
          dir_x[i] = f.ImageX(r.x + col);
          dir_y[i] = f.ImageY(sy + row);
          hit[i] = id[i] != 0 ? 1.0f : 0.0f;
          if (id[i] == 0) {
            n_x[i] = n_y[i] = g_x[i] = g_y[i] = 0;
            n_z[i] = g_z[i] = -1;
            base_b[i] = base_g[i] = base_r[i] = 0;
            continue;
          }
          const FrameObject& object = frame_objects[id[i] - 1];
          const MeshRecord& m = *object.mesh;
          const ShadingTriangle& t = m.triangles[prim[i]];
          const float u = hit_u[i], v = hit_v[i], w = 1.0f - u - v;
          // The smoothed normal (not of unit length: normalized below) and Embree's geometric
          // normal, which for an instance hit is in the object frame, unnormalized, on the
          // counter-clockwise side: (v1 - v0) x (v2 - v0). Both into the camera frame.
#if defined(__SSE2__)
          // One corner normal per register (the fourth lane, the next field, is unused); sums
          // in the order of the scalar code below, so that both give the same bits.
          const __m128 n_in_object = _mm_add_ps(
              _mm_add_ps(_mm_mul_ps(_mm_set1_ps(w), _mm_loadu_ps(t.normal[0])),
                         _mm_mul_ps(_mm_set1_ps(u), _mm_loadu_ps(t.normal[1]))),
              _mm_mul_ps(_mm_set1_ps(v), _mm_loadu_ps(t.normal[2])));
          const __m128 n = object.RotateToCam(n_in_object);
          const __m128 g = object.RotateToCam(_mm_setr_ps(g_x[i], g_y[i], g_z[i], 0.0f));
          n_x[i] = _mm_cvtss_f32(n);
          n_y[i] = _mm_cvtss_f32(_mm_shuffle_ps(n, n, _MM_SHUFFLE(1, 1, 1, 1)));
          n_z[i] = _mm_cvtss_f32(_mm_movehl_ps(n, n));
          g_x[i] = _mm_cvtss_f32(g);
          g_y[i] = _mm_cvtss_f32(_mm_shuffle_ps(g, g, _MM_SHUFFLE(1, 1, 1, 1)));
          g_z[i] = _mm_cvtss_f32(_mm_movehl_ps(g, g));
#else
          const float(&normal)[3][3] = t.normal;
          const Eigen::Vector3f normal_in_object(
              w * normal[0][0] + u * normal[1][0] + v * normal[2][0],
              w * normal[0][1] + u * normal[1][1] + v * normal[2][1],
              w * normal[0][2] + u * normal[1][2] + v * normal[2][2]);
          const Eigen::Vector3f n = object.cam_from_object_rotation * normal_in_object;
          const Eigen::Vector3f g =
              object.cam_from_object_rotation * Eigen::Vector3f(g_x[i], g_y[i], g_z[i]);
          n_x[i] = n.x();
          n_y[i] = n.y();
          n_z[i] = n.z();
          g_x[i] = g.x();
          g_y[i] = g.y();
          g_z[i] = g.z();
#endif
          const MaterialRecord& material = m.materials[t.material];
          cv::Vec3f base = material.factor_bgr;
          if (material.texture_bgr != nullptr) {
            const cv::Vec3f texel =
                SampleBilinearRepeat(*material.texture_bgr,
                                     w * t.uv[0][0] + u * t.uv[1][0] + v * t.uv[2][0],
                                     w * t.uv[0][1] + u * t.uv[1][1] + v * t.uv[2][1]);
            base = base.mul(texel);
          } else if (m.vertex_colors) {
            const std::array<std::uint32_t, 3>& corner = m.mesh->triangles[prim[i]];
            base = base.mul(w * m.vertex_bgr[corner[0]] + u * m.vertex_bgr[corner[1]] +
                            v * m.vertex_bgr[corner[2]]);
          }
          base_b[i] = base[0];
          base_g[i] = base[1];
          base_r[i] = base[2];
        }

      // Two-sided: a back face seen from the camera shades as its front. A smoothed normal
      // of (near) zero length falls back to the geometric one.
      constexpr int n_strip = kStrip;
      for (int i = 0; i < n_strip; ++i) {
        const float flip = g_x[i] * dir_x[i] + g_y[i] * dir_y[i] + g_z[i] > 0 ? -1.0f : 1.0f;
        const float g_length2 = g_x[i] * g_x[i] + g_y[i] * g_y[i] + g_z[i] * g_z[i];
        const float n_length2 = n_x[i] * n_x[i] + n_y[i] * n_y[i] + n_z[i] * n_z[i];
        const bool smooth = n_length2 > 1e-12f;
        const float scale = flip / std::sqrt(std::max(smooth ? n_length2 : g_length2, 1e-30f));
        n_x[i] = (smooth ? n_x[i] : g_x[i]) * scale;
        n_y[i] = (smooth ? n_y[i] : g_y[i]) * scale;
        n_z[i] = (smooth ? n_z[i] : g_z[i]) * scale;
        g_x[i] *= flip;
        g_y[i] *= flip;
        g_z[i] *= flip;
        const float dir_length2 = dir_x[i] * dir_x[i] + dir_y[i] * dir_y[i] + 1.0f;
        const float cos_i =
            -(n_x[i] * dir_x[i] + n_y[i] * dir_y[i] + n_z[i]) / std::sqrt(dir_length2);
        // What the images hold where nothing is hit: normal and cosine 0.
        const bool is_hit = hit[i] > 0;
        cos_out[i] = is_hit ? cos_i : 0.0f;
        n_x[i] = is_hit ? n_x[i] : 0.0f;
        n_y[i] = is_hit ? n_y[i] : 0.0f;
        n_z[i] = is_hit ? n_z[i] : 0.0f;
        light[i] = s.ambient;
      }
      for (int l = 0; l < num_lights; ++l) {
        const Eigen::Vector3f& to_light = s.light_in_cam[l];
        const float lx = to_light.x(), ly = to_light.y(), lz = to_light.z();
        const float intensity = s.light_intensity[l];
        for (int i = 0; i < n_strip; ++i)
          light[i] += intensity * std::max(0.0f, n_x[i] * lx + n_y[i] * ly + n_z[i] * lz);
      }
      const float background_b = s.background_bgr[0], background_g = s.background_bgr[1],
                  background_r = s.background_bgr[2];
      for (int i = 0; i < n_strip; ++i) {
        const bool is_hit = hit[i] > 0;
        const float b = std::min(std::max(base_b[i] * light[i] * 255.0f + 0.5f, 0.0f), 255.0f);
        const float g = std::min(std::max(base_g[i] * light[i] * 255.0f + 0.5f, 0.0f), 255.0f);
        const float r = std::min(std::max(base_r[i] * light[i] * 255.0f + 0.5f, 0.0f), 255.0f);
        // Truncated, as the clamped value was before; the background is a whole number.
        bgr[i] = static_cast<std::uint32_t>(static_cast<int>(is_hit ? b : background_b)) |
                 static_cast<std::uint32_t>(static_cast<int>(is_hit ? g : background_g)) << 8 |
                 static_cast<std::uint32_t>(static_cast<int>(is_hit ? r : background_r)) << 16;
      }
      if (s.projector_rays) {
        // The projector lights only the side of the surface it faces; the occlusion ray
        // decides whether something stands between them.
        const float px = s.projector_in_cam.x(), py = s.projector_in_cam.y(),
                    pz = s.projector_in_cam.z();
        for (int i = 0; i < n_strip; ++i) {
          const float z = z_hit[i];
          const float toward =
              g_x[i] * (px - z * dir_x[i]) + g_y[i] * (py - z * dir_y[i]) + g_z[i] * (pz - z);
          facing[i] = (hit[i] > 0) & (toward > 0) ? 1.0f : 0.0f;
        }
      }

      // Plain copies and interleavings, which the compiler turns into vector code.
      for (int row = 0; row < rows; ++row) {
        const int y = sy + row, o = row * kStripWidth;
        float* depth_row = out.depth_m.ptr<float>(y) + r.x;
        std::uint16_t* id_row = out.instance_ids.ptr<std::uint16_t>(y) + r.x;
        float* normal_row = out.normals_in_cam.ptr<float>(y) + 3 * r.x;
        float* cos_row = out.cos_incidence.ptr<float>(y) + r.x;
        std::uint8_t* color_row = out.color_bgr.ptr<std::uint8_t>(y) + 3 * r.x;
        for (int col = 0; col < width; ++col) depth_row[col] = z_hit[o + col];
        for (int col = 0; col < width; ++col) id_row[col] = id[o + col];
        for (int col = 0; col < width; ++col) cos_row[col] = cos_out[o + col];
        InterleaveNormals(n_x + o, n_y + o, n_z + o, width, normal_row);
        InterleaveColors(bgr + o, width, color_row);
        if (!s.projector_rays) continue;
        std::uint8_t* lit_row = out.projector_visible.ptr<std::uint8_t>(y) + r.x;
        for (int col = 0; col < width; ++col) lit_row[col] = facing[o + col] > 0 ? 1 : 0;
      }
    }
  }

  // Which hits that face the projector it also sees, rows [row_begin, row_end): where
  // `prove_from_image`, proved from the frame's own depth (ProveProjectorRows) with an occlusion
  // ray only where the depth cannot tell; else by an occlusion ray from the projector to every
  // such hit.
  void TraceProjectorRows(const FrameSetup& f, const ShadingSetup& s, int row_begin, int row_end,
                          bool prove_from_image, const BeyondEdge& beyond_edge,
                          FrameImages& out) const {
    // The default context: in Embree 3.13.5 a coherent rtcOccluded16 after a coherent
    // rtcIntersect16 on the same thread never returns.
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    const Eigen::Matrix3f& r = f.world_from_cam_rotation;
    const Eigen::Vector3f& origin = f.cam_center_in_world;
    // The ray from the projector to pixel (x, y)'s hit at depth z: the hit is origin + z * (its
    // ray's world direction, as the primary packet had it).
    const auto direction_to_hit = [&](int x, int y, float z) {
      const float dx = f.ImageX(x), dy = f.ImageY(y);
      return Eigen::Vector3f(
          origin.x() + z * (r(0, 0) * dx + r(0, 1) * dy + r(0, 2)) - s.projector_in_world.x(),
          origin.y() + z * (r(1, 0) * dx + r(1, 1) * dy + r(1, 2)) - s.projector_in_world.y(),
          origin.z() + z * (r(2, 0) * dx + r(2, 1) * dy + r(2, 2)) - s.projector_in_world.z());
    };
    if (prove_from_image) {
      internal::ProveProjectorRows(
          f, s.projector_in_cam, beyond_edge, out.depth_m, row_begin, row_end,
          out.projector_visible, [&](int x, int y, float t_begin, float t_end) {
            const Eigen::Vector3f dir = direction_to_hit(x, y, out.depth_m.ptr<float>(y)[x]);
            // The few rays left are scattered: one at a time beats a packet of unrelated rays.
            RTCRay ray;
            ray.org_x = s.projector_in_world.x();
            ray.org_y = s.projector_in_world.y();
            ray.org_z = s.projector_in_world.z();
            ray.dir_x = dir.x();
            ray.dir_y = dir.y();
            ray.dir_z = dir.z();
            ray.tnear = t_begin;
            ray.tfar = t_end;
            ray.time = 0.0f;
            ray.mask = 0xffffffffu;
            ray.id = 0;
            ray.flags = 0;
            rtcOccluded1(scene_, &context, &ray);
            return ray.tfar < 0;  // an occluded ray comes back with tfar = -inf
          });
      return;
    }
    alignas(64) int valid[16];
    int pixel[16];
    RTCRay16 rays;
    InitInactiveRays(s.projector_in_world, rays);
    for (int y = row_begin; y < row_end; ++y) {
      const float* depth = out.depth_m.ptr<float>(y);
      std::uint8_t* lit = out.projector_visible.ptr<std::uint8_t>(y);
      int lanes = 0;
      // An occluded ray comes back with tfar = -inf.
      const auto flush = [&] {
        for (int lane = lanes; lane < 16; ++lane) {
          valid[lane] = 0;
          rays.dir_x[lane] = 0.0f;
          rays.dir_y[lane] = 0.0f;
          rays.dir_z[lane] = 1.0f;
          rays.tfar[lane] = 0.0f;
        }
        rtcOccluded16(valid, scene_, &context, &rays);
        for (int lane = 0; lane < lanes; ++lane)
          if (rays.tfar[lane] < 0) lit[pixel[lane]] = 0;
        lanes = 0;
      };
      for (int x = 0; x < f.width; ++x) {
        if (!HasDepth(depth[x]) || lit[x] == 0) continue;
        const Eigen::Vector3f dir = direction_to_hit(x, y, depth[x]);
        valid[lanes] = -1;
        pixel[lanes] = x;
        rays.dir_x[lanes] = dir.x();
        rays.dir_y[lanes] = dir.y();
        rays.dir_z[lanes] = dir.z();
        rays.tfar[lanes] = 1.0f - kShadowRayShortening;
        if (++lanes == 16) flush();
      }
      if (lanes > 0) flush();
    }
  }

  // The objects whose bounding boxes reach beyond the image's last pixel column on the
  // projector's side (right when `right`): internal::ObjectsBeyondEdge of the frame's objects.
  BeyondEdge ObjectsBeyondEdge(const Pose& world_from_cam, const CameraIntrinsics& k,
                               bool right) const {
    const Pose cam_from_world = world_from_cam.Inverse();
    std::vector<internal::ObjectBox> objects;
    objects.reserve(objects_.size());
    for (const ObjectRecord& object : objects_)
      objects.push_back({cam_from_world * object.world_from_object, meshes_[object.mesh_id].box});
    return internal::ObjectsBeyondEdge(objects, k, right);
  }

  // The conservative box of an object's bounding box on the alone-render canvas (frame pixels,
  // the canvas of bop_toolkit's calc_gt_info: 3x the image, the image in its middle), or the
  // whole canvas when the box reaches behind the camera; empty when it is wholly behind the
  // camera or off the canvas.
  cv::Rect ProjectedBox(const FrameSetup& f, const CameraIntrinsics& k, const Pose& cam_from_object,
                        const Eigen::AlignedBox3f& box) const {
    double u_min = 1e30, u_max = -1e30, v_min = 1e30, v_max = -1e30;
    int behind = 0;
    for (const Eigen::Vector3d& p : BoxCornersInCam(cam_from_object, box)) {
      if (p.z() <= 1e-6) {
        ++behind;
        continue;
      }
      const Eigen::Vector2d uv = k.Project(p);
      u_min = std::min(u_min, uv.x());
      u_max = std::max(u_max, uv.x());
      v_min = std::min(v_min, uv.y());
      v_max = std::max(v_max, uv.y());
    }
    const cv::Rect canvas(-f.width, -f.height, 3 * f.width, 3 * f.height);
    if (behind == 8) return {};
    if (behind > 0) return canvas;
    // Pixel (u, v) covers [u - 0.5, u + 0.5); one pixel more on each side for rounding.
    const double x0 = std::max(double(canvas.x), std::floor(u_min - 1.5));
    const double y0 = std::max(double(canvas.y), std::floor(v_min - 1.5));
    const double x1 = std::min(double(canvas.x + canvas.width), std::ceil(u_max + 1.5));
    const double y1 = std::min(double(canvas.y + canvas.height), std::ceil(v_max + 1.5));
    if (x1 <= x0 || y1 <= y0) return {};
    return cv::Rect(int(x0), int(y0), int(x1 - x0), int(y1 - y0)) & canvas;
  }

  // Rows [row_begin, row_end) (frame rows, possibly outside the image) of one object rendered
  // alone, into `alone` (the size of `box`). Where the frame sees this object, alone depth is
  // the frame's; where it sees nothing, there is nothing behind either; where it sees a surface
  // beyond `far_bound_m` (the greatest Z of the object's bounding box), the object is not there
  // either, or the frame would see it in front; elsewhere (and outside the image) a ray is
  // traced against the object only.
  void TraceAloneRows(const FrameSetup& f, const FrameObject& object, std::uint16_t instance_id,
                      const cv::Rect& box, float far_bound_m, int row_begin, int row_end,
                      const FrameImages& images, cv::Mat& alone) const {
    RTCIntersectContext context = CoherentContext();
    alignas(64) int valid[16];
    RTCRayHit16 packet;
    for (int by = row_begin; by < row_end; by += kPacketSide)
      for (int bx = box.x; bx < box.x + box.width; bx += kPacketSide) {
        bool any = false;
        for (int lane = 0; lane < 16; ++lane) {
          const int x = bx + lane % kPacketSide, y = by + lane / kPacketSide;
          valid[lane] = 0;
          if (x >= box.x + box.width || y >= row_end) continue;
          const bool in_image = x >= 0 && y >= 0 && x < f.width && y < f.height;
          const std::uint16_t seen = in_image ? images.instance_ids.ptr<std::uint16_t>(y)[x] : 0;
          float& out = alone.ptr<float>(y - box.y)[x - box.x];
          const float seen_depth = in_image ? images.depth_m.ptr<float>(y)[x] : kNoDepth;
          if (in_image && seen == instance_id) {
            out = seen_depth;
          } else if (in_image && (seen == 0 || seen_depth > far_bound_m)) {
            out = kNoDepth;
          } else {
            valid[lane] = -1;
            any = true;
            const Eigen::Vector3f dir = object.object_from_cam_rotation * f.DirectionInCam(x, y);
            packet.ray.org_x[lane] = object.cam_center_in_object.x();
            packet.ray.org_y[lane] = object.cam_center_in_object.y();
            packet.ray.org_z[lane] = object.cam_center_in_object.z();
            packet.ray.dir_x[lane] = dir.x();
            packet.ray.dir_y[lane] = dir.y();
            packet.ray.dir_z[lane] = dir.z();
            packet.ray.tnear[lane] = 0.0f;
            packet.ray.tfar[lane] = std::numeric_limits<float>::infinity();
            packet.ray.time[lane] = 0.0f;
            packet.ray.mask[lane] = 0xffffffffu;
            packet.ray.id[lane] = static_cast<unsigned>(lane);
            packet.ray.flags[lane] = 0;
            packet.hit.geomID[lane] = RTC_INVALID_GEOMETRY_ID;
          }
        }
        if (!any) continue;
        // Rays in the object's frame against its mesh's own scene: the ray parameter is still Z.
        rtcIntersect16(valid, object.mesh->scene, &context, &packet);
        for (int lane = 0; lane < 16; ++lane) {
          if (!valid[lane]) continue;
          const int x = bx + lane % kPacketSide, y = by + lane / kPacketSide;
          alone.ptr<float>(y - box.y)[x - box.x] =
              packet.hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID ? packet.ray.tfar[lane] : kNoDepth;
        }
      }
  }

  void Render(const Pose& world_from_cam, const CameraIntrinsics& intrinsics,
              const SensorModel& sensor, const RenderOptions& options, std::uint64_t seed,
              std::uint64_t frame_index, RenderedFrame& result) const {
    POSEBENCH_CHECK(committed_) << "RenderWorld::Commit() must follow AddObject/SetObjectPose";
    intrinsics.Check();
    options.Check();
    const int threads = ResolveThreadCount(options.threads);
    const FrameSetup f(world_from_cam, intrinsics);
    const std::vector<FrameObject> frame_objects = SetUpObjects(world_from_cam);

    ShadingSetup s;
    const Eigen::Matrix3d cam_from_world_rotation = world_from_cam.RotationMatrix().transpose();
    for (const Light& light : options.lights) {
      // Toward the light, in the camera frame.
      s.light_in_cam.push_back(
          (-(cam_from_world_rotation * light.direction_in_world.normalized())).cast<float>());
      s.light_intensity.push_back(static_cast<float>(light.intensity));
    }
    s.ambient = static_cast<float>(options.ambient);
    s.background_bgr = options.background_bgr;
    s.projector_rays = sensor.NeedsProjectorRays();
    s.projector_in_cam = sensor.ProjectorInCam().cast<float>();
    s.projector_in_world = (world_from_cam * sensor.ProjectorInCam()).cast<float>();

    const cv::Size size(f.width, f.height);
    Reuse(result.depth_exact_m, size, CV_32F);
    Reuse(result.instance_ids, size, CV_16U);
    Reuse(result.normals_in_cam, size, CV_32FC3);
    Reuse(result.color_exact_bgr, size, CV_8UC3);
    FrameImages images;
    images.depth_m = result.depth_exact_m;
    images.instance_ids = result.instance_ids;
    images.normals_in_cam = result.normals_in_cam;
    images.color_bgr = result.color_exact_bgr;
    // Scratch images, reused from frame to frame.
    thread_local cv::Mat cos_incidence, projector_visible;
    Reuse(cos_incidence, size, CV_32F);
    images.cos_incidence = cos_incidence;
    if (s.projector_rays) {
      Reuse(projector_visible, size, CV_8U);
      images.projector_visible = projector_visible;
    }
    // The proof of projector visibility from the frame's depth needs the projector on the
    // camera's x axis.
    const bool prove = !options.trace_every_projector_ray && s.projector_in_cam.x() != 0 &&
                       s.projector_in_cam.y() == 0 && s.projector_in_cam.z() == 0;
    const BeyondEdge beyond_edge =
        s.projector_rays && prove
            ? ObjectsBeyondEdge(world_from_cam, intrinsics, s.projector_in_cam.x() > 0)
            : BeyondEdge();
    ParallelFor(f.num_bands, threads, [&](int band) {
      const cv::Rect rows = f.Band(band);
      for (int x0 = 0; x0 < f.width; x0 += kStripWidth)
        TraceFullBlock(f, frame_objects, s,
                       cv::Rect(x0, rows.y, std::min(kStripWidth, f.width - x0), rows.height),
                       images);
      if (s.projector_rays)
        TraceProjectorRows(f, s, rows.y, rows.y + rows.height, prove, beyond_edge, images);
    });

    result.frame.intrinsics = intrinsics;
    result.frame.world_from_cam = world_from_cam;
    Reuse(result.frame.depth_m, size, CV_32F);
    Reuse(result.frame.color_bgr, size, CV_8UC3);
    SensorInput input;
    input.intrinsics = intrinsics;
    input.depth_exact_m = images.depth_m;
    input.normals_in_cam = images.normals_in_cam;
    input.cos_incidence = images.cos_incidence;
    input.color_exact_bgr = images.color_bgr;
    input.projector_visible = images.projector_visible;
    input.seed = seed;
    input.frame_index = frame_index;

    // The objects rendered alone: one full-box buffer each, filled in bands of rows.
    struct AloneJob {
      int object_index;
      cv::Rect box;
      float far_bound_m;  // above the greatest Z of the object's bounding box
      cv::Mat alone_m;
    };
    std::vector<AloneJob> jobs;
    struct AloneTask {
      int job, row_begin, row_end;
    };
    std::vector<AloneTask> alone_tasks;
    if (options.compute_object_renders) {
      const Pose cam_from_world = world_from_cam.Inverse();
      for (size_t i = 0; i < objects_.size(); ++i) {
        if (!objects_[i].render_alone) continue;
        AloneJob job;
        job.object_index = static_cast<int>(i);
        const Pose cam_from_object = cam_from_world * objects_[i].world_from_object;
        const Eigen::AlignedBox3f& object_box = meshes_[objects_[i].mesh_id].box;
        job.box = ProjectedBox(f, intrinsics, cam_from_object, object_box);
        double z_max = 0;
        for (const Eigen::Vector3d& corner : BoxCornersInCam(cam_from_object, object_box))
          z_max = std::max(z_max, corner.z());
        // A margin far above float rounding: Embree's hits lie within the mesh's box.
        job.far_bound_m = static_cast<float>(z_max * (1 + 1e-5) + 1e-6);
        if (!job.box.empty()) job.alone_m.create(job.box.size(), CV_32F);
        const int job_index = static_cast<int>(jobs.size());
        for (int y = job.box.y; y < job.box.y + job.box.height; y += kAloneRowsPerTask)
          alone_tasks.push_back(
              {job_index, y, std::min(y + kAloneRowsPerTask, job.box.y + job.box.height)});
        jobs.push_back(std::move(job));
      }
    }

    // The sensor model and the alone renders read only the traced images: one parallel pass.
    const int sensor_tasks = (f.height + kSensorRowsPerTask - 1) / kSensorRowsPerTask;
    ParallelFor(sensor_tasks + static_cast<int>(alone_tasks.size()), threads, [&](int task) {
      if (task < sensor_tasks) {
        const int row_begin = task * kSensorRowsPerTask;
        sensor.Apply(input, row_begin, std::min(row_begin + kSensorRowsPerTask, f.height),
                     result.frame.depth_m, result.frame.color_bgr);
        return;
      }
      const AloneTask& a = alone_tasks[task - sensor_tasks];
      AloneJob& job = jobs[a.job];
      TraceAloneRows(f, frame_objects[job.object_index],
                     static_cast<std::uint16_t>(job.object_index + 1), job.box, job.far_bound_m,
                     a.row_begin, a.row_end, images, job.alone_m);
    });

    result.objects.assign(jobs.size(), ObjectRender());
    ParallelFor(static_cast<int>(jobs.size()), threads, [&](int j) {
      const AloneJob& job = jobs[j];
      ObjectRender& o = result.objects[j];
      o.instance_id = job.object_index + 1;
      if (job.box.empty()) return;
      int x_min = job.box.width, x_max = -1, y_min = job.box.height, y_max = -1;
      for (int y = 0; y < job.box.height; ++y) {
        const float* alone = job.alone_m.ptr<float>(y);
        const int frame_y = y + job.box.y;
        const bool row_in_image = frame_y >= 0 && frame_y < f.height;
        const std::uint16_t* ids =
            row_in_image ? images.instance_ids.ptr<std::uint16_t>(frame_y) : nullptr;
        for (int x = 0; x < job.box.width; ++x) {
          const int frame_x = x + job.box.x;
          if (ids && frame_x >= 0 && frame_x < f.width && ids[frame_x] == o.instance_id)
            ++o.px_count_visib;
          if (!HasDepth(alone[x])) continue;
          ++o.px_count_all;
          x_min = std::min(x_min, x);
          x_max = std::max(x_max, x);
          y_min = std::min(y_min, y);
          y_max = std::max(y_max, y);
        }
      }
      if (o.px_count_all == 0) return;
      const cv::Rect tight(x_min, y_min, x_max - x_min + 1, y_max - y_min + 1);
      o.bbox_alone = tight + job.box.tl();
      o.depth_alone_m = job.alone_m(tight).clone();
    });
  }

  void RenderDepthOnly(const Pose& world_from_cam, const CameraIntrinsics& intrinsics, int threads,
                       cv::Mat& depth_m) const {
    POSEBENCH_CHECK(committed_) << "RenderWorld::Commit() must follow AddObject/SetObjectPose";
    POSEBENCH_CHECK(threads >= 0);
    intrinsics.Check();
    const FrameSetup f(world_from_cam, intrinsics);
    Reuse(depth_m, cv::Size(f.width, f.height), CV_32F);
    ParallelFor(f.num_bands, ResolveThreadCount(threads),
                [&](int band) { TraceDepthBand(f, band, depth_m); });
  }

  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  std::vector<MeshRecord> meshes_;
  std::vector<ObjectRecord> objects_;
  bool committed_ = true;
};

RenderWorld::RenderWorld() : impl_(std::make_unique<Impl>()) {}
RenderWorld::~RenderWorld() = default;
RenderWorld::RenderWorld(RenderWorld&&) noexcept = default;
RenderWorld& RenderWorld::operator=(RenderWorld&&) noexcept = default;

int RenderWorld::AddMesh(std::shared_ptr<const Mesh> mesh) {
  return impl_->AddMesh(std::move(mesh));
}
int RenderWorld::AddObject(int mesh_id, const Pose& world_from_object, bool render_alone) {
  return impl_->AddObject(mesh_id, world_from_object, render_alone);
}
void RenderWorld::SetObjectPose(int instance_id, const Pose& world_from_object) {
  impl_->SetObjectPose(instance_id, world_from_object);
}
void RenderWorld::Commit() { impl_->Commit(); }
int RenderWorld::num_meshes() const { return static_cast<int>(impl_->meshes_.size()); }
int RenderWorld::num_objects() const { return static_cast<int>(impl_->objects_.size()); }
const Pose& RenderWorld::object_pose(int instance_id) const {
  return impl_->objects_[impl_->CheckedIndex(instance_id)].world_from_object;
}
int RenderWorld::object_mesh(int instance_id) const {
  return impl_->objects_[impl_->CheckedIndex(instance_id)].mesh_id;
}
std::size_t RenderWorld::NumSceneTriangles() const {
  std::size_t count = 0;
  for (const auto& object : impl_->objects_)
    count += impl_->meshes_[object.mesh_id].mesh->triangles.size();
  return count;
}

RenderedFrame RenderWorld::Render(const Pose& world_from_cam, const CameraIntrinsics& intrinsics,
                                  const SensorModel& sensor, const RenderOptions& options,
                                  std::uint64_t seed, std::uint64_t frame_index) const {
  RenderedFrame frame;
  impl_->Render(world_from_cam, intrinsics, sensor, options, seed, frame_index, frame);
  return frame;
}

void RenderWorld::Render(const Pose& world_from_cam, const CameraIntrinsics& intrinsics,
                         const SensorModel& sensor, const RenderOptions& options,
                         std::uint64_t seed, std::uint64_t frame_index,
                         RenderedFrame& frame) const {
  impl_->Render(world_from_cam, intrinsics, sensor, options, seed, frame_index, frame);
}

cv::Mat RenderWorld::RenderDepthOnly(const Pose& world_from_cam, const CameraIntrinsics& intrinsics,
                                     int threads) const {
  cv::Mat depth_m;
  impl_->RenderDepthOnly(world_from_cam, intrinsics, threads, depth_m);
  return depth_m;
}

void RenderWorld::RenderDepthOnly(const Pose& world_from_cam, const CameraIntrinsics& intrinsics,
                                  int threads, cv::Mat& depth_m) const {
  impl_->RenderDepthOnly(world_from_cam, intrinsics, threads, depth_m);
}

}  // namespace posebench::sim
