#!/usr/bin/python3
"""Measured-twin benchmark: N measured twins (default 2,000) each fed a measurement at 10 Hz, and
how long the server takes from an item's arrival to the estimate having been updated with it.

One server (127.0.0.1, a free port, --no-demo). First a simulated "truth" twin (sea state 5,
90°, VSC, time scale 100) runs until it has --record-s of telemetry, which is read back and
becomes the ship the measured twins follow: roll φ, heading ψ, yaw rate r (with the issue's
sensor noise, σ 0.05°, 0.1°, 0.05°/s, seeded), rudder δ and fin force as known inputs — the
issue's target case. Twin i starts at its own offset into the recording; its ship time advances
0.1 s per item. Then N measured twins are created (PUT /api/v1/twins/m<i>, "source": "measured").

Feeding (--transport):
  ws    (default) one WebSocket per twin, its own stream (GET /api/v1/twins/{id}/stream?hz=0.1,
        so the telemetry coming back is one frame in 10 s), one {"op": "measure", "items": [...]}
        message per twin every --batch-s (default 0.1 s: one item per message, N × 10 messages per
        second; 0.5: five items, N × 2). The sockets are
        spread over --clients load processes (default 2); each process sends its twins' items on
        a 1 ms schedule of phases (twin i at phase i mod 100), so the load is even within the
        0.1 s period, not a burst.
  rest  POST /api/v1/twins/{id}/measurements with the twin's items of the last --batch-s
        (default 0.5 s: 5 items per request, N × 2 requests per second) over --rest-conns
        keep-alive connections per process, one request in flight per connection.
Per item the server's arrival → applied latency is read from its Prometheus histogram
(shiptwin_measurement_latency_seconds: from the batch's arrival to each of its items applied;
--latency-metric names another; the difference of two scrapes, so only the window's items); the
client measures send → answer (the measure_ack on the stream, the 202 of the POST) as well,
which adds the loopback and the client's own delay to it.

Reported over --window seconds after --warmup: the latency p50 / p99 (server histogram and
client), items per second accepted (shiptwin_measurements_accepted_total) and rejected (by
reason), the server's CPU in cores (/proc/<pid>/stat) and above the idle fleet's (measured
before the feed starts), the estimator's µs per update (shiptwin_estimator_update_seconds:
sum / count over the window), the tracking statuses (shiptwin_measured_twins), the load
processes' own CPU (a client near a core each is the limit, not the server: the table says so)
and how late the clients sent against their schedule.

The load client is Python (standard library only, /usr/bin/python3) with its own minimal
RFC 6455 framing: frames are masked with the all-zero key (valid framing: XOR with it changes
nothing), so a message costs a header and one send. Everything is on 127.0.0.1, every wait is
bounded, the server and the load processes are stopped at the end (by their pids).
Usage: /usr/bin/python3 bench/measured_bench.py [--build build/release | --server-bin BIN]
       [--twins 2000] [--hz 10] [--transport ws|rest] [--clients 2] [--window 20] [--warmup 5]
       [--json out.json] [--server-arg=--flag ...]
"""
import argparse
import base64
import json
import math
import multiprocessing
import os
import random
import re
import resource
import selectors
import socket
import struct
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402
from benchlib import (Server, by_label, fraction_at_most, histogram_quantile,  # noqa: E402
                      histogram_window, loadavg, log, total, ws_frame)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Sensor noise of the target case (roll, heading, yaw rate), in the wire's units.
NOISE = {"phi_deg": 0.05, "psi_deg": 0.1, "r_deg_s": 0.05}
STREAM_HZ = 0.1  # telemetry frames the per-twin stream sends back (a stride of the twin's rate)


def twin_id(i):
    return f"m{i:05d}"


# ------------------------------------------------------------------------------------------------
# the server (benchlib.Server), its /metrics (benchlib.parse_prometheus, the histogram helpers)


def server_flags(twins, extra):
    return ["--no-demo", "--log-level", "warn", "--history-s", "400", "--max-connections",
            str(twins + 500), "--max-twins", str(twins + 100), *extra]


def find_latency_family(metrics, wanted):
    if wanted and metrics["types"].get(wanted) == "histogram":
        return wanted
    for name, kind in sorted(metrics["types"].items()):
        if (kind == "histogram" and name.startswith("shiptwin_measurement")
                and re.search(r"latency|delay|apply|applied|age", name)):
            return name
    return None


def percentile(sorted_values, q):
    if not sorted_values:
        return None
    k = min(len(sorted_values) - 1, max(0, int(math.ceil(q * len(sorted_values))) - 1))
    return sorted_values[k]


# ------------------------------------------------------------------------------------------------
# the ship: a simulated twin's telemetry, read back


def record_truth(server, seconds):
    tid = "truth"
    server.json("PUT", f"/api/v1/twins/{tid}",
                {"seed": 7, "time_scale": 100, "sea": {"sea_state": 5, "encounter_angle_deg": 90},
                 "controller": {"mode": "vsc"}})
    deadline = time.monotonic() + seconds / 100 * 3 + 30
    while server.json("GET", f"/api/v1/twins/{tid}")["t_s"] < seconds + 1:
        if time.monotonic() > deadline:
            raise RuntimeError("the truth twin did not reach the recording length")
        time.sleep(0.25)
    server.json("POST", f"/api/v1/twins/{tid}/pause")
    frames, cursor = [], None
    while True:
        q = f"?limit=5000&cursor={cursor}" if cursor else f"?last_s={seconds}&limit=5000"
        page = server.json("GET", f"/api/v1/twins/{tid}/telemetry{q}")
        frames += page["items"]
        cursor = page.get("next_cursor")
        if not cursor or not page["items"]:
            break
    server.request("DELETE", f"/api/v1/twins/{tid}")
    frames.sort(key=lambda f: f["seq"])
    keep = ("t_s", "phi_deg", "psi_deg", "r_deg_s", "delta_deg", "fin_force_n")
    rows = [tuple(f[k] for k in keep) for f in frames if all(f.get(k) is not None for k in keep)]
    if len(rows) < 100:
        raise RuntimeError(f"only {len(rows)} frames recorded")
    return rows


def create_fleet(server, n):
    def twin(i):
        return twin_id(i), {"seed": i + 1, "source": "measured",
                            "sea": {"sea_state": 5, "encounter_angle_deg": 90}}

    benchlib.create_twins(server, n, twin, "measured twins", join_s=600, snippet=300)


# ------------------------------------------------------------------------------------------------
# the load processes


class Feed:
    """Twin i's items: the recording from its offset, noise from a seeded table."""

    def __init__(self, rows, n_twins, samples_needed, seed=1):
        self.rows = rows
        span = max(1, len(rows) - samples_needed - 1)
        self.offsets = [(i * 7919) % span for i in range(n_twins)]
        rng = random.Random(seed)
        self.noise = [[rng.gauss(0.0, s) for _ in range(8192)] for s in NOISE.values()]

    def item(self, i, k):
        r = self.rows[(self.offsets[i] + k) % len(self.rows)]
        t0 = self.rows[self.offsets[i]][0]
        j = (i * 131 + k) % 8192
        psi = (r[2] + self.noise[1][j]) % 360.0
        return ('{"t_s":%.3f,"phi_deg":%.4f,"psi_deg":%.3f,"r_deg_s":%.4f,"delta_deg":%.3f,'
                '"fin_force_n":%.1f}' % (1000.0 + r[0] - t0, r[1] + self.noise[0][j], psi,
                                         r[3] + self.noise[2][j], r[4], r[5]))



def ws_connect(port, path, timeout=20):
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
               "Sec-WebSocket-Version: 13\r\n\r\n").encode())
    buf = b""
    while b"\r\n\r\n" not in buf:
        chunk = s.recv(65536)
        if not chunk:
            raise ConnectionError(f"closed during the upgrade of {path}")
        buf += chunk
    head, rest = buf.split(b"\r\n\r\n", 1)
    if not head.startswith(b"HTTP/1.1 101"):
        raise ConnectionError(f"{path}: {head.splitlines()[0].decode(errors='replace')}")
    s.setblocking(False)
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return s, bytearray(rest)


class WsConn:
    __slots__ = ("sock", "rbuf", "wbuf", "sent_at", "frag", "index", "dead")

    def __init__(self, sock, rbuf, index):
        self.sock, self.rbuf, self.wbuf, self.index = sock, rbuf, bytearray(), index
        self.dead = False
        self.sent_at = []  # (scheduled, sent) times of the messages not answered yet, oldest first
        self.frag = None


class Stats:
    def __init__(self, w0, w1):
        self.w0, self.w1 = w0, w1
        self.sent = self.answered = self.accepted_items = self.errors = 0
        self.rejected = {}
        self.latencies = []
        self.late = []
        self.first_errors = []
        self.max_wbuf = 0
        self.received = 0  # messages from the server, any type, whole run
        self.ru0 = None  # getrusage at the first turn of the schedule at or after w0
        self.cpu_s = 0.0

    def cpu_tick(self, now):
        """Starts this process's CPU account once the window has begun (each turn of the loop)."""
        if self.ru0 is None and now >= self.w0:
            self.ru0 = resource.getrusage(resource.RUSAGE_SELF)

    def cpu_stop(self):
        """Ends it (right after the loop): cpu_s, 0 when the window never began."""
        ru1 = resource.getrusage(resource.RUSAGE_SELF)
        if self.ru0 is not None:
            self.cpu_s = ru1.ru_utime - self.ru0.ru_utime + ru1.ru_stime - self.ru0.ru_stime

    def answer(self, due, sent_at, now):
        """An answer to the message scheduled at `due` and sent at `sent_at`."""
        if self.w0 <= due < self.w1:
            self.answered += 1
            self.latencies.append(now - sent_at)

    def count_ack(self, body):
        """The accepted items and the rejections (by reason) of a measure_ack or a 202's body."""
        try:
            ack = json.loads(body)
            self.accepted_items += int(ack.get("accepted", 0))
            for rej in ack.get("rejected") or ():
                reason = str(rej.get("reason"))
                self.rejected[reason] = self.rejected.get(reason, 0) + 1
        except ValueError:
            pass

    def error(self, text):
        """An error answer; the first 3 are kept."""
        self.errors += 1
        if len(self.first_errors) < 3:
            self.first_errors.append(text)

    def to_dict(self):
        return {"sent": self.sent, "answered": self.answered, "errors": self.errors,
                "accepted_items": self.accepted_items, "rejected": self.rejected,
                "latencies": self.latencies, "late": self.late,
                "first_errors": self.first_errors, "max_wbuf": self.max_wbuf,
                "received": self.received}


def ws_on_message(conn, payload, stats, now):
    stats.received += 1
    if b'"measure_ack"' in payload:
        due, sent_at = conn.sent_at.pop(0) if conn.sent_at else (None, None)
        if due is not None:
            stats.answer(due, sent_at, now)
            if stats.w0 <= due < stats.w1:
                m = re.search(rb'"accepted":(\d+),"rejected":\[\]', payload)
                if m:
                    stats.accepted_items += int(m.group(1))
                else:
                    stats.count_ack(payload)
    elif b'"type":"error"' in payload:
        # an error answers one message (a refused measure op, a rate limit)
        if conn.sent_at:
            conn.sent_at.pop(0)
        stats.error(payload[:300].decode(errors="replace"))


def ws_read(conn, stats, now):
    """Parses whole frames out of conn.rbuf; False when the server closed."""
    buf = conn.rbuf
    pos = 0
    alive = True
    while len(buf) - pos >= 2:
        b0, b1 = buf[pos], buf[pos + 1]
        n = b1 & 0x7F
        h = 2
        if n == 126:
            if len(buf) - pos < 4:
                break
            n = struct.unpack_from("!H", buf, pos + 2)[0]
            h = 4
        elif n == 127:
            if len(buf) - pos < 10:
                break
            n = struct.unpack_from("!Q", buf, pos + 2)[0]
            h = 10
        if len(buf) - pos < h + n:
            break
        payload = bytes(buf[pos + h:pos + h + n])
        pos += h + n
        opcode, fin = b0 & 0x0F, b0 & 0x80
        if opcode == 0x8:
            alive = False
            break
        if opcode == 0x9:
            conn.wbuf += ws_frame(payload[:125], 0xA)
            continue
        if opcode == 0xA:
            continue
        if opcode == 0x0:
            if conn.frag is None:
                continue
            conn.frag += payload
            if fin:
                payload, conn.frag = bytes(conn.frag), None
                if payload[:1] == b"{":
                    ws_on_message(conn, payload, stats, now)
            continue
        if not fin:
            conn.frag = bytearray(payload)
            continue
        if opcode == 0x1:
            ws_on_message(conn, payload, stats, now)
    del buf[:pos]
    return alive


def flush(conn, stats):
    if not conn.wbuf:
        return
    try:
        k = conn.sock.send(conn.wbuf)
        del conn.wbuf[:k]
    except (BlockingIOError, InterruptedError):
        pass
    stats.max_wbuf = max(stats.max_wbuf, len(conn.wbuf))


def start_load(args, indices, rows, t_start, ready_q, connect):
    """What a load process does before its schedule: its twins' feed, its connections
    (connect() -> [conn with .sock]; a failure is reported to the parent, which stops the run,
    and None returned), "ready" to the parent, the wait for the common start time, the sockets
    registered for reading. -> (feed, conns, selector, start, Stats of the window)"""
    feed = Feed(rows, args.twins, int((args.warmup + args.window + 5) * args.hz))
    try:
        conns = connect()
    except Exception as e:  # reported to the parent, which stops the run
        ready_q.put(("error", repr(e)))
        return None
    ready_q.put(("ready", len(indices)))
    start = t_start.value
    while start == 0.0:
        time.sleep(0.01)
        start = t_start.value
    sel = selectors.DefaultSelector()
    for c in conns:
        sel.register(c.sock, selectors.EVENT_READ, c)
    stats = Stats(start + args.warmup, start + args.warmup + args.window)
    return feed, conns, sel, start, stats


def by_phase(entries, slots):
    """[[entry, ...] per phase]: (i, entry) in phase i mod slots."""
    out = [[] for _ in range(slots)]
    for i, entry in entries:
        out[i % slots].append(entry)
    return out


def report(result_q, args, stats, closed_by_server):
    out = stats.to_dict()
    out["closed_by_server"] = closed_by_server
    out["cpu_s"] = stats.cpu_s
    out["window_s"] = args.window
    result_q.put(out)


def worker_ws(args, port, indices, rows, t_start, result_q, ready_q):
    def connect():
        return [WsConn(*ws_connect(port, f"/api/v1/twins/{twin_id(i)}/stream?hz={STREAM_HZ}"), i)
                for i in indices]

    started = start_load(args, indices, rows, t_start, ready_q, connect)
    if started is None:
        return
    feed, conns, sel, start, stats = started
    period = 1.0 / args.hz
    per_msg = max(1, int(round(args.batch_s * args.hz)))
    slots = 100
    by_slot = by_phase(((c.index, c) for c in conns), slots)
    w0, w1 = stats.w0, stats.w1
    end = w1 + 2.0
    k, slot = 0, 0
    closed = 0
    while True:
        now = time.time()
        stats.cpu_tick(now)
        if now >= end:
            break
        # message k of a twin holds its items k*per_msg .. (k+1)*per_msg-1, sent once the last
        # of them exists (its sample time has passed)
        due = start + ((k + 1) * per_msg - 1 + slot / slots * per_msg) * period
        while due <= now and due < w1 + 0.5:
            for c in by_slot[slot]:
                if c.dead:
                    continue
                items = ",".join(feed.item(c.index, k * per_msg + j) for j in range(per_msg))
                c.wbuf += ws_frame(('{"op":"measure","items":[%s]}' % items).encode())
                c.sent_at.append((due, time.time()))
                if w0 <= due < w1:
                    stats.sent += 1
                flush(c, stats)
            if w0 <= due < w1:
                stats.late.append(now - due)
            slot += 1
            if slot == slots:
                slot, k = 0, k + 1
            due = start + ((k + 1) * per_msg - 1 + slot / slots * per_msg) * period
        timeout = max(0.0, min(due, end) - time.time())
        for key, _ in sel.select(timeout):
            c = key.data
            try:
                chunk = c.sock.recv(262144)
            except (BlockingIOError, InterruptedError):
                continue
            except OSError:
                chunk = b""
            if not chunk:
                sel.unregister(c.sock)
                c.dead = True
                closed += 1
                continue
            c.rbuf += chunk
            if not ws_read(c, stats, time.time()):
                sel.unregister(c.sock)
                c.dead = True
                closed += 1
                continue
            flush(c, stats)
    stats.cpu_stop()
    for c in conns:
        if c.dead:
            c.sock.close()
            continue
        try:
            c.sock.setblocking(True)
            c.sock.settimeout(1)
            c.sock.sendall(ws_frame(struct.pack("!H", 1000), 0x8))
        except OSError:
            pass
        c.sock.close()
    report(result_q, args, stats, closed)


class RestConn:
    __slots__ = ("sock", "rbuf", "queue", "inflight")

    def __init__(self, sock):
        self.sock, self.rbuf, self.queue, self.inflight = sock, bytearray(), [], None


def rest_response(conn):
    """(status, body) of a whole response at the head of conn.rbuf, removed from it; or None."""
    buf = conn.rbuf
    end = buf.find(b"\r\n\r\n")
    if end < 0:
        return None
    head = bytes(buf[:end]).decode("latin-1")
    m = re.search(r"(?im)^content-length:\s*(\d+)", head)
    n = int(m.group(1)) if m else 0
    if len(buf) < end + 4 + n:
        return None
    body = bytes(buf[end + 4:end + 4 + n])
    del buf[:end + 4 + n]
    return int(head.split(" ", 2)[1]), body


def worker_rest(args, port, indices, rows, t_start, result_q, ready_q):
    def connect():
        conns = []
        for _ in range(args.rest_conns):
            s = socket.create_connection(("127.0.0.1", port), timeout=20)
            s.setblocking(False)
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            conns.append(RestConn(s))
        return conns

    started = start_load(args, indices, rows, t_start, ready_q, connect)
    if started is None:
        return
    feed, conns, sel, start, stats = started
    per_batch = max(1, int(round(args.batch_s * args.hz)))
    batch_s = per_batch / args.hz
    slots = 100
    by_slot = by_phase(((i, (i, conns[n % len(conns)])) for n, i in enumerate(indices)), slots)
    w0, w1 = stats.w0, stats.w1
    end = w1 + 3.0
    k, slot = 0, 0

    def send_next(c):
        if c.inflight is None and c.queue:
            c.inflight = c.queue.pop(0)
            c.inflight[3] = time.time()
            c.sock.setblocking(True)  # a request is ~1 KB: the send buffer takes it at once
            c.sock.settimeout(10)
            c.sock.sendall(c.inflight[1])
            c.sock.setblocking(False)

    while True:
        now = time.time()
        stats.cpu_tick(now)
        if now >= end:
            break
        # batch k of a twin holds its items k*per_batch .. (k+1)*per_batch-1, sent once the
        # last of them exists (its sample time has passed)
        due = start + (k + 1 + slot / slots) * batch_s
        while due <= now and due < w1 + 0.5:
            for i, c in by_slot[slot]:
                items = ",".join(feed.item(i, k * per_batch + j) for j in range(per_batch))
                body = ('{"items":[%s]}' % items).encode()
                req = (f"POST /api/v1/twins/{twin_id(i)}/measurements HTTP/1.1\r\n"
                       f"Host: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
                       f"Content-Length: {len(body)}\r\n\r\n").encode() + body
                c.queue.append([due, req, per_batch, None])
                if w0 <= due < w1:
                    stats.sent += 1
                send_next(c)
            if w0 <= due < w1:
                stats.late.append(now - due)
            slot += 1
            if slot == slots:
                slot, k = 0, k + 1
            due = start + (k + 1 + slot / slots) * batch_s
        timeout = max(0.0, min(due, end) - time.time())
        for key, _ in sel.select(timeout):
            c = key.data
            try:
                chunk = c.sock.recv(262144)
            except (BlockingIOError, InterruptedError):
                continue
            if not chunk:
                sel.unregister(c.sock)
                continue
            c.rbuf += chunk
            t = time.time()
            while True:
                r = rest_response(c)
                if r is None:
                    break
                status, body = r
                due, _, _, sent_at = c.inflight
                c.inflight = None
                stats.answer(due, sent_at, t)
                if w0 <= due < w1:
                    if status == 202:
                        stats.count_ack(body)
                    else:
                        stats.error(f"{status} {body[:200]!r}")
                send_next(c)
        stats.max_wbuf = max(stats.max_wbuf, max(len(c.queue) for c in conns))
    stats.cpu_stop()
    for c in conns:
        c.sock.close()
    report(result_q, args, stats, 0)


# ------------------------------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build", "release"))
    ap.add_argument("--server-bin", help="the shiptwin-server to run (default BUILD/server/…)")
    ap.add_argument("--twins", type=int, default=2000)
    ap.add_argument("--hz", type=float, default=10.0, help="items per second per twin")
    ap.add_argument("--transport", choices=["ws", "rest"], default="ws")
    ap.add_argument("--clients", type=int, default=2, help="load processes")
    ap.add_argument("--rest-conns", type=int, default=16, help="keep-alive connections per "
                    "load process (rest)")
    ap.add_argument("--batch-s", type=float, help="seconds of items per POST (rest, default 0.5) "
                    "or per measure message (ws, default 0.1: one item)")
    ap.add_argument("--window", type=float, default=20.0)
    ap.add_argument("--warmup", type=float, default=5.0)
    ap.add_argument("--idle-s", type=float, default=5.0, help="server CPU with the fleet idle")
    ap.add_argument("--record-s", type=float, default=300.0, help="simulated seconds of truth")
    ap.add_argument("--latency-metric", default="shiptwin_measurement_latency_seconds",
                    help="the server's arrival → applied histogram family (when the server has "
                    "none by this name, the first shiptwin_measurement… histogram whose name says "
                    "latency / delay / apply / age)")
    ap.add_argument("--target-ms", type=float, default=100.0, help="the p99 target")
    ap.add_argument("--json")
    ap.add_argument("--server-arg", action="append", default=[])
    args = ap.parse_args()
    if args.batch_s is None:
        args.batch_s = 0.5 if args.transport == "rest" else 1.0 / args.hz
    if not 1 <= args.twins <= 20000 or not 1 <= args.window <= 300 or not 0 < args.hz <= 20:
        ap.error("--twins in [1, 20000], --window in [1, 300], --hz in (0, 20]")
    if not 1 <= args.clients <= 8:
        ap.error("--clients in [1, 8]")
    if args.record_s > 390:
        ap.error("--record-s at most 390 (the server keeps 400 s of history)")
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    if hard < args.twins + 200:
        log(f"warning: the open-files limit {hard} is below {args.twins} sockets")
    binary = args.server_bin or os.path.join(args.build, "server", "shiptwin-server")
    server = Server(binary, server_flags(args.twins, args.server_arg))
    procs = []
    result = None
    try:
        t0 = time.monotonic()
        rows = record_truth(server, args.record_s)
        log(f"truth: {len(rows)} frames ({rows[-1][0] - rows[0][0]:.0f} s simulated) in "
            f"{time.monotonic() - t0:.1f} s")
        t0 = time.monotonic()
        create_fleet(server, args.twins)
        log(f"{args.twins} measured twins created in {time.monotonic() - t0:.1f} s")
        # the idle fleet (measured twins do not advance on the clock)
        c0, w0 = server.cpu_s(), time.monotonic()
        time.sleep(args.idle_s)
        idle_cores = (server.cpu_s() - c0) / (time.monotonic() - w0)

        ctx = multiprocessing.get_context("fork")
        t_start = ctx.Value("d", 0.0)
        result_q, ready_q = ctx.Queue(), ctx.Queue()
        target = worker_ws if args.transport == "ws" else worker_rest
        shares = [list(range(k, args.twins, args.clients)) for k in range(args.clients)]
        for share in shares:
            p = ctx.Process(target=target, args=(args, server.port, share, rows, t_start,
                                                 result_q, ready_q), daemon=True)
            p.start()
            procs.append(p)
        t0 = time.monotonic()
        for _ in procs:
            kind, detail = ready_q.get(timeout=300)
            if kind != "ready":
                raise RuntimeError(f"a load process could not connect: {detail}")
        log(f"{args.clients} load processes connected in {time.monotonic() - t0:.1f} s "
            f"({args.transport})")
        start = time.time() + 0.5
        t_start.value = start
        time.sleep(max(0.0, start + args.warmup - time.time()))
        m0, cpu0, wall0 = server.metrics(), server.cpu_s(), time.monotonic()
        client_cpu0 = [proc_cpu_s(p.pid) for p in procs]
        time.sleep(args.window)
        m1, cpu1, wall1 = server.metrics(), server.cpu_s(), time.monotonic()
        client_cpu1 = [proc_cpu_s(p.pid) for p in procs]
        results = [result_q.get(timeout=args.window + 60) for _ in procs]
        for p in procs:
            p.join(30)
        result = summarise(args, m0, m1, (cpu1 - cpu0) / (wall1 - wall0), idle_cores,
                           wall1 - wall0, results,
                           [(b - a) / (wall1 - wall0) for a, b in zip(client_cpu0, client_cpu1)])
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
                p.join(5)
        server.stop()
    if result is None:
        return 1
    print_table(args, result)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0


def proc_cpu_s(pid):
    try:
        return benchlib.proc_cpu_s(pid)
    except OSError:
        return 0.0


def summarise(args, m0, m1, cores, idle_cores, wall, results, client_cores):
    family = find_latency_family(m1, args.latency_metric)
    server_lat = None
    if family:
        rows = histogram_window(m0, m1, family)
        p50, p99 = histogram_quantile(rows, 0.5), histogram_quantile(rows, 0.99)
        server_lat = {"family": family, "items": round(sum(r[2] for r in rows)),
                      "p50_ms": None if p50 is None else round(1e3 * p50, 3),
                      "p99_ms": None if p99 is None else round(1e3 * p99, 3),
                      "within_target_pct": (None if fraction_at_most(rows, args.target_ms / 1e3)
                                            is None else round(100 * fraction_at_most(
                                                rows, args.target_ms / 1e3), 3))}
    est = "shiptwin_estimator_update_seconds"
    d_sum = total(m1, est + "_sum") - total(m0, est + "_sum")
    d_count = total(m1, est + "_count") - total(m0, est + "_count")
    est_rows = histogram_window(m0, m1, est) if m1["types"].get(est) == "histogram" else []
    est_p99 = histogram_quantile(est_rows, 0.99) if est_rows else None
    acc = "shiptwin_measurements_accepted_total"
    rej = "shiptwin_measurements_rejected_total"
    acc0, acc1 = by_label(m0, acc, "path"), by_label(m1, acc, "path")
    rej0, rej1 = by_label(m0, rej, "reason"), by_label(m1, rej, "reason")
    lat = sorted(x for r in results for x in r["latencies"])
    late = sorted(x for r in results for x in r["late"])
    sent = sum(r["sent"] for r in results)
    per_msg = max(1, int(round(args.batch_s * args.hz)))
    return {
        "meta": {"twins": args.twins, "hz": args.hz, "transport": args.transport,
                 "clients": args.clients, "items_per_message": per_msg,
                 "window_s": round(wall, 2), "warmup_s": args.warmup,
                 "offered_items_per_s": round(args.twins * args.hz),
                 "cores": os.cpu_count(), "loadavg_end": loadavg(),
                 "server_args": args.server_arg},
        "server_latency": server_lat,
        "client_latency": {"answers": len(lat),
                           "p50_ms": None if not lat else round(1e3 * percentile(lat, 0.5), 3),
                           "p99_ms": None if not lat else round(1e3 * percentile(lat, 0.99), 3),
                           "max_ms": None if not lat else round(1e3 * lat[-1], 3)},
        "items_accepted_per_s": {k: round((v - acc0.get(k, 0.0)) / wall, 1)
                                 for k, v in acc1.items()},
        "items_rejected": {k: round(v - rej0.get(k, 0.0)) for k, v in rej1.items()
                           if v - rej0.get(k, 0.0) > 0},
        "client_sent_messages_per_s": round(sent / wall, 1),
        "client_answers_lost": sum(r["sent"] - r["answered"] for r in results),
        "client_received_messages": sum(r["received"] for r in results),
        "client_errors": sum(r["errors"] for r in results),
        "client_first_errors": [e for r in results for e in r["first_errors"]][:3],
        "client_rejected": merge_counts(r["rejected"] for r in results),
        "client_send_late_p99_ms": None if not late else round(1e3 * percentile(late, 0.99), 2),
        "closed_by_server": sum(r["closed_by_server"] for r in results),
        "client_max_unsent_bytes": max(r["max_wbuf"] for r in results),
        "server_cores": round(cores, 3), "server_idle_cores": round(idle_cores, 3),
        "estimator_updates": round(d_count),
        "estimator_us_per_update": None if d_count <= 0 else round(1e6 * d_sum / d_count, 2),
        "estimator_p99_us": None if est_p99 is None else round(1e6 * est_p99, 2),
        "tracking": {k: v for k, v in by_label(m1, "shiptwin_measured_twins", "tracking").items()},
        "client_cores": [round(c, 3) for c in client_cores],
    }


def merge_counts(dicts):
    out = {}
    for d in dicts:
        for k, v in d.items():
            out[k] = out.get(k, 0) + v
    return out


def fmt(v, unit=""):
    return "n/a" if v is None else f"{v:g}{unit}"


def print_table(args, r):
    m = r["meta"]
    print(f"\nmeasured-twin benchmark: {m['twins']} measured twins at {m['hz']:g} Hz "
          f"({m['offered_items_per_s']} items/s offered), transport {m['transport']} "
          f"({m['items_per_message']} item(s) per message, {m['clients']} load processes), "
          f"{m['window_s']:g} s window, {m['cores']} cores, load {m['loadavg_end']}")
    s = r["server_latency"]
    if s:
        print(f"  arrival -> applied (server, {s['family']}): p50 {fmt(s['p50_ms'], ' ms')}, "
              f"p99 {fmt(s['p99_ms'], ' ms')}, {fmt(s['within_target_pct'], ' %')} within "
              f"{args.target_ms:g} ms, {s['items']} items")
    else:
        print("  arrival -> applied (server): n/a (the server has no such histogram)")
    c = r["client_latency"]
    print(f"  send -> answer (client): p50 {fmt(c['p50_ms'], ' ms')}, p99 "
          f"{fmt(c['p99_ms'], ' ms')}, max {fmt(c['max_ms'], ' ms')}, {c['answers']} answers, "
          f"{r['client_answers_lost']} unanswered, {r['client_errors']} errors, "
          f"{r['client_received_messages']} messages received in all")
    print(f"  items accepted/s by path: {r['items_accepted_per_s']}; rejected: "
          f"{r['items_rejected'] or 'none'}")
    print(f"  server CPU {r['server_cores']:.2f} cores (idle fleet {r['server_idle_cores']:.2f}); "
          f"estimator {fmt(r['estimator_us_per_update'], ' us')}/update "
          f"(p99 {fmt(r['estimator_p99_us'], ' us')}, {r['estimator_updates']} updates)")
    cl = r["client_cores"]
    bound = " (client-bound)" if any(x >= 0.9 for x in cl) else ""
    print(f"  load processes: {', '.join(f'{x:.2f}' for x in cl)} cores{bound}; sent "
          f"{r['client_sent_messages_per_s']:g} messages/s, late p99 "
          f"{fmt(r['client_send_late_p99_ms'], ' ms')}; {r['closed_by_server']} sockets closed by "
          f"the server; tracking {r['tracking'] or 'n/a'}")
    if r["client_first_errors"]:
        print(f"  first errors: {r['client_first_errors']}")


if __name__ == "__main__":
    sys.exit(main())
