// shiptwin-sim: batch simulation without the server (tools/README.md).
//   shiptwin-sim run SCENARIO.json [--csv OUT]
//   shiptwin-sim polar SCENARIO.json [--json|--csv] [--threads K]
//   shiptwin-sim paper [--seeds N] [--json] [--threads K] [--mismatch]
//   shiptwin-sim track LOG [--format csv|nmea] [options] [-o OUT]
// Exit codes: 0 done; 1 the simulation faulted or an output could not be written; 2 bad usage
// or a bad scenario (the message names the field).
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "api/scenario.h"
#include "tools/paper.h"
#include "tools/polar_run.h"
#include "tools/sim_run.h"
#include "tools/track.h"

namespace {

constexpr const char* kUsage =
    "usage:\n"
    "  shiptwin-sim run SCENARIO.json [--csv OUT]\n"
    "      run a scenario (a twin configuration + duration_s, output_interval_s, events);\n"
    "      write the telemetry CSV (the API's) to OUT, print a JSON summary (metrics, final-state "
    "hash)\n"
    "  shiptwin-sim polar SCENARIO.json [--json|--csv] [--threads K]\n"
    "      the roll polar of the scenario's `polar` request (a POST /twins/{id}/polar body),\n"
    "      from the twin's state after the scenario has run (duration_s, events applied);\n"
    "      prints the result as the server's job answers it (--json, default) or one CSV row\n"
    "      per cell; K threads (default: cores); timing to stderr\n"
    "  shiptwin-sim paper [--seeds N] [--json] [--threads K] [--mismatch]\n"
    "      the paper's Tables 1-2 over seeds 1..N (default 20) on K threads (default: cores);\n"
    "      --mismatch: RSR of every case with the plant's coefficients off by +-20 %\n"
    "  shiptwin-sim track LOG [--format csv|nmea] [--hz F] [--speed U] [--sea-state N]\n"
    "                         [--encounter-deg X] [--controller vsc|baseline|off]\n"
    "                         [--phi-sigma-deg S] [--p-sigma-deg-s S] [--r-sigma-deg-s S]\n"
    "                         [--psi-sigma-deg S] [--delta-sigma-deg S] [--fin-force-sigma-n S]\n"
    "                         [--gate-sigma G] [-o OUT]\n"
    "      run a measured twin's estimator over a recorded log (the API's CSV, or NMEA 0183\n"
    "      lines, each optionally after its Unix time stamp; un-stamped NMEA needs --hz) and\n"
    "      write the estimate as CSV to OUT (default stdout); a summary goes to stderr\n";

int Usage(const std::string& why) {
  std::cerr << "shiptwin-sim: " << why << "\n" << kUsage;
  return 2;
}

bool ParseInt(std::string_view s, int& out) {
  const auto res = std::from_chars(s.data(), s.data() + s.size(), out);
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

// Reads and parses a scenario file; prints the problems and returns nullopt when it is not one.
std::optional<shiptwin::api::Scenario> LoadScenario(const std::string& scenario_path) {
  std::ifstream in(scenario_path, std::ios::binary);
  if (!in) {
    std::cerr << "shiptwin-sim: cannot read " << scenario_path << "\n";
    return std::nullopt;
  }
  std::stringstream text;
  text << in.rdbuf();
  auto scenario = shiptwin::api::ParseScenarioText(text.str());
  if (!scenario.ok()) {
    const auto& p = scenario.problem();
    std::cerr << "shiptwin-sim: bad scenario " << scenario_path << " (" << p.status << " "
              << p.title << "): " << p.detail << "\n";
    for (const auto& e : p.errors) {
      std::cerr << "  " << (e.pointer.empty() ? "(document)" : e.pointer) << ": " << e.detail
                << "\n";
    }
    return std::nullopt;
  }
  return std::move(scenario).value();
}

int Run(const std::vector<std::string>& args) {
  std::string scenario_path, csv_path;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--csv") {
      if (i + 1 >= args.size()) return Usage("--csv needs a file name");
      csv_path = args[++i];
    } else if (args[i].starts_with("--csv=")) {
      csv_path = args[i].substr(6);
    } else if (args[i].starts_with("-")) {
      return Usage("unknown option " + args[i]);
    } else if (scenario_path.empty()) {
      scenario_path = args[i];
    } else {
      return Usage("more than one scenario file");
    }
  }
  if (scenario_path.empty()) return Usage("run needs a scenario file");
  auto scenario = LoadScenario(scenario_path);
  if (!scenario) return 2;
  if (scenario->twin.name.empty()) scenario->twin.name = scenario_path;
  std::ofstream csv;
  if (!csv_path.empty()) {
    csv.open(csv_path, std::ios::binary | std::ios::trunc);
    if (!csv) {
      std::cerr << "shiptwin-sim: cannot write " << csv_path << "\n";
      return 1;
    }
  }
  const shiptwin::tools::RunSummary sum =
      shiptwin::tools::RunScenario(*scenario, csv_path.empty() ? nullptr : &csv);
  if (!csv_path.empty()) {
    csv.close();
    if (!csv) {
      std::cerr << "shiptwin-sim: writing " << csv_path << " failed\n";
      return 1;
    }
  }
  std::cout << shiptwin::tools::SummaryJson(*scenario, sum).dump(2) << "\n";
  if (sum.status == shiptwin::core::TwinStatus::kFaulted) {
    std::cerr << "shiptwin-sim: the twin faulted at t = "
              << static_cast<double>(sum.ticks) / scenario->twin.config.control_hz
              << " s: " << sum.fault_reason << "\n";
    return 1;
  }
  return 0;
}

int Polar(const std::vector<std::string>& args) {
  std::string scenario_path;
  bool csv = false;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--csv") {
      csv = true;
    } else if (a == "--json") {
      csv = false;
    } else if (a == "--threads" || a.starts_with("--threads=")) {
      std::string v = a == "--threads" ? (i + 1 < args.size() ? args[++i] : "") : a.substr(10);
      if (!ParseInt(v, threads) || threads < 1 || threads > 1024) {
        return Usage("--threads needs an integer in [1, 1024]");
      }
    } else if (a.starts_with("-")) {
      return Usage("unknown option " + a);
    } else if (scenario_path.empty()) {
      scenario_path = a;
    } else {
      return Usage("more than one scenario file");
    }
  }
  if (scenario_path.empty()) return Usage("polar needs a scenario file");
  auto scenario = LoadScenario(scenario_path);
  if (!scenario) return 2;
  if (!scenario->polar) {
    std::cerr << "shiptwin-sim: " << scenario_path
              << " has no `polar` member (the request: headings_deg or heading_step_deg, "
                 "speeds_mps, horizon_s, seeds, controller, criteria)\n";
    return 2;
  }
  auto request = shiptwin::api::ParsePolarBody(*scenario->polar, scenario->twin.config);
  if (!request.ok()) {
    const auto& p = request.problem();
    std::cerr << "shiptwin-sim: bad polar request in " << scenario_path << ": " << p.detail << "\n";
    for (const auto& e : p.errors) std::cerr << "  /polar" << e.pointer << ": " << e.detail << "\n";
    return 2;
  }
  // Warm-up: the scenario itself; the polar starts from its final state.
  shiptwin::core::Twin start(scenario->twin.config);
  const shiptwin::tools::RunSummary warm = shiptwin::tools::RunScenario(*scenario, nullptr, &start);
  if (warm.status == shiptwin::core::TwinStatus::kFaulted) {
    std::cerr << "shiptwin-sim: the twin faulted during the warm-up: " << warm.fault_reason << "\n";
    return 1;
  }
  shiptwin::tools::PolarRunStats stats;
  const auto cells = shiptwin::tools::RunPolarCells(start, *request, threads, &stats);
  std::string result;
  shiptwin::api::AppendPolarResultJson(result, *request, shiptwin::api::OriginOf(start), start,
                                       cells);
  const nlohmann::json r = nlohmann::json::parse(result);
  if (csv) {
    std::cout << shiptwin::tools::PolarCsv(r);
  } else {
    const shiptwin::api::PolarOrigin o = shiptwin::api::OriginOf(start);
    nlohmann::json out = {{"scenario", scenario->twin.name},
                          {"warmup_s", scenario->duration_s},
                          {"from_t_s", o.from_t_s},
                          {"from_seq", o.from_seq},
                          {"request", shiptwin::api::PolarRequestJson(*request)},
                          {"result", r}};
    std::cout << out.dump(2) << "\n";
  }
  std::fprintf(stderr,
               "shiptwin-sim polar: %zu cells x %d seeds, %.0f simulated s in %.2f s wall, "
               "%.2f s CPU on %d threads: %.0f simulated s per CPU s\n",
               request->cells(), request->seeds, stats.simulated_s, stats.wall_s, stats.cpu_s,
               std::min<int>(threads, static_cast<int>(request->cells())),
               stats.cpu_s > 0 ? stats.simulated_s / stats.cpu_s : 0.0);
  return 0;
}

int Paper(const std::vector<std::string>& args) {
  int seeds = 20;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  bool json = false, mismatch = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](const std::string& name, int& out, int lo, int hi) -> bool {
      std::string v;
      if (a == name) {
        if (i + 1 >= args.size()) return false;
        v = args[++i];
      } else {
        v = a.substr(name.size() + 1);
      }
      return ParseInt(v, out) && out >= lo && out <= hi;
    };
    if (a == "--json") {
      json = true;
    } else if (a == "--mismatch") {
      mismatch = true;
    } else if (a == "--seeds" || a.starts_with("--seeds=")) {
      if (!value("--seeds", seeds, 1, 10000))
        return Usage("--seeds needs an integer in [1, 10000]");
    } else if (a == "--threads" || a.starts_with("--threads=")) {
      if (!value("--threads", threads, 1, 1024)) {
        return Usage("--threads needs an integer in [1, 1024]");
      }
    } else {
      return Usage("unknown argument " + a);
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  if (mismatch) {
    const auto rows = shiptwin::tools::RunMismatch(seeds, threads);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (json) {
      std::cout << shiptwin::tools::MismatchJson(rows, wall).dump(2) << "\n";
    } else {
      std::cout << shiptwin::tools::MismatchTable(rows, wall);
    }
    for (const auto& row : rows) {
      for (const auto& c : row.cases) {
        if (c.aggregate.faulted) return 1;
      }
    }
    return 0;
  }
  const auto cases = shiptwin::tools::RunPaper(seeds, threads);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (json) {
    std::cout << shiptwin::tools::PaperJson(cases, wall).dump(2) << "\n";
  } else {
    std::cout << shiptwin::tools::PaperTable(cases, wall);
  }
  for (const auto& c : cases) {
    if (c.aggregate.faulted) return 1;
  }
  return 0;
}

bool ParseDouble(std::string_view s, double& out) {
  const auto res = std::from_chars(s.data(), s.data() + s.size(), out);
  return res.ec == std::errc() && res.ptr == s.data() + s.size() && std::isfinite(out);
}

int Track(const std::vector<std::string>& args) {
  using shiptwin::core::Deg;
  shiptwin::tools::TrackOptions opt;
  shiptwin::core::TwinConfig& cfg = opt.config;
  std::string log_path, out_path;
  bool format_given = false;
  // Numeric options: name, range, and where the value goes (degrees converted).
  struct Number {
    const char* name;
    double lo, hi;
    double* to;
    bool degrees;
  };
  const Number numbers[] = {
      {"--hz", 0.01, 1000, &opt.nmea_hz, false},
      {"--speed", 3, 10, &cfg.speed_mps, false},
      {"--encounter-deg", 0, 180, &cfg.sea.encounter_angle_rad, true},
      {"--phi-sigma-deg", 1e-6, 10, &cfg.sensors.phi_sigma_rad, true},
      {"--p-sigma-deg-s", 1e-6, 10, &cfg.sensors.p_sigma_rad_s, true},
      {"--r-sigma-deg-s", 1e-6, 10, &cfg.sensors.r_sigma_rad_s, true},
      {"--psi-sigma-deg", 1e-6, 10, &cfg.sensors.psi_sigma_rad, true},
      {"--delta-sigma-deg", 1e-6, 10, &cfg.sensors.delta_sigma_rad, true},
      {"--fin-force-sigma-n", 1e-3, 1e6, &cfg.sensors.fin_force_sigma_n, false},
      {"--gate-sigma", 2, 100, &cfg.sensors.gate_sigma, false},
  };
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const size_t eq = a.find('=');
    const std::string name = a.starts_with("--") ? a.substr(0, eq) : a;
    auto value = [&](std::string& v) {
      if (eq != std::string::npos) {
        v = a.substr(eq + 1);
        return true;
      }
      if (i + 1 >= args.size()) return false;
      v = args[++i];
      return true;
    };
    std::string v;
    if (name == "-o" || name == "--out") {
      if (!value(out_path)) return Usage(name + " needs a file name");
    } else if (name == "--format") {
      if (!value(v) || (v != "csv" && v != "nmea")) return Usage("--format is csv or nmea");
      opt.format =
          v == "csv" ? shiptwin::tools::LogFormat::kCsv : shiptwin::tools::LogFormat::kNmea;
      format_given = true;
    } else if (name == "--sea-state") {
      int n = 0;
      if (!value(v) || !ParseInt(v, n) || n < 0 || n > 6) {
        return Usage("--sea-state needs an integer in [0, 6]");
      }
      cfg.sea.sea_state = n;
    } else if (name == "--controller") {
      if (!value(v) || (v != "vsc" && v != "baseline" && v != "off")) {
        return Usage("--controller is vsc, baseline or off");
      }
      cfg.controller.mode = v == "vsc"        ? shiptwin::core::ControllerMode::kVsc
                            : v == "baseline" ? shiptwin::core::ControllerMode::kBaseline
                                              : shiptwin::core::ControllerMode::kOff;
    } else if (const Number* n = [&]() -> const Number* {
                 for (const Number& k : numbers) {
                   if (name == k.name) return &k;
                 }
                 return nullptr;
               }()) {
      double d = 0;
      if (!value(v) || !ParseDouble(v, d) || d < n->lo || d > n->hi) {
        std::ostringstream why;
        why << n->name << " needs a number in [" << n->lo << ", " << n->hi << "]";
        return Usage(why.str());
      }
      *n->to = n->degrees ? Deg(d) : d;
    } else if (a.starts_with("-")) {
      return Usage("unknown option " + a);
    } else if (log_path.empty()) {
      log_path = a;
    } else {
      return Usage("more than one log file");
    }
  }
  if (log_path.empty()) return Usage("track needs a log file");
  if (!format_given && (log_path.ends_with(".nmea") || log_path.ends_with(".txt"))) {
    opt.format = shiptwin::tools::LogFormat::kNmea;
  }
  std::ifstream in(log_path, std::ios::binary);
  if (!in) {
    std::cerr << "shiptwin-sim: cannot read " << log_path << "\n";
    return 2;
  }
  std::stringstream text;
  text << in.rdbuf();
  const shiptwin::tools::TrackResult r = shiptwin::tools::TrackLog(text.str(), opt);
  if (!r.error.empty()) {
    std::cerr << "shiptwin-sim: " << log_path << ": " << r.error << "\n";
    return 2;
  }
  if (out_path.empty()) {
    std::cout << r.csv;
  } else {
    std::ofstream out(out_path, std::ios::binary | std::ios::trunc);
    out << r.csv;
    out.close();
    if (!out) {
      std::cerr << "shiptwin-sim: writing " << out_path << " failed\n";
      return 1;
    }
  }
  std::cerr << "shiptwin-sim track: " << r.items << " items, " << r.applied << " applied, "
            << r.rejected << " rejected by the parser, " << r.out_of_order
            << " out of order or duplicate, " << r.ignored << " NMEA sentences ignored\n";
  for (const std::string& p : r.problems) std::cerr << "  " << p << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) return Usage("no command");
  const std::string cmd = args.front();
  args.erase(args.begin());
  if (cmd == "run") return Run(args);
  if (cmd == "paper") return Paper(args);
  if (cmd == "polar") return Polar(args);
  if (cmd == "track") return Track(args);
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    std::cout << kUsage;
    return 0;
  }
  return Usage("unknown command " + cmd);
}
