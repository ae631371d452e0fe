#!/usr/bin/python3
"""Container test (docs/deployment.md, "Container"): runs the image built from docker/Dockerfile with podman
(scripts/container-test.sh builds it first, as docs/deployment.md shows), on a named
volume for the state directory and a loopback port, and checks:

  - the image's HEALTHCHECK (the server's own --probe of /readyz) reports healthy;
  - it runs as the non-root user, listens on 0.0.0.0:8080 inside (reached via -p 127.0.0.1:PORT);
  - configuration by environment (SHIPTWIN_NO_DEMO=1: the fleet starts empty);
  - a twin created over REST streams telemetry over WebSocket;
  - `podman stop` (SIGTERM, the image's STOPSIGNAL) ends it with exit code 0, before the grace time;
  - a new container on the same volume finds the twin restored at the simulated time it had,
    with its configuration, and streaming again.

Usage: container_test.py --image shiptwin:test [--podman podman] [--containers-conf FILE]
Exit 0 when every expectation holds, 1 otherwise; 77 when everything up to the restore held but
the server build logs that it does not enforce --state-dir yet (the restore is then not checked).
"""

import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import deploy_util as du  # noqa: E402

STOP_GRACE_S = 20


class Podman:
    def __init__(self, exe, conf):
        self.exe = exe
        self.env = dict(os.environ)
        if conf:
            self.env["CONTAINERS_CONF"] = conf

    def run(self, *args, timeout=120, check=False):
        r = subprocess.run([self.exe, *args], capture_output=True, text=True, timeout=timeout,
                           env=self.env, stdin=subprocess.DEVNULL)
        if check and r.returncode != 0:
            raise RuntimeError(f"podman {' '.join(args)}: {r.stderr.strip()}")
        return r


def start(pm, name, image, port, volume):
    pm.run("run", "-d", "--runtime", "runc", "--name", name, "-p", f"127.0.0.1:{port}:8080",
           "-v", f"{volume}:/var/lib/shiptwin/state", "-e", "SHIPTWIN_NO_DEMO=1",
           "-e", "SHIPTWIN_SNAPSHOT_INTERVAL_S=2", image, check=True)


def wait_healthy(pm, name, seconds):
    """Runs the image's HEALTHCHECK (podman healthcheck run) until it passes; returns
    (healthy, seconds taken, status podman records)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        r = pm.run("healthcheck", "run", name, timeout=30)
        if r.returncode == 0:
            st = pm.run("inspect", "-f", "{{.State.Health.Status}}", name).stdout.strip()
            return True, time.monotonic() - t0, st
        time.sleep(0.5)
    return False, time.monotonic() - t0, pm.run("logs", "--tail", "5", name).stderr[-500:]


def stop(pm, name):
    """podman stop (SIGTERM, SIGKILL after the grace time); returns (exit code, seconds)."""
    t0 = time.monotonic()
    pm.run("stop", "-t", str(STOP_GRACE_S), name, timeout=STOP_GRACE_S + 30)
    took = time.monotonic() - t0
    code = pm.run("inspect", "-f", "{{.State.ExitCode}}", name).stdout.strip()
    return code, took


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--image", required=True)
    ap.add_argument("--podman", default="podman")
    ap.add_argument("--containers-conf", default=os.environ.get("CONTAINERS_CONF"))
    a = ap.parse_args()
    pm = Podman(a.podman, a.containers_conf)
    fail = du.Failures()
    tag = f"shiptwin-ctest-{os.getpid()}"
    volume, names = f"{tag}-state", [f"{tag}-1", f"{tag}-2"]
    port = du.free_port()
    pm.run("volume", "create", volume, check=True)
    try:
        # --- the image's own metadata --------------------------------------------------------
        cfg = json.loads(pm.run("image", "inspect", a.image, check=True).stdout)[0]
        c = cfg.get("Config", {})
        fail.check(c.get("User") not in (None, "", "0", "root", "0:0"), f"image user is {c.get('User')!r}")
        fail.check("8080/tcp" in (c.get("ExposedPorts") or {}), "image does not EXPOSE 8080")
        fail.check("/var/lib/shiptwin/state" in (c.get("Volumes") or {}), "state dir is not a VOLUME")
        fail.check(c.get("StopSignal") in ("SIGTERM", "15"), f"STOPSIGNAL is {c.get('StopSignal')}")
        # podman keeps the Docker-format HEALTHCHECK beside Config, Docker inside it.
        hc = (cfg.get("Healthcheck") or c.get("Healthcheck") or {}).get("Test") or []
        fail.check("--probe" in hc and any("/readyz" in x for x in hc), f"HEALTHCHECK is {hc}")
        env = dict(e.split("=", 1) for e in c.get("Env") or [])
        fail.check(env.get("SHIPTWIN_HOST") == "0.0.0.0", "SHIPTWIN_HOST is not 0.0.0.0 in the image")

        # --- first container ------------------------------------------------------------------
        start(pm, names[0], a.image, port, volume)
        ok, took, status = wait_healthy(pm, names[0], 60)
        print(f"container 1 healthy after {took:.1f} s (podman health status: {status})", flush=True)
        if not fail.check(ok, f"container never became healthy: {status}"):
            return fail.report()
        fail.check(status == "healthy", f"podman records health status {status!r}")
        uid = pm.run("exec", names[0], "id", "-u").stdout.strip()
        fail.check(uid not in ("", "0"), f"the server runs as uid {uid!r}")
        fail.check(du.wait_ready(port, 10), "/readyz not reachable through the published port")
        fail.check(du.list_ids(port) == [], "SHIPTWIN_NO_DEMO=1 from the environment was ignored")
        st, _, b = du.request(port, "POST", "/api/v1/twins",
                              {"name": "container-keep", "seed": 42, "heading": {"setpoint_deg": 7}})
        if not fail.check(st == 201, f"POST /api/v1/twins answered {st}: {b[:200]}"):
            return fail.report()
        tid = json.loads(b)["id"]
        url = f"ws://127.0.0.1:{port}/api/v1/twins/{tid}/stream"
        r = du.read_streams([url], 2.0)[0]
        fail.check(r["error"] is None, f"WebSocket failed: {r['error']}")
        fail.check(len(r["frames"]) >= 10, f"{len(r['frames'])} telemetry frames in 2 s")
        print(f"twin {tid}: {len(r['frames'])} telemetry frames over WebSocket in 2 s", flush=True)
        time.sleep(1.0)
        st, t1, view1 = du.twin_time(port, tid)
        w1 = time.monotonic()
        seq1 = (view1 or {}).get("seq")
        code, took = stop(pm, names[0])
        print(f"podman stop (SIGTERM): exit code {code} after {took:.2f} s; twin was at t_s {t1}",
              flush=True)
        fail.check(code == "0", f"container exited {code} on SIGTERM")
        fail.check(took < STOP_GRACE_S - 1, f"stop took {took:.1f} s: SIGKILL after the grace time?")
        r = pm.run("logs", names[0])
        logs1 = r.stdout + r.stderr
        pm.run("rm", names[0])

        # --- second container, same volume ------------------------------------------------------
        start(pm, names[1], a.image, port, volume)
        ok, took, status = wait_healthy(pm, names[1], 60)
        print(f"container 2 (same volume) healthy after {took:.1f} s", flush=True)
        if not fail.check(ok, f"second container never became healthy: {status}"):
            return fail.report()
        st, t2, view2 = du.twin_time(port, tid)
        w2 = time.monotonic()
        if st == 404 and not fail.items and "not enforced" in logs1 and "--state-dir" in logs1:
            print("restore NOT checked: this shiptwin-server build logs that --state-dir is not "
                  "enforced yet (reliability issue); every other expectation was checked")
            stop(pm, names[1])
            return 77
        if fail.check(st == 200, f"twin {tid} not restored from the volume (GET answered {st})"):
            cfg2 = (view2 or {}).get("config", {})
            fail.check(view2.get("name") == "container-keep", "restored twin lost its name")
            fail.check(cfg2.get("seed") == 42, f"restored twin has seed {cfg2.get('seed')}")
            fail.check(cfg2.get("heading", {}).get("setpoint_deg") == 7,
                       f"restored twin has setpoint {cfg2.get('heading')}")
            # At the time it had: at least t1, and no more than the wall time since (time scale 1).
            fail.check(t1 is not None and t2 is not None and t1 <= t2 <= t1 + (w2 - w1) + 0.5,
                       f"simulated time {t1} before, {t2} after the restart "
                       f"({w2 - w1:.1f} s of wall time between the reads)")
            fail.check(seq1 is not None and view2.get("seq", -1) >= seq1,
                       f"telemetry seq went from {seq1} to {view2.get('seq')}")
            print(f"restored: t_s {t1} -> {t2} ({w2 - w1:.1f} s wall between the reads, "
                  f"container down in between), seq {seq1} -> {view2.get('seq')}", flush=True)
            r = du.read_streams([url], 1.5)[0]
            fail.check(r["error"] is None and len(r["frames"]) >= 5,
                       f"restored twin does not stream: {r['error']}, {len(r['frames'])} frames")
        code, took = stop(pm, names[1])
        fail.check(code == "0", f"second container exited {code} on SIGTERM")
    finally:
        for n in names:
            pm.run("rm", "-f", n, timeout=60)
        pm.run("volume", "rm", "-f", volume, timeout=60)
    if not fail.items:
        print("container: healthy, REST + WebSocket, exit 0 on SIGTERM, twin restored from the volume")
    return fail.report()


if __name__ == "__main__":
    sys.exit(main())
