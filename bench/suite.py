#!/usr/bin/python3
"""The shiptwin benchmark suite (docs/performance.md). Run it through scripts/bench.sh, which builds Release,
raises `ulimit -n` and calls this with --build. Python standard library only (/usr/bin/python3).

Sections (each prints its figures; all of them go to one JSON file):
  core      core_bench (Google Benchmark, JSON): ns per RHS evaluation, us per control tick (RK4,
            CVODE, a 10,000-twin fleet), simulated s per CPU s, frame / view / snapshot costs
  paper     `shiptwin-sim paper --seeds 20 --json` wall time (and CPU time)
  capacity  N twins at 50 Hz for --seconds at rising N, no subscribers: every twin's real-time
            factor (simulated-time gain / wall time over the window) and p99 tick lateness
            (the server's histogram, window delta); CPU and RSS per twin
  subs      the same with one 10 Hz WebSocket subscriber per twin (per-twin streams, one socket
            each, by shiptwin-loadgen); frames/s, gaps, tick -> client latency
  memory    RSS per twin with --history-s 0 (no telemetry history), and history per twin
  fanout    frames/s delivered to 1, 100 and 1,000 WebSocket clients (fleet streams all
            subscribing the same twins, so each frame is serialised once and sent K times), and
            to 1,000 clients with the binary subprotocol shiptwin.bin.v1 (bytes per frame)
  rest      `hey -z S -c 50 -q 200` (10,000 req/s offered, open loop) on GET /twins/{id} and
            PUT /twins/{id}/heading while 1,000 twins run: achieved rate, p99
  startup   exec -> /readyz 200; restore of 1,000 and 10,000 twins from --state-dir
Every server runs on 127.0.0.1 on a free port, every wait has a bound, every server is stopped.
"""
import argparse
import http.client
import json
import os
import re
import resource
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402
from benchlib import loadavg, log, proc_cpu_s, proc_rss_kib  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HISTORY_RECORD_BYTES = 320  # server/history_ring.h: TelemetrySample + wall time
HISTORY_CHUNK_RECORDS = 256
TARGETS = {
    "capacity_no_subscribers": 10000,
    "capacity_with_subscribers": 2000,
    "paper_wall_s": 2.0,
    "rss_per_twin_kib": 11.0,  # issue 18 (the first round asked <= 64)
    "fanout_frames_per_s": 100000,
    "rest_p99_ms": 5.0,
    "rest_offered_per_s": 10000,
    "restore_10000_s": 2.0,
}


# ------------------------------------------------------------------------------------------------
# /proc (a process's CPU and RSS: benchlib.proc_cpu_s, benchlib.proc_rss_kib)


def machine_jiffies():
    with open("/proc/stat") as f:
        v = [float(x) for x in f.readline().split()[1:11]]
    total = sum(v)
    return total - v[3] - v[4], total


class CpuWindow:
    """CPU of the server, of this suite's children and of the whole machine over a window."""

    def __init__(self, server_pid):
        self.pid = server_pid
        self.t0 = time.monotonic()
        self.srv0 = proc_cpu_s(server_pid)
        self.mach0 = machine_jiffies()
        self.load0 = loadavg()

    def close(self):
        wall = time.monotonic() - self.t0
        srv = proc_cpu_s(self.pid) - self.srv0
        busy1, total1 = machine_jiffies()
        ncpu = os.cpu_count() or 1
        machine = (busy1 - self.mach0[0]) / max(1.0, total1 - self.mach0[1]) * ncpu
        return {"wall_s": round(wall, 3), "server_cores": round(srv / wall, 3),
                "machine_busy_cores": round(machine, 3), "cores": ncpu,
                "loadavg_begin": self.load0, "loadavg_end": loadavg()}


# ------------------------------------------------------------------------------------------------
# the server


class Server:
    def __init__(self, binary, args, log_dir, name, ready_bound_s=120, alloc_lib=None):
        self.log_path = os.path.join(log_dir, f"server-{name}.log")
        self.stderr = open(self.log_path, "w")
        cmd = [binary, "--host", "127.0.0.1", "--port", "0", "--static-dir",
               os.path.join(ROOT, "web_static"), "--log-level", "warn"] + args
        env = None
        self.alloc_file = None
        if alloc_lib:  # bench/alloc_count.cpp: the server's allocations, counted in a file
            self.alloc_file = os.path.join(log_dir, f"allocs-{name}.bin")
            env = dict(os.environ, LD_PRELOAD=alloc_lib, SHIPTWIN_ALLOC_COUNT_FILE=self.alloc_file)
        self.t_exec = time.monotonic()
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self.stderr, bufsize=0,
                                     env=env)
        self.pid = self.proc.pid
        self.port = None
        deadline = time.monotonic() + ready_bound_s  # with --state-dir it listens after restoring
        # Raw reads (no file-object buffering: a line already buffered would not wake select()).
        fd, seen = self.proc.stdout.fileno(), b""
        while time.monotonic() < deadline and self.port is None:
            r, _, _ = select.select([fd], [], [], 0.5)
            if r:
                chunk = os.read(fd, 65536)
                if not chunk:
                    break
                seen += chunk
                m = re.search(rb"listening http://[^:\s]+:(\d+)", seen)
                if m:
                    self.port = int(m.group(1))
            elif self.proc.poll() is not None:
                break
        if self.port is None:
            code = self.proc.poll()
            self.stop()
            raise RuntimeError(f"server did not print its port (exit code {code}): "
                               f"{open(self.log_path).read()[-500:]}")
        self.t_listening = time.monotonic()
        self.ready_s = self.wait_ready(ready_bound_s)
        self.conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=60)

    def wait_ready(self, bound_s):
        """exec -> the first 200 on /readyz, polled every 5 ms over one keep-alive connection."""
        deadline = time.monotonic() + bound_s
        c = None
        while time.monotonic() < deadline:
            try:
                if c is None:
                    c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=5)
                c.request("GET", "/readyz")
                r = c.getresponse()
                r.read()
                if r.status == 200:
                    c.close()
                    return time.monotonic() - self.t_exec
            except (OSError, http.client.HTTPException):
                if c is not None:
                    c.close()
                c = None
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited ({self.proc.returncode}) before /readyz: "
                                   f"{open(self.log_path).read()[-500:]}")
            time.sleep(0.005)
        raise RuntimeError(f"server not ready within {bound_s:.0f} s")

    def get(self, path):
        for attempt in range(2):
            try:
                self.conn.request("GET", path)
                r = self.conn.getresponse()
                return r.status, r.read()
            except (OSError, http.client.HTTPException):
                self.conn.close()
                self.conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=60)
                if attempt:
                    raise
        return 0, b""

    def metrics(self):
        status, body = self.get("/metrics")
        return parse_prometheus(body.decode())

    def allocs(self):
        """Allocations the server has made so far (None unless started with the counter)."""
        if not self.alloc_file:
            return None
        with open(self.alloc_file, "rb") as f:
            return struct.unpack("<Q", f.read(8))[0]

    def twin_times(self):
        """{id: (t_s, real_time_factor, wall)} for every twin, page by page (500 a page)."""
        out = {}
        cursor = ""
        for _ in range(1000):
            path = "/api/v1/twins?limit=500" + (f"&cursor={cursor}" if cursor else "")
            w0 = time.monotonic()
            status, body = self.get(path)
            w1 = time.monotonic()
            if status != 200:
                raise RuntimeError(f"GET {path}: {status}")
            page = json.loads(body)
            for v in page["items"]:
                out[v["id"]] = (v["t_s"], v.get("real_time_factor", 0.0), (w0 + w1) / 2)
            cursor = page.get("next_cursor")
            if not cursor:
                break
        return out

    def stop(self, bound_s=20):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(bound_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self.stderr.close()
        return self.proc.returncode


def parse_prometheus(text):
    out = {}
    for line in text.splitlines():
        if not line or line.startswith("#"):
            continue
        name, _, value = line.rpartition(" ")
        try:
            out[name] = float(value)
        except ValueError:
            pass
    return out


def histogram(metrics, family):
    """[(le, cumulative count)] of a histogram family, +Inf last."""
    rows = []
    for k, v in metrics.items():
        m = re.fullmatch(family + r'_bucket\{le="([^"]+)"\}', k)
        if m:
            le = float("inf") if m.group(1) == "+Inf" else float(m.group(1))
            rows.append((le, v))
    return sorted(rows)


def histogram_window(m0, m1, family):
    """Per-bucket counts between two scrapes: [(lower, upper, count)]."""
    return benchlib.bucket_window(dict(histogram(m0, family)), dict(histogram(m1, family)))


def quantile(rows, q):
    """Prometheus-style histogram_quantile over [(lower, upper, count)]; 0 without observations."""
    value = benchlib.histogram_quantile(rows, q)
    return 0.0 if value is None else value


def fraction_at_most(rows, bound):
    total = sum(r[2] for r in rows)
    return sum(n for lo, hi, n in rows if hi <= bound) / total if total else 0.0


# ------------------------------------------------------------------------------------------------
# helpers around the load generator and hey


def loadgen_create(args, server, n, prefix="b", body=None, conns=8):
    cmd = [args.loadgen, "create", "--port", str(server.port), "--count", str(n), "--prefix",
           prefix, "--conns", str(conns), "--server-pid", str(server.pid)]
    if body:
        cmd += ["--body", body]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120 + n * 0.02)
    out = json.loads(r.stdout) if r.stdout.strip() else {"created": 0, "error": r.stderr}
    if out.get("created") != n:
        raise RuntimeError(f"created {out.get('created')} of {n} twins: {out}")
    return out


class Sample:
    """What the suite reads from the server at one edge of a measurement window. The twin list
    (N views: ~0.1 s per 1000 twins of I/O-thread work, each view under its shard's lock) is
    read outside the metrics window: before the metrics at the start, after them at the end, so
    the lateness histogram, tick counts and CPU do not include the suite's own requests."""

    def __init__(self, server, start):
        if start:
            self.twins = server.twin_times()
        self.metrics = server.metrics()
        self.allocs = server.allocs()
        self.t_mono = time.monotonic()
        self.cpu = proc_cpu_s(server.pid)
        self.rss_kib = proc_rss_kib(server.pid)
        if not start:
            self.twins = server.twin_times()


def window_figures(s0, s1, n, hz=50.0):
    """Real-time factors, lateness and throughput between two samples."""
    rtf = []
    for tid, (t1, _, w1) in s1.twins.items():
        if tid in s0.twins:
            t0, _, w0 = s0.twins[tid]
            rtf.append((t1 - t0) / (w1 - w0))
    rtf.sort()
    rtf_field = sorted(v[1] for v in s1.twins.values())
    wall = s1.t_mono - s0.t_mono
    rows = histogram_window(s0.metrics, s1.metrics, "shiptwin_tick_lateness_seconds")
    d = lambda k: s1.metrics.get(k, 0.0) - s0.metrics.get(k, 0.0)
    ticks = d("shiptwin_ticks_total")
    cpu = s1.cpu - s0.cpu
    return {
        "twins_sampled": len(rtf),
        "rtf_min": round(rtf[0], 5) if rtf else 0.0,
        "rtf_p1": round(rtf[len(rtf) // 100], 5) if rtf else 0.0,
        "rtf_mean": round(sum(rtf) / len(rtf), 5) if rtf else 0.0,
        "twins_below_0_99": sum(1 for v in rtf if v < 0.99),
        "rtf_field_min": rtf_field[0] if rtf_field else 0.0,
        "lateness_p50_ms": round(quantile(rows, 0.50) * 1e3, 4),
        "lateness_p99_ms": round(quantile(rows, 0.99) * 1e3, 4),
        "lateness_max_bucket_ms": round(max((hi for lo, hi, c in rows if c > 0), default=0) * 1e3, 3),
        "ticks_within_10ms": round(fraction_at_most(rows, 0.01), 6),
        # the window's lateness histogram: [upper bound ms, ticks] (server buckets, 10 us - 1 s)
        "lateness_buckets_ms": [[round(hi * 1e3, 3) if hi != float("inf") else "inf", int(c)]
                                for lo, hi, c in rows if c > 0],
        "ticks_per_s": round(ticks / wall, 1),
        "ticks_per_s_expected": n * hz,
        "overruns": d("shiptwin_tick_overruns_total"),
        "ticks_skipped": d("shiptwin_ticks_skipped_total"),
        "frames_sent_per_s": round(d("shiptwin_stream_frames_sent_total") / wall, 1),
        "frames_dropped": d("shiptwin_stream_frames_dropped_total"),
        "window_s": round(wall, 3),
        "server_cores": round(cpu / wall, 3),
        "server_cpu_us_per_tick": round(cpu / ticks * 1e6, 3) if ticks else 0.0,
        "server_cpu_us_per_twin_s": round(cpu / wall / n * 1e6, 2),
        "rss_kib_end": s1.rss_kib,
        "history_frames_per_twin": round(s1.metrics.get("shiptwin_history_frames", 0) / n, 1),
    }


# ------------------------------------------------------------------------------------------------
# sections


def section_core(args, results):
    log("core: core_bench ...")
    r = subprocess.run([args.core_bench, "--benchmark_format=json",
                        f"--benchmark_min_time={0.1 if args.quick else 0.5}"],
                       capture_output=True, text=True, timeout=600)
    data = json.loads(r.stdout)
    by = {b["name"]: b for b in data["benchmarks"]}

    def ns(name):
        b = by[name]
        scale = {"ns": 1, "us": 1e3, "ms": 1e6, "s": 1e9}[b.get("time_unit", "ns")]
        return b["cpu_time"] * scale

    out = {
        "rhs_vessel_ns": round(ns("BM_ShipModelDerivative"), 2),
        "rhs_closed_loop_ns": round(ns("BM_ClosedLoopDerivative"), 2),
        "tick_rk4_us": round(ns("BM_TwinTickRk4") / 1e3, 4),
        "tick_rk4_rhs_per_tick": by["BM_TwinTickRk4"].get("rhs_per_tick"),
        "tick_cvode_us": round(ns("BM_TwinTickCvode") / 1e3, 3),
        "sim_s_per_cpu_s_rk4": round(by["BM_TwinTickRk4"]["sim_s_per_s"], 0),
        "sim_s_per_cpu_s_cvode": round(by["BM_TwinTickCvode"]["sim_s_per_s"], 0),
        "tick_rk4_fleet_1_us": round(ns("BM_FleetTickRk4/1") / 1e3, 4),
        "tick_rk4_fleet_100_us": round(ns("BM_FleetTickRk4/100") / 1e3, 4),
        "tick_rk4_fleet_10000_us": round(ns("BM_FleetTickRk4/10000") / 1e3, 4),
        "twin_bytes": by["BM_FleetTickRk4/1"].get("twin_bytes"),
        "telemetry_sample_ns": round(ns("BM_TwinTelemetry"), 1),
        "twin_copy_us": round(ns("BM_TwinCopy") / 1e3, 3),
        "frame_json_us": round(ns("BM_TelemetryFrameJson") / 1e3, 3),
        "frame_json_bytes": by["BM_TelemetryFrameJson"].get("bytes"),
        "frame_binary_us": round(ns("BM_TelemetryFrameBinary") / 1e3, 3),
        "frame_binary_bytes": by["BM_TelemetryFrameBinary"].get("bytes"),
        "twin_view_text_us": round(ns("BM_TwinViewText") / 1e3, 2),
        "parse_twin_body_us": round(ns("BM_ParseTwinBody") / 1e3, 2),
        "snapshot_encode_us": round(ns("BM_SnapshotEncodeRecord") / 1e3, 2),
        "snapshot_record_bytes": by["BM_SnapshotEncodeRecord"].get("bytes"),
        "snapshot_decode_restore_us_per_twin": round(ns("BM_SnapshotDecodeRestore") / 1e3 / 1000, 2),
        "context": {k: data["context"].get(k) for k in ("num_cpus", "mhz_per_cpu", "load_avg",
                                                         "library_build_type")},
        "loadavg_end": loadavg(),
    }
    results["core"] = out


def section_paper(args, results):
    log("paper: shiptwin-sim paper --seeds 20 --json ...")
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    r = subprocess.run([args.sim, "paper", "--seeds", "20", "--json"], capture_output=True,
                       text=True, timeout=600)
    wall = time.monotonic() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    d = json.loads(r.stdout)
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    ticks = 6 * 20 * 1000 * 50
    results["paper"] = {"wall_s": round(d["wall_s"], 3), "process_wall_s": round(wall, 3),
                        "cpu_s": round(cpu, 3), "threads": os.cpu_count(),
                        "ticks": ticks, "cpu_us_per_tick": round(cpu / ticks * 1e6, 4),
                        "loadavg": loadavg(), "target_wall_s": TARGETS["paper_wall_s"],
                        "pass": d["wall_s"] < TARGETS["paper_wall_s"]}


def limits(twins, connections=0, subscribers_per_twin=0, hz=50):
    """Flags lifting the server's admission limits (docs/api.md "The server") above what a measurement needs, so
    they measure the engine rather than the guard: --max-twins, --max-sim-load (ticks/s; auto =
    250,000 per sim thread), --max-connections (1000), --max-subscribers-per-twin (256)."""
    out = ["--no-demo", "--max-twins", str(twins + 10),
           "--max-sim-load", str(max(1000, int(twins * hz * 1.2)))]
    if connections:
        out += ["--max-connections", str(connections + 100)]
    if subscribers_per_twin:
        out += ["--max-subscribers-per-twin", str(subscribers_per_twin + 10)]
    return out


def capacity_rung(args, n, subscribers):
    flags = limits(n, connections=n if subscribers else 0)
    if args.capacity_history_s is not None:
        flags += ["--history-s", str(args.capacity_history_s)]
    server = Server(args.server, flags, args.logs, f"cap-{n}-{'subs' if subscribers else 'nosubs'}",
                    alloc_lib=args.alloc_lib if subscribers else None)
    lg = None
    try:
        rss0 = proc_rss_kib(server.pid)
        created = loadgen_create(args, server, n)
        time.sleep(args.warmup)
        stream = None
        if subscribers:
            cmd = [args.loadgen, "stream", "--port", str(server.port), "--count", str(n),
                   "--mode", "twin", "--hz", "10", "--warmup-s", "3", "--seconds",
                   str(args.seconds), "--linger-s", "5", "--server-pid", str(server.pid)]
            lg = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, bufsize=0)
            wait_marker(lg, "window-begin", 120 + n * 0.02)
        s0 = Sample(server, start=True)
        mach = CpuWindow(server.pid)
        if subscribers:
            wait_marker(lg, "window-end", args.seconds + 30)
        else:
            time.sleep(args.seconds)
        cpu = mach.close()
        s1 = Sample(server, start=False)
        fig = window_figures(s0, s1, n)
        if subscribers:
            out, _ = lg.communicate(timeout=60)
            stream = json.loads(out.decode())
        fig.update({"n": n, "create_per_s": round(created["rate_per_s"], 0),
                    "create_s": round(created["seconds"], 2), "machine": cpu,
                    "rss_kib_start": rss0,
                    "rss_kib_per_twin_incl_history": round((s1.rss_kib - rss0) / n, 2)})
        if stream:
            fig["stream"] = stream
            fig["loadgen_cores"] = stream.get("loadgen_cores")
            fig.update(per_frame(s0.metrics, s1.metrics, s0.allocs, s1.allocs,
                                 s1.cpu - s0.cpu))
        # p99 lateness < 10 ms, read exactly at the histogram's 10 ms bucket bound: at least 99 %
        # of the window's ticks ran within 10 ms of their deadline (the interpolated p99 shown
        # beside it is only as fine as the buckets: 2.5, 5, 10, 25 ms).
        fig["pass"] = fig["twins_below_0_99"] == 0 and fig["ticks_within_10ms"] >= 0.99 and \
            fig["twins_sampled"] == n and fig["ticks_skipped"] == 0
        if stream:
            fig["pass"] = fig["pass"] and stream["completed"] and stream["connect_failed"] == 0 \
                and stream["min_frames_per_track"] > 0
        return fig
    finally:
        if lg is not None and lg.poll() is None:
            lg.kill()
            lg.wait(10)
        server.stop()


def per_frame(m0, m1, allocs0, allocs1, server_cpu_s):
    """Server CPU and allocations per frame the server sent over a window (its
    shiptwin_stream_frames_sent_total; allocations from bench/alloc_count.cpp when loaded)."""
    key = "shiptwin_stream_frames_sent_total"
    sent = m1.get(key, 0) - m0.get(key, 0)
    out = {"frames_sent": sent,
           "server_cpu_us_per_frame": round(server_cpu_s / sent * 1e6, 3) if sent else None}
    if allocs0 is not None and allocs1 is not None and sent:
        out["allocations"] = allocs1 - allocs0
        out["allocations_per_frame"] = round((allocs1 - allocs0) / sent, 2)
    return out


def wait_marker(proc, marker, bound_s):
    """Reads the load generator's stderr (raw, so a line already read ahead is not missed) until
    a line equal to `marker`."""
    deadline = time.monotonic() + bound_s
    fd = proc.stderr.fileno()
    proc.marker_buf = getattr(proc, "marker_buf", b"")
    while True:
        lines = proc.marker_buf.split(b"\n")
        for i, line in enumerate(lines[:-1]):
            if line.strip() == marker.encode():
                proc.marker_buf = b"\n".join(lines[i + 1:])
                return
        if time.monotonic() >= deadline:
            break
        r, _, _ = select.select([fd], [], [], 0.5)
        if r:
            chunk = os.read(fd, 65536)
            if not chunk:
                raise RuntimeError(f"loadgen ended before '{marker}'")
            proc.marker_buf += chunk
        elif proc.poll() is not None:
            raise RuntimeError(f"loadgen exited ({proc.returncode}) before '{marker}'")
    proc.kill()
    raise RuntimeError(f"no '{marker}' from loadgen within {bound_s:.0f} s")


def ladder(args, results, key, rungs, subscribers):
    rows = []
    for n in rungs:
        log(f"{key}: {n} twins{' + one 10 Hz per-twin stream each' if subscribers else ''}, "
            f"{args.seconds:.0f} s (load {loadavg()}) ...")
        try:
            fig = capacity_rung(args, n, subscribers)
        except (RuntimeError, subprocess.TimeoutExpired, OSError, ValueError) as e:
            fig = {"n": n, "pass": False, "error": str(e)}
        rows.append(fig)
        log(f"  -> rtf min {fig.get('rtf_min')}, p99 lateness {fig.get('lateness_p99_ms')} ms, "
            f"server {fig.get('server_cores')} cores, pass {fig['pass']}")
        if not fig["pass"] and not args.full_ladder:
            break
    passing = [r["n"] for r in rows if r["pass"]]
    results[key] = {"rungs": rows, "largest_passing_n": max(passing) if passing else 0,
                    "seconds": args.seconds,
                    "target": TARGETS["capacity_with_subscribers" if subscribers else
                                      "capacity_no_subscribers"],
                    "subscriber": "one per-twin WebSocket stream per twin "
                                  "(GET /api/v1/twins/{id}/stream?hz=10, one socket each)"
                                  if subscribers else None}


def section_memory(args, results):
    """RSS per twin without telemetry history: the twins run (at the default 50 Hz, for 5 s) on
    a server started with --history-s 0, which keeps no telemetry frames at all; everything else
    a twin costs (engine state, entry, event log, indices, scheduler slots) is allocated by then."""
    n = args.memory_n
    log(f"memory: {n} twins running with --history-s 0 ...")
    server = Server(args.server, limits(n) + ["--history-s", "0"], args.logs, "memory")
    try:
        rss0 = proc_rss_kib(server.pid)
        body = '{"seed":{i},"sea":{"sea_state":5,"encounter_angle_deg":90}}'
        loadgen_create(args, server, n, body=body)
        time.sleep(5)
        rss1 = proc_rss_kib(server.pid)
        m = server.metrics()
    finally:
        server.stop()
    per = (rss1 - rss0) / n
    out = {"n": n, "rss_kib_empty": rss0, "rss_kib_loaded": rss1,
           "rss_kib_per_twin_no_history": round(per, 2),
           "history_frames_held": m.get("shiptwin_history_frames", 0),
           "ticks_total": m.get("shiptwin_ticks_total", 0),
           "method": "twins running 5 s at 50 Hz on a server with --history-s 0 (no frames kept)",
           "target_kib": TARGETS["rss_per_twin_kib"], "pass": per <= TARGETS["rss_per_twin_kib"]}
    full = 300 * 10  # --history-s 300 at telemetry_hz 10
    chunks = -(-full // HISTORY_CHUNK_RECORDS)
    out["history_full_300s_kib_per_twin"] = round(chunks * HISTORY_CHUNK_RECORDS *
                                                  HISTORY_RECORD_BYTES / 1024, 1)
    # The largest capacity rung ran with the default history: its RSS growth per twin minus this
    # figure is the history it held (whole 256-frame chunks) at that rung's age.
    rungs = [r for r in results.get("capacity", {}).get("rungs", [])
             if "rss_kib_per_twin_incl_history" in r]
    if rungs:
        rung = max(rungs, key=lambda r: r["n"])
        frames = rung["history_frames_per_twin"]
        out["history_measured_at_n"] = rung["n"]
        out["history_measured_kib_per_twin"] = round(rung["rss_kib_per_twin_incl_history"] - per, 2)
        out["history_measured_frames_per_twin"] = frames
        out["history_measured_chunks_per_twin"] = -(-int(frames) // HISTORY_CHUNK_RECORDS)
    results["memory"] = out


def fanout_row(args, k, binary):
    """One fan-out run: k fleet streams each subscribing every twin, JSON or binary telemetry."""
    offered = args.fanout_offered
    hz = 50
    fmt = "binary" if binary else "json"
    t = max(1, round(offered / (k * hz)))
    log(f"fanout: {k} clients x {t} twins at {hz} Hz telemetry ({k * t * hz} frames/s offered, "
        f"{fmt}) ...")
    server = Server(args.server, limits(t, connections=k, subscribers_per_twin=k, hz=hz),
                    args.logs, f"fanout-{k}{'-binary' if binary else ''}",
                    alloc_lib=args.alloc_lib)
    lg = None
    try:
        body = '{"seed":{i},"control_hz":%d,"telemetry_hz":%d,"sea":{"sea_state":5}}' % (hz, hz)
        loadgen_create(args, server, t, prefix="f", body=body)
        m0 = server.metrics()
        lg = subprocess.Popen([args.loadgen, "stream", "--port", str(server.port), "--count",
                               str(t), "--prefix", "f", "--mode", "fleet", "--fanout",
                               "--conns", str(k), "--hz", str(hz), "--warmup-s", "3",
                               "--seconds", str(args.fanout_seconds), "--server-pid",
                               str(server.pid)] + (["--binary"] if binary else []),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, bufsize=0)
        # The server's frames sent, CPU and allocations over the load generator's own window.
        wait_marker(lg, "window-begin", 120)
        w0 = (server.metrics(), server.allocs(), proc_cpu_s(server.pid))
        wait_marker(lg, "window-end", args.fanout_seconds + 60)
        w1 = (server.metrics(), server.allocs(), proc_cpu_s(server.pid))
        out, _ = lg.communicate(timeout=120)
        m1 = server.metrics()
        s = json.loads(out.decode())
    finally:
        if lg is not None and lg.poll() is None:
            lg.kill()
            lg.wait(10)
        server.stop()
    row = {"clients": k, "twins": t, "telemetry_hz": hz, "format": fmt,
           "offered_per_s": k * t * hz,
           "delivered_per_s": round(s["frames_per_s"], 0),
           "delivered_fraction": round(s["frames_per_s"] / (k * t * hz), 4),
           "mbytes_per_s": round(s["bytes_per_s"] / 1e6, 2),
           "bytes_per_frame": round(s.get("bytes_per_frame", 0), 1),
           "latency_p50_ms": round(s["latency_us"]["p50"] / 1e3, 3),
           "latency_p99_ms": round(s["latency_us"]["p99"] / 1e3, 3),
           "latency_max_ms": round(s["latency_us"]["max"] / 1e3, 3),
           "gaps": s["gaps"], "missing_frames": s["missing_frames"],
           "server_dropped": m1.get("shiptwin_stream_frames_dropped_total", 0) -
           m0.get("shiptwin_stream_frames_dropped_total", 0),
           "server_cores": s.get("server_cores"), "loadgen_cores": s.get("loadgen_cores"),
           "machine_busy_cores": s.get("machine_busy_cores"),
           "connect_failed": s["connect_failed"], "window_s": s["window_s"],
           "loadavg": loadavg()}
    row.update(per_frame(w0[0], w1[0], w0[1], w1[1], w1[2] - w0[2]))
    if binary:
        row["malformed"] = s.get("malformed", 0)
        row["wrong_format"] = s.get("wrong_format", 0)
        if s["connect_failed"] or row["malformed"] or row["wrong_format"]:
            raise RuntimeError(f"binary fan-out: {s.get('first_error')!r}, "
                               f"{row['malformed']} malformed, {row['wrong_format']} in JSON")
    log(f"  -> {row['delivered_per_s']:.0f} frames/s, {row['bytes_per_frame']} bytes/frame, "
        f"p99 {row['latency_p99_ms']} ms, {row['server_cpu_us_per_frame']} us and "
        f"{row.get('allocations_per_frame')} allocations a frame")
    return row


def section_fanout(args, results):
    rows = []
    for k in args.fanout_clients:
        rows.append(fanout_row(args, k, False))
    for k in args.fanout_binary_clients:
        rows.append(fanout_row(args, k, True))
    results["fanout"] = {"rows": rows, "stream": "fleet streams GET /api/v1/stream, every client "
                         "subscribing every twin", "target": TARGETS["fanout_frames_per_s"]}


def parse_hey(text):
    out = {}
    m = re.search(r"Requests/sec:\s+([0-9.]+)", text)
    out["achieved_per_s"] = float(m.group(1)) if m else 0.0
    for q in ("10", "50", "90", "99"):
        m = re.search(rf"\s{q}%% in ([0-9.]+) secs", text) or re.search(rf"\s{q}% in ([0-9.]+) secs", text)
        if m:
            out[f"p{q}_ms"] = round(float(m.group(1)) * 1e3, 3)
    m = re.search(r"Slowest:\s+([0-9.]+) secs", text)
    if m:
        out["max_ms"] = round(float(m.group(1)) * 1e3, 3)
    codes = {c: int(n) for c, n in re.findall(r"\[(\d+)\]\s+(\d+) responses", text)}
    out["status_codes"] = codes
    err = re.search(r"Error distribution:(.*)", text, re.S)
    out["errors"] = err.group(1).strip()[:500] if err else ""
    return out


def section_rest(args, results):
    hey = shutil.which("hey")
    if not hey:
        results["rest"] = {"skipped": "hey is not installed (apt-get install hey)"}
        return
    n = 1000
    server = Server(args.server, limits(n, connections=100), args.logs, "rest")
    rows = []
    try:
        loadgen_create(args, server, n)
        time.sleep(3)
        base = f"http://127.0.0.1:{server.port}"
        cases = [("GET /api/v1/twins/{id}", [f"{base}/api/v1/twins/b-17"]),
                 ("PUT /api/v1/twins/{id}/heading",
                  ["-m", "PUT", "-T", "application/json", "-d", '{"setpoint_deg": 10}',
                   f"{base}/api/v1/twins/b-18/heading"])]
        for name, tail in cases:
            log(f"rest: hey -z {args.rest_seconds:.0f}s -c 50 -q 200 {name} (load {loadavg()}) ...")
            ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            s0 = Sample(server, start=True)
            mach = CpuWindow(server.pid)
            r = subprocess.run([hey, "-z", f"{args.rest_seconds:.0f}s", "-c", "50", "-q", "200"] +
                               tail, capture_output=True, text=True,
                               timeout=args.rest_seconds + 60)
            cpu = mach.close()
            s1 = Sample(server, start=False)
            ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            hey_cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
            h = parse_hey(r.stdout)
            sim = window_figures(s0, s1, n)
            h.update({"route": name, "offered_per_s": 50 * 200, "machine": cpu,
                      "hey_cores": round(hey_cpu / cpu["wall_s"], 3),
                      "twins_rtf_min": sim["rtf_min"], "twins_lateness_p99_ms": sim["lateness_p99_ms"],
                      "pass": h.get("p99_ms", 1e9) < TARGETS["rest_p99_ms"] and
                      h["achieved_per_s"] >= 0.99 * 50 * 200})
            rows.append(h)
            log(f"  -> {h['achieved_per_s']:.0f} req/s, p99 {h.get('p99_ms')} ms, "
                f"server {cpu['server_cores']} cores, hey {h['hey_cores']} cores")
    finally:
        server.stop()
    results["rest"] = {"twins": n, "rows": rows, "tool": "hey -z S -c 50 -q 200 (50 workers x "
                       "200 req/s each = 10,000 req/s offered, keep-alive)",
                       "target_p99_ms": TARGETS["rest_p99_ms"]}


def section_startup(args, results):
    log("startup: exec -> /readyz ...")
    times = []
    for i in range(3):
        server = Server(args.server, ["--no-demo"], args.logs, f"startup-{i}")
        times.append(server.ready_s)
        server.stop()
    out = {"ready_s": [round(t, 4) for t in times], "ready_s_min": round(min(times), 4)}
    rows = []
    for n in args.restore_n:
        log(f"restore: {n} twins from --state-dir ...")
        state = tempfile.mkdtemp(prefix="shiptwin-bench-state-")
        try:
            common = limits(n) + ["--state-dir", state, "--snapshot-interval-s", "3600"]
            server = Server(args.server, common, args.logs, f"restore-{n}-a")
            try:
                loadgen_create(args, server, n)
                time.sleep(2)
            finally:
                t0 = time.monotonic()
                server.stop(60)
                stop_s = time.monotonic() - t0
            files = {f: os.path.getsize(os.path.join(state, f)) for f in os.listdir(state)}
            server = Server(args.server, common, args.logs, f"restore-{n}-b", ready_bound_s=600)
            try:
                m = server.metrics()
                restored = int(m.get('shiptwin_twins{status="running"}', 0) +
                               m.get('shiptwin_twins{status="paused"}', 0) +
                               m.get('shiptwin_twins{status="faulted"}', 0))
                row = {"n": n, "restored": restored, "ready_s": round(server.ready_s, 4),
                       "listening_s": round(server.t_listening - server.t_exec, 4),
                       "shutdown_with_snapshot_s": round(stop_s, 3), "state_files": files}
            finally:
                server.stop()
            if restored != n:
                log_text = open(server.log_path).read()
                row["pending"] = ("the server did not restore the twins "
                                  f"({restored} of {n}); --state-dir restore is pending in "
                                  "server/")
                if "not enforced" in log_text:
                    row["server_says"] = "--state-dir parsed but not enforced yet"
            row["pass"] = restored == n and (n < 10000 or row["ready_s"] < TARGETS["restore_10000_s"])
            rows.append(row)
            log(f"  -> restored {restored}/{n}, ready after {row['ready_s']} s")
        finally:
            shutil.rmtree(state, ignore_errors=True)
    out["restore"] = rows
    results["startup"] = out


# ------------------------------------------------------------------------------------------------
# report


def table(results):
    lines = []
    add = lines.append
    sep = "-" * 98
    add(sep)
    add(f"shiptwin benchmark suite   {results['meta']['started']}   commit {results['meta']['commit']}"
        f"   {results['meta']['cores']} cores")
    add(f"load average at start {results['meta']['loadavg_start']}, at end "
        f"{results['meta'].get('loadavg_end')}   (server: --sim-threads = cores, --io-threads 1)")
    add(sep)
    c = results.get("core")
    if c:
        add("1 core (core_bench, CPU time)")
        add(f"  RHS evaluation: vessel 5 states {c['rhs_vessel_ns']} ns, closed loop 16 states "
            f"{c['rhs_closed_loop_ns']} ns")
        add(f"  control tick, one twin: RK4 {c['tick_rk4_us']} us ({c['tick_rk4_rhs_per_tick']:.0f} RHS), "
            f"CVODE {c['tick_cvode_us']} us")
        add(f"  simulated s per CPU s: RK4 {c['sim_s_per_cpu_s_rk4']:.0f}, CVODE "
            f"{c['sim_s_per_cpu_s_cvode']:.0f}")
        add(f"  RK4 tick in a fleet (round robin): 100 twins {c['tick_rk4_fleet_100_us']} us, "
            f"10,000 twins {c['tick_rk4_fleet_10000_us']} us (Twin = {c['twin_bytes']:.0f} B)")
        add(f"  telemetry frame JSON {c['frame_json_us']} us ({c['frame_json_bytes']:.0f} B), binary "
            f"{c['frame_binary_us']} us ({c['frame_binary_bytes']:.0f} B); twin view "
            f"as served (text) {c['twin_view_text_us']} us; POST body parse "
            f"{c['parse_twin_body_us']} us")
        add(f"  snapshot record encode {c['snapshot_encode_us']} us ({c['snapshot_record_bytes']:.0f} B), "
            f"decode + restore {c['snapshot_decode_restore_us_per_twin']} us per twin")
    p = results.get("paper")
    if p:
        add(f"2 paper 20 seeds: {p['wall_s']} s wall ({p['threads']} threads, {p['cpu_s']} s CPU, "
            f"{p['cpu_us_per_tick']} us CPU per tick)   target < {p['target_wall_s']} s: "
            f"{'PASS' if p['pass'] else 'FAIL'}")

    def rung_lines(key, title):
        cap = results.get(key)
        if not cap:
            return
        add(f"{title}   target >= {cap['target']}: largest passing N = {cap['largest_passing_n']} "
            f"{'PASS' if cap['largest_passing_n'] >= cap['target'] else 'FAIL'}")
        if cap.get("subscriber"):
            add(f"  subscriber: {cap['subscriber']}")
        add("      N  rtf_min  p99_late_ms  ticks/s   server_cores loadgen  machine  us_cpu/tick"
            "  KiB/twin*  frames/s  p99_ws_ms  ok")
        for r in cap["rungs"]:
            if "error" in r:
                add(f"  {r['n']:>5}  error: {r['error'][:80]}")
                continue
            st = r.get("stream") or {}
            lat = st.get("latency_us", {}).get("p99")
            add(f"  {r['n']:>5}  {r['rtf_min']:.4f}  {r['lateness_p99_ms']:>10.3f}  "
                f"{r['ticks_per_s']:>8.0f}  {r['server_cores']:>11.2f}  "
                f"{(r.get('loadgen_cores') or 0):>6.2f}  {r['machine']['machine_busy_cores']:>6.2f}  "
                f"{r['server_cpu_us_per_tick']:>11.3f}  {r['rss_kib_per_twin_incl_history']:>9.1f}  "
                f"{(st.get('frames_per_s') or 0):>8.0f}  {(lat or 0) / 1e3:>9.3f}  "
                f"{'yes' if r['pass'] else 'NO'}")
        for r in cap["rungs"]:
            if r.get("frames_sent"):
                add(f"  {r['n']:>5} twins' streams: {r['frames_sent']} frames sent, "
                    f"{r['server_cpu_us_per_frame']} us of server CPU and "
                    f"{r.get('allocations_per_frame', '-')} allocations a frame (all of the "
                    f"server's work over the window, ticks included)")
        add("  (* RSS growth per twin including ~the window's telemetry history; machine = busy "
            "cores of the whole machine, others' builds included)")

    rung_lines("capacity", "3a capacity, no subscribers (50 Hz control, every twin rtf >= 0.99, "
               "p99 lateness < 10 ms)")
    rung_lines("subs", "3b capacity, one 10 Hz subscriber per twin")
    m = results.get("memory")
    if m:
        add(f"  memory: {m['rss_kib_per_twin_no_history']} KiB RSS per twin without history "
            f"({m['n']} twins running, --history-s 0, {m['history_frames_held']:.0f} frames "
            f"held)   target <= {m['target_kib']} KiB: "
            f"{'PASS' if m['pass'] else 'FAIL'}")
        hist = m.get("history_measured_kib_per_twin")
        add(f"  history per twin: {hist} KiB measured holding "
            f"{m.get('history_measured_frames_per_twin')} frames "
            f"({m.get('history_measured_chunks_per_twin')} chunks of 256); full 300 s ring at 10 Hz "
            f"= {m['history_full_300s_kib_per_twin']} KiB ({-(-3000 // HISTORY_CHUNK_RECORDS)} chunks x "
            f"{HISTORY_CHUNK_RECORDS * HISTORY_RECORD_BYTES / 1000:.0f} KB)")
    f = results.get("fanout")
    if f:
        add(f"4 fan-out ({f['stream']})   target >= {f['target']} frames/s")
        add("  clients format twins  offered/s  delivered/s  fraction  B/frame  p50_ms  p99_ms  "
            "gaps  dropped  server loadgen machine  us/frame  allocs/frame")
        for r in f["rows"]:
            add(f"  {r['clients']:>7} {r.get('format', 'json'):>6} {r['twins']:>5}  "
                f"{r['offered_per_s']:>9}  "
                f"{r['delivered_per_s']:>11.0f}  {r['delivered_fraction']:>8.3f}  "
                f"{r.get('bytes_per_frame', 0):>7.0f}  "
                f"{r['latency_p50_ms']:>6.2f}  {r['latency_p99_ms']:>6.2f}  {r['gaps']:>4}  "
                f"{r['server_dropped']:>7.0f}  {(r['server_cores'] or 0):>6.2f} "
                f"{(r['loadgen_cores'] or 0):>7.2f} {(r['machine_busy_cores'] or 0):>7.2f}  "
                f"{r.get('server_cpu_us_per_frame') or 0:>8.2f}  "
                f"{r.get('allocations_per_frame', '-'):>12}")
    r = results.get("rest")
    if r:
        if "skipped" in r:
            add(f"5 REST: skipped ({r['skipped']})")
        else:
            add(f"5 REST with {r['twins']} twins running, {r['tool']}   target p99 < "
                f"{r['target_p99_ms']} ms")
            for h in r["rows"]:
                add(f"  {h['route']:<32} achieved {h['achieved_per_s']:>8.0f}/s  p50 "
                    f"{h.get('p50_ms')} ms  p99 {h.get('p99_ms')} ms  codes {h['status_codes']}  "
                    f"server {h['machine']['server_cores']} + hey {h['hey_cores']} cores  twins rtf "
                    f"min {h['twins_rtf_min']}  {'PASS' if h['pass'] else 'FAIL'}")
    s = results.get("startup")
    if s:
        add(f"6 start-up to /readyz: {s['ready_s_min']} s (best of 3, empty state)")
        for row in s["restore"]:
            if "pending" in row:
                add(f"  restore {row['n']}: PENDING - {row['pending']}")
            else:
                add(f"  restore {row['n']}: {row['restored']} twins, /readyz after {row['ready_s']} s "
                    f"(snapshot files {row['state_files']}); shutdown with final snapshot "
                    f"{row['shutdown_with_snapshot_s']} s")
    add(sep)
    return "\n".join(lines)


def on_sigterm(signum, frame):
    # Unwind through the sections' finally blocks, which stop their servers and load clients.
    raise KeyboardInterrupt(f"signal {signum}")


def main():
    signal.signal(signal.SIGTERM, on_sigterm)
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", required=True, help="CMake build dir with the binaries")
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "bench", "results.json"))
    ap.add_argument("--only", default="core,paper,capacity,subs,memory,fanout,rest,startup")
    ap.add_argument("--quick", action="store_true", help="10 s windows and fewer rungs (a smoke run)")
    ap.add_argument("--seconds", type=float, default=30.0, help="capacity window per rung")
    ap.add_argument("--capacity-n", default="2000,5000,7500,10000,15000")
    ap.add_argument("--capacity-history-s", type=float, default=None,
                    help="--history-s of the capacity servers (default: the server's, 300)")
    ap.add_argument("--subs-n", default="1000,2000,3000,4000")
    ap.add_argument("--memory-n", type=int, default=10000)
    ap.add_argument("--restore-n", default="1000,10000")
    ap.add_argument("--fanout-offered", type=int, default=110000)
    ap.add_argument("--fanout-clients", default="1,100,1000", help="JSON fan-out rows")
    ap.add_argument("--fanout-binary-clients", default="1000",
                    help="fan-out rows with the binary subprotocol shiptwin.bin.v1")
    ap.add_argument("--full-ladder", action="store_true", help="run rungs above a failing one too")
    ap.add_argument("--server-bin", help="use this shiptwin-server instead of the build's")
    ap.add_argument("--no-alloc-count", action="store_true",
                    help="do not load bench/alloc_count.cpp into the fan-out and stream servers")
    args = ap.parse_args()
    if args.quick:
        args.seconds = min(args.seconds, 10.0)
    args.warmup = 5.0
    args.fanout_seconds = 5.0 if args.quick else 10.0
    args.rest_seconds = 10.0 if args.quick else 30.0
    args.restore_n = [int(x) for x in args.restore_n.split(",") if x]
    args.fanout_clients = [int(x) for x in args.fanout_clients.split(",") if x]
    args.fanout_binary_clients = [int(x) for x in args.fanout_binary_clients.split(",") if x]

    def binary(name, required=True):  # --build may list several dirs (a:b), searched in order,
        for root in args.build.split(":"):  # shallowest first
            found = [os.path.join(d, name) for d, _, files in os.walk(root)
                     if name in files and os.access(os.path.join(d, name), os.X_OK)]
            if found:
                return os.path.abspath(min(found, key=lambda p: (p.count(os.sep), p)))
        if required:
            sys.exit(f"no {name} in {args.build}")
        return None

    args.server = args.server_bin or binary("shiptwin-server")
    args.sim = binary("shiptwin-sim")
    args.core_bench = binary("core_bench")
    args.loadgen = binary("shiptwin-loadgen")
    # The allocation counter (bench/alloc_count.cpp) is optional: without it the rows omit counts.
    args.alloc_lib = None if args.no_alloc_count else binary("libshiptwin_alloc_count.so", False)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    args.logs = tempfile.mkdtemp(prefix="shiptwin-bench-logs-")
    commit = subprocess.run(["git", "-C", ROOT, "describe", "--always", "--dirty"],
                            capture_output=True, text=True).stdout.strip() or "?"
    results = {"meta": {"started": time.strftime("%Y-%m-%d %H:%M:%S"), "commit": commit,
                        "cores": os.cpu_count(), "loadavg_start": loadavg(),
                        "server": args.server, "logs": args.logs,
                        "nofile_limit": resource.getrlimit(resource.RLIMIT_NOFILE)[0]},
               "targets": TARGETS}
    only = set(args.only.split(","))
    sections = [("core", lambda: section_core(args, results)),
                ("paper", lambda: section_paper(args, results)),
                ("capacity", lambda: ladder(args, results, "capacity",
                                            [int(x) for x in args.capacity_n.split(",")], False)),
                ("subs", lambda: ladder(args, results, "subs",
                                        [int(x) for x in args.subs_n.split(",")], True)),
                ("memory", lambda: section_memory(args, results)),
                ("fanout", lambda: section_fanout(args, results)),
                ("rest", lambda: section_rest(args, results)),
                ("startup", lambda: section_startup(args, results))]
    failed = []
    for name, fn in sections:
        if name not in only:
            continue
        try:
            fn()
        except Exception as e:  # one section's failure is reported, the others still run
            failed.append(name)
            results[name + "_error"] = f"{type(e).__name__}: {e}"
            log(f"{name}: FAILED: {e}")
        with open(args.out, "w") as f:  # partial results survive an interrupted run
            json.dump(results, f, indent=1)
    results["meta"]["loadavg_end"] = loadavg()
    results["meta"]["finished"] = time.strftime("%Y-%m-%d %H:%M:%S")
    text = table(results)
    results["table"] = text.splitlines()
    with open(args.out, "w") as f:
        json.dump(results, f, indent=1)
    print(text)
    print(f"JSON: {args.out}   server logs: {args.logs}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
