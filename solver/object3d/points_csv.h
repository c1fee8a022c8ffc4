// SPDX-License-Identifier: Apache-2.0
// POINTS.csv of `plumb calibrate-3d`: one row per image of a surveyed target point,
// header `camera,view,point,x,y,z,u,v` (columns in any order, extra columns ignored with a
// warning). `camera` is a RIG.yaml camera id, `view` an integer (one placement of the target),
// `point` the point's name, x y z its surveyed position (metres, target frame; every row of the
// same point must give the same position), u v pixels in the OpenCV convention. Blank lines and
// lines starting with '#' are skipped; CRLF and spaces around fields are tolerated. Every error
// names the file and the line.
#pragma once

#include <string>
#include <vector>

#include "solver/dataset.h"
#include "solver/object3d/object3d_calibration.h"
#include "solver/status.h"

namespace plumb {

// The input of CalibrateObject3d for the cameras of the rig (all of them, in rig order; a rig
// camera without a row is an error naming it).
StatusOr<Object3dInput> ParsePointsCsv(const std::string& text,
                                       const std::vector<CameraInfo>& cameras,
                                       const std::string& source = "POINTS.csv",
                                       std::vector<std::string>* warnings = nullptr);
StatusOr<Object3dInput> ReadPointsCsv(const std::string& path,
                                      const std::vector<CameraInfo>& cameras,
                                      std::vector<std::string>* warnings = nullptr);

}  // namespace plumb
