// SPDX-License-Identifier: Apache-2.0
// LCM log of bead_observation_t -> Dataset, through the daemon's own collector.
#include "daemon/lcmlog_dataset.h"

#include <algorithm>
#include <climits>
#include <cmath>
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

namespace {

// Whether the log's event times are receive times (they advance with the observations' stamps, as
// in plumbd's own log or lcm-logger's), so that the collector can check the cameras' clocks
// against them; a log written by a tool with made-up event times is read without that check.
bool ReceiveTimesAdvance(const EventLogContents& log, const std::string& channel) {
  // In double: a log's times are any int64 (a corrupt or hostile file), whose ns or differences
  // overflow int64.
  double t0 = HUGE_VAL, t1 = -HUGE_VAL, s0 = HUGE_VAL, s1 = -HUGE_VAL;
  for (const LogEvent& e : log.events) {
    if (!channel.empty() && e.channel != channel) continue;
    auto m = DecodeBeadObservation(e.data.data(), static_cast<int>(e.data.size()));
    if (!m.ok()) continue;
    const double t = 1000.0 * static_cast<double>(e.timestamp_us);
    const double stamp = static_cast<double>(m->timestamp_ns);
    t0 = std::min(t0, t);
    t1 = std::max(t1, t);
    s0 = std::min(s0, stamp);
    s1 = std::max(s1, stamp);
  }
  if (t1 < t0 || s1 <= s0) return false;
  return t1 - t0 >= 0.5 * (s1 - s0);
}

}  // namespace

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
  const bool use_arrival = ReceiveTimesAdvance(log, options.channel);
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
    const Status added =
        collector.Add(ToBeadObservation(*m), m->hanging, use_arrival ? e.timestamp_us : -1);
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
  for (const std::string& w : collector.TakeWarnings()) PLUMB_LOG(kWarning, "lcmlog") << w;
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
