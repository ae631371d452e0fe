// `shiptwin-sim track LOG`: runs a measured twin's estimator (core/estimator.h through
// core::Twin::Measure) over a recorded log of a ship's measurements and writes the estimate as
// CSV (tools/README.md "track"). The log is the API's CSV (api::ParseMeasurementsCsv) or NMEA
// 0183 lines (api::ParseMeasurementsNmea), each line optionally preceded by its Unix time stamp.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "core/twin_config.h"

namespace shiptwin::tools {

enum class LogFormat { kCsv, kNmea };

struct TrackOptions {
  LogFormat format = LogFormat::kCsv;
  // The twin the estimator runs in: source measured, this speed until the log gives one, the
  // assumed sea, the sensors, the controller whose advice drives the servo model.
  core::TwinConfig config = [] {
    core::TwinConfig c;
    c.source = core::TwinSource::kMeasured;
    c.controller.mode = core::ControllerMode::kVsc;
    return c;
  }();
  // NMEA logs without time stamps: one sample per 1/hz (0: the log must be stamped).
  double nmea_hz = 0;
};

struct TrackResult {
  std::string csv;                    // header + one row per applied item
  size_t items = 0;                   // items the parser produced
  size_t applied = 0;                 // items the twin applied
  size_t rejected = 0;                // parser rejections (lines, rows, cells)
  size_t out_of_order = 0;            // items not later than the previous one (duplicate included)
  size_t ignored = 0;                 // NMEA sentences with no estimator channel
  std::vector<std::string> problems;  // the first rejections, for people ("line 3: ...")
  std::string error;                  // a whole-log failure (then nothing was tracked)
};

TrackResult TrackLog(std::string_view log, const TrackOptions& options);

// The output's columns, in order.
std::vector<std::string_view> TrackCsvColumns();

}  // namespace shiptwin::tools
