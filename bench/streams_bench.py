#!/usr/bin/python3
"""Interop streaming benchmark: what a shiptwin-server with 1,000 twins sustains on its Signal K
stream and its NMEA 0183 HTTP streams, and the server CPU that costs.

One server (127.0.0.1, a free port, --no-demo) runs N twins (default 1,000) at the default 50 Hz
control and 10 Hz telemetry. Then, one phase after the other, each for --window seconds after
the clients are connected and --warmup seconds have passed:

  baseline      no stream client: the CPU of simulating the fleet (the reference)
  signalk_all   one WebSocket client on /signalk/v1/stream?subscribe=all: every twin's deltas
  signalk_twin  one client per twin: ?subscribe=none, then a subscribe message for the twin's
                context (vessels.urn:mrn:signalk:uuid:<UUID v5 of its id>), path "*", period
                = one telemetry period
  signalk_self  --self-clients clients on ?subscribe=self (all on the server's self twin)
  nmea_http     one GET /api/v1/twins/{id}/nmea stream per twin (default 10 sentence sets/s)

Per phase: messages per second received (deltas; NMEA sentences), values per second (Signal K
path values), bytes per second, the server's CPU (utime + stime from /proc/<pid>/stat over the
window, in % of one core), its CPU above the baseline per 1,000 messages, and this client's own
CPU (a client near 100 % of a core is the bottleneck, not the server: the figures then say what
one Python client takes, which the table marks). The client is Python (asyncio,
python3-websockets from Debian); it counts messages and parses every Signal K delta.

Everything talks to 127.0.0.1; every wait is bounded; the server is stopped at the end.
Usage: /usr/bin/python3 bench/streams_bench.py [--build build/release] [--twins 1000]
       [--window 10] [--phases baseline,signalk_all,signalk_twin,signalk_self,nmea_http]
       [--json out.json] [--server-arg=--flag ...]
"""
import argparse
import asyncio
import json
import os
import resource
import sys
import time
import uuid

import websockets

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import Server, create_twins, loadavg, log  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# docs/api.md "Signal K": a twin's vessel key is the UUID v5 of its id in this namespace.
TWIN_NAMESPACE = uuid.UUID("a1f0c4d2-5e3b-4c7a-9b1d-2f6e8a0c3d57")
PHASES = ["baseline", "signalk_all", "signalk_twin", "signalk_self", "nmea_http"]


def twin_id(i):
    return f"t{i:04d}"


def vessel_context(tid):
    return f"vessels.urn:mrn:signalk:uuid:{uuid.uuid5(TWIN_NAMESPACE, tid)}"


def server_flags(extra):
    return ["--no-demo", "--log-level", "warn", "--history-s", "5", "--max-connections", "5000",
            "--max-subscribers-per-twin", "4096", "--signalk-self", twin_id(0), *extra]


def create_fleet(server, n):
    create_twins(server, n, lambda i: (twin_id(i), {"seed": i + 1}), "twins", join_s=300,
                 snippet=200)


class Counter:
    def __init__(self):
        self.messages = 0
        self.values = 0
        self.bytes = 0
        self.contexts = set()
        self.connected = 0
        self.failed = 0
        self.closed = 0


async def signalk_client(url, counter, stop, sem, subscribe=None, parse=True):
    try:
        async with sem:
            ws = await asyncio.wait_for(websockets.connect(url, max_size=2 ** 24, compression=None,
                                                           open_timeout=20, ping_interval=None),
                                        30)
    except Exception:
        counter.failed += 1
        return
    counter.connected += 1
    try:
        if subscribe is not None:
            await ws.send(json.dumps(subscribe))
        while not stop.is_set():
            try:
                msg = await asyncio.wait_for(ws.recv(), 1.0)
            except asyncio.TimeoutError:
                continue
            counter.bytes += len(msg)
            if not parse:
                counter.messages += 1
                continue
            try:
                d = json.loads(msg)
            except ValueError:
                continue
            ups = d.get("updates") if isinstance(d, dict) else None
            if not ups:
                continue  # the hello, an answer
            counter.messages += 1
            counter.contexts.add(d.get("context"))
            for u in ups:
                counter.values += len(u.get("values") or ())
    except websockets.ConnectionClosed:
        counter.closed += 1
    finally:
        await ws.close()


async def nmea_client(port, tid, counter, stop, sem):
    try:
        async with sem:
            reader, writer = await asyncio.wait_for(asyncio.open_connection("127.0.0.1", port), 20)
            writer.write(f"GET /api/v1/twins/{tid}/nmea HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
                         .encode())
            await writer.drain()
            head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), 20)
    except Exception:
        counter.failed += 1
        return
    if not head.startswith(b"HTTP/1.1 200"):
        counter.failed += 1
        writer.close()
        return
    counter.connected += 1
    try:
        while not stop.is_set():
            try:
                chunk = await asyncio.wait_for(reader.read(65536), 1.0)
            except asyncio.TimeoutError:
                continue
            if not chunk:
                counter.closed += 1
                break
            counter.bytes += len(chunk)
            counter.messages += chunk.count(b"$")  # one '$' per sentence (chunk sizes are hex)
    finally:
        writer.close()


async def run_phase(server, name, args):
    counter = Counter()
    stop = asyncio.Event()
    base = f"ws://127.0.0.1:{server.port}/signalk/v1/stream"
    period_ms = 100
    sem = asyncio.Semaphore(50)  # connection attempts in flight

    coros = []
    if name == "signalk_all":
        coros = [lambda: signalk_client(base + "?subscribe=all", counter, stop, sem)]
    elif name == "signalk_twin":
        for i in range(args.twins):
            sub = {"context": vessel_context(twin_id(i)),
                   "subscribe": [{"path": "*", "period": period_ms}]}
            coros.append(lambda sub=sub: signalk_client(base + "?subscribe=none", counter, stop, sem,
                                                        subscribe=sub))
    elif name == "signalk_self":
        coros = [lambda: signalk_client(base + "?subscribe=self", counter, stop, sem)
                 for _ in range(args.self_clients)]
    elif name == "nmea_http":
        coros = [lambda tid=twin_id(i): nmea_client(server.port, tid, counter, stop, sem)
                 for i in range(args.twins)]
    tasks = [asyncio.ensure_future(c()) for c in coros]
    t_connect = time.monotonic()
    while counter.connected + counter.failed < len(coros) and time.monotonic() - t_connect < 120:
        await asyncio.sleep(0.1)
    connect_s = time.monotonic() - t_connect
    await asyncio.sleep(args.warmup)
    m0, v0, b0 = counter.messages, counter.values, counter.bytes
    cpu0, ru0, w0 = server.cpu_s(), resource.getrusage(resource.RUSAGE_SELF), time.monotonic()
    await asyncio.sleep(args.window)
    m1, v1, b1 = counter.messages, counter.values, counter.bytes
    cpu1, ru1, w1 = server.cpu_s(), resource.getrusage(resource.RUSAGE_SELF), time.monotonic()
    rss = server.rss_mib()
    stop.set()
    if tasks:
        await asyncio.wait(tasks, timeout=30)
    wall = w1 - w0
    client_cpu = (ru1.ru_utime - ru0.ru_utime + ru1.ru_stime - ru0.ru_stime) / wall
    return {
        "phase": name, "clients": len(coros), "connected": counter.connected,
        "failed": counter.failed, "closed_early": counter.closed, "connect_s": round(connect_s, 2),
        "messages_per_s": round((m1 - m0) / wall, 1), "values_per_s": round((v1 - v0) / wall, 1),
        "bytes_per_s": round((b1 - b0) / wall), "contexts": len(counter.contexts),
        "server_cpu_pct": round(100 * (cpu1 - cpu0) / wall, 1), "server_rss_mib": round(rss, 1),
        "client_cpu_pct": round(100 * client_cpu, 1), "window_s": round(wall, 2),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build", "release"))
    ap.add_argument("--twins", type=int, default=1000)
    ap.add_argument("--self-clients", type=int, default=100)
    ap.add_argument("--window", type=float, default=10.0)
    ap.add_argument("--warmup", type=float, default=2.0)
    ap.add_argument("--phases", default=",".join(PHASES))
    ap.add_argument("--json")
    ap.add_argument("--server-arg", action="append", default=[])
    args = ap.parse_args()
    phases = [p for p in args.phases.split(",") if p]
    unknown = set(phases) - set(PHASES)
    if unknown:
        ap.error(f"unknown phases {sorted(unknown)}; known: {PHASES}")
    if not 1 <= args.twins <= 10000 or not 1 <= args.window <= 600:
        ap.error("--twins in [1, 10000], --window in [1, 600]")
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    binary = os.path.join(args.build, "server", "shiptwin-server")
    server = Server(binary, server_flags(args.server_arg))
    results = []
    try:
        t0 = time.monotonic()
        create_fleet(server, args.twins)
        log(f"{args.twins} twins created in {time.monotonic() - t0:.1f} s")
        status, body = server.request("GET", "/signalk/v1/api/self")
        if status != 200 or json.loads(body) != vessel_context(twin_id(0)):
            raise RuntimeError(f"/signalk/v1/api/self answered {status} {body[:200]!r}, "
                               f"expected {vessel_context(twin_id(0))!r}")
        time.sleep(2)
        for name in phases:
            log(f"phase {name} ...")
            r = asyncio.run(asyncio.wait_for(run_phase(server, name, args),
                                             args.window + args.warmup + 300))
            log(json.dumps(r))
            results.append(r)
            time.sleep(1)
    finally:
        server.stop()
    base = next((r for r in results if r["phase"] == "baseline"), None)
    for r in results:
        extra = r["server_cpu_pct"] - base["server_cpu_pct"] if base else None
        r["server_cpu_above_baseline_pct"] = None if extra is None else round(extra, 1)
        r["server_us_per_message"] = (round(1e4 * extra / r["messages_per_s"], 2)
                                      if extra is not None and r["messages_per_s"] > 0 else None)
    meta = {"twins": args.twins, "window_s": args.window, "cores": os.cpu_count(),
            "loadavg_end": loadavg(),
            "server_args": args.server_arg}
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"meta": meta, "results": results}, f, indent=2)
    print(f"\nstreams benchmark: {args.twins} twins (50 Hz control, 10 Hz telemetry), "
          f"{args.window:g} s windows, {os.cpu_count()} cores, load {meta['loadavg_end']}")
    hdr = (f"{'phase':<13} {'clients':>7} {'conn':>5} {'msg/s':>9} {'values/s':>10} "
           f"{'MB/s':>6} {'ctx':>5} {'srv CPU%':>8} {'+CPU%':>6} {'us/msg':>7} {'cli CPU%':>8}")
    print(hdr)
    for r in results:
        bound = " (client-bound)" if r["client_cpu_pct"] >= 90 else ""
        print(f"{r['phase']:<13} {r['clients']:>7} {r['connected']:>5} {r['messages_per_s']:>9.0f} "
              f"{r['values_per_s']:>10.0f} {r['bytes_per_s'] / 1e6:>6.2f} {r['contexts']:>5} "
              f"{r['server_cpu_pct']:>8.1f} "
              f"{(r['server_cpu_above_baseline_pct'] if r['server_cpu_above_baseline_pct'] is not None else float('nan')):>6.1f} "
              f"{(r['server_us_per_message'] if r['server_us_per_message'] is not None else float('nan')):>7.2f} "
              f"{r['client_cpu_pct']:>8.1f}{bound}")
    print("msg = a Signal K delta or an NMEA sentence; +CPU% = server CPU above the baseline "
          "(% of one core); us/msg = that per message")


if __name__ == "__main__":
    main()
