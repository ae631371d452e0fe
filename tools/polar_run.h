// `shiptwin-sim polar`: the server's polar job (api/polar.h) in one process — every cell of the
// request from one twin state, on K threads that take the cells in order — and its CSV form.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/polar.h"
#include "core/twin.h"

namespace shiptwin::tools {

struct PolarRunStats {
  double simulated_s = 0;  // settling and statistics, all cells
  double wall_s = 0;
  double cpu_s = 0;  // of the worker threads
};

// Every cell (realisations 1..seeds) from `start`, a simulated twin. Deterministic whatever
// `threads` is: each cell is computed alone from the same start.
std::vector<api::PolarCellResult> RunPolarCells(const core::Twin& start,
                                                const api::PolarRequest& request, int threads,
                                                PolarRunStats* stats = nullptr);

// One row per cell of a polar result (AppendPolarResultJson's): course, speed, encounter, the
// flags, then each metric's mean and standard error.
std::string PolarCsv(const nlohmann::json& result);

}  // namespace shiptwin::tools
