// shiptwin-sim: batch simulation without the server (tools/README.md).
//   shiptwin-sim run SCENARIO.json [--csv OUT]
//   shiptwin-sim paper [--seeds N] [--json] [--threads K]
// Exit codes: 0 done; 1 the simulation faulted or an output could not be written; 2 bad usage
// or a bad scenario (the message names the field).
#include <charconv>
#include <chrono>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "api/scenario.h"
#include "tools/paper.h"
#include "tools/sim_run.h"

namespace {

constexpr const char* kUsage =
    "usage:\n"
    "  shiptwin-sim run SCENARIO.json [--csv OUT]\n"
    "      run a scenario (a twin configuration + duration_s, output_interval_s, events);\n"
    "      write the telemetry CSV (the API's) to OUT, print a JSON summary (metrics, final-state "
    "hash)\n"
    "  shiptwin-sim paper [--seeds N] [--json] [--threads K]\n"
    "      the paper's Tables 1-2 over seeds 1..N (default 20) on K threads (default: cores)\n";

int Usage(const std::string& why) {
  std::cerr << "shiptwin-sim: " << why << "\n" << kUsage;
  return 2;
}

bool ParseInt(std::string_view s, int& out) {
  const auto res = std::from_chars(s.data(), s.data() + s.size(), out);
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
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
  std::ifstream in(scenario_path, std::ios::binary);
  if (!in) {
    std::cerr << "shiptwin-sim: cannot read " << scenario_path << "\n";
    return 2;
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
    return 2;
  }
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
      shiptwin::tools::RunScenario(scenario.value(), csv_path.empty() ? nullptr : &csv);
  if (!csv_path.empty()) {
    csv.close();
    if (!csv) {
      std::cerr << "shiptwin-sim: writing " << csv_path << " failed\n";
      return 1;
    }
  }
  std::cout << shiptwin::tools::SummaryJson(scenario.value(), sum).dump(2) << "\n";
  if (sum.status == shiptwin::core::TwinStatus::kFaulted) {
    std::cerr << "shiptwin-sim: the twin faulted at t = "
              << static_cast<double>(sum.ticks) / scenario->twin.config.control_hz
              << " s: " << sum.fault_reason << "\n";
    return 1;
  }
  return 0;
}

int Paper(const std::vector<std::string>& args) {
  int seeds = 20;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  bool json = false;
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

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) return Usage("no command");
  const std::string cmd = args.front();
  args.erase(args.begin());
  if (cmd == "run") return Run(args);
  if (cmd == "paper") return Paper(args);
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    std::cout << kUsage;
    return 0;
  }
  return Usage("unknown command " + cmd);
}
