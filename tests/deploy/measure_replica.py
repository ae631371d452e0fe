#!/usr/bin/python3
"""Measures what one replica costs per twin, for the Kubernetes resource requests
(docker/k8s/sizing.json, docs/deployment.md): starts shiptwin-server on a free loopback port with
N twins (default 50 Hz control, 10 Hz telemetry, no subscribers, sea state 5 beam seas), lets them
run, and reads the server's own /proc entry: CPU seconds per wall second (cores) and resident
memory, before and after the twins. Prints one JSON object.

The telemetry history (--history-s simulated seconds at telemetry_hz, 184 bytes a frame) grows
until it is full, so memory right after creation understates a replica that has run for a while:
`--time-scale 20 --until-t 320` runs the twins 20x faster until each holds a full 300 s history
and then measures memory (its CPU figure is then for 20x real time, not for sizing).

Usage: measure_replica.py --server build/release/server/shiptwin-server [--twins 2000] [--seconds 20]
       measure_replica.py --server ... --twins 100 --time-scale 20 --until-t 320
"""

import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import deploy_util as du  # noqa: E402

TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS  # utime + stime


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--server", required=True)
    ap.add_argument("--twins", type=int, default=2000)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--time-scale", type=float, default=1.0)
    ap.add_argument("--until-t", type=float, default=0.0,
                    help="before measuring, wait (at most 600 s) until the twins reach this t_s")
    a = ap.parse_args()
    port = du.free_port()
    proc = subprocess.Popen([a.server, "--host", "127.0.0.1", "--port", str(port), "--no-demo",
                             "--max-twins", str(a.twins + 10), "--log-level", "warn"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        if not du.wait_ready(port, 20):
            print("server did not become ready")
            return 1
        time.sleep(1.0)
        base_rss = rss_kib(proc.pid)
        c0, w0 = cpu_seconds(proc.pid), time.monotonic()
        time.sleep(3.0)
        idle_cores = (cpu_seconds(proc.pid) - c0) / (time.monotonic() - w0)
        ids = []
        for i in range(a.twins):
            st, _, b = du.request(port, "POST", "/api/v1/twins",
                                  {"name": f"m{i}", "seed": i,
                                   "time_scale": a.time_scale,
                                   "sea": {"sea_state": 5, "encounter_angle_deg": 90}})
            if st != 201:
                print(f"twin {i}: POST answered {st}")
                return 1
            ids.append(json.loads(b)["id"])
        time.sleep(5.0)  # past start-up transients
        sample = ids[:: max(1, a.twins // 20)]
        deadline = time.monotonic() + 600
        while a.until_t > 0 and time.monotonic() < deadline:
            if min(du.twin_time(port, i)[1] for i in sample) >= a.until_t:
                break
            time.sleep(1.0)
        t0 = {i: du.twin_time(port, i)[1] for i in sample}
        c0, w0 = cpu_seconds(proc.pid), time.monotonic()
        time.sleep(a.seconds)
        c1, w1 = cpu_seconds(proc.pid), time.monotonic()
        t1 = {i: du.twin_time(port, i)[1] for i in sample}
        wall = w1 - w0
        rss = rss_kib(proc.pid)
        cores = (c1 - c0) / wall
        out = {
            "twins": a.twins,
            "time_scale": a.time_scale,
            "t_s_min": round(min(t1.values()), 1),
            "window_s": round(wall, 2),
            "cores_busy": round(cores, 3),
            "cores_idle_server": round(idle_cores, 4),
            "millicores_per_twin": round(1000 * (cores - idle_cores) / a.twins, 4),
            "rss_base_kib": base_rss,
            "rss_kib": rss,
            "kib_per_twin": round((rss - base_rss) / a.twins, 1),
            "worst_real_time_factor": round(min((t1[i] - t0[i]) / wall for i in sample) / a.time_scale, 3),
            "machine_cores": os.cpu_count(),
            "load_average_1m": round(os.getloadavg()[0], 2),
        }
        print(json.dumps(out))
        return 0
    finally:
        proc.terminate()  # SIGTERM: the server shuts down cleanly
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


if __name__ == "__main__":
    sys.exit(main())
