#include "tools/polar_run.h"

#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "api/json_text.h"

namespace shiptwin::tools {

namespace {

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

constexpr const char* kMetrics[] = {
    "roll_rms_deg",         "roll_max_deg",         "roll_rms_uncontrolled_deg",
    "rsr_roll_pct",         "rudder_rms_deg",       "rudder_max_deg",
    "fin_force_rms_n",      "fin_force_max_n",      "rudder_rate_limited_pct",
    "fin_rate_limited_pct", "heading_error_rms_deg"};

void Cell(std::string& out, const nlohmann::json& v) {
  out += ',';
  if (v.is_null()) return;  // an empty cell (a standard error of one seed)
  if (v.is_boolean()) {
    out += v.get<bool>() ? "true" : "false";
  } else if (v.is_number()) {
    api::AppendJsonNumber(out, v.get<double>());
  } else {
    out += v.dump();
  }
}

}  // namespace

std::vector<api::PolarCellResult> RunPolarCells(const core::Twin& start,
                                                const api::PolarRequest& request, int threads,
                                                PolarRunStats* stats) {
  std::vector<api::PolarCellResult> cells(request.cells());
  std::atomic<size_t> next{0};
  std::mutex mutex;
  double cpu = 0, simulated = 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto work = [&] {
    const double c0 = ThreadCpuSeconds();
    double sim = 0;
    for (size_t i = next++; i < cells.size(); i = next++) {
      for (int k = 1; k <= request.seeds; ++k) {
        cells[i].runs.push_back(
            api::RunPolarRealisation(start, request, i, static_cast<uint64_t>(k)));
        sim += cells[i].runs.back().simulated_s;
      }
    }
    std::lock_guard lock(mutex);
    cpu += ThreadCpuSeconds() - c0;
    simulated += sim;
  };
  std::vector<std::thread> pool;
  const int n = std::max(1, std::min<int>(threads, static_cast<int>(cells.size())));
  for (int t = 1; t < n; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (stats != nullptr) {
    stats->wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    stats->cpu_s = cpu;
    stats->simulated_s = simulated;
  }
  return cells;
}

std::string PolarCsv(const nlohmann::json& result) {
  std::string out =
      "course_deg,speed_mps,encounter_angle_deg,encounter_frequency_rad_s,settled,faulted,"
      "feasible,violates";
  for (const char* m : kMetrics) {
    out += ',';
    out += m;
    out += ',';
    out += m;
    out += "_se";
  }
  out += '\n';
  for (const nlohmann::json& c : result.at("cells")) {
    std::string row;
    for (const char* k : {"course_deg", "speed_mps", "encounter_angle_deg",
                          "encounter_frequency_rad_s", "settled", "faulted", "feasible"}) {
      Cell(row, c.at(k));
    }
    std::string violates;
    for (const auto& v : c.at("violates"))
      violates += (violates.empty() ? "" : ";") + v.get<std::string>();
    row += ',' + violates;
    for (const char* m : kMetrics) {
      Cell(row, c.at(m).at("mean"));
      Cell(row, c.at(m).at("se"));
    }
    out += row.substr(1);
    out += '\n';
  }
  return out;
}

}  // namespace shiptwin::tools
