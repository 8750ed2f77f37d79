// OBJ (+MTL), PLY, DAE, STL, FBX and the other formats assimp reads. assimp flattens the node
// hierarchy (PreTransformVertices) and flips V so UVs follow the glTF convention of core/mesh.h.

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>

#include <map>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/io/image_file.h"
#include "core/io/mesh_io.h"
#include "core/io/mesh_loaders.h"

namespace posebench::internal {

std::string OneLine(std::string text) {
  for (char& c : text)
    if (c == '\n' || c == '\r') c = ' ';
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return text;
}

namespace {

cv::Mat DecodeEmbedded(const aiTexture& texture, const std::filesystem::path& source) {
  if (texture.mHeight == 0) {  // compressed (PNG/JPEG bytes), mWidth is the byte count
    return DecodeImage(
        std::string_view(reinterpret_cast<const char*>(texture.pcData), texture.mWidth),
        cv::IMREAD_COLOR, source);
  }
  cv::Mat bgr(static_cast<int>(texture.mHeight), static_cast<int>(texture.mWidth), CV_8UC3);
  for (unsigned y = 0; y < texture.mHeight; ++y)
    for (unsigned x = 0; x < texture.mWidth; ++x) {
      const aiTexel& t = texture.pcData[y * texture.mWidth + x];
      bgr.at<cv::Vec3b>(static_cast<int>(y), static_cast<int>(x)) = {t.b, t.g, t.r};
    }
  return bgr;
}

Material ReadMaterial(const std::filesystem::path& path, const aiScene& scene,
                      const aiMaterial& source, std::map<std::string, cv::Mat>& image_cache) {
  Material material;
  aiString name;
  if (source.Get(AI_MATKEY_NAME, name) == AI_SUCCESS) material.name = name.C_Str();
  aiColor4D color;
  if (source.Get(AI_MATKEY_BASE_COLOR, color) == AI_SUCCESS ||
      source.Get(AI_MATKEY_COLOR_DIFFUSE, color) == AI_SUCCESS)
    material.base_color_factor = Eigen::Vector4f(color.r, color.g, color.b, color.a);
  float opacity;
  if (source.Get(AI_MATKEY_OPACITY, opacity) == AI_SUCCESS) material.base_color_factor[3] = opacity;

  aiString texture_path;
  if (source.GetTexture(aiTextureType_DIFFUSE, 0, &texture_path) != AI_SUCCESS &&
      source.GetTexture(aiTextureType_BASE_COLOR, 0, &texture_path) != AI_SUCCESS)
    return material;
  // A texture with a texture map: the diffuse color then only tints it when it is not black
  // (many MTL exporters write Kd 0 0 0 beside map_Kd; viewers ignore it then).
  if (material.base_color_factor.head<3>().isZero()) material.base_color_factor.head<3>().setOnes();
  const std::string reference = texture_path.C_Str();
  if (const aiTexture* embedded = scene.GetEmbeddedTexture(reference.c_str())) {
    material.base_color_bgr =
        DecodeEmbedded(*embedded, path.string() + ": embedded texture '" + reference + "'");
    material.texture_source = "embedded";
    return material;
  }
  std::string relative = reference;
  for (char& c : relative)
    if (c == '\\') c = '/';
  const std::filesystem::path resolved = (path.parent_path() / relative).lexically_normal();
  const std::string lower = resolved.extension().string();
  if (lower == ".ktx2" || lower == ".KTX2")
    throw InputError(path, "texture image '" + reference + "' is KTX2, which is not supported");
  auto cached = image_cache.find(resolved.string());
  if (cached == image_cache.end()) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(resolved, ec))
      throw InputError(path, "texture image '" + reference + "' not found (looked for " +
                                 resolved.string() + ")");
    const cv::Mat bgr = ReadImage(resolved, cv::IMREAD_COLOR);
    cached = image_cache.emplace(resolved.string(), bgr).first;
  }
  material.base_color_bgr = cached->second;
  material.texture_source = resolved.string();
  return material;
}

}  // namespace

Mesh LoadAssimpMesh(const std::filesystem::path& path) {
  Assimp::Importer importer;
  // Points and lines have no surface: drop them instead of keeping them as degenerate triangles.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_SortByPType | aiProcess_PreTransformVertices |
                         aiProcess_FlipUVs | aiProcess_ValidateDataStructure;
  const aiScene* scene = importer.ReadFile(path.string(), flags);
  if (scene == nullptr || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) ||
      scene->mRootNode == nullptr)
    throw InputError(path, "cannot be read: " + OneLine(importer.GetErrorString()));

  Mesh mesh;
  std::map<std::string, cv::Mat> image_cache;
  std::map<unsigned, std::uint32_t> material_map;
  bool any_uv = false, any_color = false, all_normals = true;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh& source = *scene->mMeshes[m];
    any_uv |= source.HasTextureCoords(0);
    any_color |= source.HasVertexColors(0);
    all_normals &= source.HasNormals();
  }
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh& source = *scene->mMeshes[m];
    if (!(source.mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    auto it = material_map.find(source.mMaterialIndex);
    if (it == material_map.end()) {
      if (source.mMaterialIndex >= scene->mNumMaterials)
        throw InputError(path, "a mesh refers to a material that does not exist");
      it = material_map
               .emplace(source.mMaterialIndex, static_cast<std::uint32_t>(mesh.materials.size()))
               .first;
      mesh.materials.push_back(
          ReadMaterial(path, *scene, *scene->mMaterials[source.mMaterialIndex], image_cache));
    }
    const auto base = static_cast<std::uint32_t>(mesh.positions_m.size());
    for (unsigned i = 0; i < source.mNumVertices; ++i) {
      const aiVector3D& p = source.mVertices[i];
      mesh.positions_m.emplace_back(p.x, p.y, p.z);
      if (all_normals) {
        const aiVector3D& n = source.mNormals[i];
        mesh.normals.emplace_back(n.x, n.y, n.z);
      }
      if (any_uv) {
        if (source.HasTextureCoords(0)) {
          const aiVector3D& uv = source.mTextureCoords[0][i];
          mesh.uvs.emplace_back(uv.x, uv.y);
        } else {
          mesh.uvs.emplace_back(0.0f, 0.0f);
        }
      }
      if (any_color) {
        if (source.HasVertexColors(0)) {
          const aiColor4D& c = source.mColors[0][i];
          mesh.vertex_colors.emplace_back(c.r, c.g, c.b);
        } else {
          mesh.vertex_colors.emplace_back(1.0f, 1.0f, 1.0f);
        }
      }
    }
    for (unsigned f = 0; f < source.mNumFaces; ++f) {
      const aiFace& face = source.mFaces[f];
      if (face.mNumIndices != 3) continue;
      mesh.triangles.push_back(
          {base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
      mesh.triangle_materials.push_back(it->second);
    }
  }
  if (mesh.materials.empty()) mesh.materials.push_back(Material{"default", {}, {}, {}});
  if (!all_normals) mesh.normals.clear();  // LoadMesh computes them
  return mesh;
}

}  // namespace posebench::internal

namespace posebench {

void SaveMeshWithAssimp(const Mesh& mesh, const std::string& format_id,
                        const std::filesystem::path& path) {
  aiScene scene;  // owns everything allocated below (its destructor frees it)
  scene.mRootNode = new aiNode();
  scene.mMaterials = new aiMaterial* [1] { new aiMaterial() };
  scene.mNumMaterials = 1;
  scene.mMeshes = new aiMesh* [1] { new aiMesh() };
  scene.mNumMeshes = 1;
  scene.mRootNode->mMeshes = new unsigned[1]{0};
  scene.mRootNode->mNumMeshes = 1;
  aiMesh& out = *scene.mMeshes[0];
  out.mMaterialIndex = 0;
  out.mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  out.mNumVertices = static_cast<unsigned>(mesh.positions_m.size());
  out.mVertices = new aiVector3D[out.mNumVertices];
  const bool normals = mesh.normals.size() == mesh.positions_m.size();
  const bool uvs = mesh.uvs.size() == mesh.positions_m.size();
  if (normals) out.mNormals = new aiVector3D[out.mNumVertices];
  if (uvs) {
    out.mTextureCoords[0] = new aiVector3D[out.mNumVertices];
    out.mNumUVComponents[0] = 2;
  }
  for (unsigned i = 0; i < out.mNumVertices; ++i) {
    const auto& p = mesh.positions_m[i];
    out.mVertices[i] = aiVector3D(p.x(), p.y(), p.z());
    if (normals)
      out.mNormals[i] = aiVector3D(mesh.normals[i].x(), mesh.normals[i].y(), mesh.normals[i].z());
    // Back to the bottom-left UV origin of the formats assimp writes (LoadMesh flips it again).
    if (uvs) out.mTextureCoords[0][i] = aiVector3D(mesh.uvs[i].x(), 1.0f - mesh.uvs[i].y(), 0);
  }
  out.mNumFaces = static_cast<unsigned>(mesh.triangles.size());
  out.mFaces = new aiFace[out.mNumFaces];
  for (unsigned f = 0; f < out.mNumFaces; ++f) {
    out.mFaces[f].mNumIndices = 3;
    out.mFaces[f].mIndices =
        new unsigned[3]{mesh.triangles[f][0], mesh.triangles[f][1], mesh.triangles[f][2]};
  }
  Assimp::Exporter exporter;
  if (exporter.Export(&scene, format_id, path.string()) != AI_SUCCESS)
    throw InputError(path, "assimp cannot export " + format_id + ": " +
                               internal::OneLine(exporter.GetErrorString()));
}

}  // namespace posebench
