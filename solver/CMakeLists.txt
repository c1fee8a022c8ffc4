# SPDX-License-Identifier: Apache-2.0
# plumb_solver: camera model, tracker, fixed point, 1D calibration, network bundle, plane and
# 3D-object calibration, quality and dataset I/O. Depends on Eigen, Ceres, OpenCV
# core/imgproc (calib3d and imgcodecs privately: chessboard corners and their images),
# yaml-cpp, nlohmann_json, fmt and Boost.Math (header-only, the quantiles; used at build time
# only, so it is not part of the exported interface) only: never on capture/, daemon/ or LCM
# (checked by the architecture_layering test).
plumb_add_folder_library(
  NAME plumb_solver
  DIRS . io math network object3d plane simulation tracker zhang1d
  LINK_PUBLIC Eigen3::Eigen Ceres::ceres opencv_core opencv_imgproc Threads::Threads
  LINK_PRIVATE opencv_calib3d opencv_imgcodecs yaml-cpp nlohmann_json::nlohmann_json fmt::fmt
               $<BUILD_INTERFACE:Boost::headers>
  # Tests may compare with OpenCV's own implementations (projectPoints, calibrateCamera, ...).
  TEST_LINK opencv_calib3d opencv_imgcodecs yaml-cpp nlohmann_json::nlohmann_json)
install(TARGETS plumb_solver EXPORT plumbTargets)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/plumb/solver
        FILES_MATCHING PATTERN "*.h")
