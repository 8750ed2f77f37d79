#pragma once
// Procedural meshes for the sensor's tests and its render benchmark: exact shapes whose depth,
// silhouette and texture are known in closed form (the project's object set is
// procedural_objects.h; textures for them, such as MakeCheckerTexture, are in textures.h).
// Each mesh has unit vertex normals, UVs in glTF's convention (see core/mesh.h) and one material.

#include <opencv2/core.hpp>

#include "core/mesh.h"
#include "core/pose.h"

namespace posebench::sim {

// A width_m x height_m rectangle in the object's z = 0 plane, centered, facing +z (two
// triangles). Seen from its front with y up, UV (0, 0) is the top-left corner (-w/2, +h/2) and
// (1, 1) the bottom-right (+w/2, -h/2). texture_bgr (CV_8UC3) may be empty.
Mesh MakeQuadMesh(float width_m, float height_m, const cv::Mat& texture_bgr = cv::Mat());

// An icosahedron subdivided `subdivisions` times (20 * 4^s triangles), vertices on the sphere of
// radius_m about the origin; equirectangular UVs.
Mesh MakeIcosphereMesh(float radius_m, int subdivisions, const cv::Mat& texture_bgr = cv::Mat());

// A torus about the z axis: 2 * major_segments * minor_segments triangles; UVs wrap once around
// each circle.
Mesh MakeTorusMesh(float major_radius_m, float minor_radius_m, int major_segments,
                   int minor_segments, const cv::Mat& texture_bgr = cv::Mat());

// An axis-aligned box centered at the origin; each face a grid of cells_per_edge^2 squares
// (12 * cells_per_edge^2 triangles), flat normals, UVs spanning [0, 1] on every face.
Mesh MakeBoxMesh(const Eigen::Vector3f& size_m, int cells_per_edge,
                 const cv::Mat& texture_bgr = cv::Mat());

}  // namespace posebench::sim
