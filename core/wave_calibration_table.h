// The fin-channel wave calibration table (docs/wave-calibration/: docs/model.md §5.3 over the
// whole envelope): sigma_fin [N] = RMS of the fin-channel filter output that reproduces the
// RAO-based open-loop roll of the vessel, per preset, speed and encounter angle.
#pragma once

namespace shiptwin::core {

inline constexpr int kCalibSeaStates = 6;  // presets 1..6
inline constexpr int kCalibSpeeds = 15;    // 3.0, 3.5, ..., 10.0 m/s
inline constexpr int kCalibAngles = 37;    // 0, 5, ..., 180 deg
inline constexpr double kCalibSpeedMin = 3.0;
inline constexpr double kCalibSpeedStep = 0.5;
inline constexpr double kCalibAngleStepDeg = 5.0;

extern const double kWaveCalibrationSigmaFin[kCalibSeaStates][kCalibSpeeds][kCalibAngles];

}  // namespace shiptwin::core
