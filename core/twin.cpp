#include "core/twin.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "core/sea_inversion.h"

namespace shiptwin::core {

Twin::Twin(const TwinConfig& config) : config_(config), model_(config.vessel, config.speed_mps) {
  Rebuild();
  InitState();
}

Twin Twin::FromState(const TwinConfig& config, const TwinState& state) {
  Twin twin(config);
  twin.state_ = state;
  if (!std::isfinite(state.position.lat_rad) || !std::isfinite(state.position.lon_rad)) {
    twin.state_.position = config.position;  // a state file that predates positions
  }
  // A decoded state holds an estimator and latest values whatever the source; a simulated twin
  // never writes them and reads the defaults (what its state file holds), so it keeps neither.
  if (!twin.measured()) {
    twin.state_.estimator.reset();
    twin.state_.last.reset();
  }
  twin.DeriveWaveFilter();  // the filter the state's last tick ran with
  return twin;
}

Twin::Twin(const Twin& other)
    : config_(other.config_),
      model_(other.model_),
      plant_model_(other.plant_model_ ? std::make_unique<ShipModel>(*other.plant_model_) : nullptr),
      zero_dynamics_(other.zero_dynamics_),
      system_(other.system_),
      telemetry_stride_(other.telemetry_stride_),
      rk4_steps_(other.rk4_steps_),
      state_(other.state_) {
  system_.model = plant_model_ ? plant_model_.get() : &model_;
}

Twin& Twin::operator=(const Twin& other) {
  if (this != &other) {
    Twin copy(other);
    *this = std::move(copy);
  }
  return *this;
}

Twin::Twin(Twin&& other) noexcept
    : config_(std::move(other.config_)),
      model_(std::move(other.model_)),
      plant_model_(std::move(other.plant_model_)),
      zero_dynamics_(other.zero_dynamics_),
      system_(other.system_),
      telemetry_stride_(other.telemetry_stride_),
      rk4_steps_(other.rk4_steps_),
      state_(std::move(other.state_)),
      cvode_(std::move(other.cvode_)) {
  system_.model = plant_model_ ? plant_model_.get() : &model_;
}

Twin& Twin::operator=(Twin&& other) noexcept {
  config_ = std::move(other.config_);
  model_ = std::move(other.model_);
  plant_model_ = std::move(other.plant_model_);
  zero_dynamics_ = other.zero_dynamics_;
  system_ = other.system_;
  system_.model = plant_model_ ? plant_model_.get() : &model_;
  telemetry_stride_ = other.telemetry_stride_;
  rk4_steps_ = other.rk4_steps_;
  state_ = std::move(other.state_);
  cvode_ = std::move(other.cvode_);
  return *this;
}

Twin::~Twin() = default;

void Twin::Rebuild() {
  model_ = ShipModel(config_.vessel, config_.speed_mps);
  zero_dynamics_ = ComputeZeroDynamics(model_);
  // Model mismatch: a simulated twin's plant (and shadow) integrate the scaled hull; the
  // controller, zero dynamics, actuator limits and wave calibration keep the nominal model.
  if (config_.source == TwinSource::kSimulated && !IsNominalScale(config_.vessel_scale)) {
    plant_model_ = std::make_unique<ShipModel>(
        ScaledVesselParams(config_.vessel, config_.vessel_scale), config_.speed_mps);
    system_.model = plant_model_.get();
    system_.actuator_gain = Vec2(1.0, plant_model_->FinForcePerRad() / model_.FinForcePerRad());
    system_.wave_gain = Vec2(model_.RudderLiftPerRad() / plant_model_->RudderLiftPerRad(), 1.0);
  } else {
    plant_model_.reset();
    system_.model = &model_;
    system_.actuator_gain = Vec2::Ones();
    system_.wave_gain = Vec2::Ones();
  }
  const ActuatorConfig& a = config_.actuators;
  const double k_fin = model_.FinForcePerRad();
  system_.rudder = {a.rudder_max_rad, a.rudder_rate_rad_s, a.time_constant_s};
  system_.fin = {k_fin * a.fin_max_rad, k_fin * a.fin_rate_rad_s,
                 a.fin_time_constant_given ? a.fin_time_constant_s : a.time_constant_s};
  telemetry_stride_ =
      static_cast<uint64_t>(std::max(1.0, std::round(config_.control_hz / config_.telemetry_hz)));
  const double period = control_period_s();
  rk4_steps_ = std::max(
      1, static_cast<int>(std::ceil(period / config_.integrator_options.rk4_max_step_s - 1e-9)));
}

void Twin::UpdateWaveFilter() {
  state_.wave_filter_psi_rad = state_.x[kPlant + kPsi];
  DeriveWaveFilter();
}

void Twin::DeriveWaveFilter() {
  const SeaConfig& sea = config_.sea;
  const double chi = sea.encounter_mode == EncounterMode::kFollowsHeading
                         ? state_.wave_direction_rad - state_.wave_filter_psi_rad
                         : sea.encounter_angle_rad;
  system_.waves =
      CalibratedWaveFilter({sea.sea_state, sea.custom, sea.hs_m, sea.t1_s}, chi, config_.speed_mps);
  const double wrapped = chi > -kPi && chi <= kPi ? chi : WrapPi(chi);  // exact when in range
  system_.waves.encounter_angle_rad = wrapped == -kPi ? kPi : wrapped;
}

void Twin::InitState() {
  state_ = TwinState{};
  const InitialState& s0 = config_.initial_state;
  Vec5 x0;
  x0 << s0.v_mps, s0.p_rad_s, s0.r_rad_s, s0.phi_rad, s0.psi_rad;
  state_.x.segment<5>(kPlant) = x0;
  state_.x.segment<5>(kShadow) = x0;
  state_.rng.seed(config_.seed);
  state_.metrics.Configure(control_period_s(), config_.metrics_window_s);
  state_.wave_direction_rad = config_.sea.encounter_angle_rad + s0.psi_rad;
  state_.position = config_.position;
  UpdateWaveFilter();
}

namespace {
// Every cache line of [p, p + bytes): a read hint, kept in all cache levels.
void PrefetchRange(const void* p, size_t bytes) {
  const char* c = static_cast<const char*>(p);
  for (size_t off = 0; off < bytes; off += 64) __builtin_prefetch(c + off, 0, 3);
}
}  // namespace

void Twin::PrefetchForStep() const {
  PrefetchRange(&config_, 64);
  PrefetchRange(&config_.controller, sizeof config_.controller);
  PrefetchRange(&config_.integrator, 64);
  PrefetchRange(plant_model_ ? plant_model_.get() : &model_, sizeof(ShipModel));
  if (plant_model_) PrefetchRange(&model_, sizeof(ShipModel));
  PrefetchRange(&zero_dynamics_, sizeof zero_dynamics_);
  PrefetchRange(&system_, sizeof system_);
  const auto* head = reinterpret_cast<const char*>(&state_);
  PrefetchRange(head, static_cast<size_t>(reinterpret_cast<const char*>(&state_.rng) - head));
  PrefetchRange(&state_.metrics, 192);  // its counters and the totals
  PrefetchRange(&state_.position, sizeof state_.position);
  PrefetchRange(&ground_cache_, sizeof ground_cache_);
}

StepResult Twin::Step() {
  StepResult result;
  if (state_.status != TwinStatus::kRunning || measured()) return result;
  result.advanced = true;
  const double dt = control_period_s();
  const Vec5 x = state_.x.segment<5>(kPlant);

  // Control law at the tick, held over it (zero-order hold).
  const ControlOutput out =
      ComputeControl(model_, config_.controller, x, config_.heading_setpoint_rad);
  if (!out.u.allFinite()) {
    Fault("non-finite controller output");
    result.faulted = true;
    return result;
  }
  Vec2 cmd(std::clamp(out.u[kRudder], -system_.rudder.max, system_.rudder.max),
           std::clamp(out.u[kFin], -system_.fin.max, system_.fin.max));
  // Bumpless transfer: slew from the previous command at the actuator rate limits. A tick
  // whose command the slew holds back counts as rate-limited time.
  bool rudder_slewed = false, fin_slewed = false;
  if (state_.bumpless.active) {
    const Vec2 step(system_.rudder.rate * dt, system_.fin.rate * dt);
    const Vec2 lo = state_.bumpless.last_command - step;
    const Vec2 hi = state_.bumpless.last_command + step;
    const Vec2 slewed = cmd.cwiseMax(lo).cwiseMin(hi);
    rudder_slewed = slewed[kRudder] != cmd[kRudder];
    fin_slewed = slewed[kFin] != cmd[kFin];
    if (!rudder_slewed && !fin_slewed) state_.bumpless.active = false;
    cmd = slewed;
  }
  state_.bumpless.last_command = cmd;
  state_.command = cmd;
  state_.last_control = out;
  const bool rudder_limited =
      rudder_slewed || ActuatorRateLimited(cmd[kRudder], state_.x[kActRudder], system_.rudder);
  const bool fin_limited =
      fin_slewed || ActuatorRateLimited(cmd[kFin], state_.x[kActFin], system_.fin);

  // Unit-intensity white noise, one sample per tick and channel: N(0,1)/sqrt(dt) (§5.1).
  const NormalPair n = DrawNormalPair(state_.rng);
  const double scale = 1.0 / std::sqrt(dt);
  state_.noise = Vec2(n.rudder * scale, n.fin * scale);
  if (config_.sea.encounter_mode == EncounterMode::kFollowsHeading) UpdateWaveFilter();
  system_.command = state_.command;
  system_.noise = state_.noise;

  // The last tick's ground velocity after it is this one's before, unless something changed the
  // state or the speed in between: reused only when its inputs are bit-equal.
  const GroundCache& gc = ground_cache_;
  const Vec2 ground_before =
      gc.valid && gc.u_mps == config_.speed_mps && gc.v_mps == x[kV] && gc.psi_rad == x[kPsi]
          ? gc.velocity
          : GroundVelocity(config_.speed_mps, x[kV], x[kPsi]);
  IntegrationStatus status;
  if (config_.integrator == IntegratorKind::kCvode) {
    if (!cvode_) {
      cvode_ = std::make_unique<CvodeIntegrator>(config_.integrator_options.cvode_rtol,
                                                 config_.integrator_options.cvode_atol);
    }
    status = cvode_->Integrate(system_, state_.x, dt);
  } else {
    status = IntegrateRk4(system_, state_.x, dt, rk4_steps_);
  }
  if (!status.ok) {
    Fault(status.error);
    result.faulted = true;
    return result;
  }

  ++state_.tick;
  state_.t_s = static_cast<double>(state_.tick) * dt;
  const TwinVector& xs = state_.x;
  // Dead reckoning: the trapezoid of the ground velocity over the tick.
  const Vec2 ground_after = GroundVelocity(config_.speed_mps, xs[kPlant + kV], xs[kPlant + kPsi]);
  ground_cache_ = {true, config_.speed_mps, xs[kPlant + kV], xs[kPlant + kPsi], ground_after};
  const Vec2 moved = 0.5 * dt * (ground_before + ground_after);
  state_.position = MoveBy(state_.position, moved[0], moved[1]);
  result.sample = {xs[kPlant + kPhi],
                   xs[kPlant + kP],
                   xs[kShadow + kPhi],
                   xs[kShadow + kP],
                   xs[kActRudder],
                   xs[kActFin],
                   WrapPi(xs[kPlant + kPsi] - config_.heading_setpoint_rad),
                   zero_dynamics_.Eta(xs.segment<5>(kPlant)),
                   rudder_limited,
                   fin_limited};
  state_.metrics.Add(result.sample);
  if (state_.tick % telemetry_stride_ == 0) {
    ++state_.seq;
    result.telemetry_due = true;
  }
  return result;
}

EstimatorModel Twin::estimator_model() const {
  EstimatorModel m;
  m.model = &model_;
  m.rudder = system_.rudder;
  m.fin = system_.fin;
  m.waves = system_.waves;
  m.sensors = config_.sensors;
  m.max_step_s = config_.integrator_options.rk4_max_step_s;
  if (measured() && config_.sea_estimation.enabled) {
    m.sea.enabled = true;
    if (config_.sea_estimation.roll_mode) m.sea = RollModeSeaTuning(m.sea);
  }
  return m;
}

namespace {

// Control ticks or telemetry periods completed by time t. A twin time is a difference of ship
// times, exact to a few units in the last place of the ship time: the allowance `tol_s` keeps
// t = k periods in period k.
int64_t Periods(double t_s, double hz, double tol_s) {
  return static_cast<int64_t>(std::floor((t_s + tol_s) * hz));
}

// The latest value of each channel: `into` keeps what `m` does not measure.
void KeepLatest(Measurement& into, const Measurement& m) {
  const auto keep = [](double& to, double from) {
    if (!std::isnan(from)) to = from;
  };
  keep(into.t_s, m.t_s);
  keep(into.phi_rad, m.phi_rad);
  keep(into.p_rad_s, m.p_rad_s);
  keep(into.r_rad_s, m.r_rad_s);
  keep(into.psi_rad, m.psi_rad);
  keep(into.delta_rad, m.delta_rad);
  keep(into.fin_angle_rad, m.fin_angle_rad);
  keep(into.fin_force_n, m.fin_force_n);
  keep(into.speed_mps, m.speed_mps);
}

// A measured twin's servo command: per channel, the latest measured actuator position (the
// ship's own controller moved the actuator there: it is the known input, whatever the twin's
// controller advises), and the controller's advice for a channel never measured (its force and
// the fin-channel wave input cannot be told apart; docs/estimator.md). A measured fin force
// before a measured fin angle.
Vec2 ServoCommand(const Measurement& latest, const Vec2& advice, const ShipModel& model,
                  const ActuatorLimits& rudder, const ActuatorLimits& fin) {
  Vec2 u = advice;
  if (std::isfinite(latest.delta_rad))
    u[kRudder] = std::clamp(latest.delta_rad, -rudder.max, rudder.max);
  double force = latest.fin_force_n;
  if (!std::isfinite(force) && std::isfinite(latest.fin_angle_rad)) {
    force = latest.fin_angle_rad * model.FinForcePerRad();
  }
  if (std::isfinite(force)) u[kFin] = std::clamp(force, -fin.max, fin.max);
  return u;
}

}  // namespace

MeasureResult Twin::Measure(const Measurement& m) {
  MeasureResult result;
  if (!measured() || state_.status != TwinStatus::kRunning || !std::isfinite(m.t_s)) {
    return result;
  }
  // Ordering on the ship's clock, and on the twin's (two ship times can round to one twin time).
  if (!std::isnan(state_.last_ship_t_s)) {
    const double t_twin = m.t_s - state_.time_origin_s;
    if (m.t_s < state_.last_ship_t_s) {
      result.reject = MeasureReject::kOutOfOrder;
      return result;
    }
    if (m.t_s == state_.last_ship_t_s || t_twin <= state_.estimator->t_s) {
      result.reject = MeasureReject::kDuplicate;
      return result;
    }
  }
  result.applied = true;
  const bool first = std::isnan(state_.time_origin_s);
  if (first) state_.time_origin_s = m.t_s;
  const double t = m.t_s - state_.time_origin_s;
  const double t_prev = first ? t : state_.t_s;
  const double dt = t - t_prev;
  const double tol = 1e-9 + 1e-15 * std::abs(state_.time_origin_s);

  // The nominal model at the measured speed.
  bool rebuilt = false;
  if (std::isfinite(m.speed_mps)) {
    const double u = std::clamp(m.speed_mps, kMeasuredSpeedMinMps, kMeasuredSpeedMaxMps);
    if (std::abs(u - config_.speed_mps) > kSpeedRebuildMps) {
      config_.speed_mps = u;
      Rebuild();
      rebuilt = true;
    }
  }
  if (first || rebuilt || config_.sea.encounter_mode == EncounterMode::kFollowsHeading) {
    if (first && std::isfinite(m.psi_rad)) state_.x[kPlant + kPsi] = m.psi_rad;
    if (first) state_.wave_direction_rad = config_.sea.encounter_angle_rad + state_.x[kPsi];
    UpdateWaveFilter();
  }
  const EstimatorModel em = estimator_model();
  const TwinVector before = state_.x;
  // The servo command over the interval: the positions measured up to the previous item (not
  // this item's: the measurement would enter twice, as the input and as the update).
  const Vec2 held = ServoCommand(state_.last, state_.advice, model_, system_.rudder, system_.fin);
  // An applied item ends staleness; the update derives the status again.
  EstimatorState& estimator = state_.estimator.mut();
  if (estimator.status == TrackingStatus::kStale) {
    estimator.status = TrackingStatus::kConverging;
  }
  if (!estimator.initialised) {
    estimator = InitEstimator(em, m, t);
    result.report.reinitialised = true;
  } else {
    result.report = UpdateEstimator(em, estimator, m, t, held);
  }
  KeepLatest(state_.last.mut(), m);
  state_.last_ship_t_s = m.t_s;
  state_.t_s = t;
  const EstVector& est = estimator.x;
  if (!est.allFinite()) {
    Fault("non-finite estimate");
    return result;
  }

  // The shadow: the uncontrolled hull over the same interval, driven by the wave input the
  // filter predicted (its wave states from the previous estimate, no noise). Across a gap too
  // long to predict it restarts from the plant.
  TwinVector next = before;
  if (dt > 0 && dt <= kMaxPredictGapS && !result.report.reinitialised) {
    ClosedLoopSystem sys = system_;
    sys.command = held;
    sys.noise = Vec2::Zero();
    const int steps = std::max(
        1, static_cast<int>(std::ceil(dt / config_.integrator_options.rk4_max_step_s - 1e-9)));
    const IntegrationStatus status = IntegrateRk4(sys, next, dt, steps);
    if (!status.ok) {
      Fault(status.error);
      return result;
    }
  } else {
    next.segment<5>(kShadow) = est.segment<5>(kPlant);
  }
  next.head<kEstStates>() = est;
  state_.x = next;

  // Dead reckoning from the estimate: the trapezoid of the ground velocity over the interval.
  if (dt > 0) {
    const Vec2 moved =
        0.5 * dt *
        (GroundVelocity(config_.speed_mps, before[kPlant + kV], before[kPlant + kPsi]) +
         GroundVelocity(config_.speed_mps, next[kPlant + kV], next[kPlant + kPsi]));
    state_.position = MoveBy(state_.position, moved[0], moved[1]);
  }

  // The controller as an advisor: what it would command from the estimate.
  const Vec5 plant = next.segment<5>(kPlant);
  const ControlOutput out =
      ComputeControl(model_, config_.controller, plant, config_.heading_setpoint_rad);
  if (!out.u.allFinite()) {
    Fault("non-finite controller output");
    return result;
  }
  state_.advice = Vec2(std::clamp(out.u[kRudder], -system_.rudder.max, system_.rudder.max),
                       std::clamp(out.u[kFin], -system_.fin.max, system_.fin.max));
  state_.command = ServoCommand(state_.last, state_.advice, model_, system_.rudder, system_.fin);
  state_.last_control = out;
  state_.noise = Vec2::Zero();

  // The metrics as a simulated twin's: one sample per control tick the interval completed (at
  // most one window's worth across a gap), from the estimate.
  const double hz = config_.control_hz;
  const int64_t ticks_now = Periods(t, hz, tol);
  const int64_t window_ticks = Periods(config_.metrics_window_s, hz, 0) + 1;
  const int64_t samples =
      std::min(ticks_now - (first ? ticks_now : Periods(t_prev, hz, tol)), window_ticks);
  const bool rudder_limited =
      ActuatorRateLimited(state_.advice[kRudder], next[kActRudder], system_.rudder);
  const bool fin_limited = ActuatorRateLimited(state_.advice[kFin], next[kActFin], system_.fin);
  for (int64_t i = 0; i < samples; ++i) {
    state_.metrics.Add({next[kPlant + kPhi], next[kPlant + kP], next[kShadow + kPhi],
                        next[kShadow + kP], next[kActRudder], next[kActFin],
                        WrapPi(next[kPlant + kPsi] - config_.heading_setpoint_rad),
                        zero_dynamics_.Eta(plant), rudder_limited, fin_limited});
  }
  state_.tick = static_cast<uint64_t>(std::max<int64_t>(0, ticks_now));

  if (first || Periods(t, config_.telemetry_hz, tol) > Periods(t_prev, config_.telemetry_hz, tol)) {
    ++state_.seq;
    result.telemetry_due = true;
  }
  return result;
}

void Twin::SetStale(bool stale) {
  if (!measured()) return;
  if (stale) {
    state_.estimator.mut().status = TrackingStatus::kStale;
  } else if (state_.estimator->status == TrackingStatus::kStale) {
    state_.estimator.mut().status = TrackingStatus::kConverging;
  }
}

void Twin::SetSensors(const SensorConfig& sensors) { config_.sensors = sensors; }

Twin Twin::ForkSimulated(uint64_t seed) const {
  return ForkSimulated(seed, state_.x.head<kEstStates>(),
                       ReportedSea(state_.estimator.get()).theta);
}

Twin Twin::ForkSimulated(uint64_t seed, const EstVector& start) const {
  return ForkSimulated(seed, start, ReportedSea(state_.estimator.get()).theta);
}

Twin Twin::ForkSimulated(uint64_t seed, const EstVector& start, const SeaVector& theta) const {
  TwinConfig cfg = config_;
  cfg.source = TwinSource::kSimulated;
  cfg.sensors = SensorConfig{};
  cfg.feed_from.clear();
  cfg.sea_estimation = SeaEstimationConfig{};
  cfg.seed = seed;
  const EstimatorModel m = estimator_model();
  if (measured() && m.sea.enabled && state_.estimator->sea_initialised && theta.allFinite()) {
    const SeaMatrix e = ReportedSea(state_.estimator.get()).P;
    const SeaReading r = ReadSea(m, theta, e.diagonal().cwiseMax(0.0).cwiseSqrt());
    const SeaStatePreset prior = config_.sea.custom
                                     ? SeaStatePreset{config_.sea.hs_m, config_.sea.t1_s}
                                     : SeaStatePresetFor(config_.sea.sea_state);
    const SeaInversion inv =
        InvertSea(r.waves.omega0_rad_s, r.waves.kw_fin, e(kSeaLnOmega0, kSeaLnOmega0),
                  e(kSeaLnKwFin, kSeaLnKwFin), e(kSeaLnOmega0, kSeaLnKwFin),
                  m.waves.encounter_angle_rad, config_.speed_mps, prior.t1_s);
    // A calm prior (Hs 0) has no gains to scale: the fork keeps it.
    if (inv.chosen >= 0 && prior.hs_m > 0) {
      const SeaBranch& b = inv.branches[inv.chosen];
      // The wire's ranges (core/twin_config.h SeaConfig), so the fork's configuration
      // validates (a fork is a twin of its own and may be snapshotted).
      cfg.sea.custom = true;
      cfg.sea.hs_m = std::clamp(b.hs_m, 1e-3, 14.0);
      cfg.sea.t1_s = std::clamp(b.t1_s, 2.0, 20.0);
    }
    if (config_.sea_estimation.roll_mode) {
      cfg.vessel_scale.roll_restoring = std::clamp(r.roll_restoring_scale, 0.5, 2.0);
      cfg.vessel_scale.roll_damping = std::clamp(r.roll_damping_scale, 0.5, 2.0);
    }
  }
  Twin fork(cfg);
  TwinState& s = fork.state_;
  s.x.head<kEstStates>() = start;
  s.x.segment<5>(kShadow) = s.x.segment<5>(kPlant);
  s.t_s = state_.t_s;
  s.tick = static_cast<uint64_t>(std::max<int64_t>(0, Periods(state_.t_s, cfg.control_hz, 1e-9)));
  s.seq = state_.seq;
  s.position = state_.position;
  s.metrics = state_.metrics;
  s.command = state_.advice;
  s.last_control = state_.last_control;
  // The fork's controller takes over from where the ship's actuators are.
  s.bumpless.active = true;
  s.bumpless.last_command = Vec2(s.x[kActRudder], s.x[kActFin]);
  s.wave_direction_rad = state_.wave_direction_rad;
  s.status = state_.status == TwinStatus::kPaused ? TwinStatus::kPaused : TwinStatus::kRunning;
  if (state_.status == TwinStatus::kFaulted) fork.Fault(state_.fault_reason);
  fork.UpdateWaveFilter();
  return fork;
}

void Twin::Reseed(uint64_t seed) {
  config_.seed = seed;
  state_.rng.seed(seed);
}

void Twin::SetHeadingSetpoint(double psi_d_rad) { config_.heading_setpoint_rad = psi_d_rad; }

void Twin::SetSea(const SeaConfig& sea) {
  const bool redirect = sea.encounter_mode == EncounterMode::kFollowsHeading &&
                        (config_.sea.encounter_mode != EncounterMode::kFollowsHeading ||
                         sea.encounter_angle_rad != config_.sea.encounter_angle_rad);
  config_.sea = sea;
  // The given angle holds at the current heading; the waves keep that absolute direction.
  if (redirect) state_.wave_direction_rad = sea.encounter_angle_rad + state_.x[kPlant + kPsi];
  UpdateWaveFilter();
}

void Twin::SetController(const ControllerConfig& controller) {
  config_.controller = controller;
  state_.bumpless.active = true;
  state_.bumpless.last_command = Vec2(state_.x[kActRudder], state_.x[kActFin]);
}

void Twin::SetSpeed(double speed_mps) {
  config_.speed_mps = speed_mps;
  Rebuild();
  UpdateWaveFilter();
}

void Twin::SetTelemetryHz(double hz) {
  config_.telemetry_hz = hz;
  Rebuild();
}

void Twin::SetTimeScale(double time_scale) { config_.time_scale = time_scale; }

void Twin::SetPaused(bool paused) {
  if (state_.status == TwinStatus::kFaulted) return;
  state_.status = paused ? TwinStatus::kPaused : TwinStatus::kRunning;
}

void Twin::Reset() {
  const uint64_t seq = state_.seq;
  InitState();
  state_.seq = seq;
}

void Twin::Fault(const std::string& reason) {
  state_.status = TwinStatus::kFaulted;
  state_.fault_reason = reason;
}

TelemetrySample Twin::Telemetry() const {
  const TwinVector& x = state_.x;
  const Vec5 plant = x.segment<5>(kPlant);
  const Vec2 w = system_.WaveOutput(x);
  const Vec2 s = SlidingVariables(plant, config_.heading_setpoint_rad, config_.controller.vsc,
                                  config_.vessel.variant);
  const MetricsBlock window = state_.metrics.Window();
  TelemetrySample t;
  t.seq = state_.seq;
  t.t_s = state_.t_s;
  t.v_mps = plant[kV];
  t.p_rad_s = plant[kP];
  t.r_rad_s = plant[kR];
  t.phi_rad = plant[kPhi];
  t.psi_rad = plant[kPsi];
  t.psi_d_rad = config_.heading_setpoint_rad;
  t.delta_cmd_rad = state_.command[kRudder];
  t.delta_rad = x[kActRudder];
  t.fin_force_cmd_n = state_.command[kFin];
  t.fin_force_n = x[kActFin];
  t.fin_angle_rad = x[kActFin] / model_.FinForcePerRad();
  t.w_rudder_rad = w[0];
  t.w_fin_n = w[1];
  t.s1 = s[0];
  t.s2 = s[1];
  t.eta = zero_dynamics_.Eta(plant);
  t.phi_shadow_rad = x[kShadow + kPhi];
  t.rsr_roll_pct = window.rsr_roll_pct;
  t.rsr_roll_rate_pct = window.rsr_roll_rate_pct;
  t.rot_rad_s = model_.HeadingRate(plant);
  t.u_mps = config_.speed_mps;
  t.lat_rad = state_.position.lat_rad;
  t.lon_rad = state_.position.lon_rad;
  const Vec2 ground = GroundVelocity(config_.speed_mps, plant[kV], plant[kPsi]);
  t.cog_rad = CourseOverGround(ground);
  t.sog_mps = SpeedOverGround(ground);
  if (measured()) {
    const EstimatorState& e = state_.estimator;
    const EstVector sd = EstimatorStdDev(e);
    t.nis = e.nis;
    t.nis_dof = e.nis_dof;
    t.tracking = e.status;
    t.sd_v_mps = sd[kPlant + kV];
    t.sd_p_rad_s = sd[kPlant + kP];
    t.sd_r_rad_s = sd[kPlant + kR];
    t.sd_phi_rad = sd[kPlant + kPhi];
    t.sd_psi_rad = sd[kPlant + kPsi];
    t.phi_meas_rad = state_.last->phi_rad;
    t.psi_meas_rad = state_.last->psi_rad;
  }
  t.advised_delta_rad = measured() ? state_.advice[kRudder] : state_.command[kRudder];
  t.advised_fin_force_n = measured() ? state_.advice[kFin] : state_.command[kFin];
  t.status = state_.status;
  return t;
}

MetricsReport Twin::Metrics() const {
  return {state_.metrics.SinceReset(), state_.metrics.Window()};
}

const char* ToString(TwinStatus status) {
  switch (status) {
    case TwinStatus::kRunning:
      return "running";
    case TwinStatus::kPaused:
      return "paused";
    case TwinStatus::kFaulted:
      return "faulted";
  }
  return "running";
}

}  // namespace shiptwin::core
