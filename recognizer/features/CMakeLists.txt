# posebench::recognizer_features: SIFT keypoints lifted to 6-DoF frames with covariances.
posebench_add_library(recognizer_features
  SOURCES
    keypoints.cc
  PUBLIC_LIBS
    posebench::core
    opencv_core
    opencv_features2d
    opencv_imgproc
)

# Seed 001's global features (segment extents as words), the support plane (PCL's RANSAC) they
# share with ppf, and the organized cloud with PCL's integral-image normals (ppf, liu).
find_library(POSEBENCH_PCL_SEGMENTATION_LIBRARY pcl_segmentation REQUIRED)
find_library(POSEBENCH_PCL_SAMPLE_CONSENSUS_LIBRARY pcl_sample_consensus REQUIRED)
find_library(POSEBENCH_PCL_FEATURES_LIBRARY pcl_features REQUIRED)
posebench_add_library(recognizer_global
  SOURCES
    global_features.cc
    organized_cloud.cc
    support_plane.cc
  PUBLIC_LIBS
    posebench::core
    opencv_core
    opencv_imgproc
  PRIVATE_LIBS
    pcl_common
    ${POSEBENCH_PCL_SEGMENTATION_LIBRARY}
    ${POSEBENCH_PCL_SAMPLE_CONSENSUS_LIBRARY}
    ${POSEBENCH_PCL_FEATURES_LIBRARY}
)
posebench_add_test(recognizer/global_features_test SOURCES global_features_test.cc
  LIBS posebench::recognizer_global)

posebench_add_test(recognizer/keypoints_test SOURCES keypoints_test.cc
  LIBS posebench::recognizer_features)

# The normal-estimation measurement compares our per-keypoint plane fit with PCL's integral-image
# normals, so this test links pcl_features (recognizer_features itself does not use PCL). The
# top-level find_package(PCL ... COMPONENTS common) defines pcl_common; pcl_features is found
# directly (above), because a second find_package(PCL) would redefine the imported pcl_common
# target.
find_library(POSEBENCH_PCL_SEARCH_LIBRARY pcl_search REQUIRED)
posebench_add_test(recognizer/normal_accuracy_test SOURCES normal_accuracy_test.cc
  LIBS posebench::recognizer_features pcl_common ${POSEBENCH_PCL_FEATURES_LIBRARY}
    ${POSEBENCH_PCL_SEARCH_LIBRARY})

# Shape keypoints (issue 20 item 3): PCL's ISS detector and SHOT frame on the depth, words from
# the local shape. The libraries are found directly, as above.
find_library(POSEBENCH_PCL_KEYPOINTS_LIBRARY pcl_keypoints REQUIRED)
find_library(POSEBENCH_PCL_FILTERS_LIBRARY pcl_filters REQUIRED)
find_library(POSEBENCH_PCL_KDTREE_LIBRARY pcl_kdtree REQUIRED)
find_library(POSEBENCH_FLANN_CPP_LIBRARY flann_cpp REQUIRED)
posebench_add_library(recognizer_shape
  SOURCES
    shape_keypoints.cc
  PUBLIC_LIBS
    posebench::recognizer_features
  PRIVATE_LIBS
    posebench::recognizer_global
    pcl_common
    ${POSEBENCH_PCL_KEYPOINTS_LIBRARY}
    ${POSEBENCH_PCL_FEATURES_LIBRARY}
    ${POSEBENCH_PCL_FILTERS_LIBRARY}
    ${POSEBENCH_PCL_SEARCH_LIBRARY}
    ${POSEBENCH_PCL_KDTREE_LIBRARY}
    ${POSEBENCH_FLANN_CPP_LIBRARY}
)
posebench_add_test(recognizer/shape_keypoints_test SOURCES shape_keypoints_test.cc
  LIBS posebench::recognizer_shape)
