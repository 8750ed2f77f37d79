#include "tests/fuzz/seeds.h"

#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace posebench::fuzz {
namespace fs = std::filesystem;
namespace {

// A cube of 0.1 m around the origin: 8 corners, 12 triangles (outward, counter-clockwise).
constexpr std::array<std::array<float, 3>, 8> kCorners = {{{-0.05f, -0.05f, -0.05f},
                                                           {0.05f, -0.05f, -0.05f},
                                                           {0.05f, 0.05f, -0.05f},
                                                           {-0.05f, 0.05f, -0.05f},
                                                           {-0.05f, -0.05f, 0.05f},
                                                           {0.05f, -0.05f, 0.05f},
                                                           {0.05f, 0.05f, 0.05f},
                                                           {-0.05f, 0.05f, 0.05f}}};
constexpr std::array<std::array<int, 3>, 12> kTriangles = {{{0, 2, 1},
                                                            {0, 3, 2},
                                                            {4, 5, 6},
                                                            {4, 6, 7},
                                                            {0, 1, 5},
                                                            {0, 5, 4},
                                                            {2, 3, 7},
                                                            {2, 7, 6},
                                                            {0, 4, 7},
                                                            {0, 7, 3},
                                                            {1, 2, 6},
                                                            {1, 6, 5}}};

float Uv(float coordinate_m) { return (coordinate_m + 0.05f) * 10.0f; }

void AppendLe(std::string& bytes, std::uint64_t value, int size) {
  for (int i = 0; i < size; ++i) bytes.push_back(static_cast<char>(value >> (8 * i) & 0xFF));
}

void AppendFloat(std::string& bytes, float value) {
  std::uint32_t bits;
  std::memcpy(&bits, &value, 4);
  AppendLe(bytes, bits, 4);
}

std::string PlyAscii() {
  std::ostringstream out;
  out << "ply\nformat ascii 1.0\ncomment fuzz seed cube\nelement vertex 8\nproperty float x\n"
         "property float y\nproperty float z\nelement face 12\n"
         "property list uchar int vertex_indices\nend_header\n";
  for (const auto& c : kCorners) out << c[0] << " " << c[1] << " " << c[2] << "\n";
  for (const auto& t : kTriangles) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  return out.str();
}

std::string PlyBinary() {
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty float x\n"
      "property float y\nproperty float z\nelement face 12\n"
      "property list uchar int vertex_indices\nend_header\n";
  for (const auto& c : kCorners)
    for (const float v : c) AppendFloat(bytes, v);
  for (const auto& t : kTriangles) {
    bytes.push_back(3);
    for (const int i : t) AppendLe(bytes, static_cast<std::uint32_t>(i), 4);
  }
  return bytes;
}

std::string Obj() {
  std::ostringstream out;
  out << "# fuzz seed cube\nmtllib cube.mtl\no cube\n";
  for (const auto& c : kCorners) out << "v " << c[0] << " " << c[1] << " " << c[2] << "\n";
  for (const auto& c : kCorners) out << "vt " << Uv(c[0]) << " " << Uv(c[1]) << "\n";
  out << "usemtl skin\n";
  for (const auto& t : kTriangles)
    out << "f " << t[0] + 1 << "/" << t[0] + 1 << " " << t[1] + 1 << "/" << t[1] + 1 << " "
        << t[2] + 1 << "/" << t[2] + 1 << "\n";
  return out.str();
}

std::string Mtl() { return "newmtl skin\nKa 0 0 0\nKd 1 1 1\nmap_Kd tex.png\n"; }

// The glTF buffer: positions (96 bytes), UVs (64), uint16 indices (72).
std::string GltfBuffer() {
  std::string bytes;
  for (const auto& c : kCorners)
    for (const float v : c) AppendFloat(bytes, v);
  for (const auto& c : kCorners) {
    AppendFloat(bytes, Uv(c[0]));
    AppendFloat(bytes, Uv(c[1]));
  }
  for (const auto& t : kTriangles)
    for (const int i : t) AppendLe(bytes, static_cast<std::uint32_t>(i), 2);
  return bytes;
}

// The glTF JSON; `buffer_uri` empty: the GLB's own BIN chunk, and no texture.
std::string GltfJson(const std::string& buffer_uri) {
  const bool textured = !buffer_uri.empty();
  std::ostringstream out;
  out << "{\n \"asset\": {\"version\": \"2.0\"},\n \"scene\": 0,\n"
         " \"scenes\": [{\"nodes\": [0]}],\n \"nodes\": [{\"mesh\": 0}],\n"
         " \"meshes\": [{\"primitives\": [{\"attributes\": {\"POSITION\": 0, \"TEXCOORD_0\": 1}, "
         "\"indices\": 2"
      << (textured ? ", \"material\": 0" : "") << "}]}],\n";
  if (textured)
    out << " \"materials\": [{\"pbrMetallicRoughness\": {\"baseColorTexture\": {\"index\": 0}}}],\n"
           " \"textures\": [{\"source\": 0}],\n \"images\": [{\"uri\": \"tex.png\"}],\n";
  out << " \"accessors\": [\n"
         "  {\"bufferView\": 0, \"componentType\": 5126, \"count\": 8, \"type\": \"VEC3\", "
         "\"min\": [-0.05, -0.05, -0.05], \"max\": [0.05, 0.05, 0.05]},\n"
         "  {\"bufferView\": 1, \"componentType\": 5126, \"count\": 8, \"type\": \"VEC2\"},\n"
         "  {\"bufferView\": 2, \"componentType\": 5123, \"count\": 36, \"type\": \"SCALAR\"}],\n"
         " \"bufferViews\": [\n"
         "  {\"buffer\": 0, \"byteOffset\": 0, \"byteLength\": 96},\n"
         "  {\"buffer\": 0, \"byteOffset\": 96, \"byteLength\": 64},\n"
         "  {\"buffer\": 0, \"byteOffset\": 160, \"byteLength\": 72, \"target\": 34963}],\n"
         " \"buffers\": [{"
      << (textured ? "\"uri\": \"" + buffer_uri + "\", " : "") << "\"byteLength\": 232}]\n}\n";
  return out.str();
}

std::string Glb() {
  std::string json = GltfJson("");
  while (json.size() % 4) json.push_back(' ');
  const std::string bin = GltfBuffer();
  std::string bytes = "glTF";
  AppendLe(bytes, 2, 4);
  AppendLe(bytes, 12 + 8 + json.size() + 8 + bin.size(), 4);
  AppendLe(bytes, json.size(), 4);
  bytes += "JSON" + json;
  AppendLe(bytes, bin.size(), 4);
  bytes += std::string("BIN\0", 4) + bin;
  return bytes;
}

std::string StlAscii() {
  std::ostringstream out;
  out << "solid cube\n";
  for (const auto& t : kTriangles) {
    out << " facet normal 0 0 0\n  outer loop\n";
    for (const int i : t)
      out << "   vertex " << kCorners[i][0] << " " << kCorners[i][1] << " " << kCorners[i][2]
          << "\n";
    out << "  endloop\n endfacet\n";
  }
  out << "endsolid cube\n";
  return out.str();
}

std::string StlBinary() {
  std::string bytes = "posebench fuzz seed cube";
  bytes.resize(80, ' ');
  AppendLe(bytes, kTriangles.size(), 4);
  for (const auto& t : kTriangles) {
    for (int i = 0; i < 3; ++i) AppendFloat(bytes, 0);
    for (const int i : t)
      for (const float v : kCorners[i]) AppendFloat(bytes, v);
    AppendLe(bytes, 0, 2);
  }
  return bytes;
}

std::string Off() {
  std::ostringstream out;
  out << "OFF\n8 12 0\n";
  for (const auto& c : kCorners) out << c[0] << " " << c[1] << " " << c[2] << "\n";
  for (const auto& t : kTriangles) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  return out.str();
}

// Two objects (a textured can from make-objects and a default box), two small cameras.
constexpr const char* kTinyScene = R"({
  "description": "fuzz seed: two objects, two 320x240 cameras",
  "seed": 3,
  "objects": [
    {"mesh": "objects/obj_02_can.glb", "mass_kg": 0.3},
    {"name": "obj_01_box", "mass_kg": 0.35, "friction": 0.5, "restitution": 0.1}
  ],
  "support": {"table": {"size_m": [0.8, 0.6], "texture": "wood"}},
  "drop": {"region_m": [[-0.08, -0.06], [0.08, 0.06]], "height_m": [0.05, 0.2],
           "random_orientation": false, "mode": "one_after_another"},
  "camera": {"orbit": {"elevations_deg": [45], "azimuths_deg": [0, 180], "distance_m": 0.7,
                       "target_m": [0, 0, 0.05]}},
  "sensor": {"profile": "kinect_v1", "width_px": 320, "height_px": 240, "fx": 262.5, "fy": 262.5},
  "lights": [{"direction": [0.2, 0.3, -1], "intensity": 2.5}],
  "ambient": 0.3
}
)";

// The smallest whole pipeline (about 3 s on one core): both protocols, loose thresholds.
constexpr const char* kTinySuite = R"({
  "description": "fuzz seed: the smallest whole pipeline",
  "turntable": {"elevations_deg": [45], "frames_per_rev": 8, "distance_m": 0.8, "seed": 1,
                "sensor": "kinect_v1", "background": "none", "placements": ["upright"]},
  "recognizer": {"method": "mopg", "word_ratio": 1.0, "sift_contrast": 0.04, "min_votes": 1,
                 "calibration_every": 4, "calibrate_scenes": 0},
  "test": {"scene_file": "tiny_scene.json", "scenes": 1, "seed": 2, "vsd": false, "overlays": 1,
           "min_score": 0.3, "recognize_every": 0, "single_frame": false},
  "compare": {"every": 4, "seed": 5, "max_translation_m": 0.5},
  "thresholds": {"min_ar_bop19": 0.0, "max_compare_median_rot_err_deg": 180}
}
)";

// Two recognizers side by side, each with settings and thresholds of its own.
constexpr const char* kTinyPeersSuite = R"({
  "description": "fuzz seed: recognizers side by side",
  "turntable": {"elevations_deg": [45], "frames_per_rev": 8, "distance_m": 0.8, "seed": 1},
  "recognizers": [
    {"name": "mog", "method": "mopg", "min_votes": 1, "calibration_every": 4,
     "calibrate_scenes": 0, "single_frame": true, "min_fit": 0.4},
    {"method": "ppf", "calibrate_scenes": 0, "thresholds": {"min_recall_adds_0.1": 0.0, "max_median_rot_err_deg": 180}}
  ],
  "test": {"scene_file": "tiny_scene.json", "scenes": 1, "seed": 2, "vsd": false, "overlays": 0},
  "thresholds": {"min_ar_bop19": 0.0}
}
)";

void Run(const fs::path& posebench, const fs::path& dir, const std::vector<std::string>& args) {
  ProcessLimits limits;
  limits.timeout_s = 120;
  const ProcessOutcome outcome = RunProcess(posebench, args, dir, "/dev/null", limits);
  if (!outcome.exited || outcome.exit_code != 0)
    throw std::runtime_error("seed command failed (exit " + std::to_string(outcome.exit_code) +
                             ", signal " + std::to_string(outcome.signal) +
                             "): " + ShellLine(posebench, args) + ": " + outcome.stderr_text);
}

}  // namespace

void WriteBytes(const fs::path& path, const std::string& bytes) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

void MakeSeeds(const fs::path& posebench, const fs::path& source_dir, const fs::path& dir) {
  fs::create_directories(dir);
  const std::string box = (source_dir / "meshes" / "obj_01_box.glb").string();
  const std::vector<std::string> small_camera = {"--width", "160",    "--height", "120",
                                                 "--fx",    "131.25", "--fy",     "131.25"};
  Run(posebench, dir,
      {"make-objects", "--count", "2", "--seed", "1", "--texture-size", "64", "--out", "objects"});
  Run(posebench, dir,
      {"turntable",
       "--mesh",
       "objects/obj_02_can.glb",
       "--mesh",
       box,
       "--width",
       "320",
       "--height",
       "240",
       "--fx",
       "262.5",
       "--fy",
       "262.5",
       "--frames-per-rev",
       "8",
       "--elevations",
       "45",
       "--out",
       "turntable",
       "--quiet",
       "--threads",
       "1"});
  Run(posebench, dir,
      {"train", "--data", "turntable", "--out", "models", "--quiet", "--threads", "1",
       "--word-ratio", "1", "--calibration-every", "4", "--calibrate-scenes", "0"});
  Run(posebench, dir,
      {"train", "--method", "ppf", "--data", "turntable", "--out", "models_ppf", "--quiet",
       "--threads", "1", "--calibrate-scenes", "0"});
  Run(posebench, dir,
      {"train", "--method", "tang", "--data", "turntable", "--out", "models_tang", "--quiet",
       "--threads", "1"});
  Run(posebench, dir,
      {"train",
       "--method",
       "liu",
       "--liu-config",
       "tiny",
       "--liu-views",
       "4",
       "--liu-epochs",
       "1",
       "--liu-train-spheres",
       "200",
       "--liu-keypoints",
       "64",
       "--data",
       "turntable",
       "--out",
       "models_liu",
       "--quiet",
       "--threads",
       "1",
       "--calibrate-scenes",
       "0"});
  WriteBytes(dir / "tiny_scene.json", kTinyScene);
  WriteBytes(dir / "tiny_suite.json", kTinySuite);
  WriteBytes(dir / "tiny_peers_suite.json", kTinyPeersSuite);
  Run(posebench, dir,
      {"scene", "--config", "tiny_scene.json", "--out", "scene_data", "--quiet", "--threads", "1"});
  fs::create_directories(dir / "results");
  Run(posebench, dir,
      {"recognize", "--models", "models", "--data", "scene_data", "--out", "results/results.csv",
       "--quiet", "--threads", "1", "--min-score", "0.3"});
  std::vector<std::string> render = {"render",
                                     "--mesh",
                                     "objects/obj_02_can.glb",
                                     "--cam-from-object",
                                     "0 0 0.5 120 0 0",
                                     "--out",
                                     "render",
                                     "--threads",
                                     "1"};
  render.insert(render.end(), small_camera.begin(), small_camera.end());
  Run(posebench, dir, render);
  Run(posebench, dir,
      {"make-scene", "--mesh", "objects/obj_02_can.glb", "--mesh", box, "--count", "3", "--out",
       "made_scene.json"});

  const fs::path cube = dir / "cube";
  WriteBytes(cube / "cube.ply", PlyAscii());
  WriteBytes(cube / "cube_binary.ply", PlyBinary());
  WriteBytes(cube / "cube.obj", Obj());
  WriteBytes(cube / "cube.mtl", Mtl());
  WriteBytes(cube / "cube.gltf", GltfJson("cube.bin"));
  WriteBytes(cube / "cube.bin", GltfBuffer());
  WriteBytes(cube / "cube.glb", Glb());
  WriteBytes(cube / "cube.stl", StlAscii());
  WriteBytes(cube / "cube_binary.stl", StlBinary());
  WriteBytes(cube / "cube.off", Off());
  fs::copy_file(dir / "scene_data" / "models" / "obj_000001.png", cube / "tex.png");

  const fs::path repo = dir / "repo";
  fs::create_directories(repo);
  for (const char* mesh : {"obj_01_box.glb", "obj_05_mug.glb"})
    fs::copy_file(source_dir / "meshes" / mesh, repo / mesh);
  // tabletop_clutter.json is left out: a valid arrangement of it takes 5 s, a mutated one more.
  for (const char* scene : {"demo.json", "bin_picking.json"})
    fs::copy_file(source_dir / "scenes" / scene, repo / scene);
}

}  // namespace posebench::fuzz
