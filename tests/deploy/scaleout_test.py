#!/usr/bin/python3
"""Scale-out on loopback (docs/deployment.md): two shiptwin-server replicas, each with its
own --state-dir, behind Debian's nginx configured with docker/nginx/shiptwin-http.conf and
shiptwin-proxy.conf exactly as shipped (only the upstream's two loopback addresses and the listen
port are this test's).

Checks: twins created through the proxy (POST, whose id nginx chooses and passes as X-Twin-Id,
and PUT with client-chosen ids) spread over both replicas, each on exactly one; every one is
reached through the proxy over REST and over WebSocket; a client's X-Twin-Id cannot steer
placement; X-Request-Id passes through; the fleet list through the proxy is one replica's, says
"scope": "replica", and is the same replica's on every request from the same client; while one replica is down its twins answer 502 (never another replica's
404) and the other's keep working; after that replica restarts on its state directory its twins
come back behind the same proxy at the simulated time they had.

Usage: scaleout_test.py --server build/release/server/shiptwin-server [--root .] [--twins 24]
Exit 0 when every expectation holds, 1 otherwise, 77 (skipped) when nginx is not installed or
when the server build says it does not enforce --state-dir yet (then the restore is not checked,
and it says so; everything before the restore still is, and any failure there still exits 1).
"""

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import deploy_util as du  # noqa: E402

SHUTDOWN_TIMEOUT_S = 8


class Replica:
    """One shiptwin-server process on a fixed loopback port with its own state directory."""

    def __init__(self, name, server, static_dir, port, state_dir, log_dir):
        self.name, self.server, self.static_dir = name, server, static_dir
        self.port, self.state_dir, self.log_dir = port, state_dir, log_dir
        self.proc, self.starts = None, 0

    def start(self):
        self.starts += 1
        log = open(os.path.join(self.log_dir, f"{self.name}-{self.starts}.log"), "wb")
        self.proc = subprocess.Popen(
            [self.server, "--host", "127.0.0.1", "--port", str(self.port), "--no-demo",
             "--static-dir", self.static_dir, "--state-dir", self.state_dir,
             "--snapshot-interval-s", "2", "--shutdown-timeout-s", str(SHUTDOWN_TIMEOUT_S),
             "--log-format", "json"],
            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        log.close()
        return du.wait_ready(self.port, 20)

    def stop(self):
        """SIGTERM; returns (exit code or None if it had to be killed, seconds taken)."""
        if not self.proc or self.proc.poll() is not None:
            return (self.proc.returncode if self.proc else None), 0.0
        t0 = time.monotonic()
        self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(timeout=SHUTDOWN_TIMEOUT_S + 5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=5)
            rc = None
        return rc, time.monotonic() - t0

    def log_text(self, start):
        try:
            with open(os.path.join(self.log_dir, f"{self.name}-{start}.log"), "rb") as f:
                return f.read().decode(errors="replace")
        except OSError:
            return ""

    def log_tail(self):
        p = os.path.join(self.log_dir, f"{self.name}-{self.starts}.log")
        try:
            with open(p, "rb") as f:
                return f.read()[-600:].decode(errors="replace")
        except OSError:
            return ""


class Nginx:
    """Debian's nginx in the foreground with a config written into `work`."""

    def __init__(self, nginx, conf_dir, work, port, upstreams):
        self.nginx, self.work, self.port = nginx, work, port
        self.conf = os.path.join(work, "nginx.conf")
        servers = "\n".join(f"        server 127.0.0.1:{p} max_fails=0;" for p in upstreams)
        with open(self.conf, "w") as f:
            f.write(f"""# written by tests/deploy/scaleout_test.py
worker_processes 1;
pid {work}/nginx.pid;
events {{ worker_connections 512; }}
http {{
    include {conf_dir}/shiptwin-http.conf;
    access_log {work}/access.log shiptwin;
    client_body_temp_path {work}/client_body;
    proxy_temp_path {work}/proxy;
    fastcgi_temp_path {work}/fastcgi;
    uwsgi_temp_path {work}/uwsgi;
    scgi_temp_path {work}/scgi;
    upstream shiptwin_replicas {{
        hash $shiptwin_hash_key consistent;
{servers}
        keepalive 16;
        keepalive_timeout 20s;
    }}
    server {{
        listen 127.0.0.1:{port};
        include {conf_dir}/shiptwin-proxy.conf;
    }}
}}
""")
        self.proc = None

    def args(self):
        return [self.nginx, "-p", self.work, "-c", self.conf, "-e", f"{self.work}/error.log"]

    def test_config(self):
        r = subprocess.run(self.args() + ["-t"], capture_output=True, text=True, timeout=30)
        return r.returncode == 0, (r.stdout + r.stderr).strip()

    def start(self):
        self.proc = subprocess.Popen(self.args() + ["-g", "daemon off;"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                     stdin=subprocess.DEVNULL)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            if du.request(self.port, "GET", "/livez", timeout=2)[0] == 200:
                return True
            time.sleep(0.1)
        return False

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGQUIT)  # graceful: finish open requests
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)

    def access_log(self):
        try:
            with open(os.path.join(self.work, "access.log")) as f:
                return f.read()
        except OSError:
            return ""


def state_dir_enforced(replica):
    """False when the server said at start that it accepts --state-dir without enforcing it
    (server/config.cpp NotYetEnforcedFlags: the restore is not implemented in that build)."""
    for line in replica.log_text(1).splitlines():
        if "not enforced" in line and "--state-dir" in line:
            return False
    return True


def stream_url(port, twin_id):
    return f"ws://127.0.0.1:{port}/api/v1/twins/{twin_id}/stream"


def check_streams(fail, port, ids, seconds, when):
    """Every twin's WebSocket through the proxy: hello for that twin, telemetry frames for it."""
    results = du.read_streams([stream_url(port, i) for i in ids], seconds)
    counts = []
    for twin_id, r in zip(ids, results):
        frames = r["frames"]
        counts.append(len(frames))
        fail.check(r["error"] is None, f"{when}: WebSocket of {twin_id} failed: {r['error']}")
        hello_id = ((r["hello"] or {}).get("twin") or {}).get("id")
        fail.check(hello_id == twin_id, f"{when}: hello of {twin_id} names {hello_id}")
        fail.check(len(frames) >= 5, f"{when}: {len(frames)} telemetry frames from {twin_id}")
        fail.check(all(f.get("twin") == twin_id for f in frames),
                   f"{when}: a frame on {twin_id}'s stream belongs to another twin")
        seqs = [f.get("seq") for f in frames]
        fail.check(seqs == sorted(seqs), f"{when}: {twin_id}'s frames are out of order")
    return counts


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--server", required=True)
    ap.add_argument("--root", default=os.getcwd(), help="repository root (docker/nginx, web_static)")
    ap.add_argument("--nginx", default=shutil.which("nginx") or "/usr/sbin/nginx")
    ap.add_argument("--twins", type=int, default=24, help="twins made with POST (plus 4 by PUT)")
    ap.add_argument("--keep", action="store_true", help="keep the work folder (logs)")
    a = ap.parse_args()
    if not os.path.exists(a.nginx):
        print("nginx is not installed (apt-get install nginx): skipping")
        return 77
    root = os.path.abspath(a.root)
    conf_dir = os.path.join(root, "docker", "nginx")
    work = tempfile.mkdtemp(prefix="shiptwin-scaleout.")
    os.chmod(work, 0o755)  # nginx workers run as nobody when the master is root
    fail = du.Failures()
    ports = [du.free_port() for _ in range(3)]
    while len(set(ports)) < 3:
        ports = [du.free_port() for _ in range(3)]
    reps = [Replica(n, os.path.abspath(a.server), os.path.join(root, "web_static"), p,
                    os.path.join(work, f"state-{n}"), work)
            for n, p in (("a", ports[0]), ("b", ports[1]))]
    proxy = Nginx(a.nginx, conf_dir, work, ports[2], [r.port for r in reps])
    print(f"work folder {work}; replicas a=127.0.0.1:{reps[0].port} b=127.0.0.1:{reps[1].port}, "
          f"nginx 127.0.0.1:{proxy.port}", flush=True)
    try:
        for r in reps:
            if not r.start():
                print(f"replica {r.name} did not become ready: {r.log_tail()}")
                return 1
        ok, text = proxy.test_config()
        if not fail.check(ok, f"nginx -t failed: {text}") or not proxy.start():
            print(f"nginx did not start: {open(os.path.join(work, 'error.log')).read()[-800:]}")
            return 1
        P = proxy.port

        # --- create through the proxy -------------------------------------------------------
        ids, names = [], {}
        for i in range(a.twins):
            headers = {"X-Twin-Id": "client-says-here"} if i == 0 else {}
            st, hd, b = du.request(P, "POST", "/api/v1/twins",
                                   {"name": f"scale-{i}", "seed": 100 + i}, headers)
            if not fail.check(st == 201, f"POST #{i} through the proxy answered {st}: {b[:200]}"):
                continue
            tid = json.loads(b)["id"]
            ids.append(tid)
            names[tid] = f"scale-{i}"
            # Without a client X-Request-Id nginx's $request_id is the request id, and its first
            # 24 digits the twin's id.
            fail.check(hd.get("x-request-id", "")[:24] == tid,
                       f"POST #{i}: X-Request-Id {hd.get('x-request-id')} does not begin with the "
                       f"twin id {tid}")
            fail.check(re.fullmatch(r"[0-9a-f]{24}", tid) is not None,
                       f"POST #{i}: id {tid} is not made from nginx's $request_id")
        fail.check(ids and ids[0] != "client-says-here",
                   "a client's X-Twin-Id reached the server through the proxy")
        # A client X-Request-Id is passed through (and the server echoes it).
        st, hd, b = du.request(P, "POST", "/api/v1/twins", {"name": "with-rid"},
                               {"X-Request-Id": "deploy-test-rid-1"})
        if fail.check(st == 201, f"POST with X-Request-Id answered {st}"):
            fail.check(hd.get("x-request-id") == "deploy-test-rid-1",
                       f"X-Request-Id not passed through: got {hd.get('x-request-id')}")
            tid = json.loads(b)["id"]
            ids.append(tid)
            names[tid] = "with-rid"
        # Client-chosen ids with PUT hash on the path like every later request.
        for k in range(4):
            tid = f"chosen-{k}"
            st, _, b = du.request(P, "PUT", f"/api/v1/twins/{tid}", {"name": f"put-{k}"})
            if fail.check(st == 201, f"PUT {tid} through the proxy answered {st}: {b[:200]}"):
                ids.append(tid)
                names[tid] = f"put-{k}"

        # --- placement ------------------------------------------------------------------------
        on = {r.name: set(du.list_ids(r.port)) for r in reps}
        placed = {tid: [n for n, s in on.items() if tid in s] for tid in ids}
        fail.check(all(len(v) == 1 for v in placed.values()),
                   "a twin is not on exactly one replica: "
                   + str({k: v for k, v in placed.items() if len(v) != 1}))
        fail.check(on["a"] | on["b"] == set(ids), "the replicas hold twins nobody created")
        spread = {n: len(s) for n, s in on.items()}
        print(f"placement of {len(ids)} twins: replica a {spread['a']}, replica b {spread['b']}",
              flush=True)
        fail.check(min(spread.values()) > 0, f"twins did not spread over both replicas: {spread}")

        # --- forks through the proxy stay with their source ------------------------------------
        # The fork runs on the source's replica (the path names the source) and the server names
        # it "<source key>--<suffix>", which nginx hashes like the source: later requests find it.
        forks = 0
        for owner in reps:
            sources = sorted(t for t in on[owner.name] if t in names)[:2]
            for src in sources:
                st, _, b = du.request(P, "POST", f"/api/v1/twins/{src}/fork", {})
                if not fail.check(st == 201, f"fork of {src} through the proxy answered {st}: {b[:200]}"):
                    continue
                fid = json.loads(b)["id"]
                fail.check(fid.startswith(src.split("--")[0] + "--"),
                           f"fork {fid} of {src} does not keep the routing key")
                # A fork of the fork keeps the same key.
                st2, _, b2 = du.request(P, "POST", f"/api/v1/twins/{fid}/fork", {"name": f"fork2-{src}"})
                fid2 = json.loads(b2)["id"] if st2 == 201 else None
                fail.check(fid2 is not None and fid2.split("--")[0] == src.split("--")[0],
                           f"fork of the fork {fid} answered {st2} with id {fid2}")
                for f in (fid, fid2):
                    if f is None:
                        continue
                    st, _, doc = du.get_json(P, f"/api/v1/twins/{f}")
                    fail.check(st == 200, f"fork {f} is not reachable through the proxy ({st})")
                    fail.check(f in du.list_ids(owner.port),
                               f"fork {f} is not on its source's replica {owner.name}")
                    if st == 200 and doc:
                        ids.append(f)
                        names[f] = doc.get("name")
                        on[owner.name].add(f)
                        forks += 1
        print(f"forks through the proxy: {forks}, each on its source's replica and reachable",
              flush=True)
        fail.check(forks == 8, f"{forks} of 8 forks reached through the proxy")

        # --- reach every twin through the proxy: REST ----------------------------------------
        for tid in ids:
            st, _, doc = du.get_json(P, f"/api/v1/twins/{tid}")
            fail.check(st == 200 and doc and doc.get("name") == names[tid],
                       f"GET {tid} through the proxy answered {st}")
        st, hd, _ = du.request(P, "PUT", "/api/v1/twins/chosen-0/heading", {"setpoint_deg": 12})
        fail.check(st == 200, f"PUT chosen-0/heading through the proxy answered {st}")
        # A body id on POST cannot be routed (nginx does not read bodies): refused, not misplaced.
        st, _, _ = du.request(P, "POST", "/api/v1/twins", {"id": "in-the-body"})
        fail.check(st == 422, f"POST with a body id through the proxy answered {st}, not 422")
        fail.check(all("in-the-body" not in du.list_ids(r.port) for r in reps),
                   "a POST body id created a twin")

        # --- the fleet list through the proxy is one replica's, says so, and is the same one for
        # the same client every time (so a dashboard's list and multi-twin stream agree) ---------
        lists = []
        for _ in range(6):
            st, _, doc = du.get_json(P, "/api/v1/twins?limit=500")
            if fail.check(st == 200 and doc is not None, f"GET /api/v1/twins through the proxy: {st}"):
                lists.append({t["id"] for t in doc["items"]})
                fail.check(doc.get("scope") == "replica",
                           f"the fleet list says scope {doc.get('scope')!r}, not 'replica'")
        fail.check(bool(lists) and lists[0] in (on["a"], on["b"]),
                   "the fleet list through the proxy is not exactly one replica's")
        fail.check(all(x == lists[0] for x in lists),
                   "the same client got fleet lists of different replicas")

        # --- WebSocket through the proxy --------------------------------------------------------
        counts = check_streams(fail, P, ids, 2.0, "before the restart")
        print(f"WebSocket through the proxy: {len(ids)} streams, {min(counts)}-{max(counts)} "
              f"telemetry frames each in 2 s", flush=True)
        # REST telemetry from the ring buffer (the twins have run for the 2 s above).
        for tid in ids:
            st, _, doc = du.get_json(P, f"/api/v1/twins/{tid}/telemetry?last_s=5")
            fail.check(st == 200 and doc is not None and len(doc.get("items", [])) >= 5,
                       f"GET {tid}/telemetry through the proxy answered {st} "
                       f"({len((doc or {}).get('items', []))} frames)")
        log = proxy.access_log()
        for tid in ids:
            owner = [r for r in reps if tid in on[r.name]][0]
            lines = [ln for ln in log.splitlines() if f"/api/v1/twins/{tid}/stream" in ln]
            fail.check(lines and all(f"upstream=127.0.0.1:{owner.port}" in ln for ln in lines),
                       f"{tid}'s WebSocket upgrade did not go to replica {owner.name}")

        # --- one replica restarts -------------------------------------------------------------
        down = max(reps, key=lambda r: len(on[r.name]))
        up = [r for r in reps if r is not down][0]
        before = {tid: (du.twin_time(P, tid)[1], time.monotonic()) for tid in on[down.name]}
        rc, took = down.stop()
        print(f"replica {down.name} stopped by SIGTERM: exit {rc} in {took:.2f} s", flush=True)
        fail.check(rc == 0, f"replica {down.name} exited {rc} on SIGTERM")
        for tid in sorted(on[down.name])[:4]:
            st, _, _ = du.request(P, "GET", f"/api/v1/twins/{tid}")
            fail.check(st == 502, f"{tid} answered {st} while its replica was down, not 502")
        for tid in sorted(on[up.name])[:4]:
            st, _, _ = du.request(P, "GET", f"/api/v1/twins/{tid}")
            fail.check(st == 200, f"{tid} on the running replica answered {st} during the outage")
        t_restart = time.monotonic()
        if not fail.check(down.start(), f"replica {down.name} did not come back: {down.log_tail()}"):
            return fail.report()
        print(f"replica {down.name} ready again {time.monotonic() - t_restart:.2f} s after its "
              f"restart", flush=True)
        if not state_dir_enforced(down):
            print("restore NOT checked: this shiptwin-server build logs that --state-dir is not "
                  "enforced yet (reliability issue); every other expectation was checked")
            return 77 if not fail.items else fail.report()
        back, gains = 0, []
        for tid, (t1, w1) in before.items():
            st, t2, doc = du.twin_time(P, tid)
            wall = time.monotonic() - w1
            if not fail.check(st == 200, f"{tid} not back behind the proxy after the restart ({st})"):
                continue
            back += 1
            fail.check((doc or {}).get("name") == names[tid], f"{tid} lost its name")
            # Restored at the time it had: not from 0, and no further than the wall time since the
            # read before the stop (time scale 1; it did not run while the replica was down).
            ok = t1 is not None and t2 is not None and t1 <= t2 <= t1 + wall + 0.5
            fail.check(ok, f"{tid}: simulated time {t1} before the restart, {t2} after "
                           f"({wall:.1f} s of wall time between the reads)")
            if ok:
                gains.append((t2 - t1, wall))
        if gains:
            print(f"after the restart: {back}/{len(before)} twins of replica {down.name} back "
                  f"behind the proxy; t_s gained {min(g for g, _ in gains):.2f}-"
                  f"{max(g for g, _ in gains):.2f} s over {min(w for _, w in gains):.2f}-"
                  f"{max(w for _, w in gains):.2f} s of wall time", flush=True)
        check_streams(fail, P, sorted(on[down.name])[:6] + sorted(on[up.name])[:2], 1.5,
                      "after the restart")
        fail.check(set(du.list_ids(down.port)) == on[down.name],
                   f"replica {down.name} holds other twins after the restart")
    finally:
        proxy.stop()
        for r in reps:
            r.stop()
        if not a.keep and not fail.items:
            shutil.rmtree(work, ignore_errors=True)
        else:
            print(f"logs kept in {work}")
    if not fail.items:
        print("scale-out: twins spread over two replicas, reached through nginx over REST and "
              "WebSocket, back after a replica restart")
    return fail.report()


if __name__ == "__main__":
    sys.exit(main())
