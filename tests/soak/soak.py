#!/usr/bin/python3
"""Soak test of shiptwin-server (docs/reliability.md): a real server on loopback,
twins created and deleted continuously, stream clients coming and going, REST reads, forecasts
and snapshots, for a warm-up and then a measured period. Reports the RSS slope over the measured
period (least squares, MB/min) and the tick lateness p50/p99/max over it (from the server's
histogram, differenced between the start and the end of the period).

usage: soak.py [--minutes 10] [--warmup-minutes 2] [--base-twins 100] [--json]
Environment: SHIPTWIN_SERVER_BIN (the binary), SHIPTWIN_STATIC_DIR.
Exit status 0 when the RSS slope is < 1 MB/min and p99 lateness < 20 ms, 1 otherwise.
Everything is bounded: every wait has a timeout and the run ends after warm-up + minutes.
"""
import argparse
import asyncio
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import http.client

import websockets
import websockets.exceptions

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
from harness import histogram_quantile  # noqa: E402  (the shared histogram arithmetic)

BIN = os.environ.get("SHIPTWIN_SERVER_BIN", "")
STATIC_DIR = os.environ.get("SHIPTWIN_STATIC_DIR", "web_static")


def rss_mb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


class Http:
    def __init__(self, port):
        self.port = port
        self.conn = None

    def call(self, method, path, body=None, timeout=10):
        for attempt in range(2):
            try:
                if self.conn is None:
                    self.conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
                headers = {"Content-Type": "application/json"} if body is not None else {}
                self.conn.request(method, path, body=None if body is None else json.dumps(body),
                                  headers=headers)
                r = self.conn.getresponse()
                data = r.read()
                return r.status, data
            except (OSError, http.client.HTTPException):
                self.conn = None
                if attempt:
                    raise
        return 0, b""


def lateness_histogram(text):
    """-> ([(le, cumulative)], count) of shiptwin_tick_lateness_seconds."""
    buckets = []
    count = 0
    for line in text.splitlines():
        m = re.match(r'shiptwin_tick_lateness_seconds_bucket\{le="([^"]+)"\} (\S+)', line)
        if m:
            le = float("inf") if m.group(1) == "+Inf" else float(m.group(1))
            buckets.append((le, float(m.group(2))))
        m = re.match(r"shiptwin_tick_lateness_seconds_count (\S+)", line)
        if m:
            count = float(m.group(1))
    return buckets, count


def metric(text, name):
    for line in text.splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    return 0.0


def max_bucket(b0, b1):
    """Upper bound of the highest bucket that gained observations."""
    top = 0.0
    prev0, prev1 = 0.0, 0.0
    for (le, c0), (_, c1) in zip(b0, b1):
        if (c1 - prev1) - (c0 - prev0) > 0:
            top = le
        prev0, prev1 = c0, c1
    return top


def slope_mb_per_min(samples):
    """Least-squares slope of (t_s, rss_mb) in MB/min."""
    n = len(samples)
    if n < 2:
        return 0.0
    mt = sum(t for t, _ in samples) / n
    mr = sum(r for _, r in samples) / n
    num = sum((t - mt) * (r - mr) for t, r in samples)
    den = sum((t - mt) ** 2 for t, _ in samples)
    return 60.0 * num / den if den > 0 else 0.0


def start_server(state, extra_args, log_level="warn"):
    """Starts SHIPTWIN_SERVER_BIN on a free loopback port (--no-demo, --state-dir STATE, logs to
    STATE/server.log) and waits (bounded) for /readyz. -> (proc, port, log file, log path);
    RuntimeError when it does not start."""
    log_path = os.path.join(state, "server.log")
    log = open(log_path, "w")
    proc = subprocess.Popen([BIN, "--host", "127.0.0.1", "--port", "0", "--static-dir", STATIC_DIR,
                             "--no-demo", "--state-dir", state, "--log-level", log_level,
                             *extra_args],
                            stdout=subprocess.PIPE, stderr=log, text=True)
    port = None
    t_start = time.monotonic()
    while port is None and time.monotonic() - t_start < 20:
        line = proc.stdout.readline()
        if not line and proc.poll() is not None:
            break
        m = re.match(r"listening http://\S+:(\d+)$", line.strip())
        if m:
            port = int(m.group(1))
    if port is None:
        proc.kill()
        log.close()
        raise RuntimeError("server did not start; log: " + log_path)
    threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()
    probe = Http(port)
    for _ in range(200):
        try:
            if probe.call("GET", "/readyz")[0] == 200:
                break
        except OSError:
            pass
        time.sleep(0.05)
    return proc, port, log, log_path


class Load:
    """The workload: churned twins, stream clients, REST reads, forecasts."""

    def __init__(self, port, base_twins, deadline):
        self.port = port
        self.base_twins = base_twins
        self.deadline = deadline
        self.http = Http(port)
        self.base = []
        self.churn = []
        self.counts = {"created": 0, "deleted": 0, "ws_sessions": 0, "frames": 0, "reads": 0,
                       "forecasts": 0, "errors": 0, "fleet_cycles": 0}
        self.seq = 0

    def create(self, body):
        st, data = self.http.call("POST", "/api/v1/twins", body)
        if st != 201:
            self.counts["errors"] += 1
            return None
        self.counts["created"] += 1
        return json.loads(data)["id"]

    def setup(self):
        for i in range(self.base_twins):
            tid = self.create({"name": f"base-{i}", "seed": i,
                               "sea": {"sea_state": 3 + i % 4, "encounter_angle_deg": 45 + i % 4 * 45},
                               "controller": {"mode": ["vsc", "baseline", "off"][i % 3]}})
            if tid:
                self.base.append(tid)

    async def churn_loop(self):
        # About two creations and two deletions a second; a churned twin lives ~10 s.
        loop = asyncio.get_running_loop()
        while time.monotonic() < self.deadline:
            self.seq += 1
            body = {"name": f"churn-{self.seq}", "seed": self.seq, "telemetry_hz": 10,
                    "time_scale": random.choice([1, 2, 5])}
            tid = await loop.run_in_executor(None, self.create, body)
            if tid:
                self.churn.append(tid)
            while len(self.churn) > 20:
                old = self.churn.pop(0)
                st, _ = await loop.run_in_executor(None, self.http.call, "DELETE",
                                                   f"/api/v1/twins/{old}")
                if st == 204:
                    self.counts["deleted"] += 1
                else:
                    self.counts["errors"] += 1
            await asyncio.sleep(0.5)

    async def reads_loop(self):
        loop = asyncio.get_running_loop()
        http_reads = Http(self.port)
        i = 0
        while time.monotonic() < self.deadline:
            i += 1
            tid = random.choice(self.base)
            path = random.choice([f"/api/v1/twins/{tid}", f"/api/v1/twins/{tid}/telemetry?last_s=10",
                                  f"/api/v1/twins/{tid}/metrics", f"/api/v1/twins/{tid}/events",
                                  "/api/v1/twins?limit=50"])
            st, _ = await loop.run_in_executor(None, http_reads.call, "GET", path)
            self.counts["reads"] += 1
            if st != 200:
                self.counts["errors"] += 1
            if i % 25 == 0:
                st, _ = await loop.run_in_executor(
                    None, http_reads.call, "POST", f"/api/v1/twins/{tid}/forecast",
                    {"horizon_s": 10})
                self.counts["forecasts"] += 1
                if st not in (200, 429):
                    self.counts["errors"] += 1
            await asyncio.sleep(0.1)

    async def stream_client(self):
        # A client that follows a twin for 1-5 s and goes away; some churned twins get deleted
        # under their clients (the stream then closes 1000).
        while time.monotonic() < self.deadline:
            pool = self.base + self.churn
            tid = random.choice(pool)
            hz = random.choice([1, 5, 10])
            try:
                async with websockets.connect(
                        f"ws://127.0.0.1:{self.port}/api/v1/twins/{tid}/stream?hz={hz}",
                        open_timeout=10, close_timeout=2, max_size=2 ** 22) as ws:
                    self.counts["ws_sessions"] += 1
                    end = time.monotonic() + random.uniform(1, 5)
                    while time.monotonic() < min(end, self.deadline):
                        try:
                            msg = await asyncio.wait_for(ws.recv(), 2)
                        except asyncio.TimeoutError:
                            continue
                        if '"telemetry"' in msg[:40]:
                            self.counts["frames"] += 1
            except (OSError, websockets.exceptions.WebSocketException, asyncio.TimeoutError):
                pass  # a churned twin deleted before or during the session
            await asyncio.sleep(random.uniform(0, 0.5))

    async def fleet_client(self):
        # The fleet stream: subscribe to a changing set of twins, unsubscribe, reconnect.
        while time.monotonic() < self.deadline:
            try:
                async with websockets.connect(f"ws://127.0.0.1:{self.port}/api/v1/stream?hz=2",
                                              open_timeout=10, close_timeout=2,
                                              max_size=2 ** 22) as ws:
                    for _ in range(5):
                        if time.monotonic() >= self.deadline:
                            break
                        ids = random.sample(self.base, min(20, len(self.base)))
                        await ws.send(json.dumps({"op": "subscribe", "twins": ids}))
                        end = time.monotonic() + 2
                        while time.monotonic() < end:
                            try:
                                msg = await asyncio.wait_for(ws.recv(), 1)
                            except asyncio.TimeoutError:
                                continue
                            if '"telemetry"' in msg[:40]:
                                self.counts["frames"] += 1
                        await ws.send(json.dumps({"op": "unsubscribe", "twins": ids}))
                        self.counts["fleet_cycles"] += 1
            except (OSError, websockets.exceptions.WebSocketException, asyncio.TimeoutError):
                self.counts["errors"] += 1
            await asyncio.sleep(0.2)

    async def run(self, stream_clients):
        tasks = [asyncio.create_task(self.churn_loop()), asyncio.create_task(self.reads_loop()),
                 asyncio.create_task(self.fleet_client())]
        tasks += [asyncio.create_task(self.stream_client()) for _ in range(stream_clients)]
        await asyncio.wait_for(asyncio.gather(*tasks), self.deadline - time.monotonic() + 30)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10)
    ap.add_argument("--warmup-minutes", type=float, default=2)
    ap.add_argument("--base-twins", type=int, default=100)
    ap.add_argument("--stream-clients", type=int, default=12)
    ap.add_argument("--sample-s", type=float, default=10)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if not BIN or not os.path.exists(BIN):
        print(f"SHIPTWIN_SERVER_BIN not set or missing: {BIN!r}", file=sys.stderr)
        return 2
    state = tempfile.mkdtemp(prefix="shiptwin-soak-")
    # --history-s 60: a long-lived twin's telemetry ring is full after one minute, inside the
    # warm-up, so the measured period sees the steady state (the default 300 s would still be
    # filling). Snapshots every 5 s exercise --state-dir too.
    try:
        proc, port, log, log_path = start_server(
            state, ["--history-s", "60", "--snapshot-interval-s", "5"])
    except RuntimeError as e:
        print(e, file=sys.stderr)
        return 1

    warmup_s = args.warmup_minutes * 60
    measure_s = args.minutes * 60
    t0 = time.monotonic()
    deadline = t0 + warmup_s + measure_s
    load = Load(port, args.base_twins, deadline)
    load.setup()

    samples = []  # (t since measuring began, rss MB)
    marks = {}
    stop = threading.Event()

    def sampler():
        scrape = Http(port)
        while not stop.is_set():
            now = time.monotonic()
            if now - t0 >= warmup_s and "start" not in marks:
                marks["start"] = (now, scrape.call("GET", "/metrics")[1].decode())
            if "start" in marks:
                samples.append((now - marks["start"][0], rss_mb(proc.pid)))
            stop.wait(args.sample_s)
        marks["end"] = (time.monotonic(), scrape.call("GET", "/metrics")[1].decode())

    th = threading.Thread(target=sampler, daemon=True)
    th.start()
    try:
        asyncio.run(load.run(args.stream_clients))
    finally:
        stop.set()
        th.join(30)
    samples.append((time.monotonic() - marks["start"][0], rss_mb(proc.pid)))
    proc.send_signal(signal.SIGTERM)
    try:
        code = proc.wait(20)
    except subprocess.TimeoutExpired:
        proc.kill()
        code = None
    log.close()

    b0, c0 = lateness_histogram(marks["start"][1])
    b1, c1 = lateness_histogram(marks["end"][1])
    end_text = marks["end"][1]
    start_text = marks["start"][1]
    span = marks["end"][0] - marks["start"][0]
    result = {
        "measured_minutes": round(span / 60, 2),
        "warmup_minutes": args.warmup_minutes,
        "rss_start_mb": round(samples[0][1], 1),
        "rss_end_mb": round(samples[-1][1], 1),
        "rss_max_mb": round(max(r for _, r in samples), 1),
        "rss_slope_mb_per_min": round(slope_mb_per_min(samples), 3),
        "ticks": int(c1 - c0),
        "tick_lateness_p50_ms": round(histogram_quantile(b0, b1, 0.50) * 1e3, 3),
        "tick_lateness_p99_ms": round(histogram_quantile(b0, b1, 0.99) * 1e3, 3),
        "tick_lateness_max_bucket_ms": round(max_bucket(b0, b1) * 1e3, 3),
        "overruns": int(metric(end_text, "shiptwin_tick_overruns_total") -
                        metric(start_text, "shiptwin_tick_overruns_total")),
        "frames_dropped": int(metric(end_text, "shiptwin_stream_frames_dropped_total") -
                              metric(start_text, "shiptwin_stream_frames_dropped_total")),
        "snapshots": int(metric(end_text, "shiptwin_snapshots_total") -
                         metric(start_text, "shiptwin_snapshots_total")),
        "snapshot_failures": int(metric(end_text, "shiptwin_snapshot_failures_total")),
        "twins_at_end": int(sum(float(l.split()[1]) for l in end_text.splitlines()
                                if l.startswith("shiptwin_twins{"))),
        "load": load.counts,
        "server_exit": code,
        "samples": len(samples),
    }
    ok = (result["rss_slope_mb_per_min"] < 1.0 and result["tick_lateness_p99_ms"] < 20.0
          and code == 0)
    result["pass"] = ok
    shutil.rmtree(state, ignore_errors=True)
    if args.json:
        print(json.dumps(result))
    else:
        print(json.dumps(result, indent=2))
        print(f"soak: {result['measured_minutes']} min after {args.warmup_minutes} min warm-up: "
              f"RSS {result['rss_start_mb']} -> {result['rss_end_mb']} MB, slope "
              f"{result['rss_slope_mb_per_min']} MB/min (< 1); tick lateness p50 "
              f"{result['tick_lateness_p50_ms']} ms, p99 {result['tick_lateness_p99_ms']} ms "
              f"(< 20); {load.counts['created']} twins created, {load.counts['deleted']} deleted, "
              f"{load.counts['ws_sessions']} stream sessions: {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
