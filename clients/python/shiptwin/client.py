"""REST client: Client (the server) and Twin (one twin), on the standard library's http.client."""
import http.client
import json
import time
import urllib.parse
from typing import Any, Callable, Dict, Iterable, Iterator, List, Optional, Union

from .errors import ApiError
from .models import (Event, ForecastResult, Job, MeasurementAck, Metrics, NmeaInfo,
                     SeaStatePreset, TwinView, Version, from_json)
from .stream import AsyncStream, Stream

API = "/api/v1"


class TelemetryRows(list):
    """Telemetry frames (dicts, oldest first) with `as_dataframe()` when pandas is installed."""

    def as_dataframe(self):
        try:
            import pandas
        except ImportError as e:  # pandas is optional (Debian: python3-pandas)
            raise ImportError("as_dataframe() needs pandas (apt-get install python3-pandas)") from e
        return pandas.DataFrame.from_records(list(self))


class Client:
    """A shiptwin server. `api_key` is the write key (`--api-key`, it also reads); `read_key`
    (`--read-key`) is used for reads when given. Every non-2xx answer raises ApiError.

    retries: how many times an answer 429 or 503 that carries Retry-After (a limit: forecasts in
    flight, the rate limit, a restore in progress) is tried again after waiting what it says (at
    most max_retry_wait_s each time); 0, the default, raises at once. The server refuses those
    before acting, so a retry never applies a change twice."""

    def __init__(self, base_url: str = "http://localhost:8080", api_key: Optional[str] = None,
                 read_key: Optional[str] = None, timeout: float = 30.0,
                 user_agent: str = "shiptwin-python/0.1.0", retries: int = 0,
                 max_retry_wait_s: float = 30.0):
        self.base_url = base_url.rstrip("/")
        u = urllib.parse.urlsplit(self.base_url)
        if u.scheme not in ("http", "https") or not u.hostname:
            raise ValueError(f"base_url must be http(s)://host[:port], not {base_url!r}")
        self._scheme, self._host, self._port = u.scheme, u.hostname, u.port
        self._prefix = u.path
        self.api_key = api_key
        self.read_key = read_key
        self.timeout = timeout
        self.user_agent = user_agent
        self.retries = retries
        self.max_retry_wait_s = max_retry_wait_s

    def __repr__(self):
        return f"Client({self.base_url!r})"

    # -- transport -------------------------------------------------------------------------
    def _auth_headers(self, write: bool) -> Dict[str, str]:
        # A client holding only the read key sends it on a change too: the server's 403
        # (insufficient_scope) says more than a 401 for a missing key would.
        key = (self.api_key or self.read_key) if write else (self.read_key or self.api_key)
        return {"Authorization": f"Bearer {key}"} if key else {}

    def request(self, method: str, path: str, *, query: Optional[Dict[str, Any]] = None,
                json_body: Any = None, body: Union[bytes, str, None] = None,
                content_type: Optional[str] = None, accept: Optional[str] = None,
                headers: Optional[Dict[str, str]] = None):
        """-> (status, headers with lower-case names, body bytes); raises ApiError on >= 400."""
        attempt = 0
        while True:
            try:
                return self._request_once(method, path, query=query, json_body=json_body,
                                          body=body, content_type=content_type, accept=accept,
                                          headers=headers)
            except ApiError as e:
                if (e.status not in (429, 503) or e.retry_after is None
                        or attempt >= self.retries):
                    raise
                attempt += 1
                time.sleep(min(max(e.retry_after, 0.0), self.max_retry_wait_s))

    def _request_once(self, method, path, *, query, json_body, body, content_type, accept,
                      headers):
        q = {k: v for k, v in (query or {}).items() if v is not None}
        url = self._prefix + path + ("?" + urllib.parse.urlencode(q) if q else "")
        h = {"User-Agent": self.user_agent}
        h.update(self._auth_headers(write=method not in ("GET", "HEAD")))
        if json_body is not None:
            body = json.dumps(json_body)
            content_type = content_type or "application/json"
        if isinstance(body, str):
            body = body.encode("utf-8")
        if content_type:
            h["Content-Type"] = content_type
        if accept:
            h["Accept"] = accept
        h.update(headers or {})
        cls = http.client.HTTPSConnection if self._scheme == "https" else http.client.HTTPConnection
        conn = cls(self._host, self._port, timeout=self.timeout)
        try:
            conn.request(method, url, body=body, headers=h)
            r = conn.getresponse()
            data = r.read()
            hdrs = {k.lower(): v for k, v in r.getheaders()}
        finally:
            conn.close()
        if r.status >= 400:
            raise ApiError.from_answer(r.status, r.reason, hdrs, data, method,
                                       self.base_url + path)
        return r.status, hdrs, data

    def _json(self, method, path, **kw):
        _, _, data = self.request(method, path, **kw)
        return json.loads(data) if data.strip() else None

    # -- twins -----------------------------------------------------------------------------
    def twin(self, twin_id: str) -> "Twin":
        """A handle on twin `twin_id` (no request is made)."""
        return Twin(self, twin_id)

    def create_twin(self, config: Optional[Dict[str, Any]] = None, *, id: Optional[str] = None,
                    **fields) -> "Twin":
        """POST /twins (createTwin): config and/or keyword fields (`sea=`, `controller=`,
        `seed=`, ...); `id=` asks for that id (409 when taken)."""
        body = dict(config or {}, **fields)
        if id is not None:
            body["id"] = id
        view = from_json(TwinView, self._json("POST", f"{API}/twins", json_body=body))
        return Twin(self, view.id, view)

    def put_twin(self, twin_id: str, config: Optional[Dict[str, Any]] = None, **fields) -> "Twin":
        """PUT /twins/{id} (putTwin): creates it, or answers the twin when it exists with the same
        configuration (another one is ApiError 409)."""
        body = dict(config or {}, **fields)
        view = from_json(TwinView, self._json("PUT", f"{API}/twins/{_q(twin_id)}", json_body=body))
        return Twin(self, view.id, view)

    def get_twin(self, twin_id: str) -> TwinView:
        """GET /twins/{id} (getTwin)."""
        return from_json(TwinView, self._json("GET", f"{API}/twins/{_q(twin_id)}"))

    def list_twins(self, limit: Optional[int] = None) -> List[TwinView]:
        """GET /twins (listTwins), every page (limit: the page size)."""
        return list(self.iter_twins(limit))

    def iter_twins(self, limit: Optional[int] = None) -> Iterator[TwinView]:
        cursor = None
        while True:
            page = self._json("GET", f"{API}/twins", query={"limit": limit, "cursor": cursor})
            for item in page["items"]:
                yield from_json(TwinView, item)
            cursor = page.get("next_cursor")
            if not cursor:
                return

    def twins(self, limit: Optional[int] = None) -> List["Twin"]:
        """Every twin as a Twin object."""
        return [Twin(self, v.id, v) for v in self.iter_twins(limit)]

    # -- meta ------------------------------------------------------------------------------
    def version(self) -> Version:
        """GET /version (getVersion)."""
        return from_json(Version, self._json("GET", f"{API}/version"))

    def sea_states(self) -> List[SeaStatePreset]:
        """GET /sea-states (getSeaStates): the presets `sea.sea_state` names."""
        return [from_json(SeaStatePreset, x)
                for x in self._json("GET", f"{API}/sea-states")["items"]]

    def nmea_info(self) -> NmeaInfo:
        """GET /nmea (getNmeaInfo): the --nmea-port TCP source and the HTTP stream's rates."""
        return from_json(NmeaInfo, self._json("GET", f"{API}/nmea"))

    def openapi(self) -> Dict[str, Any]:
        """GET /openapi.json (getOpenApi): the served OpenAPI 3 document."""
        return self._json("GET", f"{API}/openapi.json")

    def livez(self) -> bool:
        """GET /livez: True when the process answers 200."""
        self.request("GET", "/livez")
        return True

    def readyz(self) -> bool:
        """GET /readyz: True when ready, False on 503 (restoring, draining, snapshots failing)."""
        try:
            self.request("GET", "/readyz")
            return True
        except ApiError as e:
            if e.status == 503:
                return False
            raise

    def prometheus_metrics(self) -> str:
        """GET /metrics (getPrometheusMetrics): the Prometheus text."""
        return self.request("GET", "/metrics")[2].decode("utf-8")

    # -- jobs ------------------------------------------------------------------------------
    def get_job(self, job_id: str) -> Job:
        """GET /jobs/{job} (getJob): status, progress and, once done, the result."""
        return from_json(Job, self._json("GET", f"{API}/jobs/{_q(job_id)}"))

    def list_jobs(self) -> List[Job]:
        """GET /jobs (listJobs): queued, running and recently finished jobs, newest first."""
        return [from_json(Job, j) for j in self._json("GET", f"{API}/jobs")["items"]]

    def cancel_job(self, job_id: str) -> Optional[Job]:
        """DELETE /jobs/{job} (deleteJob): cancels a queued or running job (its view, status
        cancelled) or forgets a finished one (None)."""
        data = self._json("DELETE", f"{API}/jobs/{_q(job_id)}")
        return from_json(Job, data) if data else None

    def wait_job(self, job_id: str, timeout_s: float = 300.0, poll_s: float = 0.5,
                 on_progress: Optional[Callable[[Job], Any]] = None) -> Job:
        """Polls GET /jobs/{job} until the job has finished (done, failed or cancelled), calling
        `on_progress(job)` each time its progress changed (the last call sees it finished);
        raises TimeoutError after `timeout_s` (the job keeps running: cancel_job stops it)."""
        deadline = time.monotonic() + timeout_s
        seen = None
        while True:
            job = self.get_job(job_id)
            mark = (job.status, (job.progress or {}).get("cells_done"))
            if on_progress is not None and mark != seen:
                on_progress(job)
            seen = mark
            if job.finished:
                return job
            if time.monotonic() >= deadline:
                raise TimeoutError(f"job {job_id} still {job.status} after {timeout_s} s")
            time.sleep(poll_s)

    # -- streams ---------------------------------------------------------------------------
    def fleet_stream(self, twins: Iterable[str] = (), **kw) -> Stream:
        """GET /stream (streamFleet), synchronous: subscribes to `twins` (Twin objects or ids) and
        yields their messages; reconnects, re-subscribes and resumes each twin by since_seq.
        Keywords: hz, binary, since_seq, types, reconnect, max_reconnects (see AsyncStream)."""
        return Stream(self, f"{API}/stream", twins=[_id(t) for t in twins], **kw)

    def afleet_stream(self, twins: Iterable[str] = (), **kw) -> AsyncStream:
        """The async form of fleet_stream: `async for msg in client.afleet_stream([...])`."""
        return AsyncStream(self, f"{API}/stream", twins=[_id(t) for t in twins], **kw)


class Twin:
    """One twin: its id, the last view the server answered (`view`), and its operations. Every
    operation that answers a twin view updates `view` and returns it."""

    def __init__(self, client: Client, twin_id: str, view: Optional[TwinView] = None):
        self.client = client
        self.id = twin_id
        self.view = view
        self._p = f"{API}/twins/{_q(twin_id)}"

    def __repr__(self):
        status = f" {self.view.status}" if self.view else ""
        return f"<Twin {self.id}{status}>"

    def _view(self, method, path="", **kw) -> TwinView:
        self.view = from_json(TwinView, self.client._json(method, self._p + path, **kw))
        return self.view

    # -- the twin itself -------------------------------------------------------------------
    def get(self) -> TwinView:
        """GET /twins/{id} (getTwin)."""
        return self._view("GET")

    def put(self, config: Optional[Dict[str, Any]] = None, **fields) -> TwinView:
        """PUT /twins/{id} (putTwin)."""
        return self._view("PUT", json_body=dict(config or {}, **fields))

    def patch(self, changes: Optional[Dict[str, Any]] = None, **fields) -> TwinView:
        """PATCH /twins/{id} (patchTwin), a merge patch: name, speed_mps, time_scale,
        telemetry_hz, sensors (measured twins)."""
        return self._view("PATCH", json_body=dict(changes or {}, **fields),
                          content_type="application/merge-patch+json")

    def delete(self) -> None:
        """DELETE /twins/{id} (deleteTwin)."""
        self.client.request("DELETE", self._p)

    def exists(self) -> bool:
        try:
            self.get()
            return True
        except ApiError as e:
            if e.status == 404:
                return False
            raise

    # -- control ---------------------------------------------------------------------------
    def set_heading(self, setpoint_deg: float) -> TwinView:
        """PUT /twins/{id}/heading (setHeading)."""
        return self._view("PUT", "/heading", json_body={"setpoint_deg": setpoint_deg})

    def set_sea_state(self, sea_state: Optional[int] = None, **fields) -> TwinView:
        """PUT /twins/{id}/sea-state (setSeaState): a preset `sea_state` or `hs_m` and `t1_s`,
        optional `encounter_angle_deg`, `encounter_mode`."""
        body = dict(fields)
        if sea_state is not None:
            body["sea_state"] = sea_state
        return self._view("PUT", "/sea-state", json_body=body)

    def set_controller(self, mode: Optional[str] = None, **fields) -> TwinView:
        """PUT /twins/{id}/controller (setController): `mode` (vsc, baseline, off), `vsc=`,
        `baseline=` gains."""
        body = dict(fields)
        if mode is not None:
            body["mode"] = mode
        return self._view("PUT", "/controller", json_body=body)

    def pause(self) -> TwinView:
        """POST /twins/{id}/pause (pauseTwin)."""
        return self._view("POST", "/pause")

    def resume(self) -> TwinView:
        """POST /twins/{id}/resume (resumeTwin)."""
        return self._view("POST", "/resume")

    def reset(self) -> TwinView:
        """POST /twins/{id}/reset (resetTwin): t = 0, same seed, seq keeps counting."""
        return self._view("POST", "/reset")

    def fork(self, id: Optional[str] = None, name: Optional[str] = None,
             changes: Optional[Dict[str, Any]] = None) -> "Twin":
        """POST /twins/{id}/fork (forkTwin): a new twin continuing from this one's exact state."""
        body = {k: v for k, v in (("id", id), ("name", name), ("changes", changes)) if v is not None}
        view = from_json(TwinView, self.client._json("POST", self._p + "/fork", json_body=body))
        return Twin(self.client, view.id, view)

    def forecast(self, horizon_s: float, changes: Optional[Dict[str, Any]] = None,
                 include_trajectory: Optional[bool] = None,
                 output_interval_s: Optional[float] = None,
                 ensemble: Optional[int] = None) -> ForecastResult:
        """POST /twins/{id}/forecast (forecastTwin): runs a copy `horizon_s` ahead (the twin is
        untouched); `ensemble` members add the result's `ensemble` statistics and `horizon`
        block (a measured twin: 20 by default). A 429 (forecasts in flight) is ApiError with
        retry_after."""
        body: Dict[str, Any] = {"horizon_s": horizon_s}
        for k, v in (("changes", changes), ("include_trajectory", include_trajectory),
                     ("output_interval_s", output_interval_s), ("ensemble", ensemble)):
            if v is not None:
                body[k] = v
        return from_json(ForecastResult, self.client._json("POST", self._p + "/forecast",
                                                           json_body=body))

    def polar(self, headings_deg: Optional[List[float]] = None, *,
              heading_step_deg: Optional[float] = None, speeds_mps: Optional[List[float]] = None,
              horizon_s: Optional[float] = None, seeds: Optional[int] = None,
              controller: Optional[str] = None, criteria: Optional[Dict[str, float]] = None,
              wait: bool = False, timeout_s: float = 300.0,
              on_progress: Optional[Callable[[Job], Any]] = None) -> Job:
        """POST /twins/{id}/polar (startPolar): a roll-polar job over courses x speeds from the
        twin's state now (criteria: the limits a cell must keep, at least one; the server has no
        default); returns the queued Job (202), or with wait=True (or an on_progress callback)
        the finished one (Client.wait_job). A 429 (--max-jobs) is ApiError with retry_after."""
        body: Dict[str, Any] = {}
        for k, v in (("headings_deg", headings_deg), ("heading_step_deg", heading_step_deg),
                     ("speeds_mps", speeds_mps), ("horizon_s", horizon_s), ("seeds", seeds),
                     ("controller", controller), ("criteria", criteria)):
            if v is not None:
                body[k] = v
        job = from_json(Job, self.client._json("POST", self._p + "/polar", json_body=body))
        if wait or on_progress is not None:
            return self.client.wait_job(job.id, timeout_s=timeout_s, on_progress=on_progress)
        return job

    # -- reads -----------------------------------------------------------------------------
    def telemetry(self, last_s: Optional[float] = None, limit: Optional[int] = None,
                  max_frames: Optional[int] = None) -> TelemetryRows:
        """GET /twins/{id}/telemetry (getTelemetry) as rows (dicts), every page of the window
        (or at most max_frames); `.as_dataframe()` with pandas."""
        rows = TelemetryRows()
        cursor = None
        while True:
            q = {"limit": limit, "cursor": cursor}
            if cursor is None:
                q["last_s"] = last_s
            page = self.client._json("GET", self._p + "/telemetry", query=q)
            rows.extend(page["items"])
            cursor = page.get("next_cursor")
            if not cursor or (max_frames is not None and len(rows) >= max_frames):
                break
        if max_frames is not None:
            del rows[max_frames:]
        return rows

    def telemetry_csv(self, last_s: Optional[float] = None, limit: Optional[int] = None,
                      cursor: Optional[str] = None) -> str:
        """One page of telemetry as CSV text (the header row names the fields)."""
        return self.client.request("GET", self._p + "/telemetry",
                                   query={"last_s": last_s, "format": "csv", "limit": limit,
                                          "cursor": cursor})[2].decode("utf-8")

    def events(self) -> List[Event]:
        """GET /twins/{id}/events (getEvents): the last 1000, oldest first."""
        return [from_json(Event, e)
                for e in self.client._json("GET", self._p + "/events")["items"]]

    def metrics(self) -> Metrics:
        """GET /twins/{id}/metrics (getTwinMetrics): since_reset and window blocks."""
        return from_json(Metrics, self.client._json("GET", self._p + "/metrics"))

    # -- measured twins --------------------------------------------------------------------
    def send_measurements(self, items: Optional[List[Dict[str, Any]]] = None, *,
                          csv: Optional[str] = None, nmea: Union[str, List[str], None] = None
                          ) -> MeasurementAck:
        """POST /twins/{id}/measurements (postMeasurements), exactly one of: `items` (JSON: dicts
        with `t_s` and any channels), `csv` (text with a header row of channel names), `nmea`
        (NMEA 0183 lines, a string or a list; one sample stamped on arrival). Each item is
        applied or rejected on its own: see the answer's `rejected`."""
        if sum(x is not None for x in (items, csv, nmea)) != 1:
            raise ValueError("give exactly one of items, csv, nmea")
        if items is not None:
            kw = {"json_body": {"items": list(items)}}
        elif csv is not None:
            kw = {"body": csv, "content_type": "text/csv"}
        else:
            text = nmea if isinstance(nmea, str) else "".join(l.rstrip("\r\n") + "\r\n" for l in nmea)
            kw = {"body": text, "content_type": "text/plain"}
        return from_json(MeasurementAck, self.client._json("POST", self._p + "/measurements", **kw))

    # -- streams ---------------------------------------------------------------------------
    def stream(self, **kw) -> Stream:
        """GET /twins/{id}/stream (streamTwin), synchronous iterator of messages; reconnects and
        resumes by since_seq. Keywords: hz, binary (shiptwin.bin.v1), since_seq, types (e.g.
        {"telemetry"}), reconnect, max_reconnects, write (send the write key: the measure op)."""
        return Stream(self.client, self._p + "/stream", **kw)

    def astream(self, **kw) -> AsyncStream:
        """The async form of stream(): `async for msg in twin.astream(): ...`."""
        return AsyncStream(self.client, self._p + "/stream", **kw)

    def nmea(self, hz: Optional[float] = None, max_lines: Optional[int] = None,
             timeout: Optional[float] = None) -> Iterator[str]:
        """GET /twins/{id}/nmea (streamTwinNmea): NMEA 0183 sentences as they come (str without
        CR LF), until max_lines, the twin's deletion, or `timeout` s of wall time."""
        c = self.client
        cls = http.client.HTTPSConnection if c._scheme == "https" else http.client.HTTPConnection
        conn = cls(c._host, c._port, timeout=c.timeout)
        q = "?" + urllib.parse.urlencode({"hz": hz}) if hz is not None else ""
        try:
            conn.request("GET", c._prefix + self._p + "/nmea" + q, headers=c._auth_headers(False))
            r = conn.getresponse()
            if r.status >= 400:
                raise ApiError.from_answer(r.status, r.reason, {k.lower(): v for k, v in
                                           r.getheaders()}, r.read(), "GET", c.base_url + self._p + "/nmea")
            deadline = None if timeout is None else time.monotonic() + timeout
            n = 0
            while max_lines is None or n < max_lines:
                if deadline is not None and time.monotonic() >= deadline:
                    return
                line = r.readline()
                if not line:
                    return
                n += 1
                yield line.decode("ascii", "replace").rstrip("\r\n")
        finally:
            conn.close()


def _q(twin_id: str) -> str:
    return urllib.parse.quote(twin_id, safe="")


def _id(t) -> str:
    return t.id if isinstance(t, Twin) else str(t)
