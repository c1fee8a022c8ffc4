// SPDX-License-Identifier: Apache-2.0
// The backend registry and trigger-mode names.
#include "capture/frame_source.h"

#include <algorithm>
#include <mutex>

#include "solver/io/text_file.h"

namespace plumb {

const char* TriggerModeName(TriggerMode mode) {
  switch (mode) {
    case TriggerMode::kFreeRun:
      return "free_run";
    case TriggerMode::kSoftware:
      return "software";
    case TriggerMode::kHardware:
      return "hardware";
  }
  return "?";
}

StatusOr<TriggerMode> ParseTriggerMode(const std::string& name) {
  if (name == "free_run" || name == "freerun" || name == "off") return TriggerMode::kFreeRun;
  if (name == "software") return TriggerMode::kSoftware;
  if (name == "hardware" || name == "line") return TriggerMode::kHardware;
  return InvalidArgument("unknown trigger mode '" + name +
                         "' (expected free_run, software or hardware)");
}

const char* ShutterKindName(ShutterKind kind) {
  switch (kind) {
    case ShutterKind::kUnknown:
      return "unknown";
    case ShutterKind::kGlobal:
      return "global";
    case ShutterKind::kRolling:
      return "rolling";
  }
  return "?";
}

StatusOr<ShutterKind> ParseShutterKind(const std::string& name) {
  if (name == "global") return ShutterKind::kGlobal;
  if (name == "rolling") return ShutterKind::kRolling;
  return InvalidArgument("unknown shutter '" + name + "' (expected global or rolling)");
}

int64_t MidExposureNs(int64_t stamp_ns, bool stamp_at_start, int64_t exposure_ns) {
  if (exposure_ns <= 0) return stamp_ns;
  return stamp_at_start ? stamp_ns + exposure_ns / 2 : stamp_ns - exposure_ns / 2;
}

struct BackendRegistry::Impl {
  mutable std::mutex mutex;
  std::map<std::string, Factory> factories;
};

BackendRegistry::BackendRegistry() : impl_(std::make_shared<Impl>()) {}

bool BackendRegistry::Register(const std::string& name, Factory factory) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->factories.emplace(name, std::move(factory)).second;
}

StatusOr<std::unique_ptr<Backend>> BackendRegistry::Create(const std::string& name) const {
  Factory factory;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    auto it = impl_->factories.find(name);
    if (it != impl_->factories.end()) factory = it->second;
  }
  if (!factory) {
    return NotFound("unknown capture backend '" + name +
                    "' (this build has: " + io::Join(Names(), ", ") + ")");
  }
  return factory();
}

std::vector<std::string> BackendRegistry::Names() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<std::string> names;
  for (const auto& [n, f] : impl_->factories) names.push_back(n);
  return names;
}

}  // namespace plumb
