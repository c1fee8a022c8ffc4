// SPDX-License-Identifier: Apache-2.0
// The live page's coverage maps and co-visibility (incremental over the collection's dataset)
// and its JSON document.
#include "daemon/live_page.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

namespace plumb::plumbd {

extern const char kLivePageHtml[];  // Generated from daemon/live_page.html by CMake.

const std::string& LivePageHtml() {
  static const std::string kText(kLivePageHtml);
  return kText;
}

namespace {

constexpr int kMaxMatrixCameras = 64;

// A finite number or null (JSON has no NaN).
nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

const char* CameraStateText(int8_t state) {
  switch (state) {
    case status_v2_t::CAMERA_RUNNING:
      return "running";
    case status_v2_t::CAMERA_FAILED:
      return "failed";
    case status_v2_t::CAMERA_ENDED:
      return "ended";
    default:
      return "unknown";
  }
}

nlohmann::json VerdictJson(const LiveVerdict& verdict) {
  if (verdict.calibration == nullptr) return nullptr;
  const Calibration& c = *verdict.calibration;
  nlohmann::json j;
  j["calibration_id"] = c.calibration_id;
  j["success"] = c.success;
  j["rms_px"] = Number(c.rms_px);
  j["message"] = c.message;
  j["reason"] = verdict.reason;
  j["num_instants"] = c.num_instants;
  j["num_observations"] = c.num_observations;
  j["num_outliers"] = c.num_outliers;
  j["solve_seconds"] = Number(verdict.solve_seconds);
  j["created_unix_ns"] = c.created_unix_ns;
  j["warnings"] = c.warnings;
  nlohmann::json cameras = nlohmann::json::array();
  for (const CameraCalibration& cam : c.cameras) {
    cameras.push_back({{"id", cam.camera.id},
                       {"calibrated", cam.calibrated},
                       {"rms_px", Number(cam.rms_px)},
                       {"warnings", cam.warnings}});
  }
  j["cameras"] = std::move(cameras);
  nlohmann::json hangings = nlohmann::json::array();
  for (const SuggestedHanging& h : c.suggested_hangings) {
    hangings.push_back(
        {{"fixed_point_world",
          {Number(h.fixed_point_world.x()), Number(h.fixed_point_world.y()),
           Number(h.fixed_point_world.z())}},
         {"predicted_mean_center_stddev_m", Number(h.predicted_mean_center_stddev_m)},
         {"current_mean_center_stddev_m", Number(h.current_mean_center_stddev_m)},
         {"cameras_gaining", h.cameras_gaining}});
  }
  j["suggested_hangings"] = std::move(hangings);
  j["report"] = verdict.report_available ? nlohmann::json("/report") : nlohmann::json();
  j["report_error"] = verdict.report_error;
  return j;
}

}  // namespace

Status LiveViewOptions::Check() const {
  if (grid_cols < 1 || grid_cols > 256 || grid_rows < 1 || grid_rows > 256) {
    return InvalidArgument("live view grid must be 1..256 cells a side");
  }
  return Status::Ok();
}

LiveView::LiveView(LiveViewOptions options) : options_(options) {}

void LiveView::Reset(const Rig& rig) {
  consumed_ = 0;
  const size_t n = rig.cameras.size();
  cells_.assign(
      n, std::vector<int64_t>(static_cast<size_t>(options_.grid_cols) * options_.grid_rows, 0));
  shared_.assign(n, std::vector<int64_t>(n, 0));
  instant_cameras_.clear();
}

void LiveView::Update(const Dataset& dataset) {
  if (dataset.points.size() < consumed_ || cells_.size() != dataset.rig.cameras.size()) {
    Reset(dataset.rig);
  }
  const int n = static_cast<int>(cells_.size());
  for (size_t i = consumed_; i < dataset.points.size(); ++i) {
    const BeadPoint& p = dataset.points[i];
    const int c = p.camera.value();
    if (c < 0 || c >= n) continue;
    const CameraInfo& info = dataset.rig.cameras[static_cast<size_t>(c)];
    if (info.width > 0 && info.height > 0 && std::isfinite(p.uv.x()) && std::isfinite(p.uv.y())) {
      const int col = std::clamp(static_cast<int>(p.uv.x() * options_.grid_cols / info.width), 0,
                                 options_.grid_cols - 1);
      const int row = std::clamp(static_cast<int>(p.uv.y() * options_.grid_rows / info.height), 0,
                                 options_.grid_rows - 1);
      ++cells_[static_cast<size_t>(c)]
              [static_cast<size_t>(row) * static_cast<size_t>(options_.grid_cols) +
               static_cast<size_t>(col)];
    }
    if (c >= kMaxMatrixCameras) continue;
    uint64_t& seen = instant_cameras_[p.instant.value()];
    const uint64_t bit = uint64_t{1} << c;
    if ((seen & bit) != 0) continue;
    ++shared_[static_cast<size_t>(c)][static_cast<size_t>(c)];
    for (int other = 0; other < std::min(n, kMaxMatrixCameras); ++other) {
      if ((seen & (uint64_t{1} << other)) == 0) continue;
      ++shared_[static_cast<size_t>(c)][static_cast<size_t>(other)];
      ++shared_[static_cast<size_t>(other)][static_cast<size_t>(c)];
    }
    seen |= bit;
  }
  consumed_ = dataset.points.size();
}

std::vector<int64_t> LiveView::Cells(int camera) const {
  if (camera < 0 || camera >= NumCameras()) return {};
  return cells_[static_cast<size_t>(camera)];
}

int64_t LiveView::Shared(int a, int b) const {
  if (a < 0 || b < 0 || a >= NumCameras() || b >= NumCameras()) return 0;
  return shared_[static_cast<size_t>(a)][static_cast<size_t>(b)];
}

std::string LiveStatusJson(const status_v2_t& status, const CollectionConfig& targets,
                           const LiveView& view, const Rig& rig, const LiveVerdict& verdict,
                           const LiveWatch& watch) {
  nlohmann::json j;
  j["utime"] = status.utime;
  j["source"] = status.source;
  j["state"] = StateName(status.state);
  j["message"] = status.message;
  j["progress"] = Number(status.progress);
  j["instants_collected"] = status.instants_collected;
  j["targets"] = {{"instants_per_camera", targets.instants_per_camera},
                  {"min_coverage", targets.min_coverage},
                  {"max_instants", targets.max_instants}};
  j["grid"] = {{"cols", view.options().grid_cols}, {"rows", view.options().grid_rows}};
  j["bad_messages"] = status.bad_messages;
  j["warnings"] = status.warnings;
  nlohmann::json cameras = nlohmann::json::array();
  std::vector<int> rig_index;
  for (size_t k = 0; k < status.camera_ids.size(); ++k) {
    const std::string& id = status.camera_ids[k];
    const int c = rig.FindCamera(id);
    rig_index.push_back(c);
    const bool enough = status.observations[k] >= targets.instants_per_camera &&
                        status.coverage[k] >= targets.min_coverage;
    const auto flagged = watch.flagged.find(id);
    nlohmann::json cam = {{"id", id},
                          {"state", CameraStateText(status.camera_state[k])},
                          {"phase", flagged != watch.flagged.end() ? "moved"
                                    : enough                       ? "enough"
                                                                   : "collecting"},
                          {"frames", status.frames[k]},
                          {"drops", status.drops[k]},
                          {"incomplete", status.incomplete[k]},
                          {"frame_rate_hz", Number(status.frame_rate_hz[k])},
                          {"instants", status.observations[k]},
                          {"coverage", Number(status.coverage[k])},
                          {"cells", view.Cells(c)},
                          {"moved", flagged != watch.flagged.end() ? flagged->second : ""}};
    cameras.push_back(std::move(cam));
  }
  j["cameras"] = std::move(cameras);
  nlohmann::json matrix = nlohmann::json::array();
  for (int a : rig_index) {
    nlohmann::json row = nlohmann::json::array();
    for (int b : rig_index) row.push_back(view.Shared(a, b));
    matrix.push_back(std::move(row));
  }
  j["covisibility"] = std::move(matrix);
  j["calibration"] = VerdictJson(verdict);
  j["watch"] = {{"active", watch.active},
                {"instants", watch.instants},
                {"flagged", watch.flagged},
                {"beads_checked", watch.beads_checked}};
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace plumb::plumbd
