#!/usr/bin/python3
"""Hostile soak of shiptwin-server (`scripts/soak.sh --hostile`; not part of the CI test command).

Beside --healthy-twins (1000) ordinary twins (RK4, 50 Hz, time scale 1) it runs, for
--duration-s (300) after a short warm-up:
  1. tiny and extreme time scales: PUT (create) and PATCH (merge patch) with time_scale 1e-13 ...
     5e-324, 0, -0, negatives, 1e308, and numbers outside the double range written as JSON text;
     each answer is counted (422 or a harmless 2xx are both fine; a 5xx or a dropped connection
     is an error); an accepted twin is deleted or patched back at once;
  2. CVODE twins at control_hz 100 and time_scale 100, created until the server refuses (429) and
     churned, and CVODE forecasts of 3600 s in a loop (429 is fine);
  3. --stalled-sockets (60) sockets at a time that send a GET of a full telemetry history
     (the server runs with --history-s, 120) or a
     POST of a trajectory forecast and never read the answer (replaced as the server closes
     them), plus paced forecast requests read in full.
Measured throughout: /livez latency (p99 < --livez-p99-ms, 100), every healthy twin's real-time
factor (simulated seconds per wall second between two list scans of GET /api/v1/twins, each
>= --min-rtf, 0.99; the server's own 1 s window value is reported beside it), the server's RSS
(max < --rss-bound-mb, 600), and at the end SIGTERM must end the process within
--shutdown-timeout-s (8, also passed to the server) with exit status 0.
Prints a table and PASS/FAIL; exit status 0 on PASS, 1 on FAIL, 2 when it cannot run.
Loopback only; every loop ends at the deadline and every wait has a timeout. The workload's
random choices use --seed.
"""
import argparse
import http.client
import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from soak import BIN, Http, metric, rss_mb, start_server  # noqa: E402  (the soak harness)

# Time scales that must be refused (422) or harmless; the last ones are JSON text outside the
# double range (underflow to 0, overflow to infinity).
TIME_SCALES = ["1e-13", "1e-15", "1e-20", "1e-50", "1e-100", "1e-200", "1e-300", "1e-307",
               "2.2250738585072014e-308", "1e-310", "4.9e-324", "5e-324", "0", "-0.0", "-1e-13",
               "-5e-324", "1e308", "1.7976931348623157e308", "1e-400", "1e400", "-1e400"]


def percentile(values, q):
    if not values:
        return 0.0
    v = sorted(values)
    return v[min(len(v) - 1, int(q * len(v)))]


class Counts:
    """Thread-safe counters by name."""

    def __init__(self):
        self.lock = threading.Lock()
        self.data = {}

    def add(self, key, n=1):
        with self.lock:
            self.data[key] = self.data.get(key, 0) + n

    def snapshot(self):
        with self.lock:
            return dict(sorted(self.data.items()))


class Hostile:
    def __init__(self, port, args):
        self.port = port
        self.args = args
        self.deadline = 0.0
        self.stop = threading.Event()
        self.counts = Counts()
        self.rng = random.Random(args.seed)
        self.healthy = []
        self.livez_ms = []
        self.rss = []
        self.rtf_interval = {}   # twin -> lowest simulated/wall ratio between two scans
        self.rtf_window_min = None  # lowest server-reported real_time_factor seen
        self.rtf_window_below = 0  # samples of the server's value below --min-rtf
        self.scans = 0

    @staticmethod
    def call(conn, method, path, body=None, timeout=30):
        """soak.Http.call with a failed connection answered as status 0 instead of raised."""
        try:
            return conn.call(method, path, body, timeout=timeout)
        except (OSError, http.client.HTTPException):
            return 0, b""

    def running(self):
        return not self.stop.is_set() and time.monotonic() < self.deadline

    # --- the healthy fleet and its measurement -------------------------------------------------

    def create_healthy(self):
        http = Http(self.port)
        for i in range(self.args.healthy_twins):
            st, data = self.call(http, "PUT", f"/api/v1/twins/healthy-{i:04d}",
                                 {"name": f"healthy {i}", "seed": i,
                                  "sea": {"sea_state": 3 + i % 4}})
            if st in (200, 201):
                self.healthy.append(f"healthy-{i:04d}")
            else:
                self.counts.add(f"healthy create {st}")

    def scan(self, http):
        """-> {id: (t_s, real_time_factor, wall midpoint)} for the healthy twins."""
        out = {}
        cursor = None
        for _ in range(100):  # bounded: 1000 twins are 2 pages of 500
            path = "/api/v1/twins?limit=500" + (f"&cursor={cursor}" if cursor else "")
            t0 = time.monotonic()
            st, data = self.call(http, "GET", path, timeout=30)
            t1 = time.monotonic()
            if st != 200:
                self.counts.add(f"scan {st}")
                return out
            page = json.loads(data)
            for v in page["items"]:
                if v["id"].startswith("healthy-"):
                    out[v["id"]] = (v["t_s"], v.get("real_time_factor", 0.0), (t0 + t1) / 2)
            cursor = page.get("next_cursor")
            if not cursor:
                break
        return out

    def rtf_loop(self):
        http = Http(self.port)
        prev = self.scan(http)
        while self.running():
            self.stop.wait(self.args.scan_s)
            cur = self.scan(http)
            self.scans += 1
            for tid, (t_s, window, wall) in cur.items():
                if tid in prev:
                    p_t, _, p_wall = prev[tid]
                    ratio = (t_s - p_t) / max(wall - p_wall, 1e-9)
                    self.rtf_interval[tid] = min(self.rtf_interval.get(tid, ratio), ratio)
                if self.rtf_window_min is None or window < self.rtf_window_min:
                    self.rtf_window_min = window
                if window < self.args.min_rtf:
                    self.rtf_window_below += 1
            missing = len(self.healthy) - len(cur)
            if missing:
                self.counts.add("healthy twins missing from a scan", missing)
            prev = cur

    def livez_loop(self):
        http = Http(self.port)
        while self.running():
            t0 = time.monotonic()
            st, _ = self.call(http, "GET", "/livez", timeout=10)
            ms = (time.monotonic() - t0) * 1e3
            self.livez_ms.append(ms if st == 200 else 10000.0)
            if st != 200:
                self.counts.add(f"livez {st}")
            self.stop.wait(0.1)

    def rss_loop(self, pid):
        while self.running():
            self.rss.append(rss_mb(pid))
            self.stop.wait(2)

    # --- 1: tiny and extreme time scales ------------------------------------------------------

    def raw(self, method, path, text, content_type="application/json"):
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=15)
        try:
            conn.request(method, path, body=text, headers={"Content-Type": content_type})
            r = conn.getresponse()
            r.read()
            return r.status
        except (OSError, http.client.HTTPException):
            return 0
        finally:
            conn.close()

    def time_scale_loop(self, worker):
        http = Http(self.port)
        base = f"hostile-ts-base-{worker}"
        self.call(http, "PUT", f"/api/v1/twins/{base}", {"name": "time scale target", "seed": 1})
        n = 0
        while self.running():
            n += 1
            value = self.rng.choice(TIME_SCALES)
            tid = f"hostile-ts-{worker}-{n % 50}"
            st = self.raw("PUT", f"/api/v1/twins/{tid}", f'{{"seed": 5, "time_scale": {value}}}')
            self.counts.add(f"1 PUT time_scale {st}")
            if 200 <= st < 300:
                self.raw("DELETE", f"/api/v1/twins/{tid}", None)
            st = self.raw("PATCH", f"/api/v1/twins/{base}", f'{{"time_scale": {value}}}',
                          "application/merge-patch+json")
            self.counts.add(f"1 PATCH time_scale {st}")
            if 200 <= st < 300:
                self.raw("PATCH", f"/api/v1/twins/{base}", '{"time_scale": 1}',
                         "application/merge-patch+json")
            self.stop.wait(0.05)

    # --- 2: CVODE twins and forecasts ---------------------------------------------------------

    def cvode_loop(self):
        http = Http(self.port)
        alive = []
        n = 0
        while self.running():
            n += 1
            st, data = self.call(http, "POST", "/api/v1/twins",
                                 {"name": f"cvode {n}", "seed": n, "integrator": "cvode",
                                  "control_hz": 100, "time_scale": 100})
            self.counts.add(f"2 create cvode x100 {st}")
            if st == 201:
                alive.append(json.loads(data)["id"])
                continue
            # Refused (the load limit): churn one and wait a little.
            if alive:
                old = alive.pop(self.rng.randrange(len(alive)))
                st, _ = self.call(http, "DELETE", f"/api/v1/twins/{old}")
                self.counts.add(f"2 delete cvode {st}")
            self.stop.wait(1.0)
        self.counts.add("2 cvode twins alive at the end", len(alive))

    def cvode_forecast_loop(self, worker):
        http = Http(self.port)
        tid = f"hostile-cvode-forecast-{worker}"
        self.call(http, "PUT", f"/api/v1/twins/{tid}",
                  {"name": "cvode forecast source", "seed": 11, "integrator": "cvode"})
        while self.running():
            st, _ = self.call(http, "POST", f"/api/v1/twins/{tid}/forecast", {"horizon_s": 3600},
                              timeout=120)
            self.counts.add(f"2 forecast cvode 3600 s {st}")
            if st == 429:
                self.stop.wait(0.5)

    # --- 3: requests whose answers are never read ---------------------------------------------

    def stalled_request(self):
        tid = self.rng.choice(self.healthy)
        if self.rng.random() < 0.5:
            text = (f"GET /api/v1/twins/{tid}/telemetry?last_s={self.args.history_s:g} "
                    f"HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        else:
            body = json.dumps({"horizon_s": 3600, "include_trajectory": True,
                               "output_interval_s": 0.2})  # 18001 points, under the cap
            text = (f"POST /api/v1/twins/{tid}/forecast HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                    f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n{body}")
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        s.settimeout(5)
        s.connect(("127.0.0.1", self.port))
        s.sendall(text.encode())
        return s

    def stalled_loop(self):
        open_socks = []  # (socket, opened at)
        while self.running():
            # Replace the ones the server closed (a peek that sees EOF or an error), and the
            # oldest after 30 s, keeping --stalled-sockets open.
            keep = []
            for s, t in open_socks:
                closed = False
                try:
                    s.setblocking(False)
                    closed = s.recv(1, socket.MSG_PEEK) == b""
                except BlockingIOError:
                    pass
                except OSError:
                    closed = True
                if closed or time.monotonic() - t > 30:
                    self.counts.add("3 stalled sockets closed by the server" if closed
                                    else "3 stalled sockets given up after 30 s")
                    s.close()
                else:
                    keep.append((s, t))
            open_socks = keep
            while len(open_socks) < self.args.stalled_sockets and self.running():
                try:
                    open_socks.append((self.stalled_request(), time.monotonic()))
                    self.counts.add("3 stalled requests sent")
                except OSError:
                    self.counts.add("3 stalled connect failed")
                    break
            self.stop.wait(1.0)
        for s, _ in open_socks:
            s.close()

    def paced_forecast_loop(self):
        http = Http(self.port)
        while self.running():
            tid = self.rng.choice(self.healthy)
            st, _ = self.call(http, "POST", f"/api/v1/twins/{tid}/forecast",
                              {"horizon_s": 60, "include_trajectory": True}, timeout=60)
            self.counts.add(f"3 paced forecast {st}")
            self.stop.wait(0.5)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration-s", type=float, default=300)
    ap.add_argument("--warmup-s", type=float, default=10)
    ap.add_argument("--healthy-twins", type=int, default=1000)
    ap.add_argument("--stalled-sockets", type=int, default=60)
    ap.add_argument("--shutdown-timeout-s", type=float, default=8)
    ap.add_argument("--history-s", type=float, default=120,
                    help="the server's --history-s: the rings are full after 2 of the 5 minutes")
    ap.add_argument("--livez-p99-ms", type=float, default=100)
    ap.add_argument("--min-rtf", type=float, default=0.99)
    ap.add_argument("--rss-bound-mb", type=float, default=600)
    ap.add_argument("--scan-s", type=float, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workloads", default="1,2,3",
                    help="which hostile workloads run beside the healthy twins (to find which "
                         "one hurts): 1 time scales, 2 CVODE, 3 unread answers")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if not BIN or not os.path.exists(BIN):
        print(f"SHIPTWIN_SERVER_BIN not set or missing: {BIN!r}", file=sys.stderr)
        return 2
    state = tempfile.mkdtemp(prefix="shiptwin-hostile-")
    try:
        proc, port, log, log_path = start_server(
            state, ["--shutdown-timeout-s", str(args.shutdown_timeout_s),
                    "--history-s", str(args.history_s)])
    except RuntimeError as e:
        print(e, file=sys.stderr)
        return 2
    h = Hostile(port, args)
    t_created = time.monotonic()
    h.create_healthy()
    created_s = time.monotonic() - t_created
    time.sleep(args.warmup_s)
    h.deadline = time.monotonic() + args.duration_s
    workloads = set(args.workloads.split(","))
    threads = [threading.Thread(target=h.rtf_loop), threading.Thread(target=h.livez_loop),
               threading.Thread(target=h.rss_loop, args=(proc.pid,))]
    if "1" in workloads:
        threads += [threading.Thread(target=h.time_scale_loop, args=(w,)) for w in range(2)]
    if "2" in workloads:
        threads += [threading.Thread(target=h.cvode_loop)]
        threads += [threading.Thread(target=h.cvode_forecast_loop, args=(w,)) for w in range(2)]
    if "3" in workloads:
        threads += [threading.Thread(target=h.stalled_loop),
                    threading.Thread(target=h.paced_forecast_loop)]
    for t in threads:
        t.daemon = True
        t.start()
    try:
        while time.monotonic() < h.deadline and proc.poll() is None:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    h.stop.set()
    join_until = time.monotonic() + 20  # a loop still in a long call is left (daemon thread)
    for t in threads:
        t.join(max(0.0, join_until - time.monotonic()))
    end_text = ""
    try:
        end_text = Http(port).call("GET", "/metrics", timeout=10)[1].decode()
    except (OSError, http.client.HTTPException):
        pass
    alive_before_stop = proc.poll() is None
    t_term = time.monotonic()
    if alive_before_stop:
        proc.send_signal(signal.SIGTERM)
    try:
        code = proc.wait(args.shutdown_timeout_s + 20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)
        code = None
    shutdown_s = time.monotonic() - t_term
    log.close()

    rtf = sorted(h.rtf_interval.values())
    rows = []

    def row(name, value, bound, ok):
        rows.append((name, value, bound, "ok" if ok else "FAIL"))
        return ok

    ok = True
    ok &= row("server alive until SIGTERM", "yes" if alive_before_stop else "no (crashed)",
              "yes", alive_before_stop)
    ok &= row("healthy twins created", f"{len(h.healthy)} in {created_s:.1f} s",
              f"{args.healthy_twins}", len(h.healthy) == args.healthy_twins)
    p99 = percentile(h.livez_ms, 0.99)
    ok &= row("/livez latency p50 / p99 / max",
              f"{percentile(h.livez_ms, 0.5):.1f} / {p99:.1f} / "
              f"{max(h.livez_ms) if h.livez_ms else 0:.1f} ms ({len(h.livez_ms)} probes)",
              f"p99 < {args.livez_p99_ms:g} ms", bool(h.livez_ms) and p99 < args.livez_p99_ms)
    below = sum(1 for r in rtf if r < args.min_rtf)
    ok &= row("healthy real-time factor (lowest between scans)",
              f"min {rtf[0]:.4f}, {below} of {len(rtf)} twins below" if rtf else "no scans",
              f"every one >= {args.min_rtf:g}",
              bool(rtf) and len(rtf) == len(h.healthy) and below == 0)
    rows.append(("  server's 1 s window value (reported)",
                 f"min {h.rtf_window_min if h.rtf_window_min is not None else 0:.3f}, "
                 f"{h.rtf_window_below} samples below {args.min_rtf:g} in {h.scans} scans", "", ""))
    rss_max = max(h.rss) if h.rss else float("nan")
    ok &= row("server RSS start / max", f"{h.rss[0] if h.rss else 0:.0f} / {rss_max:.0f} MB",
              f"< {args.rss_bound_mb:g} MB", bool(h.rss) and rss_max < args.rss_bound_mb)
    ok &= row("SIGTERM to exit", f"{shutdown_s:.2f} s, exit status {code}",
              f"<= {args.shutdown_timeout_s:g} s, status 0",
              code == 0 and shutdown_s <= args.shutdown_timeout_s)
    errors = {k: v for k, v in h.counts.snapshot().items()
              if k.split()[-1] in ("0", "500", "502", "503", "504")}
    ok &= row("5xx or dropped answers to the hostile requests",
              ", ".join(f"{k}: {v}" for k, v in errors.items()) or "none", "none", not errors)
    rows.append(("sim load at the end (ticks/s)",
                 f"{metric(end_text, 'shiptwin_sim_load'):.0f} of "
                 f"{metric(end_text, 'shiptwin_sim_load_limit'):.0f}", "", ""))
    rows.append(("tick overruns / skipped", f"{metric(end_text, 'shiptwin_tick_overruns_total'):.0f}"
                 f" / {metric(end_text, 'shiptwin_ticks_skipped_total'):.0f}", "", ""))

    result = {"duration_s": args.duration_s, "rows": rows, "counts": h.counts.snapshot(),
              "pass": bool(ok), "server_log": log_path}
    if args.json:
        print(json.dumps(result))
    else:
        w0 = max(len(r[0]) for r in rows)
        w1 = max(len(str(r[1])) for r in rows)
        w2 = max(len(str(r[2])) for r in rows)
        print(f"hostile soak: {args.duration_s:g} s, {args.healthy_twins} healthy twins, "
              f"workloads {args.workloads}, {args.stalled_sockets} stalled sockets")
        for name, value, bound, verdict in rows:
            print(f"  {name:<{w0}}  {value!s:<{w1}}  {bound!s:<{w2}}  {verdict}")
        print("  requests:")
        for k, v in h.counts.snapshot().items():
            print(f"    {k}: {v}")
        print("PASS" if ok else f"FAIL (server log kept: {log_path})")
    if ok:
        shutil.rmtree(state, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
