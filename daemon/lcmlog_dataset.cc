// SPDX-License-Identifier: Apache-2.0
// LCM log of bead_observation_t -> Dataset, through the daemon's own collector.
#include "daemon/lcmlog_dataset.h"

#include <fstream>

#include "daemon/collector.h"
#include "daemon/event_log.h"
#include "daemon/lcm_messages.h"
#include "solver/logging.h"

namespace plumb::plumbd {

bool LooksLikeLcmLog(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char b[4] = {0, 0, 0, 0};
  if (!in.read(reinterpret_cast<char*>(b), 4)) return false;
  return b[0] == 0xED && b[1] == 0xA1 && b[2] == 0xDA && b[3] == 0x01;
}

StatusOr<Dataset> ReadObservationLog(const std::string& path, const Rig& rig,
                                     const LcmlogReadOptions& options, LcmlogReadSummary* summary) {
  LcmlogReadSummary local;
  LcmlogReadSummary& s = summary ? *summary : local;
  s = LcmlogReadSummary{};
  PLUMB_ASSIGN_OR_RETURN(auto log, ReadEventLog(path));
  for (const std::string& w : log.warnings) PLUMB_LOG(kWarning, "lcmlog") << w;
  s.dropped_events = static_cast<int64_t>(log.dropped_events.size());
  CollectionConfig collection = options.collection;
  collection.max_instants = 100000000;
  collection.instants_per_camera = 1;
  Collector collector(rig, collection);
  s.events = static_cast<int64_t>(log.events.size());
  for (const LogEvent& e : log.events) {
    if (!options.channel.empty() && e.channel != options.channel) {
      ++s.other_events;
      continue;
    }
    auto m = DecodeBeadObservation(e.data.data(), static_cast<int>(e.data.size()));
    if (!m.ok()) {
      ++s.other_events;
      continue;
    }
    const Status valid = CheckObservation(*m, rig.string.NumBeads());
    if (!valid.ok()) {
      ++s.invalid;
      if (s.first_problem.empty()) {
        s.first_problem = "event " + std::to_string(e.event_number) + ": " + valid.message();
      }
      continue;
    }
    const Status added = collector.Add(ToBeadObservation(*m), m->hanging);
    if (!added.ok()) {
      ++s.unknown_camera;
      if (s.first_problem.empty()) {
        s.first_problem = "event " + std::to_string(e.event_number) + ": " + added.message();
      }
      continue;
    }
    ++s.observations;
    collector.Update(/*flush=*/false);
  }
  collector.Update(/*flush=*/true);
  s.instants = collector.NumInstants();
  if (s.instants == 0) {
    std::string what = path + ": no usable bead observation of the rig's cameras (" +
                       std::to_string(s.events) + " events, " + std::to_string(s.observations) +
                       " observations accepted, " + std::to_string(s.invalid) + " invalid, " +
                       std::to_string(s.unknown_camera) + " of unknown cameras)";
    if (!s.first_problem.empty()) what += "; first problem: " + s.first_problem;
    return InvalidArgument(what);
  }
  Dataset d = collector.dataset();
  d.Sort();
  return d;
}

}  // namespace plumb::plumbd
