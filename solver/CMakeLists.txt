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
  TEST_LINK opencv_calib3d opencv_imgcodecs yaml-cpp nlohmann_json::nlohmann_json
  # The installed API (everything else is internal: cost functions, math helpers, the
  # simulator, test utilities). A public header includes public ones only (tests/install/).
  PUBLIC_HEADERS
    calibrate.h calibration.h camera_model.h dataset.h frame.h ids.h logging.h observation.h
    rigid3.h status.h distortion_selection.h intrinsics_covariance.h
    io/calibration_json.h io/export_calibration.h io/observations_csv.h io/rig_yaml.h
    io/text_file.h io/yaml_options.h  # The options readers tracker_options_io.h declares.
    math/robust_loss.h  # RobustLoss of the stage options.
    zhang1d/zhang1d.h zhang1d/fixed_point.h
    # The stage headers zhang1d.h includes (their options are members of Zhang1dOptions).
    zhang1d/zhang1d_closed_form.h zhang1d/zhang1d_covariance.h zhang1d/zhang1d_directions.h
    zhang1d/zhang1d_problem.h zhang1d/zhang1d_refinement.h zhang1d/zhang1d_starts.h
    # network_calibrate.h and the stages whose options and results it holds.
    network/network_calibrate.h network/network_bundle.h network/network_covariance.h
    network/network_failure.h network/network_init.h network/next_hanging.h network/quality.h
    network/pose_watch.h network/triangulation.h network/wand_init.h network/world_frame.h
    plane/planar_calibration.h plane/stereo_calibration.h plane/chessboard_detector.h
    plane/homography.h plane/target_bundle.h
    object3d/object3d_calibration.h object3d/dlt.h object3d/points_csv.h
    # tracker.h, its options file and the stages whose options it holds.
    tracker/tracker.h tracker/tracker_options_io.h tracker/blob_detector.h
    tracker/score_image.h tracker/string_identifier.h tracker/subpixel.h)
