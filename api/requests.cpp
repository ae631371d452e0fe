#include "api/requests.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <utility>

#include "api/config_schema.h"
#include "core/ensemble.h"

namespace shiptwin::api {

using nlohmann::json;

namespace {
constexpr std::string_view kPatchRoute = "PATCH /api/v1/twins/{id}";
}  // namespace

uint64_t TicksInInterval(double interval_s, double control_hz) {
  if (!(interval_s > 0) || !(control_hz > 0) || !std::isfinite(interval_s)) return 0;
  const double x = interval_s * control_hz;
  const double n = std::round(x);
  if (n < 1 || std::abs(x - n) > 1e-9 * std::max(1.0, n)) return 0;
  return static_cast<uint64_t>(n);
}

core::TwinConfig MergeChange(const core::TwinConfig& current, const RuntimeChange& change) {
  core::TwinConfig out = current;
  bool preset = false, custom = false;
  for (const auto& [leaf, value] : change.values) {
    leaf->Set(out, value);
    preset = preset || leaf->row->pointer == "/sea/sea_state";
    custom = custom || leaf->row->pointer == "/sea/hs_m";
  }
  if (preset && !custom) out.sea.custom = false;
  return out;
}

void ApplyChange(core::Twin& twin, const RuntimeChange& change) {
  const core::TwinConfig merged = MergeChange(twin.config(), change);
  // Speed first: the wave filter of the new sea depends on it.
  if (change.speed) twin.SetSpeed(merged.speed_mps);
  if (change.sea) twin.SetSea(merged.sea);
  if (change.heading) twin.SetHeadingSetpoint(merged.heading_setpoint_rad);
  if (change.controller) twin.SetController(merged.controller);
  if (change.seed) twin.Reseed(merged.seed);
}

namespace {

// Lands one validated leaf (named by its twin-configuration row) in the change.
void AssignLeaf(const FieldSpec& row, const json& v, RuntimeChange& c) {
  const std::string_view p = row.pointer;
  c.heading = c.heading || p.starts_with("/heading/");
  c.sea = c.sea || p.starts_with("/sea/");
  c.controller = c.controller || p.starts_with("/controller/");
  c.speed = c.speed || p == "/speed_mps";
  c.seed = c.seed || p == "/seed";
  if (const ConfigLeaf* leaf = FindLeaf(p)) c.values.emplace_back(leaf, v);
}

// hs_m / t1_s both or neither, reported at `at` (the sea object's pointer in the body).
void CheckSeaPair(const json& sea, const std::string& at, ProblemCollector& problems) {
  if (!sea.is_object()) return;
  const bool hs = sea.contains("hs_m"), t1 = sea.contains("t1_s");
  if (hs && !t1) problems.ValueError(JsonPointerAppend(at, "t1_s"), "required together with hs_m");
  if (t1 && !hs) problems.ValueError(JsonPointerAppend(at, "hs_m"), "required together with t1_s");
}

// One sub-body (heading / sea / controller) of the twin-configuration table at `table_ptr`.
void CollectSection(std::string_view table_ptr, const json& body, const std::string& at,
                    ProblemCollector& problems, RuntimeChange& change) {
  ValidateObject(
      TwinConfigFields(), table_ptr, body, at, problems,
      [&](const FieldSpec& row, const json& v, const std::string&) { AssignLeaf(row, v, change); });
}

void CollectRuntimeChange(const json& body, const std::string& at,
                          std::span<const std::string_view> extra_keys, ProblemCollector& problems,
                          RuntimeChange& change) {
  ValidateObject(
      RuntimeChangeFields(), "", body, at, problems,
      [&](const FieldSpec& row, const json& v, const std::string&) { AssignLeaf(row, v, change); },
      extra_keys);
  if (!body.is_object()) return;
  if (auto s = body.find("sea"); s != body.end()) {
    CheckSeaPair(*s, JsonPointerAppend(at, "sea"), problems);
    if (s->is_object() && s->empty()) {
      problems.ValueError(JsonPointerAppend(at, "sea"), "must change at least one field");
    }
  }
  if (auto h = body.find("heading");
      h != body.end() && h->is_object() && !h->contains("setpoint_deg")) {
    problems.ValueError(JsonPointerAppend(JsonPointerAppend(at, "heading"), "setpoint_deg"),
                        "required");
  }
  if (auto c = body.find("controller"); c != body.end() && c->is_object() && c->empty()) {
    problems.ValueError(JsonPointerAppend(at, "controller"), "must change at least one field");
  }
}

Problem WholeBodyTypeError(const json& body, const char* what) {
  ProblemCollector p;
  p.TypeError("", std::string(what) + " must be a JSON object, got " + body.type_name());
  return p.Build();
}

}  // namespace

Result<RuntimeChange> ParseRuntimeChange(const json& body, const core::TwinConfig& current,
                                         const std::string& at,
                                         std::span<const std::string_view> extra_keys) {
  (void)current;  // changes are merged when applied (MergeChange / ApplyChange)
  try {
    ProblemCollector problems;
    RuntimeChange change;
    CollectRuntimeChange(body, at, extra_keys, problems, change);
    if (!problems.empty()) return problems.Build();
    return change;
  } catch (const std::exception& e) {
    return MakeProblem(400, std::string("invalid change: ") + e.what());
  }
}

namespace {
// A PUT body: the rows of one configuration object (`section`), every member optional; `check`
// adds the body's own rules.
template <class Check>
Result<RuntimeChange> ParseSectionBody(const json& body, std::string_view section, const char* what,
                                       Check check) {
  try {
    if (!body.is_object()) return WholeBodyTypeError(body, what);
    ProblemCollector problems;
    RuntimeChange change;
    CollectSection(section, body, "", problems, change);
    check(problems);
    if (!problems.empty()) return problems.Build();
    change.heading = change.heading || section == "/heading";
    change.sea = change.sea || section == "/sea";
    change.controller = change.controller || section == "/controller";
    return change;
  } catch (const std::exception& e) {
    return MakeProblem(400, std::string("invalid ") + (what + 2) + ": " + e.what());
  }
}
}  // namespace

Result<RuntimeChange> ParseHeadingBody(const json& body, const core::TwinConfig&) {
  return ParseSectionBody(body, "/heading", "a heading body", [&](ProblemCollector& problems) {
    if (!body.contains("setpoint_deg")) problems.ValueError("/setpoint_deg", "required");
  });
}

Result<RuntimeChange> ParseSeaBody(const json& body, const core::TwinConfig&) {
  return ParseSectionBody(body, "/sea", "a sea-state body", [&](ProblemCollector& problems) {
    CheckSeaPair(body, "", problems);
    if (body.empty()) {
      problems.ValueError("",
                          "give sea_state, or hs_m and t1_s, and/or encounter_angle_deg, "
                          "encounter_mode");
    }
  });
}

Result<RuntimeChange> ParseControllerBody(const json& body, const core::TwinConfig&) {
  return ParseSectionBody(body, "/controller", "a controller body",
                          [&](ProblemCollector& problems) {
                            if (body.empty())
                              problems.ValueError("", "give mode and/or vsc / baseline gains");
                          });
}

Result<TwinPatch> ParseTwinPatch(const json& body, const core::TwinConfig& current) {
  try {
    if (!body.is_object()) return WholeBodyTypeError(body, "a merge patch");
    ProblemCollector problems;
    TwinPatch patch;
    json present = json::object();
    for (auto it = body.begin(); it != body.end(); ++it) {
      const std::string at = JsonPointerAppend("", it.key());
      const FieldSpec* patchable = FindField(PatchFields(), "/" + it.key());
      const FieldSpec* config_row = FindField(TwinConfigFields(), "/" + it.key());
      if (it->is_null() && patchable != nullptr) {
        problems.ValueError(at, "cannot be removed (null is not allowed for this field)");
      } else if (patchable == nullptr && config_row != nullptr) {
        problems.ValueError(at,
                            config_row->changed_by.empty() || config_row->changed_by == kPatchRoute
                                ? "set at creation only"
                                : "changed through " + std::string(config_row->changed_by));
      } else if (patchable != nullptr && !FieldAppliesTo(*patchable, current.source)) {
        problems.ValueError(at, "only on a " + std::string(patchable->source_only) +
                                    " twin (this twin's source is " +
                                    std::string(SourceWire(current.source)) + ")");
      } else {
        present[it.key()] = *it;
      }
    }
    ValidateObject(PatchFields(), "", present, "", problems,
                   [&](const FieldSpec& row, const json& v, const std::string&) {
                     if (row.pointer == "/name") patch.name = v.get<std::string>();
                     if (row.pointer == "/speed_mps") patch.speed_mps = v.get<double>();
                     if (row.pointer == "/time_scale") patch.time_scale = v.get<double>();
                     if (row.pointer == "/telemetry_hz") patch.telemetry_hz = v.get<double>();
                     if (row.pointer.starts_with("/sensors/")) {
                       if (const ConfigLeaf* leaf = FindLeaf(row.pointer)) {
                         patch.sensors.emplace_back(leaf, v);
                       }
                     }
                   });
    if (patch.telemetry_hz) {
      const double t = *patch.telemetry_hz;
      if (t > current.control_hz) {
        problems.ValueError("/telemetry_hz",
                            "must be at most control_hz (" + json(current.control_hz).dump() + ")");
      } else if (TicksInInterval(1.0 / t, current.control_hz) == 0) {
        problems.ValueError("/telemetry_hz",
                            "must divide control_hz (" + json(current.control_hz).dump() + ")");
      }
    }
    if (!problems.empty()) return problems.Build();
    return patch;
  } catch (const std::exception& e) {
    return MakeProblem(400, std::string("invalid merge patch: ") + e.what());
  }
}

void ApplyPatch(TwinIdentity& identity, core::Twin& twin, const TwinPatch& patch) {
  if (patch.name) {
    identity.name = *patch.name;
    identity.name_given = true;
  }
  if (patch.speed_mps) twin.SetSpeed(*patch.speed_mps);
  if (patch.time_scale) twin.SetTimeScale(*patch.time_scale);
  if (patch.telemetry_hz) twin.SetTelemetryHz(*patch.telemetry_hz);
  if (!patch.sensors.empty()) {
    core::TwinConfig merged = twin.config();
    for (const auto& [leaf, value] : patch.sensors) leaf->Set(merged, value);
    twin.SetSensors(merged.sensors);
  }
}

Result<ForkRequest> ParseForkBody(const json& body, const core::TwinConfig& current) {
  (void)current;
  try {
    if (body.is_null()) return ForkRequest{};  // no body: a plain fork
    if (!body.is_object()) return WholeBodyTypeError(body, "a fork body");
    ProblemCollector problems;
    ForkRequest fork;
    ValidateObject(ForkFields(), "", body, "", problems,
                   [&](const FieldSpec& row, const json& v, const std::string& at) {
                     if (row.pointer == "/id") fork.id = v.get<std::string>();
                     if (row.pointer == "/name") fork.name = v.get<std::string>();
                     if (row.pointer == "/changes") {
                       CollectRuntimeChange(v, at, {}, problems, fork.changes);
                     }
                   });
    if (!problems.empty()) return problems.Build();
    return fork;
  } catch (const std::exception& e) {
    return MakeProblem(400, std::string("invalid fork body: ") + e.what());
  }
}

Result<ForecastRequest> ParseForecastBody(const json& body, const core::TwinConfig& current) {
  try {
    if (!body.is_object()) return WholeBodyTypeError(body, "a forecast body");
    ProblemCollector problems;
    ForecastRequest req;
    std::optional<double> interval;
    std::optional<uint64_t> ensemble;
    ValidateObject(ForecastFields(), "", body, "", problems,
                   [&](const FieldSpec& row, const json& v, const std::string& at) {
                     if (row.pointer == "/horizon_s") req.horizon_s = v.get<double>();
                     if (row.pointer == "/include_trajectory") {
                       req.include_trajectory = v.get<bool>();
                     }
                     if (row.pointer == "/output_interval_s") interval = v.get<double>();
                     if (row.pointer == "/ensemble") {  // an integer in range, maybe 3.0
                       ensemble = v.is_number_float() ? static_cast<uint64_t>(v.get<double>())
                                                      : v.get<uint64_t>();
                     }
                     if (row.pointer == "/changes") {
                       CollectRuntimeChange(v, at, {}, problems, req.changes);
                     }
                   });
    const bool measured = current.source == core::TwinSource::kMeasured;
    req.ensemble = ensemble.value_or(measured ? kMeasuredEnsembleDefault : 1);
    req.ensemble_answer = ensemble.has_value() || measured;
    const double hz = current.control_hz;
    if (req.horizon_s > 0) {
      req.horizon_ticks =
          static_cast<uint64_t>(std::max(1.0, std::ceil(req.horizon_s * hz - 1e-9)));
    }
    if (interval) {
      req.output_stride_ticks = TicksInInterval(*interval, hz);
      if (req.output_stride_ticks == 0) {
        problems.ValueError("/output_interval_s",
                            "must be a whole multiple of the control "
                            "period " +
                                json(1.0 / hz).dump() + " s");
      }
    } else {
      req.output_stride_ticks =
          static_cast<uint64_t>(std::max(1.0, std::round(hz / current.telemetry_hz)));
    }
    if (req.output_stride_ticks > 0) {
      req.output_interval_s = static_cast<double>(req.output_stride_ticks) / hz;
      if (req.include_trajectory &&
          req.horizon_ticks / req.output_stride_ticks > kMaxTrajectoryPoints) {
        problems.ValueError(interval ? "/output_interval_s" : "/horizon_s",
                            "the trajectory would exceed " + std::to_string(kMaxTrajectoryPoints) +
                                " points: choose a longer output_interval_s");
      }
    }
    if (!problems.empty()) return problems.Build();
    return req;
  } catch (const std::exception& e) {
    return MakeProblem(400, std::string("invalid forecast body: ") + e.what());
  }
}

ForecastOutcome RunForecast(const core::Twin& live, const ForecastRequest& request,
                            const std::function<bool()>& keep_going) {
  ForecastOutcome out{live, {}, false, {}};
  core::Twin& twin = out.twin;
  // A paused twin is predicted as if resumed now.
  if (twin.state().status == core::TwinStatus::kPaused) twin.SetPaused(false);
  ApplyChange(twin, request.changes);
  const uint64_t stride = std::max<uint64_t>(1, request.output_stride_ticks);
  if (request.include_trajectory) {
    out.trajectory.reserve(request.horizon_ticks / stride + 1);
    out.trajectory.push_back(twin.Telemetry());
  }
  for (uint64_t i = 1; i <= request.horizon_ticks; ++i) {
    if (keep_going && i % kForecastCheckTicks == 0 && !keep_going()) {
      out.stopped = true;
      break;
    }
    const core::StepResult step = twin.Step();
    if (!step.advanced) break;  // faulted: the prediction ends there
    out.horizon.Add(step.sample);
    if (request.include_trajectory && i % stride == 0) out.trajectory.push_back(twin.Telemetry());
  }
  return out;
}

EnsembleMember PrepareEnsembleMember(const core::Twin& live, const RuntimeChange& changes,
                                     uint64_t k) {
  const uint64_t base = MergeChange(live.config(), changes).seed;
  const uint64_t seed = k == 0 ? base : core::DeriveSeed(base, k);
  RuntimeChange member = changes;
  if (k > 0) {
    static const ConfigLeaf* const seed_leaf = FindLeaf("/seed");
    member.values.emplace_back(seed_leaf, json(seed));
    member.seed = true;
  }
  if (!live.measured()) return {live, std::move(member), seed};
  const uint64_t own = live.config().seed;
  if (k == 0) return {live.ForkSimulated(own), std::move(member), seed};
  const core::EstimatorModel limits = live.estimator_model();
  std::mt19937_64 draw(core::DeriveSeed(seed, 1));
  const core::EstimatorState& estimate = live.state().estimator;
  if (limits.sea.enabled && estimate.sea_initialised) {
    // The state and the sea drawn together (their cross-covariance kept).
    const core::JointVector joint = core::DrawJointEstimate(
        live.state().x.head<core::kEstStates>(), estimate, limits.rudder, limits.fin, draw);
    return {live.ForkSimulated(own, joint.head<core::kEstStates>(), joint.tail<core::kSeaParams>()),
            std::move(member), seed};
  }
  const core::EstVector start = core::DrawEstimate(live.state().x.head<core::kEstStates>(),
                                                   estimate.P, limits.rudder, limits.fin, draw);
  return {live.ForkSimulated(own, start), std::move(member), seed};
}

EnsembleOutcome RunEnsemble(const core::Twin& live, const ForecastRequest& request,
                            const std::function<bool()>& keep_going) {
  EnsembleOutcome out{ForecastOutcome{live, {}, false, {}}, {}, {}, false};
  const uint64_t n = std::max<uint64_t>(1, request.ensemble);
  out.seeds.reserve(n);
  out.members.reserve(n);
  for (uint64_t k = 0; k < n; ++k) {
    EnsembleMember member = PrepareEnsembleMember(live, request.changes, k);
    ForecastRequest one = request;
    one.changes = std::move(member.changes);
    one.include_trajectory = k == 0 && request.include_trajectory;
    ForecastOutcome run = RunForecast(member.start, one, keep_going);
    out.seeds.push_back(member.seed);
    out.members.push_back(core::Summarise(run.horizon, run.twin.control_period_s()));
    const bool stopped = run.stopped;
    if (k == 0) out.plain = std::move(run);
    if (stopped) {
      out.stopped = true;
      break;
    }
  }
  return out;
}

}  // namespace shiptwin::api
