// A measured twin (core/twin.h Measure, SetStale, ForkSimulated): driven by measurements, never
// by the clock; rejected items change nothing; the advice is the controller on the estimate.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <type_traits>

#include "core/twin.h"
#include "tests/unit/core/measured_feed.h"

namespace shiptwin::core {
namespace {

using testing::FeedChannels;
using testing::ShipFeed;

// Every member of a TwinState as bytes (doubles by their bits), by its Visit list: equal
// strings are equal states.
struct StateBytes {
  std::string& out;

  template <class T>
  void Put(const T& m) {
    if constexpr (kIsLazyBox<T>) {
      Put(m.get());
    } else if constexpr (std::is_same_v<T, double>) {
      const auto bits = std::bit_cast<uint64_t>(m);
      out.append(reinterpret_cast<const char*>(&bits), sizeof bits);
    } else if constexpr (std::is_enum_v<T> || std::is_integral_v<T>) {
      out += std::to_string(static_cast<int64_t>(m));
    } else if constexpr (std::is_same_v<T, std::string>) {
      out += m;
    } else if constexpr (std::is_base_of_v<Eigen::MatrixBase<T>, T>) {
      for (Eigen::Index i = 0; i < m.size(); ++i) Put(m.data()[i]);
    } else if constexpr (std::is_same_v<T, std::mt19937_64>) {
      std::ostringstream os;
      os << m;
      out += os.str();
    } else if constexpr (std::is_same_v<T, MetricsTracker>) {
      Put(m.contents());
    } else if constexpr (HasFields<T>) {
      T::Visit(m, *this);
    } else {
      for (const auto& e : m) Put(e);
    }
  }
  template <class T>
  void operator()(const T& m, const FieldInfo& f) {
    out += f.name;
    out.push_back('=');
    Put(m);
    out.push_back(';');
  }
  template <class Fn>
  void Group(const FieldInfo& f, Fn&& fn) {
    out += f.name;
    fn(*this);
  }
};

std::string Bytes(const TwinState& s) {
  std::string out;
  StateBytes{out}.Put(s);
  return out;
}

TwinConfig TruthConfig(uint64_t seed = 5) {
  TwinConfig cfg;
  cfg.seed = seed;
  cfg.sea.sea_state = 5;
  cfg.sea.encounter_angle_rad = 90 * kDegToRad;
  cfg.controller.mode = ControllerMode::kVsc;
  return cfg;
}

TwinConfig MeasuredConfig() {
  TwinConfig cfg = TruthConfig();
  cfg.source = TwinSource::kMeasured;
  cfg.seed = 0;
  return cfg;
}

// Feeds n samples at 10 Hz; every one must be applied.
void Feed(Twin& twin, ShipFeed& feed, int n) {
  for (int i = 0; i < n; ++i) {
    const MeasureResult r = twin.Measure(feed.Next());
    ASSERT_TRUE(r.applied);
    ASSERT_EQ(r.reject, MeasureReject::kNone);
  }
}

TEST(TwinMeasured, StepDoesNotAdvanceAMeasuredTwin) {
  Twin twin(MeasuredConfig());
  EXPECT_TRUE(twin.measured());
  ShipFeed feed(TruthConfig(), 10, 1);
  for (int round = 0; round < 2; ++round) {
    const std::string before = Bytes(twin.state());
    for (int i = 0; i < 100; ++i) {
      const StepResult r = twin.Step();
      EXPECT_FALSE(r.advanced);
      EXPECT_FALSE(r.telemetry_due);
    }
    EXPECT_EQ(Bytes(twin.state()), before);
    Feed(twin, feed, 20);  // and again once it has an estimate
  }
  EXPECT_FALSE(Twin(TruthConfig()).measured());
}

// The estimator's state (~2 KB), the latest measured values and the process-noise cache
// (~7 KB) are on the heap only once a filter runs: a simulated twin holds none of them (also
// after a restore from its state), a measured twin holds the state and the values from its
// first item and the cache after its second, and a copy keeps them.
TEST(TwinMeasured, OnlyARunningFilterHoldsTheEstimatorAndItsCache) {
  Twin simulated(TruthConfig());
  for (int i = 0; i < 100; ++i) simulated.Step();
  EXPECT_FALSE(simulated.state().estimator.allocated());
  EXPECT_FALSE(simulated.state().estimator->cache.allocated());
  EXPECT_FALSE(simulated.state().last.allocated());
  TwinState decoded = simulated.state();
  decoded.estimator.mut();  // a decoder materialises every member it reads
  EXPECT_FALSE(Twin::FromState(simulated.config(), decoded).state().estimator.allocated());
  Twin twin(MeasuredConfig());
  EXPECT_FALSE(twin.state().estimator.allocated());
  ShipFeed feed(TruthConfig(), 10, 2, {}, {}, 1000.0);
  ASSERT_TRUE(twin.Measure(feed.Sample()).applied);
  EXPECT_TRUE(twin.state().estimator.allocated());
  EXPECT_TRUE(twin.state().last.allocated());
  EXPECT_FALSE(twin.state().estimator->cache.allocated());
  ASSERT_TRUE(twin.Measure(feed.Next()).applied);
  EXPECT_TRUE(twin.state().estimator->cache.allocated());
  const Twin copy(twin);
  EXPECT_TRUE(copy.state().estimator.allocated());
  EXPECT_TRUE(copy.state().estimator->cache.allocated());
  EXPECT_TRUE(Twin::FromState(twin.config(), twin.state()).state().estimator.allocated());
}

TEST(TwinMeasured, MeasureAdvancesTimeFromTheFirstItem) {
  Twin twin(MeasuredConfig());
  EXPECT_TRUE(std::isnan(twin.time_origin_s()));
  for (double t0 : {1000.0, 1.7e9}) {
    twin.Reset();
    ShipFeed feed(TruthConfig(), 10, 2, {}, {}, t0);
    const uint64_t seq0 = twin.state().seq;
    const MeasureResult first = twin.Measure(feed.Sample());
    EXPECT_TRUE(first.applied);
    EXPECT_TRUE(first.telemetry_due);
    EXPECT_EQ(twin.time_origin_s(), t0);
    EXPECT_EQ(twin.state().t_s, 0.0);
    for (int i = 1; i <= 50; ++i) {
      const Measurement m = feed.Next();
      const MeasureResult r = twin.Measure(m);
      ASSERT_TRUE(r.applied);
      EXPECT_TRUE(r.telemetry_due) << i;  // 10 Hz items, 10 Hz telemetry
      EXPECT_EQ(twin.state().t_s, m.t_s - t0);
      EXPECT_EQ(twin.state().last_ship_t_s, m.t_s);
      EXPECT_NEAR(twin.state().t_s, 0.1 * i, 1e-6);
      EXPECT_EQ(twin.state().estimator->t_s, twin.state().t_s);
      EXPECT_EQ(twin.state().estimator->updates > 0, true);
    }
    EXPECT_EQ(twin.state().seq, seq0 + 51);
    EXPECT_EQ(twin.state().tick, 250u);  // control ticks of 50 Hz in 5 s
  }
}

// Telemetry is due when the twin time crosses a telemetry period: items at 50 Hz, frames at 10.
TEST(TwinMeasured, TelemetryDueOncePerPeriod) {
  for (double hz : {5.0, 10.0, 25.0}) {
    TwinConfig cfg = MeasuredConfig();
    cfg.telemetry_hz = hz;
    Twin twin(cfg);
    ShipFeed feed(TruthConfig(), 50, 3);
    int due = 0;
    for (int i = 0; i < 500; ++i) due += twin.Measure(feed.Next()).telemetry_due ? 1 : 0;
    EXPECT_EQ(due, static_cast<int>(10 * hz)) << hz;  // 10 s of items
  }
}

// A duplicate or an earlier item is refused with its reason and leaves every member of the
// state as it was; the next good item applies as if they had not come.
TEST(TwinMeasured, RejectedItemsLeaveTheWholeStateUnchanged) {
  Twin twin(MeasuredConfig());
  ShipFeed feed(TruthConfig(), 10, 4);
  Feed(twin, feed, 30);
  Twin control = twin;
  const Measurement last = twin.state().last;
  const double t_last = twin.state().last_ship_t_s;
  const std::string before = Bytes(twin.state());
  for (double dt : {0.0, -0.05, -0.1, -1.0, -2.9, -1e6}) {
    Measurement m = feed.Sample();  // the truth at the last applied time, other noise
    m.t_s = t_last + dt;
    m.phi_rad = 0.3;
    const MeasureResult r = twin.Measure(m);
    EXPECT_FALSE(r.applied);
    EXPECT_EQ(r.reject, dt == 0 ? MeasureReject::kDuplicate : MeasureReject::kOutOfOrder) << dt;
    EXPECT_FALSE(r.telemetry_due);
    EXPECT_EQ(Bytes(twin.state()), before) << dt;
  }
  EXPECT_EQ(twin.state().last->phi_rad, last.phi_rad);
  const Measurement next = feed.Next();
  twin.Measure(next);
  control.Measure(next);
  EXPECT_EQ(Bytes(twin.state()), Bytes(control.state()));
}

ControlOutput AdviceOf(const Twin& twin) {
  return ComputeControl(twin.model(), twin.config().controller,
                        twin.state().estimator->x.segment<5>(kPlant),
                        twin.config().heading_setpoint_rad);
}

TEST(TwinMeasured, TheAdviceIsTheControllerOnTheEstimate) {
  for (ControllerMode mode :
       {ControllerMode::kVsc, ControllerMode::kBaseline, ControllerMode::kOff}) {
    TwinConfig cfg = MeasuredConfig();
    cfg.controller.mode = mode;
    cfg.heading_setpoint_rad = 0.05;
    Twin twin(cfg);
    ShipFeed feed(TruthConfig(), 10, 5);
    for (int i = 0; i < 100; ++i) {
      twin.Measure(feed.Next());
      const Vec2 want = AdviceOf(twin).u;
      const double rud_max = cfg.actuators.rudder_max_rad;
      const double fin_max = twin.model().FinForcePerRad() * cfg.actuators.fin_max_rad;
      EXPECT_EQ(twin.state().advice[kRudder], std::clamp(want[kRudder], -rud_max, rud_max));
      EXPECT_EQ(twin.state().advice[kFin], std::clamp(want[kFin], -fin_max, fin_max));
      const TelemetrySample t = twin.Telemetry();
      EXPECT_EQ(t.advised_delta_rad, twin.state().advice[kRudder]);
      EXPECT_EQ(t.advised_fin_force_n, twin.state().advice[kFin]);
      // The mirror: x[0..10] is the estimate.
      ASSERT_TRUE(twin.state().x.head<kEstStates>() == twin.state().estimator->x);
    }
    EXPECT_EQ(twin.state().advice.isZero(), mode == ControllerMode::kOff);
  }
}

// The ship's own actuators are the known input: its controller is not the twin's (a baseline
// autopilot turning to 10 deg, or no controller at all, while the twin's VSC advises), so the
// advice is far from what moved the rudder and fins. With the measured delta and fin force as
// the servo command the filter stays consistent enough to track (NIS in its band 85-90 % of the
// time; with the advice as the command, as before, 27 % for the baseline ship), and the command
// the twin reports is the measured one, the advice beside it the VSC's.
TEST(TwinMeasured, MeasuredActuatorsAreTheServoCommand) {
  for (ControllerMode ship_mode : {ControllerMode::kBaseline, ControllerMode::kOff}) {
    TwinConfig ship = TruthConfig(9);
    ship.controller.mode = ship_mode;
    ship.heading_setpoint_rad = 10 * kDegToRad;
    Twin twin(MeasuredConfig());
    ShipFeed feed(ship, 10, 11);
    int inside = 0, counted = 0;
    double advice_gap = 0;
    Measurement previous;
    for (int i = 0; i < 1800; ++i) {
      const Measurement m = feed.Next();
      const MeasureResult r = twin.Measure(m);
      ASSERT_TRUE(r.applied);
      const TelemetrySample t = twin.Telemetry();
      ASSERT_EQ(t.delta_cmd_rad, m.delta_rad);
      ASSERT_EQ(t.fin_force_cmd_n, m.fin_force_n);
      ASSERT_EQ(t.advised_delta_rad, twin.state().advice[kRudder]);
      if (i >= 300) {
        const ChiSquareBand band = NisBand95(r.report.nis_dof);
        inside += r.report.nis >= band.lo && r.report.nis <= band.hi;
        ++counted;
        advice_gap = std::max(advice_gap, std::abs(t.advised_delta_rad - t.delta_cmd_rad));
      }
    }
    const double fraction = static_cast<double>(inside) / counted;
    std::printf(
        "ship controller %s: NIS inside its 95 %% band %.3f of the time; the advice up to "
        "%.1f deg from the rudder\n",
        std::string(kControllerModeNames[static_cast<int>(ship_mode)]).c_str(), fraction,
        advice_gap * kRadToDeg);
    // The tracking status's own threshold (EstimatorTuning::tracking_enter).
    EXPECT_GE(fraction, 0.8);
    EXPECT_EQ(twin.Telemetry().tracking, TrackingStatus::kTracking);
    EXPECT_GT(advice_gap, 2 * kDegToRad);  // the two controllers did disagree
  }
}

// A channel that is not measured keeps the advice as its servo command.
TEST(TwinMeasured, AnUnmeasuredActuatorFollowsTheAdvice) {
  FeedChannels channels;
  channels.fin_force = false;
  Twin twin(MeasuredConfig());
  ShipFeed feed(TruthConfig(), 10, 12, {}, channels);
  for (int i = 0; i < 50; ++i) {
    const Measurement m = feed.Next();
    twin.Measure(m);
    const TelemetrySample t = twin.Telemetry();
    ASSERT_EQ(t.delta_cmd_rad, m.delta_rad);
    ASSERT_EQ(t.fin_force_cmd_n, twin.state().advice[kFin]);
  }
}

// The estimate follows the ship: roll within a fraction of a degree in SS5 beam seas, and the
// telemetry carries the estimate, its spread and the latest measurements.
TEST(TwinMeasured, TheEstimateFollowsTheShip) {
  Twin twin(MeasuredConfig());
  ShipFeed feed(TruthConfig(), 10, 6);
  double sum2 = 0;
  int n = 0;
  for (int i = 0; i < 1200; ++i) {
    const Measurement m = feed.Next();
    twin.Measure(m);
    if (i >= 300) {
      const double e = twin.state().x[kPlant + kPhi] - feed.truth().state().x[kPlant + kPhi];
      sum2 += e * e;
      ++n;
    }
    const TelemetrySample t = twin.Telemetry();
    ASSERT_EQ(t.phi_meas_rad, m.phi_rad);
    ASSERT_EQ(t.psi_meas_rad, m.psi_rad);
    ASSERT_EQ(t.phi_rad, twin.state().estimator->x[kPlant + kPhi]);
  }
  const double rms_deg = std::sqrt(sum2 / n) * kRadToDeg;
  EXPECT_LT(rms_deg, 0.2);
  const TelemetrySample t = twin.Telemetry();
  EXPECT_NE(t.tracking, TrackingStatus::kNone);
  EXPECT_GT(t.sd_phi_rad, 0);
  EXPECT_GT(t.sd_psi_rad, 0);
  EXPECT_GT(t.sd_v_mps, 0);
  EXPECT_GT(t.nis_dof, 0);
  EXPECT_EQ(t.t_s, twin.state().t_s);
  // The shadow (uncontrolled hull on the estimated waves) rolls more: RSR is estimated.
  EXPECT_GT(twin.Metrics().window.rsr_roll_pct, 0);
  // A simulated twin reports none, NaN measurements and its command as advice.
  Twin sim(TruthConfig());
  for (int i = 0; i < 10; ++i) sim.Step();
  const TelemetrySample s = sim.Telemetry();
  EXPECT_EQ(s.tracking, TrackingStatus::kNone);
  EXPECT_TRUE(std::isnan(s.phi_meas_rad) && std::isnan(s.psi_meas_rad));
  EXPECT_EQ(s.advised_delta_rad, s.delta_cmd_rad);
  EXPECT_EQ(s.advised_fin_force_n, s.fin_force_cmd_n);
  EXPECT_EQ(s.nis, 0);
}

TEST(TwinMeasured, TheModelFollowsTheMeasuredSpeed) {
  Twin twin(MeasuredConfig());
  ShipFeed feed(TruthConfig(), 10, 7, {}, {.speed = false});
  Measurement m = feed.Sample();
  for (const auto& [speed, want] : std::vector<std::pair<double, double>>{
           {7.04, 7.0}, {7.06, 7.06}, {7.1, 7.06}, {7.2, 7.2}, {12.0, 10.0}, {1.0, 3.0}}) {
    m.speed_mps = speed;
    twin.Measure(m);
    EXPECT_EQ(twin.config().speed_mps, want) << speed;
    EXPECT_EQ(twin.model().speed_mps(), want) << speed;
    EXPECT_EQ(twin.estimator_model().model, &twin.model());
    m = feed.Next();
  }
}

// A fork into a simulated twin starts from the estimate and runs on its own waves.
TEST(TwinMeasured, ForkSimulatedContinuesFromTheEstimate) {
  Twin twin(MeasuredConfig());
  ShipFeed feed(TruthConfig(), 10, 8);
  Feed(twin, feed, 200);
  const Twin fork = twin.ForkSimulated(77);
  EXPECT_FALSE(fork.measured());
  EXPECT_EQ(fork.config().seed, 77u);
  EXPECT_TRUE(fork.config().feed_from.empty());
  EXPECT_TRUE(fork.state().x.head<kEstStates>() == twin.state().estimator->x);
  EXPECT_TRUE(fork.state().x.segment<5>(kShadow) == fork.state().x.segment<5>(kPlant));
  EXPECT_EQ(fork.state().t_s, twin.state().t_s);
  EXPECT_EQ(fork.state().seq, twin.state().seq);
  EXPECT_EQ(fork.state().position.lat_rad, twin.state().position.lat_rad);
  EXPECT_EQ(fork.state().position.lon_rad, twin.state().position.lon_rad);
  std::mt19937_64 seeded(77);
  std::mt19937_64 rng = fork.state().rng;
  EXPECT_EQ(rng(), seeded());
  // It advances from there, continuously, and two forks with one seed are the same twin.
  Twin a = fork, b = twin.ForkSimulated(77), c = twin.ForkSimulated(78);
  const double phi0 = a.state().x[kPlant + kPhi];
  const double t0 = a.state().t_s;
  a.Step();
  EXPECT_TRUE(a.Step().advanced);
  EXPECT_GT(a.state().t_s, t0);
  EXPECT_LT(a.state().t_s, t0 + 2.0 / a.config().control_hz + 1e-9);
  EXPECT_NEAR(a.state().x[kPlant + kPhi], phi0, 0.01);
  for (int i = 0; i < 2; ++i) b.Step();
  for (int i = 0; i < 500; ++i) {
    a.Step();
    b.Step();
    c.Step();
  }
  EXPECT_EQ(Bytes(a.state()), Bytes(b.state()));
  EXPECT_NE(a.state().x[kPlant + kPhi], c.state().x[kPlant + kPhi]);
  // The measured twin is untouched by forking.
  Twin again(MeasuredConfig());
  ShipFeed feed2(TruthConfig(), 10, 8);
  Feed(again, feed2, 200);
  EXPECT_EQ(Bytes(again.state()), Bytes(twin.state()));
}

// With the sea estimated (the default), a fork's sea is the estimate's: a custom Hs and T1
// whose calibrated wave filter has the estimate's omega0 and K_w,fin (core::InvertSea is exact
// on its chosen branch), and a member's draw of theta moves the fork's sea with it. With
// sea_estimation off the fork keeps the configured sea.
TEST(TwinMeasured, ForkCarriesTheEstimatedSea) {
  TwinConfig truth = TruthConfig();
  truth.sea.sea_state = 6;  // the measured twin's prior stays SS5
  Twin twin(MeasuredConfig());
  ASSERT_TRUE(twin.estimator_model().sea.enabled);
  ShipFeed feed(truth, 10, 8);
  Feed(twin, feed, 3000);
  const SeaReading sea = ReadSea(twin.estimator_model(), twin.state().estimator);
  ASSERT_TRUE(twin.state().estimator->sea_initialised);
  // 300 s of SS6 pulled omega0 and K_w,fin from the SS5 prior's most of the way to the ship's.
  const WaveFilterParams ship = Twin(truth).wave_filter();
  const WaveFilterParams prior = twin.wave_filter();
  std::printf(
      "omega0 prior %.4f estimate %.4f ship %.4f; K_w,fin prior %.0f estimate %.0f ship %.0f\n",
      prior.omega0_rad_s, sea.waves.omega0_rad_s, ship.omega0_rad_s, prior.kw_fin, sea.waves.kw_fin,
      ship.kw_fin);
  EXPECT_LT(std::abs(std::log(sea.waves.omega0_rad_s / ship.omega0_rad_s)),
            0.5 * std::abs(std::log(prior.omega0_rad_s / ship.omega0_rad_s)));
  EXPECT_LT(std::abs(std::log(sea.waves.kw_fin / ship.kw_fin)),
            0.5 * std::abs(std::log(prior.kw_fin / ship.kw_fin)));
  const Twin fork = twin.ForkSimulated(77);
  EXPECT_TRUE(fork.config().sea.custom);
  EXPECT_NEAR(fork.wave_filter().omega0_rad_s, sea.waves.omega0_rad_s,
              1e-9 * sea.waves.omega0_rad_s);
  EXPECT_NEAR(fork.wave_filter().kw_fin, sea.waves.kw_fin, 1e-9 * sea.waves.kw_fin);
  EXPECT_EQ(fork.config().vessel_scale.roll_damping, 1.0);  // roll_mode off
  SeaVector theta = ReportedSea(twin.state().estimator.get()).theta;
  theta[kSeaLnKwFin] += 0.1;
  const Twin moved = twin.ForkSimulated(77, twin.state().estimator->x, theta);
  EXPECT_NEAR(moved.wave_filter().kw_fin / fork.wave_filter().kw_fin, std::exp(0.1), 1e-9);
  TwinConfig off = MeasuredConfig();
  off.sea_estimation.enabled = false;
  Twin plain(off);
  ShipFeed feed2(truth, 10, 8);
  Feed(plain, feed2, 200);
  EXPECT_FALSE(plain.estimator_model().sea.enabled);
  EXPECT_FALSE(plain.ForkSimulated(77).config().sea.custom);
  EXPECT_EQ(plain.ForkSimulated(77).wave_filter().kw_fin, plain.wave_filter().kw_fin);
}

TEST(TwinMeasured, ResetClearsTheEstimateAndTheOrigin) {
  Twin twin(MeasuredConfig());
  ShipFeed feed(TruthConfig(), 10, 9);
  Feed(twin, feed, 50);
  const uint64_t seq = twin.state().seq;
  twin.Reset();
  EXPECT_FALSE(twin.state().estimator->initialised);
  EXPECT_TRUE(std::isnan(twin.time_origin_s()));
  EXPECT_TRUE(std::isnan(twin.state().last_ship_t_s));
  EXPECT_TRUE(std::isnan(twin.state().last->phi_rad));
  EXPECT_EQ(twin.state().t_s, 0.0);
  EXPECT_EQ(twin.state().seq, seq);
  // An earlier ship time is welcome after a reset and sets the new origin.
  ShipFeed earlier(TruthConfig(), 10, 9, {}, {}, 10.0);
  const Measurement m = earlier.Sample();
  EXPECT_TRUE(twin.Measure(m).applied);
  EXPECT_EQ(twin.time_origin_s(), 10.0);
  EXPECT_EQ(twin.state().t_s, 0.0);
}

TEST(TwinMeasured, StaleUntilTheNextItem) {
  Twin twin(MeasuredConfig());
  ShipFeed feed(TruthConfig(), 10, 10);
  Feed(twin, feed, 100);
  EXPECT_NE(twin.Telemetry().tracking, TrackingStatus::kStale);
  const std::string before = Bytes(twin.state());
  twin.SetStale(true);
  EXPECT_EQ(twin.Telemetry().tracking, TrackingStatus::kStale);
  twin.SetStale(true);
  EXPECT_EQ(twin.Telemetry().tracking, TrackingStatus::kStale);
  twin.SetStale(false);
  EXPECT_NE(twin.Telemetry().tracking, TrackingStatus::kStale);
  twin.SetStale(true);
  twin.Measure(feed.Next());
  EXPECT_NE(twin.Telemetry().tracking, TrackingStatus::kStale);
  // A simulated twin is never stale.
  Twin sim(TruthConfig());
  sim.SetStale(true);
  EXPECT_EQ(sim.Telemetry().tracking, TrackingStatus::kNone);
  (void)before;
}

TEST(TwinMeasured, PausedOrSimulatedTwinsApplyNothing) {
  Twin twin(MeasuredConfig());
  ShipFeed feed(TruthConfig(), 10, 11);
  Feed(twin, feed, 10);
  twin.SetPaused(true);
  const std::string before = Bytes(twin.state());
  EXPECT_FALSE(twin.Measure(feed.Next()).applied);
  EXPECT_EQ(Bytes(twin.state()), before);
  twin.SetPaused(false);
  EXPECT_TRUE(twin.Measure(feed.Next()).applied);
  Twin sim(TruthConfig());
  const std::string sim_before = Bytes(sim.state());
  EXPECT_FALSE(sim.Measure(feed.Next()).applied);
  EXPECT_EQ(Bytes(sim.state()), sim_before);
}

TEST(TwinMeasured, SensorsChangeAtRuntime) {
  Twin twin(MeasuredConfig());
  SensorConfig s;
  s.phi_sigma_rad = 0.2 * kDegToRad;
  s.gate_sigma = 8;
  twin.SetSensors(s);
  EXPECT_EQ(twin.config().sensors.phi_sigma_rad, s.phi_sigma_rad);
  EXPECT_EQ(twin.estimator_model().sensors.gate_sigma, 8);
}

// A copy of a measured twin (a fork of the Twin object) is the same twin: fed the same items
// it stays identical, member for member.
TEST(TwinMeasured, ACopyGivesIdenticalResults) {
  Twin twin(MeasuredConfig());
  ShipFeed feed(TruthConfig(), 10, 12);
  Feed(twin, feed, 150);
  Twin copy = twin;
  Twin moved = Twin(twin);
  for (int i = 0; i < 150; ++i) {
    const Measurement m = feed.Next();
    const MeasureResult a = twin.Measure(m), b = copy.Measure(m), c = moved.Measure(m);
    ASSERT_EQ(a.report.nis, b.report.nis);
    ASSERT_EQ(a.report.nis, c.report.nis);
  }
  EXPECT_EQ(Bytes(twin.state()), Bytes(copy.state()));
  EXPECT_EQ(Bytes(twin.state()), Bytes(moved.state()));
  Twin assigned(TruthConfig());
  assigned = copy;
  const Measurement m = feed.Next();
  assigned.Measure(m);
  twin.Measure(m);
  EXPECT_EQ(Bytes(twin.state()), Bytes(assigned.state()));
}

// A restored measured twin continues exactly (FromState keeps the estimator's state).
TEST(TwinMeasured, FromStateContinuesExactly) {
  Twin twin(MeasuredConfig());
  ShipFeed feed(TruthConfig(), 10, 13);
  Feed(twin, feed, 100);
  Twin restored = Twin::FromState(twin.config(), twin.state());
  for (int i = 0; i < 100; ++i) {
    const Measurement m = feed.Next();
    twin.Measure(m);
    restored.Measure(m);
  }
  EXPECT_EQ(Bytes(twin.state()), Bytes(restored.state()));
}

}  // namespace
}  // namespace shiptwin::core
