#include "tools/paper.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <thread>

#include "api/units.h"
#include "core/twin.h"

namespace shiptwin::tools {

namespace {
constexpr double kControlOnS = 300.0;
constexpr double kEffortFromS = 320.0;
constexpr double kHeadingStepS = 600.0;
constexpr double kEndS = 1000.0;
constexpr double kHeadingStepDeg = 10.0;
}  // namespace

std::span<const PaperCase> PaperCases() {
  // [P] Tables 1-2, rows read RSR(phi_dot) first, then RSR(phi) (docs/model.md §6).
  static constexpr PaperCase kCases[] = {
      {3, 45, 90.1423, 89.0501}, {3, 90, 93.8579, 95.2255}, {3, 135, 89.7812, 93.9063},
      {5, 45, 88.8968, 86.8729}, {5, 90, 90.5029, 90.8779}, {5, 135, 91.6357, 93.3571},
  };
  return kCases;
}

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  // Nearest rank: the smallest value with at least q of the sample at or below it.
  size_t rank = static_cast<size_t>(std::ceil(q * static_cast<double>(values.size())));
  rank = std::clamp<size_t>(rank, 1, values.size());
  std::nth_element(values.begin(), values.begin() + static_cast<long>(rank - 1), values.end());
  return values[rank - 1];
}

double Mean(std::span<const double> v) {
  if (v.empty()) return 0.0;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double SampleStd(std::span<const double> v) {
  if (v.size() < 2) return 0.0;
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

core::TwinConfig PaperConfig(const PaperCase& c, uint64_t seed, const core::VesselScale& scale) {
  core::TwinConfig cfg;
  cfg.vessel_scale = scale;
  cfg.speed_mps = 7.0;
  cfg.sea.sea_state = c.sea_state;
  cfg.sea.encounter_angle_rad = api::DegToRad(c.encounter_angle_deg);
  cfg.sea.encounter_mode = core::EncounterMode::kFixed;
  cfg.controller.mode = core::ControllerMode::kOff;
  cfg.heading_setpoint_rad = 0.0;
  cfg.seed = seed;
  return cfg;
}

PaperRun RunPaperCase(const PaperCase& c, uint64_t seed, const core::VesselScale& scale) {
  const auto wall0 = std::chrono::steady_clock::now();
  PaperRun run;
  run.seed = seed;
  core::Twin twin(PaperConfig(c, seed, scale));
  const double hz = twin.config().control_hz;
  const uint64_t on_tick = static_cast<uint64_t>(std::llround(kControlOnS * hz));
  const uint64_t step_tick = static_cast<uint64_t>(std::llround(kHeadingStepS * hz));
  const uint64_t end_tick = static_cast<uint64_t>(std::llround(kEndS * hz));
  const uint64_t effort_tick = static_cast<uint64_t>(std::llround(kEffortFromS * hz));

  double s_phi = 0, s_p = 0, s_phi_sh = 0, s_p_sh = 0;
  uint64_t n = 0;
  std::vector<double> rudder_after;  // |delta| for t > 320 s, deg
  rudder_after.reserve(end_tick - effort_tick);
  double rud_max = 0, rud_max_after = 0, fin_max = 0, fin_max_after = 0, eta_max = 0;
  double psi_max = -1e300;
  // Rate-limited ticks over [300, 1000]: difference of the twin's since-reset counters, so the
  // definition is core's (ActuatorRateLimited at the start of each tick).
  double rud_lim_at_on = 0, fin_lim_at_on = 0;
  auto limited_ticks = [&](double pct, double duration_s) {
    return std::round(pct / 100.0 * duration_s * hz);
  };

  auto sample = [&](uint64_t tick) {
    const core::TwinVector& x = twin.state().x;
    const double phi = x[core::kPlant + core::kPhi], p = x[core::kPlant + core::kP];
    const double phi_sh = x[core::kShadow + core::kPhi], p_sh = x[core::kShadow + core::kP];
    s_phi += phi * phi;
    s_p += p * p;
    s_phi_sh += phi_sh * phi_sh;
    s_p_sh += p_sh * p_sh;
    ++n;
    const double rud = std::abs(api::RadToDeg(x[core::kActRudder]));
    const double fin = std::abs(x[core::kActFin]);
    rud_max = std::max(rud_max, rud);
    fin_max = std::max(fin_max, fin);
    if (tick > effort_tick) {
      rudder_after.push_back(rud);
      rud_max_after = std::max(rud_max_after, rud);
      fin_max_after = std::max(fin_max_after, fin);
    }
    eta_max = std::max(eta_max, std::abs(twin.zero_dynamics().Eta(x.segment<5>(core::kPlant))));
    if (tick > step_tick) {
      const double psi_deg = api::RadToDeg(x[core::kPlant + core::kPsi]);
      psi_max = std::max(psi_max, psi_deg);
      if (!run.heading_t9_s && psi_deg >= kHeadingStepDeg - 1.0) {
        run.heading_t9_s = static_cast<double>(tick - step_tick) / hz;
      }
    }
  };

  for (uint64_t tick = 0; tick < end_tick; ++tick) {
    if (tick == on_tick) {
      core::ControllerConfig ctl = twin.config().controller;
      ctl.mode = core::ControllerMode::kVsc;
      twin.SetController(ctl);
      const core::MetricsBlock m = twin.Metrics().since_reset;
      rud_lim_at_on = limited_ticks(m.rudder_rate_limited_pct, m.duration_s);
      fin_lim_at_on = limited_ticks(m.fin_rate_limited_pct, m.duration_s);
    }
    if (tick == step_tick) twin.SetHeadingSetpoint(api::DegToRad(kHeadingStepDeg));
    if (!twin.Step().advanced) {
      run.faulted = true;
      break;
    }
    if (tick + 1 >= on_tick) sample(tick + 1);
  }
  auto rms = [](double sum, uint64_t count) {
    return count ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
  };
  run.rsr_roll = 100.0 * (1.0 - rms(s_phi, n) / rms(s_phi_sh, n));
  run.rsr_roll_rate = 100.0 * (1.0 - rms(s_p, n) / rms(s_p_sh, n));
  run.controlled_rms_roll_deg = api::RadToDeg(rms(s_phi, n));
  run.shadow_rms_roll_deg = api::RadToDeg(rms(s_phi_sh, n));
  run.rudder_max_deg = rud_max;
  run.rudder_max_after_320s_deg = rud_max_after;
  run.rudder_p99_after_320s_deg = Quantile(std::move(rudder_after), 0.99);
  run.fin_force_max_n = fin_max;
  run.fin_force_max_after_320s_n = fin_max_after;
  const core::MetricsBlock m = twin.Metrics().since_reset;
  const double window_ticks = (kEndS - kControlOnS) * hz;
  run.rudder_rate_limited_pct =
      100.0 * (limited_ticks(m.rudder_rate_limited_pct, m.duration_s) - rud_lim_at_on) /
      window_ticks;
  run.fin_rate_limited_pct =
      100.0 * (limited_ticks(m.fin_rate_limited_pct, m.duration_s) - fin_lim_at_on) / window_ticks;
  run.heading_overshoot_deg = psi_max - kHeadingStepDeg;
  run.eta_max = eta_max;
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return run;
}

PaperSummary Summarise(const PaperCase& c, std::vector<PaperRun> runs) {
  PaperSummary s;
  s.c = c;
  std::vector<double> roll, rate, p99, rlim, flim, shadow, ctl_rms, t9, over;
  PaperRun& a = s.aggregate;
  a.seed = runs.size();
  bool all_reached = true;
  for (const PaperRun& r : runs) {
    roll.push_back(r.rsr_roll);
    rate.push_back(r.rsr_roll_rate);
    p99.push_back(r.rudder_p99_after_320s_deg);
    rlim.push_back(r.rudder_rate_limited_pct);
    flim.push_back(r.fin_rate_limited_pct);
    shadow.push_back(r.shadow_rms_roll_deg);
    ctl_rms.push_back(r.controlled_rms_roll_deg);
    over.push_back(r.heading_overshoot_deg);
    if (r.heading_t9_s) {
      t9.push_back(*r.heading_t9_s);
    } else {
      all_reached = false;
    }
    a.faulted = a.faulted || r.faulted;
    a.rudder_max_deg = std::max(a.rudder_max_deg, r.rudder_max_deg);
    a.rudder_max_after_320s_deg =
        std::max(a.rudder_max_after_320s_deg, r.rudder_max_after_320s_deg);
    a.fin_force_max_n = std::max(a.fin_force_max_n, r.fin_force_max_n);
    a.fin_force_max_after_320s_n =
        std::max(a.fin_force_max_after_320s_n, r.fin_force_max_after_320s_n);
    a.eta_max = std::max(a.eta_max, r.eta_max);
    a.wall_s += r.wall_s;
  }
  s.rsr_roll = Mean(roll);
  s.rsr_roll_std = SampleStd(roll);
  s.rsr_roll_rate = Mean(rate);
  s.rsr_roll_rate_std = SampleStd(rate);
  a.rsr_roll = s.rsr_roll;
  a.rsr_roll_rate = s.rsr_roll_rate;
  a.rudder_p99_after_320s_deg = Mean(p99);
  a.rudder_rate_limited_pct = Mean(rlim);
  a.fin_rate_limited_pct = Mean(flim);
  a.shadow_rms_roll_deg = Mean(shadow);
  a.controlled_rms_roll_deg = Mean(ctl_rms);
  a.heading_overshoot_deg = Mean(over);
  if (all_reached && !t9.empty()) a.heading_t9_s = Mean(t9);
  s.per_seed = std::move(runs);
  return s;
}

std::vector<PaperSummary> RunPaper(int seeds, int threads, const core::VesselScale& scale) {
  const auto cases = PaperCases();
  const size_t n_seeds = static_cast<size_t>(std::max(1, seeds));
  const size_t total = cases.size() * n_seeds;
  std::vector<PaperRun> results(total);
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t i = next.fetch_add(1); i < total; i = next.fetch_add(1)) {
      results[i] = RunPaperCase(cases[i / n_seeds], i % n_seeds + 1, scale);
    }
  };
  const int n_threads = std::clamp(threads, 1, static_cast<int>(total));
  std::vector<std::thread> pool;
  for (int t = 1; t < n_threads; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  std::vector<PaperSummary> out;
  for (size_t c = 0; c < cases.size(); ++c) {
    std::vector<PaperRun> runs(results.begin() + static_cast<long>(c * n_seeds),
                               results.begin() + static_cast<long>((c + 1) * n_seeds));
    out.push_back(Summarise(cases[c], std::move(runs)));
  }
  return out;
}

namespace {
nlohmann::json RunJson(const PaperRun& r) {
  return {{"seed", r.seed},
          {"faulted", r.faulted},
          {"rsr_roll", r.rsr_roll},
          {"rsr_roll_rate", r.rsr_roll_rate},
          {"rudder_max_deg", r.rudder_max_deg},
          {"rudder_p99_after_320s_deg", r.rudder_p99_after_320s_deg},
          {"rudder_max_after_320s_deg", r.rudder_max_after_320s_deg},
          {"fin_force_max_n", r.fin_force_max_n},
          {"fin_force_max_after_320s_n", r.fin_force_max_after_320s_n},
          {"rudder_rate_limited_pct", r.rudder_rate_limited_pct},
          {"fin_rate_limited_pct", r.fin_rate_limited_pct},
          {"shadow_rms_roll_deg", r.shadow_rms_roll_deg},
          {"controlled_rms_roll_deg", r.controlled_rms_roll_deg},
          {"heading_t9_s", r.heading_t9_s ? nlohmann::json(*r.heading_t9_s) : nlohmann::json()},
          {"heading_overshoot_deg", r.heading_overshoot_deg},
          {"eta_max", r.eta_max},
          {"wall_s", r.wall_s}};
}
}  // namespace

nlohmann::json PaperJson(const std::vector<PaperSummary>& cases, double wall_s) {
  nlohmann::json arr = nlohmann::json::array();
  for (const PaperSummary& s : cases) {
    const PaperRun& a = s.aggregate;
    nlohmann::json seeds = nlohmann::json::array();
    for (const PaperRun& r : s.per_seed) seeds.push_back(RunJson(r));
    arr.push_back(
        {{"sea_state", s.c.sea_state},
         {"encounter_angle_deg", s.c.encounter_angle_deg},
         {"seeds", s.per_seed.size()},
         {"rsr_roll", s.rsr_roll},
         {"rsr_roll_std", s.rsr_roll_std},
         {"rsr_roll_rate", s.rsr_roll_rate},
         {"rsr_roll_rate_std", s.rsr_roll_rate_std},
         {"paper_rsr_roll", s.c.paper_rsr_roll},
         {"paper_rsr_roll_rate", s.c.paper_rsr_roll_rate},
         {"rudder_max_deg", a.rudder_max_deg},
         {"rudder_p99_after_320s_deg", a.rudder_p99_after_320s_deg},
         {"rudder_max_after_320s_deg", a.rudder_max_after_320s_deg},
         {"fin_force_max_n", a.fin_force_max_n},
         {"fin_force_max_after_320s_n", a.fin_force_max_after_320s_n},
         {"rudder_rate_limited_pct", a.rudder_rate_limited_pct},
         {"fin_rate_limited_pct", a.fin_rate_limited_pct},
         {"shadow_rms_roll_deg", a.shadow_rms_roll_deg},
         {"controlled_rms_roll_deg", a.controlled_rms_roll_deg},
         {"heading_t9_s", a.heading_t9_s ? nlohmann::json(*a.heading_t9_s) : nlohmann::json()},
         {"heading_overshoot_deg", a.heading_overshoot_deg},
         {"eta_max", a.eta_max},
         {"faulted", a.faulted},
         {"per_seed", seeds}});
  }
  return {{"cases", arr},
          {"aggregation",
           "rsr_*: mean and sample std over seeds; *_max_*, eta_max: maximum over seeds; other "
           "figures: mean over seeds. Windows: RSR, RMS, maxima and rate-limited time over "
           "[300, 1000] s; *_after_320s over (320, 1000] s; heading after the 600 s step."},
          {"wall_s", wall_s}};
}

std::string PaperTable(const std::vector<PaperSummary>& cases, double wall_s) {
  std::ostringstream o;
  char line[512];
  const size_t seeds = cases.empty() ? 0 : cases.front().per_seed.size();
  std::snprintf(line, sizeof line,
                "Carletti et al. 2010, Tables 1-2: U = 7 m/s, VSC from 300 s, heading 0 -> 10 deg "
                "at 600 s, RSR over 300-1000 s, seeds 1..%zu\n\n",
                seeds);
  o << line;
  o << "case       RSR(phi) %            paper   RSR(phi_dot) %        paper   shadow   "
       "rudder max  p99>320  max>320  fin max     fin>320     rate-lim %   t9     overshoot  "
       "eta max\n";
  o << "                                                                        phi deg  deg   "
       "      deg      deg      N           N           rud / fin    s      deg\n";
  for (const PaperSummary& s : cases) {
    const PaperRun& a = s.aggregate;
    char t9[16];
    if (a.heading_t9_s) {
      std::snprintf(t9, sizeof t9, "%6.1f", *a.heading_t9_s);
    } else {
      std::snprintf(t9, sizeof t9, "%6s", "never");
    }
    std::snprintf(
        line, sizeof line,
        "SS%d/%-3.0f    %6.2f +- %-5.2f      %7.2f  %6.2f +- %-5.2f      %7.2f   %5.2f    "
        "%5.2f       %5.2f    %5.2f    %9.0f   %9.0f   %4.1f / %-4.1f  %s  %6.2f     "
        "%.4f%s\n",
        s.c.sea_state, s.c.encounter_angle_deg, s.rsr_roll, s.rsr_roll_std, s.c.paper_rsr_roll,
        s.rsr_roll_rate, s.rsr_roll_rate_std, s.c.paper_rsr_roll_rate, a.shadow_rms_roll_deg,
        a.rudder_max_deg, a.rudder_p99_after_320s_deg, a.rudder_max_after_320s_deg,
        a.fin_force_max_n, a.fin_force_max_after_320s_n, a.rudder_rate_limited_pct,
        a.fin_rate_limited_pct, t9, a.heading_overshoot_deg, a.eta_max,
        a.faulted ? "  FAULTED" : "");
    o << line;
  }
  double got = 0, ref = 0;
  for (const PaperSummary& s : cases) {
    got += s.rsr_roll + s.rsr_roll_rate;
    ref += s.c.paper_rsr_roll + s.c.paper_rsr_roll_rate;
  }
  const double k = cases.empty() ? 1.0 : 2.0 * static_cast<double>(cases.size());
  std::snprintf(line, sizeof line,
                "\nmean of the %zu RSR figures: %.2f (paper %.2f, %+.2f points); wall %.1f s\n",
                2 * cases.size(), got / k, ref / k, (got - ref) / k, wall_s);
  o << line;
  o << "maxima: over seeds; p99, rate-limited time, shadow RMS, t9, overshoot: mean over seeds\n";
  return o.str();
}

std::vector<MismatchSet> MismatchSets() {
  std::vector<MismatchSet> sets = {{"nominal", {}}};
  auto pct = [](double f) { return f > 1 ? std::string("+20%") : std::string("-20%"); };
  for (int pattern = 0; pattern < 8; ++pattern) {
    core::VesselScale s;
    s.roll_damping = pattern & 1 ? 1.2 : 0.8;
    s.roll_restoring = pattern & 2 ? 1.2 : 0.8;
    s.roll_inertia = pattern & 4 ? 1.2 : 0.8;
    sets.push_back({"damping " + pct(s.roll_damping) + " restoring " + pct(s.roll_restoring) +
                        " inertia " + pct(s.roll_inertia),
                    s});
  }
  for (const auto& [name, member] :
       {std::pair{"fin effectiveness", &core::VesselScale::fin_effectiveness},
        {"rudder lift", &core::VesselScale::rudder_lift},
        {"yaw damping", &core::VesselScale::yaw_damping}}) {
    for (double f : {0.8, 1.2}) {
      core::VesselScale s;
      s.*member = f;
      sets.push_back({std::string(name) + " " + pct(f), s});
    }
  }
  return sets;
}

std::vector<MismatchRow> RunMismatch(int seeds, int threads) {
  std::vector<MismatchRow> rows;
  for (const MismatchSet& set : MismatchSets()) {
    rows.push_back({set, RunPaper(seeds, threads, set.scale)});
  }
  return rows;
}

namespace {
double MeanOf(const std::vector<PaperSummary>& cases, double PaperSummary::*member) {
  double sum = 0;
  for (const PaperSummary& c : cases) sum += c.*member;
  return cases.empty() ? 0.0 : sum / static_cast<double>(cases.size());
}
}  // namespace

nlohmann::json MismatchJson(const std::vector<MismatchRow>& rows, double wall_s) {
  nlohmann::json out = nlohmann::json::array();
  for (const MismatchRow& row : rows) {
    const core::VesselScale& s = row.set.scale;
    nlohmann::json cases = nlohmann::json::array();
    bool faulted = false;
    for (const PaperSummary& c : row.cases) {
      faulted = faulted || c.aggregate.faulted;
      cases.push_back({{"sea_state", c.c.sea_state},
                       {"encounter_angle_deg", c.c.encounter_angle_deg},
                       {"rsr_roll", c.rsr_roll},
                       {"rsr_roll_std", c.rsr_roll_std},
                       {"rsr_roll_rate", c.rsr_roll_rate},
                       {"rsr_roll_rate_std", c.rsr_roll_rate_std},
                       {"shadow_rms_roll_deg", c.aggregate.shadow_rms_roll_deg},
                       {"faulted", c.aggregate.faulted}});
    }
    out.push_back({{"label", row.set.label},
                   {"scale",
                    {{"roll_damping", s.roll_damping},
                     {"roll_restoring", s.roll_restoring},
                     {"roll_inertia", s.roll_inertia},
                     {"fin_effectiveness", s.fin_effectiveness},
                     {"rudder_lift", s.rudder_lift},
                     {"yaw_damping", s.yaw_damping}}},
                   {"seeds", row.cases.empty() ? 0 : row.cases.front().per_seed.size()},
                   {"mean_rsr_roll", MeanOf(row.cases, &PaperSummary::rsr_roll)},
                   {"mean_rsr_roll_rate", MeanOf(row.cases, &PaperSummary::rsr_roll_rate)},
                   {"faulted", faulted},
                   {"cases", cases}});
  }
  return {{"mismatch", out}, {"wall_s", wall_s}};
}

std::string MismatchTable(const std::vector<MismatchRow>& rows, double wall_s) {
  std::ostringstream o;
  char line[512];
  const size_t seeds =
      rows.empty() || rows.front().cases.empty() ? 0 : rows.front().cases.front().per_seed.size();
  std::snprintf(line, sizeof line,
                "VSC under model mismatch: the plant's coefficients scaled, the controller on the "
                "nominal model; RSR(phi) %% over 300-1000 s, mean of seeds 1..%zu\n\n",
                seeds);
  o << line;
  o << "plant                                        SS3/45  SS3/90  SS3/135 SS5/45  SS5/90  "
       "SS5/135  mean RSR(phi)  mean RSR(phi_dot)\n";
  for (const MismatchRow& row : rows) {
    std::snprintf(line, sizeof line, "%-44s", row.set.label.c_str());
    o << line;
    bool faulted = false;
    for (const PaperSummary& c : row.cases) {
      std::snprintf(line, sizeof line, " %6.2f ", c.rsr_roll);
      o << line;
      faulted = faulted || c.aggregate.faulted;
    }
    std::snprintf(line, sizeof line, "  %6.2f         %6.2f%s\n",
                  MeanOf(row.cases, &PaperSummary::rsr_roll),
                  MeanOf(row.cases, &PaperSummary::rsr_roll_rate), faulted ? "  FAULTED" : "");
    o << line;
  }
  std::snprintf(line, sizeof line, "\nwall %.1f s\n", wall_s);
  o << line;
  return o.str();
}

}  // namespace shiptwin::tools
