#!/usr/bin/python3
"""Polar jobs (docs/performance.md "Polar jobs"): the issue's polar — 36 courses x 8 speeds x
4 seeds x 600 s of statistics, settling on top — through a real server's job threads.

  offline   shiptwin-sim polar scenarios/polar-ss5.json --threads 1: simulated s per CPU s of one
            core, the reference a job thread is compared with
  alone     a server with --job-threads 2 and one twin: the job's wall time, and its throughput
            per job thread against the offline rate
  beside    the same polar on a server with --job-threads 2 and 1,000 real-time twins: their
            real-time factor (simulated time gained / wall time, every twin) and the p99 of the
            control ticks' lateness (the server's histogram) while the job runs

Loopback only, bounded waits. Prints a table and, with --json, the figures."""
import argparse
import json
import os
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import Server, create_twins, fraction_at_most, histogram_quantile, histogram_window, log  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIO = os.path.join(ROOT, "scenarios", "polar-ss5.json")


def load_scenario():
    with open(SCENARIO, encoding="utf-8") as f:
        sc = json.load(f)
    polar = sc.pop("polar")
    twin = {k: v for k, v in sc.items() if k not in ("duration_s", "output_interval_s", "events")}
    return twin, polar


def offline_rate(build):
    sim = os.path.join(build, "tools", "shiptwin-sim")
    t0 = time.monotonic()
    r = subprocess.run([sim, "polar", SCENARIO, "--threads", "1", "--csv"], capture_output=True,
                       text=True, timeout=900)
    if r.returncode != 0:
        raise RuntimeError(f"shiptwin-sim polar failed: {r.stderr[-500:]}")
    m = re.search(r"([\d.]+) simulated s in ([\d.]+) s wall, ([\d.]+) s CPU .*: (\d+) simulated s "
                  r"per CPU s", r.stderr)
    return {"simulated_s": float(m.group(1)), "wall_s": float(m.group(2)),
            "cpu_s": float(m.group(3)), "sim_s_per_cpu_s": float(m.group(4)),
            "elapsed_s": round(time.monotonic() - t0, 2)}


def twin_times(server):
    """{id: (t_s, wall)} for every twin, page by page."""
    out, cursor = {}, ""
    for _ in range(100):
        path = "/api/v1/twins?limit=500" + (f"&cursor={cursor}" if cursor else "")
        w0 = time.monotonic()
        page = server.json("GET", path)
        w1 = time.monotonic()
        for v in page["items"]:
            out[v["id"]] = (v["t_s"], (w0 + w1) / 2)
        cursor = page.get("next_cursor")
        if not cursor:
            break
    return out


def run_polar(server, tid, polar, timeout_s=300):
    view = server.json("POST", f"/api/v1/twins/{tid}/polar", polar)
    job = view["id"]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        time.sleep(0.25)
        view = server.json("GET", f"/api/v1/jobs/{job}")
        if view["status"] in ("done", "failed", "cancelled"):
            break
    if view["status"] != "done":
        raise RuntimeError(f"job {job} ended {view['status']}: {view.get('error')}")
    return view


def alone(build, twin, polar, threads):
    server = Server(os.path.join(build, "server", "shiptwin-server"),
                    ["--no-demo", "--job-threads", str(threads), "--log-level", "warn"])
    try:
        server.json("PUT", "/api/v1/twins/polar", twin)
        time.sleep(2)
        cpu0 = server.cpu_s()
        view = run_polar(server, "polar", polar)
        cpu = server.cpu_s() - cpu0
        sim = view["progress"]["simulated_s"]
        wall = view["elapsed_s"]
        return {"wall_s": round(wall, 2), "simulated_s": round(sim),
                "server_cpu_s": round(cpu, 2),
                "sim_s_per_thread_s": round(sim / (wall * threads)),
                "sim_s_per_cpu_s": round(sim / cpu) if cpu > 0 else 0,
                "cells": view["progress"]["cells_total"]}
    finally:
        server.stop()


def beside(build, twin, polar, threads, n):
    server = Server(os.path.join(build, "server", "shiptwin-server"),
                    ["--no-demo", "--job-threads", str(threads), "--log-level", "warn",
                     "--max-twins", str(n + 10)])
    try:
        fleet = {"sea": {"sea_state": 5, "encounter_angle_deg": 135},
                 "controller": {"mode": "vsc"}, "telemetry_hz": 1}
        create_twins(server, n, lambda i: (f"t{i:05d}", dict(fleet, seed=i + 1)))
        server.json("PUT", "/api/v1/twins/polar", twin)
        time.sleep(5)  # the fleet's pacing settles
        t0, m0 = twin_times(server), server.metrics()
        view = run_polar(server, "polar", polar)
        m1, t1 = server.metrics(), twin_times(server)
        rtf = sorted((t1[k][0] - t0[k][0]) / (t1[k][1] - t0[k][1]) for k in t0 if k in t1)
        rows = histogram_window(m0, m1, "shiptwin_tick_lateness_seconds")
        return {"twins": n, "wall_s": round(view["elapsed_s"], 2),
                "rtf_min": round(rtf[0], 4), "rtf_p1": round(rtf[len(rtf) // 100], 4),
                "twins_below_0_99": sum(1 for v in rtf if v < 0.99),
                "lateness_p99_ms": round(histogram_quantile(rows, 0.99) * 1e3, 3),
                "ticks_within_10ms": round(fraction_at_most(rows, 0.01), 6)}
    finally:
        server.stop()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build", "release"))
    ap.add_argument("--job-threads", type=int, default=2)
    ap.add_argument("--twins", type=int, default=1000)
    ap.add_argument("--phases", default="offline,alone,beside")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    twin, polar = load_scenario()
    out = {"polar": polar}
    phases = args.phases.split(",")
    if "offline" in phases:
        log("offline: shiptwin-sim polar --threads 1")
        out["offline"] = offline_rate(args.build)
    if "alone" in phases:
        log(f"alone: a server with --job-threads {args.job_threads}")
        out["alone"] = alone(args.build, twin, polar, args.job_threads)
    if "beside" in phases:
        log(f"beside: {args.twins} real-time twins")
        out["beside"] = beside(args.build, twin, polar, args.job_threads, args.twins)
    if "offline" in out and "alone" in out:
        out["alone"]["per_thread_vs_offline"] = round(
            out["alone"]["sim_s_per_thread_s"] / out["offline"]["sim_s_per_cpu_s"], 3)
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print("polar: 36 courses x 8 speeds x 4 seeds x 600 s (scenarios/polar-ss5.json)")
    if "offline" in out:
        o = out["offline"]
        print(f"  offline   shiptwin-sim, 1 thread: {o['simulated_s']:.0f} simulated s in "
              f"{o['cpu_s']:.2f} CPU s = {o['sim_s_per_cpu_s']:.0f} simulated s per CPU s")
    if "alone" in out:
        a = out["alone"]
        print(f"  alone     --job-threads {args.job_threads}: {a['wall_s']} s wall (target <= 10), "
              f"{a['sim_s_per_thread_s']} simulated s per thread-second"
              + (f" = {a['per_thread_vs_offline']:.0%} of offline (target >= 80 %)"
                 if "per_thread_vs_offline" in a else ""))
    if "beside" in out:
        b = out["beside"]
        print(f"  beside    {b['twins']} twins: polar {b['wall_s']} s wall; twins' RTF min "
              f"{b['rtf_min']} (target >= 0.99, {b['twins_below_0_99']} below), lateness p99 "
              f"{b['lateness_p99_ms']} ms (target < 10; {b['ticks_within_10ms']:.4%} within)")


if __name__ == "__main__":
    main()
