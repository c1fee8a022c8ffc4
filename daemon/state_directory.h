// SPDX-License-Identifier: Apache-2.0
// The state directory of plumbd (/var/lib/plumb): the observation log of the current collection,
// the session (state to resume after a restart), the latest calibration and its history. Every
// file is replaced atomically (temporary file, fsync, rename, fsync of the directory), so a crash
// leaves either the old or the new version, never a mix.
//
//   observations.lcmlog          current collection (LCM log, appended as observations arrive)
//   session.json                 state, hanging, last calibration id
//   calibration.json             the latest calibration (CALIB.json format)
//   current -> history/<id>      symlink to the latest calibration's folder (JSON + exports)
//   history/<id>-<utc>/          every calibration, the newest `history` of them kept
//   history/observations-<utc>.lcmlog   collections discarded by `reset`
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>

#include "solver/status.h"

namespace plumb::plumbd {

// Writes `contents` to `path` atomically: `path.tmp-<pid>` in the same folder, fsync, rename over
// `path`, fsync of the folder. On failure the old file is untouched and the temporary removed.
Status WriteFileAtomically(const std::string& path, const std::string& contents);

// What must survive a restart.
struct Session {
  bool collecting = false;           // Resume collecting on start.
  int hanging = 0;                   // Hanging number given with the last `start`.
  int64_t last_calibration_id = -1;  // -1 before the first solve.
  int64_t collection_started_unix_ns = 0;
  // Image size of each camera of the collection, as learned from its frames (width, height):
  // after a restart a `solve` may come before the cameras' first frames.
  std::map<std::string, std::pair<int, int>> image_sizes;
};

class StateDirectory {
 public:
  // Creates the folder (and history/) when missing; kIoError naming the path when it cannot be
  // created or written. Removes what a crash may have left: temporaries of atomic replaces and
  // calibration folders half staged or half removed (none of them is ever read).
  static StatusOr<StateDirectory> Open(const std::string& path);

  const std::string& path() const { return path_; }
  std::string ObservationLogPath() const { return path_ + "/observations.lcmlog"; }
  std::string CalibrationJsonPath() const { return path_ + "/calibration.json"; }
  std::string HistoryPath() const { return path_ + "/history"; }

  // The saved session, or a default one when there is none; kInvalidArgument for a corrupt file.
  StatusOr<Session> LoadSession() const;
  Status SaveSession(const Session& session) const;

  // Whether `bytes` can be written in the folder now (a file written, then removed): kIoError
  // naming the reason (no space, file size limit) when not.
  Status ProbeSpace(int64_t bytes) const;

  // Moves the observation log (when it exists) to history/observations-<utc>.lcmlog (with a
  // -<n> suffix when that name is taken: an archive is never replaced).
  Status ArchiveObservationLog() const;

  // Publishes calibration `id`: `write_files(folder)` fills a staging folder (calibration.json and
  // the exports), which is renamed to history/<id>-<utc>/ in one step; then `current` is switched
  // to it and calibration.json replaced, both atomically; then history beyond `keep` calibrations
  // is removed. Returns the published folder.
  StatusOr<std::string> PublishCalibration(
      int64_t id, const std::function<Status(const std::string& folder)>& write_files,
      int keep) const;

 private:
  explicit StateDirectory(std::string path) : path_(std::move(path)) {}
  std::string path_;
};

}  // namespace plumb::plumbd
