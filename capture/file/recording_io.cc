// SPDX-License-Identifier: Apache-2.0
// Reading and writing the files of a recording: timestamps.csv, frames as images.
#include "capture/file/recording_io.h"

#include <cctype>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "solver/io/text_file.h"

namespace plumb {
namespace {

namespace fs = std::filesystem;

// The columns of a sidecar's header.
struct TimestampColumns {
  int time = -1;
  int frame = -1;
  int file = -1;
  size_t count = 0;
};

Status ParseTimestampHeader(const std::vector<std::string>& cells, const std::string& where,
                            TimestampColumns* columns) {
  for (size_t i = 0; i < cells.size(); ++i) {
    const std::string name = io::AsciiLower(cells[i]);
    if (name == "timestamp_ns" || name == "time_ns") {
      columns->time = static_cast<int>(i);
    }
    if (name == "frame" || name == "sequence") {
      columns->frame = static_cast<int>(i);
    }
    if (name == "file" || name == "filename") {
      columns->file = static_cast<int>(i);
    }
  }
  if (columns->time < 0) {
    return InvalidArgument(where + ": the header has no timestamp_ns (or time_ns) column");
  }
  columns->count = cells.size();
  return Status::Ok();
}

// One data row, checked against the row before it (`previous`, null for the first).
StatusOr<TimestampRow> ParseTimestampRow(const std::vector<std::string>& cells,
                                         const TimestampColumns& columns, const std::string& where,
                                         const TimestampRow* previous) {
  if (cells.size() != columns.count) {
    return InvalidArgument(where + ": " + std::to_string(cells.size()) +
                           " columns, the header has " + std::to_string(columns.count));
  }
  TimestampRow row;
  if (!io::ParseInt64(cells[columns.time], &row.timestamp_ns)) {
    return InvalidArgument(where + ": timestamp_ns '" + cells[columns.time] +
                           "' is not an integer");
  }
  if (columns.frame >= 0 && (!io::ParseInt64(cells[columns.frame], &row.frame) || row.frame < 0)) {
    return InvalidArgument(where + ": frame '" + cells[columns.frame] +
                           "' is not a non-negative integer");
  }
  if (columns.file >= 0) {
    row.file = cells[columns.file];
  }
  if (previous != nullptr && row.timestamp_ns < previous->timestamp_ns) {
    return InvalidArgument(where + ": timestamp goes backwards (" +
                           std::to_string(row.timestamp_ns) + " after " +
                           std::to_string(previous->timestamp_ns) + ")");
  }
  if (previous != nullptr && row.frame >= 0 && row.frame <= previous->frame) {
    return InvalidArgument(where + ": frame " + std::to_string(row.frame) + " does not increase");
  }
  return row;
}

// "PNG" for frame_1.png: the image kind that error messages name.
std::string ImageKind(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  if (!ext.empty()) {
    ext = ext.substr(1);
  }
  for (char& c : ext) {
    c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  return ext.empty() ? std::string("image") : ext;
}

// The image as stored, reduced to one channel (grey) or three (BGR): alpha dropped, 16-bit
// colour to its grey.
StatusOr<cv::Mat> StoredSamples(const cv::Mat& image, const std::string& what) {
  const int depth = image.depth();
  const int channels = image.channels();
  if ((depth != CV_8U && depth != CV_16U) || channels < 1 || channels > 4) {
    return InvalidArgument(what + " has an unsupported sample type (" + std::to_string(channels) +
                           " channels of depth " + std::to_string(depth) + ")");
  }
  cv::Mat out;
  if (channels == 1 || channels == 3) {
    out = image;
  } else if (channels == 2) {
    cv::extractChannel(image, out, 0);  // Grey + alpha.
  } else {
    cv::cvtColor(image, out, cv::COLOR_BGRA2BGR);
  }
  if (depth == CV_16U && out.channels() == 3) {
    cv::cvtColor(out, out, cv::COLOR_BGR2GRAY);
  }
  return out;
}

// Converts stored 8-bit grey or BGR samples to `format` (MONO8, BGR8 or RGB8).
cv::Mat ConvertEightBit(const cv::Mat& stored, PixelFormat format) {
  cv::Mat out;
  if (stored.channels() == 1) {
    if (format == PixelFormat::kMono8) {
      return stored;
    }
    cv::cvtColor(stored, out,
                 format == PixelFormat::kRgb8 ? cv::COLOR_GRAY2RGB : cv::COLOR_GRAY2BGR);
  } else if (format == PixelFormat::kMono8) {
    cv::cvtColor(stored, out, cv::COLOR_BGR2GRAY);
  } else if (format == PixelFormat::kRgb8) {
    cv::cvtColor(stored, out, cv::COLOR_BGR2RGB);
  } else {
    return stored;
  }
  return out;
}

// A frame that keeps `mat` (and so its pixels) alive.
Frame FrameSharingMat(const cv::Mat& mat, PixelFormat format) {
  auto kept = std::make_shared<cv::Mat>(mat);
  Frame frame;
  frame.image.data = kept->data;
  frame.image.width = kept->cols;
  frame.image.height = kept->rows;
  frame.image.stride_bytes = static_cast<int>(kept->step[0]);
  frame.image.format = format;
  frame.storage = std::move(kept);
  return frame;
}

}  // namespace

StatusOr<std::vector<TimestampRow>> ReadTimestampsCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    return NotFound("cannot read timestamp file " + path);
  }
  std::string line;
  int line_no = 0;
  TimestampColumns columns;
  std::vector<TimestampRow> rows;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') {
      line.pop_back();
    }
    if (line_no == 1 && line.size() >= 3 && static_cast<unsigned char>(line[0]) == 0xEF) {
      line = line.substr(3);  // UTF-8 byte order mark.
    }
    const std::string_view t = io::Trim(line);
    if (t.empty() || t[0] == '#') {
      continue;
    }
    const std::string where = path + ":" + std::to_string(line_no);
    std::vector<std::string> cells;
    std::string split_error;
    if (!io::SplitCsvLine(t, &cells, &split_error)) {
      return InvalidArgument(where + ": " + split_error);
    }
    if (columns.count == 0) {
      PLUMB_RETURN_IF_ERROR(ParseTimestampHeader(cells, where, &columns));
      continue;
    }
    PLUMB_ASSIGN_OR_RETURN(
        TimestampRow row,
        ParseTimestampRow(cells, columns, where, rows.empty() ? nullptr : &rows.back()));
    rows.push_back(std::move(row));
  }
  if (columns.count == 0) {
    return InvalidArgument(path + ": empty timestamp file (no header)");
  }
  return rows;
}

Status WriteTimestampsCsv(const std::string& path, const std::vector<TimestampRow>& rows) {
  std::string text = "frame,file,timestamp_ns\n";
  for (const TimestampRow& row : rows) {
    if (row.frame < 0 || row.file.empty() || row.file.find_first_of(",\"\n") != std::string::npos) {
      return InvalidArgument(path + ": a row needs a frame counter >= 0 and a plain file name ('" +
                             row.file + "', frame " + std::to_string(row.frame) + ")");
    }
    text.append(std::to_string(row.frame)).append(",").append(row.file).append(",");
    text.append(std::to_string(row.timestamp_ns)).append("\n");
  }
  return io::WriteTextFile(path, text);
}

StatusOr<Frame> ImageToFrame(const cv::Mat& image, std::optional<PixelFormat> format,
                             const std::string& what) {
  try {
    PLUMB_ASSIGN_OR_RETURN(cv::Mat stored, StoredSamples(image, what));
    const PixelFormat native = stored.channels() == 3     ? PixelFormat::kBgr8
                               : stored.depth() == CV_16U ? PixelFormat::kMono16
                                                          : PixelFormat::kMono8;
    const PixelFormat wanted = format.value_or(native);
    if (wanted == PixelFormat::kMono16) {
      if (native != PixelFormat::kMono16) {
        return InvalidArgument(what + " is 8-bit, it cannot be delivered as MONO16");
      }
      return FrameSharingMat(stored, wanted);
    }
    if (wanted != PixelFormat::kMono8 && wanted != PixelFormat::kBgr8 &&
        wanted != PixelFormat::kRgb8) {
      return InvalidArgument(what + " cannot be delivered as " + PixelFormatName(wanted));
    }
    cv::Mat eight_bit = stored;
    if (native == PixelFormat::kMono16) {
      stored.convertTo(eight_bit, CV_8U, 1.0 / 256.0);
    }
    return FrameSharingMat(ConvertEightBit(eight_bit, wanted), wanted);
  } catch (const cv::Exception& e) {
    return InvalidArgument("cannot convert " + what + ": " + e.what());
  }
}

StatusOr<Frame> ReadImageFrame(const std::string& path, std::optional<PixelFormat> format) {
  cv::Mat image;
  try {
    image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return InvalidArgument("cannot read " + ImageKind(path) + " frame " + path + ": " + e.what());
  }
  if (image.empty()) {
    return InvalidArgument("cannot read " + ImageKind(path) + " frame " + path +
                           ": OpenCV cannot decode it");
  }
  return ImageToFrame(image, format, path);
}

Status WriteFramePng(const std::string& path, const Frame& frame, int compression) {
  const ImageView& im = frame.image;
  auto* data = const_cast<uint8_t*>(im.data);  // cv::Mat has no const view; only read here.
  cv::Mat mat;
  switch (im.format) {
    case PixelFormat::kMono8:
    case PixelFormat::kBayerRggb8:
      mat = cv::Mat(im.height, im.width, CV_8UC1, data, im.stride_bytes);
      break;
    case PixelFormat::kMono16:
      mat = cv::Mat(im.height, im.width, CV_16UC1, data, im.stride_bytes);
      break;
    case PixelFormat::kBgr8:
      mat = cv::Mat(im.height, im.width, CV_8UC3, data, im.stride_bytes);
      break;
    case PixelFormat::kRgb8:
      cv::cvtColor(cv::Mat(im.height, im.width, CV_8UC3, data, im.stride_bytes), mat,
                   cv::COLOR_RGB2BGR);
      break;
    case PixelFormat::kYuyv:
      return InvalidArgument(path + ": YUYV frames cannot be stored as PNG");
  }
  try {
    if (!cv::imwrite(path, mat, {cv::IMWRITE_PNG_COMPRESSION, compression})) {
      return IoError(path + ": cannot write the PNG");
    }
  } catch (const cv::Exception& e) {
    return IoError(path + ": " + e.what());
  }
  return Status::Ok();
}

}  // namespace plumb
