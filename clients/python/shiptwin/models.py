"""Typed results: one dataclass per component schema of the served OpenAPI document that the
client returns. SCHEMAS maps each to its schema name; tests/clients/python/test_openapi.py checks
every field against the served document's `properties` (names and nested schemas), so a field the
server adds or renames fails that test instead of drifting silently.

Members the server sends that a dataclass does not know (a newer server) are kept in `extra`,
never dropped. Objects without a schema of their own here (`config`, `state`, telemetry frames)
stay plain dicts: they follow the server's field lists, which grow with the model.
"""
import dataclasses
import typing
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, TypedDict


def _strip_optional(tp):
    if typing.get_origin(tp) is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def _convert(tp, value):
    tp = _strip_optional(tp)
    if value is None:
        return None
    if dataclasses.is_dataclass(tp) and isinstance(value, dict):
        return from_json(tp, value)
    if typing.get_origin(tp) in (list, List) and isinstance(value, list):
        (item,) = typing.get_args(tp) or (Any,)
        return [_convert(item, v) for v in value]
    return value


def from_json(cls, d: Dict[str, Any]):
    """Builds dataclass `cls` from a JSON object; unknown members go to `extra`."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)} - {"extra"}
    kw = {k: _convert(hints[k], d[k]) for k in names if k in d}
    obj = cls(**kw)
    obj.extra = {k: v for k, v in d.items() if k not in names}
    return obj


class _Model:
    def to_dict(self) -> Dict[str, Any]:
        """The JSON object again (unknown members included)."""
        out = {}
        for f in dataclasses.fields(self):
            if f.name == "extra":
                continue
            v = getattr(self, f.name)
            out[f.name] = _to_plain(v)
        out.update(self.extra)
        return out


def _to_plain(v):
    if isinstance(v, _Model):
        return v.to_dict()
    if isinstance(v, list):
        return [_to_plain(x) for x in v]
    return v


@dataclass
class Limits(_Model):
    rudder_max_deg: Optional[float] = None
    rudder_rate_deg_s: Optional[float] = None
    fin_force_max_n: Optional[float] = None
    fin_force_rate_n_s: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class SeaEffective(_Model):
    encounter_angle_deg: Optional[float] = None
    wave_direction_deg: Optional[float] = None
    hs_m: Optional[float] = None
    t1_s: Optional[float] = None
    omega0_rad_s: Optional[float] = None
    wave_rudder_sigma_deg: Optional[float] = None
    wave_fin_sigma_n: Optional[float] = None
    kw_fin: Optional[float] = None
    kw_rudder: Optional[float] = None
    note: Optional[str] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class SeaBranch(_Model):
    """One wave frequency that meets the ship at the estimated encounter frequency."""
    omega_wave_rad_s: Optional[float] = None
    t1_s: Optional[float] = None
    t1_sd_s: Optional[float] = None
    hs_m: Optional[float] = None
    hs_sd_m: Optional[float] = None
    preset: Optional[int] = None
    in_calibration: Optional[bool] = None
    overtaking: Optional[bool] = None
    beyond_peak: Optional[bool] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class SeaEstimate(_Model):
    """A measured twin's estimated sea (docs/api.md "Sea estimation"): `hs_m`, `t1_s` are the
    chosen branch's (`branches[branch]`, by `branch_rule`)."""
    omega0_rad_s: Optional[float] = None
    omega0_sd_rad_s: Optional[float] = None
    kw_fin: Optional[float] = None
    kw_fin_sd: Optional[float] = None
    wave_fin_sigma_n: Optional[float] = None
    kw_rudder: Optional[float] = None
    kw_rudder_sd: Optional[float] = None
    rudder_observable: Optional[bool] = None
    roll_mode: Optional[Dict[str, Any]] = None
    steady: Optional[Dict[str, Any]] = None
    prior: Optional[Dict[str, Any]] = None
    hs_m: Optional[float] = None
    hs_sd_m: Optional[float] = None
    t1_s: Optional[float] = None
    t1_sd_s: Optional[float] = None
    branch: Optional[int] = None
    branch_rule: Optional[str] = None
    branches: Optional[List[SeaBranch]] = None
    note: Optional[str] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class Estimate(_Model):
    tracking: Optional[str] = None
    nis: Optional[float] = None
    nis_dof: Optional[int] = None
    nis_inside: Optional[float] = None
    updates: Optional[int] = None
    gated: Optional[int] = None
    resets: Optional[int] = None
    origin_s: Optional[float] = None
    clock_offset_s: Optional[float] = None
    last_item_age_s: Optional[float] = None
    sd: Optional[Dict[str, Any]] = None
    sea: Optional[SeaEstimate] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class MetricsBlock(_Model):
    duration_s: Optional[float] = None
    rms_roll_deg: Optional[float] = None
    rms_roll_shadow_deg: Optional[float] = None
    rms_roll_rate_deg_s: Optional[float] = None
    rms_roll_rate_shadow_deg_s: Optional[float] = None
    rsr_roll_pct: Optional[float] = None
    rsr_roll_rate_pct: Optional[float] = None
    heading_error_rms_deg: Optional[float] = None
    rudder_rms_deg: Optional[float] = None
    rudder_max_deg: Optional[float] = None
    rudder_rate_limited_pct: Optional[float] = None
    fin_force_rms_n: Optional[float] = None
    fin_force_max_n: Optional[float] = None
    fin_rate_limited_pct: Optional[float] = None
    eta_max: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class Metrics(_Model):
    since_reset: Optional[MetricsBlock] = None
    window: Optional[MetricsBlock] = None
    twin: Optional[str] = None
    t_s: Optional[float] = None
    metrics_window_s: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class TwinView(_Model):
    id: str = ""
    name: str = ""
    status: str = ""
    fault_reason: Optional[str] = None
    t_s: Optional[float] = None
    seq: int = 0
    config: Dict[str, Any] = field(default_factory=dict)
    state: Optional[Dict[str, Any]] = None
    metrics: Optional[Metrics] = None
    limits: Optional[Limits] = None
    sea_effective: Optional[SeaEffective] = None
    real_time_factor: Optional[float] = None
    tick_lateness_max_s: Optional[float] = None
    estimate: Optional[Estimate] = None
    forked_from: Optional[str] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class EnsembleSpread(_Model):
    mean: Optional[float] = None
    sd: Optional[float] = None
    p10: Optional[float] = None
    p90: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class Ensemble(_Model):
    n: int = 0
    seeds: List[int] = field(default_factory=list)
    # metric name (a MetricsBlock field) -> its statistics over the members, as sent
    metrics: Dict[str, Dict[str, Optional[float]]] = field(default_factory=dict)
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class ForecastResult(_Model):
    twin: Optional[str] = None
    from_t_s: Optional[float] = None
    from_seq: Optional[int] = None
    horizon_s: Optional[float] = None
    t_s: Optional[float] = None
    seq: Optional[int] = None
    status: Optional[str] = None
    fault_reason: Optional[str] = None
    config: Optional[Dict[str, Any]] = None
    metrics: Optional[Metrics] = None
    state: Optional[Dict[str, Any]] = None
    trajectory: Optional[List[Dict[str, Any]]] = None
    horizon: Optional[MetricsBlock] = None
    ensemble: Optional[Ensemble] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class Event(_Model):
    type: str = "event"
    kind: str = ""
    twin: str = ""
    t_s: Optional[float] = None
    seq: int = 0
    details: Optional[Dict[str, Any]] = None
    event_id: Optional[int] = None
    wall_unix_ns: Optional[int] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class MeasurementRejection(_Model):
    index: int = 0
    pointer: str = ""
    reason: str = ""
    detail: str = ""
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class MeasurementAck(_Model):
    accepted: int = 0
    rejected: List[MeasurementRejection] = field(default_factory=list)
    ignored: Optional[int] = None
    t_s: Optional[float] = None
    tracking: Optional[str] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class Version(_Model):
    version: str = ""
    api_version: str = ""
    schema_version: str = ""
    build: Optional[Dict[str, Any]] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class SeaStatePreset(_Model):
    sea_state: int = 0
    hs_m: float = 0.0
    t1_s: float = 0.0
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class NmeaInfo(_Model):
    tcp: Optional[Dict[str, Any]] = None
    default_hz: Optional[float] = None
    min_hz: Optional[float] = None
    max_hz: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class Job(_Model):
    """A background job (POST /twins/{id}/polar): status, progress, and `result` once done (the
    PolarResult dict: cells heading-major, each with mean and se per metric)."""
    id: str = ""
    kind: str = ""
    twin: str = ""
    status: str = ""
    from_t_s: Optional[float] = None
    from_seq: Optional[int] = None
    request: Optional[Dict[str, Any]] = None
    progress: Optional[Dict[str, Any]] = None
    elapsed_s: Optional[float] = None
    error: Optional[str] = None
    result: Optional[Dict[str, Any]] = None
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def finished(self) -> bool:
        return self.status in ("done", "failed", "cancelled")


# dataclass -> the component schema of the served OpenAPI document it mirrors.
SCHEMAS = {
    Job: "Job",
    TwinView: "TwinView",
    Limits: "Limits",
    SeaEffective: "SeaEffective",
    Estimate: "Estimate",
    SeaEstimate: "SeaEstimate",
    SeaBranch: "SeaBranch",
    Metrics: "Metrics",
    MetricsBlock: "MetricsBlock",
    ForecastResult: "ForecastResult",
    Ensemble: "Ensemble",
    EnsembleSpread: "EnsembleSpread",
    Event: "Event",
    MeasurementAck: "MeasurementAck",
    MeasurementRejection: "MeasurementRejection",
    Version: "Version",
    SeaStatePreset: "SeaStatePreset",
    NmeaInfo: "NmeaInfo",
}


# Stream messages stay dicts (as the server sends them); these TypedDicts name their members for
# type checkers and are checked against the served document like the dataclasses above
# (MESSAGE_SCHEMAS). TelemetryFrame is also the row type of Twin.telemetry().


class TelemetryFrame(TypedDict, total=False):
    type: str
    twin: str
    seq: int
    t_s: Optional[float]
    advised_delta_deg: Optional[float]
    advised_fin_force_n: Optional[float]
    cog_deg: Optional[float]
    delta_cmd_deg: Optional[float]
    delta_deg: Optional[float]
    eta: Optional[float]
    fin_angle_deg: Optional[float]
    fin_force_cmd_n: Optional[float]
    fin_force_n: Optional[float]
    lat_deg: Optional[float]
    lon_deg: Optional[float]
    nis: Optional[float]
    nis_dof: int
    p_deg_s: Optional[float]
    phi_deg: Optional[float]
    phi_meas_deg: Optional[float]
    phi_shadow_deg: Optional[float]
    psi_d_deg: Optional[float]
    psi_deg: Optional[float]
    psi_meas_deg: Optional[float]
    r_deg_s: Optional[float]
    rot_deg_s: Optional[float]
    rsr_roll_pct: Optional[float]
    rsr_roll_rate_pct: Optional[float]
    s1: Optional[float]
    s2: Optional[float]
    sd_p_deg_s: Optional[float]
    sd_phi_deg: Optional[float]
    sd_psi_deg: Optional[float]
    sd_r_deg_s: Optional[float]
    sd_v_mps: Optional[float]
    sog_mps: Optional[float]
    status: str
    tick_wall_unix_ns: int
    tracking: str
    u_mps: Optional[float]
    v_mps: Optional[float]
    w_fin_n: Optional[float]
    w_rudder_deg: Optional[float]


class HelloMessage(TypedDict, total=False):
    schema_version: str
    server_time_unix_ns: int
    twin: Dict[str, Any]
    type: str


class GapMessage(TypedDict, total=False):
    from_seq: int
    to_seq: int
    twin: str
    type: str


class ErrorMessage(TypedDict, total=False):
    problem: Dict[str, Any]
    type: str


class PongMessage(TypedDict, total=False):
    server_time_unix_ns: int
    type: str


class MeasureAckMessage(TypedDict, total=False):
    accepted: int
    ignored: int
    rejected: List[Any]
    t_s: Optional[float]
    tracking: str
    type: str


class JobMessage(TypedDict, total=False):
    job: str
    kind: str
    progress: Dict[str, Any]
    status: str
    twin: str
    type: str


# TypedDict -> the component schema of the served OpenAPI document it mirrors.
MESSAGE_SCHEMAS = {
    JobMessage: "JobMessage",
    TelemetryFrame: "TelemetryFrame",
    HelloMessage: "HelloMessage",
    GapMessage: "GapMessage",
    ErrorMessage: "ErrorMessage",
    PongMessage: "PongMessage",
    MeasureAckMessage: "MeasureAckMessage",
}
