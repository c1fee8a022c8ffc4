// SPDX-License-Identifier: Apache-2.0
// The files of a recording, one set of rules for whoever reads or writes them (the file backend,
// `plumb track`, `plumb simulate`): the timestamps.csv sidecar and frames as image files.
//
// timestamps.csv: a header row naming `timestamp_ns` (or `time_ns`) and optionally `frame` (or
// `sequence`: the camera's own frame counter, starting anywhere; gaps are dropped frames) and
// `file` (or `filename`: the image of a folder the row is for), in any order and case; then one
// row per frame. '#' starts a comment line; a UTF-8 byte order mark and CRLF line ends are
// accepted. Timestamps (host clock, ns) must not decrease and frame counters must increase from
// row to row.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "solver/frame.h"
#include "solver/status.h"

namespace plumb {

// One row of a timestamps.csv sidecar.
struct TimestampRow {
  int64_t timestamp_ns = 0;
  int64_t frame = -1;  // The camera's frame counter; -1 when the file has no `frame` column.
  std::string file;    // The image the row is for; "" when the file has no `file` column.
};

// Reads a sidecar. Errors name the file and the line.
StatusOr<std::vector<TimestampRow>> ReadTimestampsCsv(const std::string& path);

// Writes `frame,file,timestamp_ns` rows (what ReadTimestampsCsv reads back).
Status WriteTimestampsCsv(const std::string& path, const std::vector<TimestampRow>& rows);

// A decoded image as a Frame. As stored (`format` empty): 8-bit grey -> MONO8, 8-bit colour ->
// BGR8, 16-bit grey or colour -> MONO16 (colour as its grey); alpha is dropped. `format` converts
// to MONO8, BGR8, RGB8 (16-bit samples scaled to 8 bits) or MONO16 (16-bit images only). The
// frame shares the pixels of `image` (no copy where no conversion is needed). `what` names the
// image in errors.
StatusOr<Frame> ImageToFrame(const cv::Mat& image, std::optional<PixelFormat> format,
                             const std::string& what);

// Reads one image file (PNG, JPEG, BMP, TIFF, PNM, WebP) as ImageToFrame() converts it.
StatusOr<Frame> ReadImageFrame(const std::string& path, std::optional<PixelFormat> format = {});

// Writes a frame as a PNG (MONO8 and BAYER_RGGB8 as 8-bit grey, MONO16 as 16-bit grey, BGR8 and
// RGB8 as colour); `compression` is the PNG level 0..9.
Status WriteFramePng(const std::string& path, const Frame& frame, int compression = 1);

}  // namespace plumb
