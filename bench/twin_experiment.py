#!/usr/bin/python3
"""The twin experiment of issue 15: a simulated truth ship, its sensors corrupted, fed through a
running server's ingestion path into a measured twin that estimates the sea; the estimate and the
ensemble forecasts are scored against the truth.

One server (bench/benchlib.py: 127.0.0.1, a free port, --no-demo) or --url. Every trial runs
concurrently on it in real time (time scale 1), started --stagger-s apart so that the forecasts
do not all arrive at once:

  truth     a simulated twin: the case's sea preset and encounter angle (`encounter_mode`
            `fixed`, so the truth's ω0 and K_w,fin stay what its `sea_effective` says),
            --speed (7 m/s), its own seed, the VSC on, telemetry at 50 Hz, in the mismatch set
            a `vessel.scale` of roll damping, restoring and inertia at 0.8 / 1.2;
  measured  a measured twin (`source: measured`) whose configured sea, the estimate's PRIOR, is
            the neighbouring preset (SS3 -> SS4, SS5 -> SS4, SS6 -> SS5; same angle and speed),
            its `sensors` sigmas the white noise below; sea estimation on by the server's default
            (`--roll-mode on|off` sends `sea_estimation.roll_mode`; the twin's effective
            `sea_estimation` is recorded with each estimate).

The script reads every truth's telemetry over one fleet stream (50 Hz, binary frames of
shiptwin.bin.v1, read on a timer: TruthFeed) and makes the ship's sensors of it: a 10 Hz sample
clock whose instants are jittered by ±--jitter-s (uniform), each sample the truth frame nearest
to its instant (at 50 Hz and ±10 ms that is the nominal frame: the jitter acts as a stamp error
of up to 10 ms) stamped with its jittered instant; white noise of the sensors' sigmas; a
constant bias per channel, its sign drawn once per trial (BIAS: roll 0.05°, heading 0.3°, the
others small); --dropout (2 %) of the samples not sent; each sample sent --latency-s (0.1 s)
after its instant on the wall clock (the truth frame's tick_wall_unix_ns maps ship time to wall
time), one `{"op": "measure"}` message per due batch on the measured twin's own stream. The
heading goes out wrapped to [0, 360) as a compass gives it. Channels: φ, p, r, ψ, δ, the fin
force (or with --fin-channel angle the fin angle: the API refuses both in one item) and the
speed (the configured one: surge is frozen, and the binary frame has no u_mps). Every draw is
from a generator seeded by (--seed, the trial), in a fixed order per sample (jitter, dropout,
one noise draw per channel even when dropped): the same seed gives the same corruption.

Per nominal trial (SS3, SS5, SS6 x 45, 90, 135 deg x --seeds):
  at --estimate-at (300 s of truth time)  the measured twin's `estimate.sea` against the truth's
      `sea_effective` (omega0_rad_s, kw_fin): errors in %, z = error / sd; then a forecast of
      the measured twin, {"horizon_s": --horizon (600), "ensemble": --ensemble (20)}; its
      start on the truth's clock is the answer's `from_t_s` + the twin's `estimate.origin_s`,
      so a forecast the server admits late is still scored over its own 600 s;
  at the end of that forecast's window (900 s)  the course change: the truth's sea switches to
      `follows_heading` (the waves keep their direction in space) and its heading setpoint
      turns by --turn-deg (+45), so its encounter angle changes by 45 deg; at the same instant a
      forecast of the measured twin with `changes` {heading +45, sea: follows_heading}; the
      persistence forecast is the truth's roll RMS over the last --horizon seconds;
  600 s later  the realised roll RMS of the truth (sqrt of the mean of phi^2 over its 50 Hz
      frames, as the server's metrics block computes rms_roll_deg) against each forecast.
Per mismatch trial (8 sign patterns x SS5 x 45, 90, 135 deg; --mismatch-all: every case):
  the estimate at --estimate-at, then the trial ends.

Tables (and --json PATH with every figure): per case errors, coverage (|z| <= --coverage-z,
default 2, which PASS judges; |z| <= 1.28, the 80 % interval, printed beside it), forecast
calibration (in the p10-p90 band 65-95 % of >= 30 trials, MAE <= 12 %), course change (the
ensemble's MAE below persistence's), mismatch (worst |error| per pattern <= 15 % / 25 %), each
with PASS or FAIL. Exit status 0 when the run completed (whatever the targets say), 1 when not.

The client is one process: asyncio, python3-websockets (Debian) for the measured twins' streams,
a minimal RFC 6455 reader for the truths' fleet stream, the REST calls on a pool of threads
(http.client); about 10 % of a core for the 60 trials of the full run. Everything on
127.0.0.1 or --url, every wait bounded, the twins deleted and the server stopped at the end.
Usage: /usr/bin/python3 bench/twin_experiment.py [--server-bin BIN | --url http://HOST:PORT]
       [--seeds 4] [--seed 1] [--quick] [--json out.json] [--server-arg=--flag ...]
"""
import argparse
import array
import asyncio
import base64
import bisect
import collections
import concurrent.futures
import http.client
import json
import math
import os
import random
import socket
import struct
import sys
import time
import urllib.parse

import websockets

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import Server, loadavg, log, ws_frame  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

PRIOR = {3: 4, 4: 5, 5: 4, 6: 5}  # the case's preset -> the measured twin's (the prior)
CASES = [(ss, a) for ss in (3, 5, 6) for a in (45, 90, 135)]
QUICK_CASES = [(3, 135), (5, 90), (6, 45)]
# The corruption's white noise, 1 sigma, in the item's units: the measured twin's `sensors`
# defaults (docs/api.md "Measured twins"), so the twin is told the truth about its sensors.
SIGMA = {"phi_deg": 0.05, "p_deg_s": 0.05, "r_deg_s": 0.05, "psi_deg": 0.1, "delta_deg": 0.1,
         "fin_angle_deg": 0.1, "fin_force_n": 2000.0, "speed_mps": 0.05}
SENSOR_NAME = {"phi_deg": "phi_sigma_deg", "p_deg_s": "p_sigma_deg_s", "r_deg_s": "r_sigma_deg_s",
               "psi_deg": "psi_sigma_deg", "delta_deg": "delta_sigma_deg",
               "fin_angle_deg": "fin_angle_sigma_deg", "fin_force_n": "fin_force_sigma_n",
               "speed_mps": "speed_sigma_mps"}
# Constant biases (magnitude; the sign drawn per trial): the task's roll 0.05 deg and heading
# 0.3 deg (a gyro compass's typical alignment error), the others a fraction of their noise.
BIAS = {"phi_deg": 0.05, "p_deg_s": 0.01, "r_deg_s": 0.01, "psi_deg": 0.3, "delta_deg": 0.05,
        "fin_angle_deg": 0.05, "fin_force_n": 300.0, "speed_mps": 0.02}
# The truth's frames come as shiptwin.bin.v1 binary messages (docs/api.md: 20 float64 values
# after seq and tick_wall_unix_ns), a fraction of a JSON frame's parsing cost; the value index of
# each channel. The frame has no u_mps: surge is frozen (the speed is the configured one), so the
# speed sample is --speed plus its noise and bias.
BIN_FIELDS = ["t_s", "phi_deg", "p_deg_s", "psi_deg", "r_deg_s", "v_mps", "psi_d_deg",
              "delta_cmd_deg", "delta_deg", "fin_force_cmd_n", "fin_force_n", "fin_angle_deg",
              "w_rudder_deg", "w_fin_n", "s1", "s2", "eta", "phi_shadow_deg", "rsr_roll_pct",
              "rsr_roll_rate_pct"]
BIN_VALUES = struct.Struct("<Qq20d")
TRUTH_INDEX = {c: 2 + BIN_FIELDS.index(c) for c in ("phi_deg", "p_deg_s", "r_deg_s", "psi_deg",
                                                     "delta_deg", "fin_angle_deg", "fin_force_n")}
PATTERNS = [(d, k, i) for d in (0.8, 1.2) for k in (0.8, 1.2) for i in (0.8, 1.2)]
LAMBDA = 0.2573  # the wave filter's damping ratio (docs/physics.md "Waves")
TELEMETRY_HZ = 50


# ------------------------------------------------------------------------------------------------
# REST on a pool of threads (each call its own keep-alive-less connection: a few per trial)


class Api:
    def __init__(self, host, port, threads=64):
        self.host, self.port = host, port
        self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=threads)

    def _call(self, method, path, body, timeout):
        conn = http.client.HTTPConnection(self.host, self.port, timeout=timeout)
        try:
            headers = {"Content-Type": "application/json"} if body is not None else {}
            conn.request(method, path, body=None if body is None else json.dumps(body),
                         headers=headers)
            r = conn.getresponse()
            data = r.read()
            retry = r.getheader("Retry-After")
        finally:
            conn.close()
        try:
            doc = json.loads(data) if data else None
        except ValueError:
            doc = {"raw": data[:300].decode(errors="replace")}
        return r.status, doc, retry

    async def call(self, method, path, body=None, timeout=60):
        loop = asyncio.get_running_loop()
        return await loop.run_in_executor(self.pool, self._call, method, path, body, timeout)

    async def json(self, method, path, body=None, timeout=60):
        status, doc, _ = await self.call(method, path, body, timeout)
        if status >= 300:
            raise RuntimeError(f"{method} {path}: {status} {json.dumps(doc)[:400]}")
        return doc


# ------------------------------------------------------------------------------------------------
# the truth's stream: a minimal RFC 6455 client on a non-blocking socket, read every --pace-s.
# A message costs python3-websockets (and any asyncio reader) a wake-up of the event loop, and the
# server writes each twin's frame on its own (the twins tick at their own phases): 60 truths at
# 50 Hz would be 3,000 wake-ups a second. Read on a timer instead, one recv brings every frame
# the kernel gathered meanwhile. The measured twins' streams (10 messages a second each, sent on
# time) keep python3-websockets.

BIN_PROTOCOL = "shiptwin.bin.v1"



class RawWs:
    def __init__(self, host, port, path, protocol, timeout=20):
        """The upgrade (blocking: run it on a thread); the socket is non-blocking afterwards."""
        sock = socket.create_connection((host, port), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        sock.sendall((f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
                      f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                      f"Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: {protocol}\r\n"
                      "\r\n").encode())
        buf = b""
        while b"\r\n\r\n" not in buf:
            chunk = sock.recv(65536)
            if not chunk or len(buf) > 65536:
                sock.close()
                raise ConnectionError(f"{path}: closed during the upgrade")
            buf += chunk
        head, rest = buf.split(b"\r\n\r\n", 1)
        lines = head.decode(errors="replace").split("\r\n")
        chosen = [ln.split(":", 1)[1].strip() for ln in lines
                  if ln.lower().startswith("sec-websocket-protocol:")]
        if not lines[0].startswith("HTTP/1.1 101") or chosen != [protocol]:
            sock.close()
            raise ConnectionError(f"{path}: {lines[0]}, subprotocol {chosen}")
        sock.setblocking(False)
        self.sock, self.rbuf, self.wbuf = sock, bytearray(rest), bytearray()
        self.frag_op, self.frag = None, None
        self.closed = False

    def send(self, payload, opcode=0x1):
        self.wbuf += ws_frame(payload, opcode)
        self.flush()

    def flush(self):
        while self.wbuf:
            try:
                k = self.sock.send(self.wbuf)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                self.closed = True
                return
            del self.wbuf[:k]

    def poll(self, counts):
        """Every whole message the socket holds now: [(opcode, payload)]; self.closed once the
        server closed (or the socket failed)."""
        while True:
            try:
                chunk = self.sock.recv(1 << 20)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self.closed = True
                break
            counts["reads"] += 1
            if not chunk:
                self.closed = True
                break
            self.rbuf += chunk
        out, buf, pos, end = [], self.rbuf, 0, len(self.rbuf)
        while end - pos >= 2:
            b0, b1 = buf[pos], buf[pos + 1]
            n, h = b1 & 0x7F, 2
            if n == 126:
                if end - pos < 4:
                    break
                n, h = int.from_bytes(buf[pos + 2:pos + 4], "big"), 4
            elif n == 127:
                if end - pos < 10:
                    break
                n, h = int.from_bytes(buf[pos + 2:pos + 10], "big"), 10
            if end - pos < h + n:
                break
            payload = bytes(buf[pos + h:pos + h + n])
            pos += h + n
            op, fin = b0 & 0x0F, b0 & 0x80
            if op == 0x8:
                self.closed = True
                break
            if op == 0x9:
                self.send(payload[:125], 0xA)
            elif op == 0x0 and self.frag is not None:
                self.frag += payload
                if fin:
                    out.append((self.frag_op, bytes(self.frag)))
                    self.frag = None
            elif op in (0x1, 0x2):
                if fin:
                    out.append((op, payload))
                else:
                    self.frag_op, self.frag = op, bytearray(payload)
        del buf[:pos]
        self.flush()
        return out

    def close(self):
        try:
            self.sock.send(ws_frame(struct.pack("!H", 1000), 0x8))
        except OSError:
            pass
        self.sock.close()
        self.closed = True


class TruthFeed:
    """Every truth's telemetry on one fleet stream (GET /api/v1/stream?hz=50, shiptwin.bin.v1),
    read every pace_s (RawWs). A trial is followed (`subscribe`) once its truth exists; frames go
    to it by the id they carry. After a drop the stream is opened again (at most 5 times) and
    each truth resumed from its last seq (frames seen twice are skipped by seq)."""

    def __init__(self, host, port, pace_s):
        self.host, self.port, self.pace_s = host, port, pace_s
        self.trials = {}
        self.ws = None
        self.ready = asyncio.Event()
        self.stopped = False
        self.counts = {"frames": 0, "reads": 0, "reconnects": 0, "unknown_twin_frames": 0}
        self.errors = []

    def error(self, text):
        if len(self.errors) < 10:
            self.errors.append(text[:300])
            log("truth feed: " + text[:300])

    def send(self, obj):
        if self.ws is not None:
            self.ws.send(json.dumps(obj).encode())

    async def follow(self, trial):
        self.trials[trial.tid] = trial
        await asyncio.wait_for(self.ready.wait(), 60)
        self.send({"op": "subscribe", "twins": [trial.tid]})

    def unfollow(self, trial):
        if self.trials.pop(trial.tid, None) is not None:
            self.send({"op": "unsubscribe", "twins": [trial.tid]})

    async def run(self):
        loop = asyncio.get_running_loop()
        for attempt in range(6):
            try:
                ws = await loop.run_in_executor(None, RawWs, self.host, self.port,
                                                f"/api/v1/stream?hz={TELEMETRY_HZ}", BIN_PROTOCOL)
            except OSError as e:
                self.counts["reconnects"] += 1
                self.error(f"{e!r}")
                await asyncio.sleep(1.0)
                continue
            self.ws = ws
            for tid, tr in list(self.trials.items()):  # after a drop
                self.send({"op": "subscribe", "twins": [tid]})
                if tr.last_seq is not None:
                    self.send({"op": "resume", "since_seq": tr.last_seq, "twin": tid})
                await asyncio.sleep(0.12)  # within the stream's 20 client messages a second
            self.ready.set()
            while not ws.closed and not self.stopped:
                await asyncio.sleep(self.pace_s)
                for op, payload in ws.poll(self.counts):
                    if op == 0x2:
                        if payload[0] != 0x53 or payload[1] != 1 or payload[2] != 1:
                            continue
                        self.counts["frames"] += 1
                        tr = self.trials.get(payload[7:7 + payload[6]].decode())
                        if tr is None:
                            self.counts["unknown_twin_frames"] += 1
                        else:
                            tr.on_binary(payload)
                    elif op == 0x1 and (b'"type":"gap"' in payload or
                                        b'"type":"error"' in payload):
                        self.error(payload[:300].decode(errors="replace"))
            self.ready.clear()
            self.ws = None
            if self.stopped:
                ws.close()
                return
            ws.close()
            self.counts["reconnects"] += 1
            self.error("the server closed the fleet stream")
            await asyncio.sleep(1.0)
        self.error("gave up")
        for tr in list(self.trials.values()):
            tr.error("truth feed: gave up")
            tr.done.set()

    def stop(self):
        self.stopped = True


# ------------------------------------------------------------------------------------------------
# a trial


def kw_fin_of(sea_effective):
    """The truth's fin-channel gain: `kw_fin` of its sea_effective (the contract), else worked
    out as the wave filter does, K_w = 2 sigma sqrt(lambda w0) (core/waves.cpp)."""
    kw = sea_effective.get("kw_fin")
    if kw is not None:
        return kw
    s, w0 = sea_effective.get("wave_fin_sigma_n"), sea_effective.get("omega0_rad_s")
    if s is None or w0 is None:
        return None
    return 2.0 * s * math.sqrt(LAMBDA * w0)


def rms_between(t, phi, a, b):
    """sqrt(mean phi^2) over the frames with a < t <= b, and the span they cover."""
    i, j = bisect.bisect_right(t, a), bisect.bisect_right(t, b)
    if j - i < 2:
        return None, 0.0
    s = 0.0
    for k in range(i, j):
        s += phi[k] * phi[k]
    return math.sqrt(s / (j - i)), t[j - 1] - t[i]


class Trial:
    def __init__(self, args, kind, ss, angle, k, scale=None):
        self.args, self.kind, self.ss, self.angle, self.k, self.scale = (args, kind, ss, angle, k,
                                                                         scale)
        self.prior = PRIOR[ss]
        tag = f"{kind}{ss}-{angle:03d}-{k}"
        self.name = f"SS{ss} {angle:3d} deg " + (f"seed {k}" if kind == "n" else
                                                 "scale d%.1f k%.1f i%.1f" % scale)
        self.tid, self.mid = f"x{args.seed % 10000}-{tag}-t", f"x{args.seed % 10000}-{tag}-m"
        self.rng = random.Random(f"twin-experiment:{args.seed}:{tag}")
        self.retry_rng = random.Random(f"twin-experiment-retry:{args.seed}:{tag}")
        self.truth_seed = self.rng.getrandbits(53)
        self.meas_seed = self.rng.getrandbits(53)
        self.channels = [c for c in ("phi_deg", "p_deg_s", "r_deg_s", "psi_deg", "delta_deg",
                                     "fin_force_n" if args.fin_channel == "force"
                                     else "fin_angle_deg", "speed_mps")]
        self.bias = {c: BIAS[c] * self.rng.choice((-1.0, 1.0)) for c in self.channels}
        # truth frames (t, phi) for the RMS windows; the last few whole frames for sampling
        self.t, self.phi = array.array("d"), array.array("d")
        self.recent = collections.deque(maxlen=8)
        self.sample_k = 1
        self.next_sample = self.draw_sample()
        self.sendq = collections.deque()
        self.send_event = asyncio.Event()
        self.done = asyncio.Event()
        self.stage = "estimate"  # estimate -> forecast -> change -> final -> done
        self.last_seq = None
        self.change_at = args.estimate_at + args.horizon
        self.end_at = None
        self.counts = {"samples": 0, "dropped": 0, "sent": 0, "accepted": 0, "rejected": 0,
                       "messages": 0, "acks": 0, "errors": 0, "truth_frames": 0, "gap_samples": 0}
        self.rejected_reasons = {}
        self.first_errors = []
        self.result = {"kind": "nominal" if kind == "n" else "mismatch", "case": f"SS{ss}/{angle}",
                       "sea_state": ss, "prior_sea_state": self.prior, "angle_deg": angle,
                       "trial": k, "truth_id": self.tid, "measured_id": self.mid,
                       "truth_seed": self.truth_seed, "measured_seed": self.meas_seed,
                       "scale": None if scale is None else dict(zip(
                           ("roll_damping", "roll_restoring", "roll_inertia"), scale)),
                       "bias": self.bias}
        self.tasks = []

    def error(self, text):
        self.counts["errors"] += 1
        if len(self.first_errors) < 5:
            self.first_errors.append(text[:400])
            log(f"{self.tid}: {text[:400]}")

    # -------------------------------------------------------------------------------- the sensors

    def draw_sample(self):
        """The next 10 Hz sample's draws, always in the same order: jitter, dropout, noise."""
        tau = self.sample_k / self.args.sample_hz + self.rng.uniform(-self.args.jitter_s,
                                                                     self.args.jitter_s)
        drop = self.rng.random() < self.args.dropout
        noise = {c: self.rng.gauss(0.0, SIGMA[c]) for c in self.channels}
        self.sample_k += 1
        return tau, drop, noise

    def on_truth_frame(self, f):
        """f: (seq, tick_wall_unix_ns, the 20 values of a shiptwin.bin.v1 frame)."""
        t = f[2]
        self.counts["truth_frames"] += 1
        self.t.append(t)
        self.phi.append(f[3])
        self.recent.append(f)
        half = 0.5 / TELEMETRY_HZ
        # a sample is made once the frame after its instant has come (its nearest is known)
        while t >= self.next_sample[0] + half:
            tau, drop, noise = self.next_sample
            self.next_sample = self.draw_sample()
            self.counts["samples"] += 1
            if drop:
                self.counts["dropped"] += 1
                continue
            near = min(self.recent, key=lambda g: abs(g[2] - tau))
            if abs(near[2] - tau) > 1.5 / TELEMETRY_HZ:  # frames missing: no sample
                self.counts["dropped"] += 1
                self.counts["gap_samples"] += 1
                continue
            item = {"t_s": round(tau, 4)}
            for c in self.channels:
                v = (self.args.speed if c == "speed_mps" else near[TRUTH_INDEX[c]]) + \
                    self.bias[c] + noise[c]
                if c == "psi_deg":
                    v %= 360.0
                item[c] = v
            wall = near[1] * 1e-9 + (tau - near[2]) + self.args.latency_s
            self.sendq.append((wall, item))
            self.send_event.set()

    async def sender(self, ws):
        """Sends every queued item at its due wall time, the items due together in one message."""
        while not self.done.is_set():
            if not self.sendq:
                self.send_event.clear()
                try:
                    await asyncio.wait_for(self.send_event.wait(), 5.0)
                except asyncio.TimeoutError:
                    pass
                continue
            delay = self.sendq[0][0] - time.time()
            if delay > 0:
                await asyncio.sleep(delay)
            now = time.time()
            items = []
            while self.sendq and self.sendq[0][0] <= now + 0.002 and len(items) < 50:
                items.append(self.sendq.popleft()[1])
            if not items:
                continue
            try:
                await ws.send(json.dumps({"op": "measure", "items": items},
                                         separators=(",", ":")))
            except websockets.exceptions.ConnectionClosed as e:
                self.error(f"measured stream closed: {e!r}")
                return
            self.counts["sent"] += len(items)
            self.counts["messages"] += 1

    async def measured_reader(self, ws):
        async for msg in ws:
            if isinstance(msg, bytes):
                continue
            if '"measure_ack"' in msg:
                ack = json.loads(msg)
                self.counts["acks"] += 1
                self.counts["accepted"] += int(ack.get("accepted", 0))
                for r in ack.get("rejected") or ():
                    self.counts["rejected"] += 1
                    reason = str(r.get("reason"))
                    self.rejected_reasons[reason] = self.rejected_reasons.get(reason, 0) + 1
            elif '"type":"error"' in msg:
                self.error("measured stream: " + msg[:300])

    def on_binary(self, payload):
        """A shiptwin.bin.v1 telemetry frame of the truth (from the TruthFeed)."""
        f = BIN_VALUES.unpack_from(payload, (7 + payload[6] + 7) // 8 * 8)
        if self.last_seq is not None and f[0] <= self.last_seq:
            return  # a frame again after a resume
        self.last_seq = f[0]
        self.on_truth_frame(f)
        self.milestones(f[2])

    # ----------------------------------------------------------------------------- the milestones

    def spawn(self, coro):
        self.tasks.append(asyncio.ensure_future(coro))

    def milestones(self, t):
        a = self.args
        if self.stage == "estimate" and t >= a.estimate_at:
            self.stage = "forecast" if self.kind == "n" else "final"
            self.spawn(self.at_estimate())
        elif self.stage == "change" and t >= self.change_at:
            self.stage = "final"
            self.spawn(self.at_change(t))
        elif self.stage == "final-wait" and self.end_at is not None and t >= self.end_at:
            self.stage = "done"
            self.done.set()

    async def at_estimate(self):
        api = self.api
        try:
            mv, tv = await asyncio.gather(api.json("GET", f"/api/v1/twins/{self.mid}"),
                                          api.json("GET", f"/api/v1/twins/{self.tid}"))
            self.result["estimate"] = score_estimate(mv, tv, self.t[-1])
            self.origin_s = (mv.get("estimate") or {}).get("origin_s")
        except Exception as e:  # noqa: BLE001 (reported in the trial's errors)
            self.error(f"estimate: {e!r}")
            self.result["estimate"] = None
            self.origin_s = None
        if self.kind != "n":
            self.done.set()
            return
        f = await self.forecast({"horizon_s": self.args.horizon, "ensemble": self.args.ensemble})
        self.result["forecast"] = f
        if f is not None:
            self.change_at = max(self.change_at, f["truth_from_t_s"] + self.args.horizon + 0.1)
        self.stage = "change"

    async def at_change(self, t_now):
        api, a = self.api, self.args
        try:
            tv = await api.json("GET", f"/api/v1/twins/{self.tid}")
            setpoint = tv["config"]["heading"]["setpoint_deg"] + a.turn_deg
            # the waves keep their direction in space from now on: the turn changes chi by 45 deg
            await api.json("PUT", f"/api/v1/twins/{self.tid}/sea-state",
                           {"encounter_mode": "follows_heading"})
            tv = await api.json("PUT", f"/api/v1/twins/{self.tid}/heading",
                                {"setpoint_deg": setpoint})
            t_change = tv["t_s"]
        except Exception as e:  # noqa: BLE001
            self.error(f"course change: {e!r}")
            self.result["course_change"] = None
            self.end_at = t_now + 1
            self.stage = "final-wait"
            return
        pers, span = rms_between(self.t, self.phi, t_change - a.horizon, t_change)
        try:
            mv = await api.json("GET", f"/api/v1/twins/{self.mid}")
            m_setpoint = mv["config"]["heading"]["setpoint_deg"] + a.turn_deg
        except (OSError, RuntimeError) as e:
            self.error(f"course change, the measured twin: {e!r}")
            m_setpoint = setpoint
        f = await self.forecast({"horizon_s": a.horizon, "ensemble": a.ensemble,
                                 "changes": {"heading": {"setpoint_deg": m_setpoint},
                                             "sea": {"encounter_mode": "follows_heading"}}})
        self.result["course_change"] = {
            "truth_change_t_s": t_change, "truth_setpoint_deg": setpoint,
            "measured_setpoint_deg": m_setpoint, "persistence_rms_roll_deg": pers,
            "persistence_span_s": span, "forecast": f,
            "truth_wave_direction_deg": tv["sea_effective"].get("wave_direction_deg")}
        start = f["truth_from_t_s"] if f is not None else t_change
        self.end_at = start + a.horizon + 0.5
        self.stage = "final-wait"

    async def forecast(self, body):
        """POST …/forecast, again after each 429 (Retry-After) for up to --forecast-wait-s; its
        start on the truth's clock, the ensemble's rms_roll_deg and member 0's."""
        deadline = time.monotonic() + self.args.forecast_wait_s
        tries = 0
        while True:
            tries += 1
            w0 = time.monotonic()
            try:
                status, doc, retry = await self.api.call(
                    "POST", f"/api/v1/twins/{self.mid}/forecast", body, timeout=120)
            except OSError as e:
                self.error(f"forecast {json.dumps(body)}: {e!r}")
                return None
            if status == 200:
                break
            if status in (429, 503) and time.monotonic() < deadline:
                # its own generator: the corruption's draws do not depend on the server's load
                await asyncio.sleep(float(retry or 1.0) * (0.5 + self.retry_rng.random()))
                continue
            self.error(f"forecast {json.dumps(body)}: {status} {json.dumps(doc)[:300]}")
            return None
        origin = self.origin_s
        if origin is None:
            try:
                view = await self.api.json("GET", f"/api/v1/twins/{self.mid}")
                origin = self.origin_s = (view.get("estimate") or {}).get("origin_s")
            except (OSError, RuntimeError) as e:
                self.error(f"the measured twin's origin_s: {e!r}")
        ens = (doc.get("ensemble") or {}).get("metrics", {}).get("rms_roll_deg")
        return {"request": body, "from_t_s": doc.get("from_t_s"),
                "truth_from_t_s": doc.get("from_t_s", 0.0) + (origin or 0.0),
                "ensemble_n": (doc.get("ensemble") or {}).get("n"), "rms_roll_deg": ens,
                "member0_rms_roll_deg": (doc.get("horizon") or {}).get("rms_roll_deg"),
                "tries": tries, "answer_s": round(time.monotonic() - w0, 3)}

    def finish(self):
        """The realised RMS of each forecast's window, from the truth's frames."""
        h = self.args.horizon
        for f in (self.result.get("forecast"),
                  (self.result.get("course_change") or {}).get("forecast")):
            if not f:
                continue
            real, span = rms_between(self.t, self.phi, f["truth_from_t_s"],
                                     f["truth_from_t_s"] + h)
            f["realised_rms_roll_deg"], f["realised_span_s"] = real, span
            e = f["rms_roll_deg"]
            if real and e:
                f["in_band"] = e["p10"] <= real <= e["p90"]
                f["abs_error_pct"] = 100.0 * abs(e["mean"] - real) / real
        cc = self.result.get("course_change")
        if cc and cc.get("forecast") and cc["persistence_rms_roll_deg"]:
            real = cc["forecast"].get("realised_rms_roll_deg")
            if real:
                cc["persistence_abs_error_pct"] = (100.0 * abs(cc["persistence_rms_roll_deg"] -
                                                               real) / real)
        self.result["counts"] = self.counts
        self.result["rejected_reasons"] = self.rejected_reasons
        self.result["errors"] = self.first_errors

    # ------------------------------------------------------------------------------------ the run

    def truth_body(self):
        a = self.args
        body = {"seed": self.truth_seed, "speed_mps": a.speed, "telemetry_hz": TELEMETRY_HZ,
                "sea": {"sea_state": self.ss, "encounter_angle_deg": self.angle,
                        "encounter_mode": "fixed"},
                "controller": {"mode": "vsc"}}
        if self.scale is not None:
            body["vessel"] = {"scale": self.result["scale"]}
        return body

    def measured_body(self):
        a = self.args
        body = {"source": "measured", "seed": self.meas_seed, "speed_mps": a.speed,
                "sea": {"sea_state": self.prior, "encounter_angle_deg": self.angle,
                        "encounter_mode": "fixed"},
                "controller": {"mode": "vsc"},
                "sensors": {SENSOR_NAME[c]: SIGMA[c] for c in self.channels}}
        if a.roll_mode != "default":
            body["sea_estimation"] = {"enabled": True, "roll_mode": a.roll_mode == "on"}
        return body

    async def run(self, api, ws_base, feed, start_delay):
        self.api, self.feed = api, feed
        await asyncio.sleep(start_delay)
        for tid in (self.mid, self.tid):  # a --url server may hold a previous run's
            await api.call("DELETE", f"/api/v1/twins/{tid}")
        await api.json("PUT", f"/api/v1/twins/{self.mid}", self.measured_body())
        mws = await websockets.connect(f"{ws_base}/api/v1/twins/{self.mid}/stream?hz=0.1",
                                       max_size=2 ** 22, open_timeout=20, close_timeout=2)
        # the truth is created after the measured twin's stream is up: its first frames count
        await api.json("PUT", f"/api/v1/twins/{self.tid}", self.truth_body())
        self.created = time.monotonic()
        reader = asyncio.ensure_future(self.measured_reader(mws))
        sender = asyncio.ensure_future(self.sender(mws))
        await self.feed.follow(self)
        limit = (self.args.estimate_at + 2 * self.args.horizon + 4 * self.args.forecast_wait_s
                 + 300)
        try:
            await asyncio.wait_for(self.done.wait(), limit)
        except asyncio.TimeoutError:
            self.error(f"trial did not finish within {limit:.0f} s (stage {self.stage})")
        self.done.set()
        for task in self.tasks:  # a milestone still waiting on the server
            try:
                await asyncio.wait_for(task, 180)
            except Exception as e:  # noqa: BLE001
                self.error(f"milestone: {e!r}")
        self.feed.unfollow(self)
        self.send_event.set()
        try:
            await asyncio.wait_for(sender, 10)
        except (asyncio.TimeoutError, Exception):  # noqa: BLE001
            sender.cancel()
        await mws.close()
        reader.cancel()
        try:  # where the truth's sea ended (after the course change: chi turned by the turn)
            self.result["truth_sea_effective_end"] = (
                await self.api.json("GET", f"/api/v1/twins/{self.tid}"))["sea_effective"]
        except Exception as e:  # noqa: BLE001
            self.error(f"truth view at the end: {e!r}")
        for tid in (self.tid, self.mid):
            await api.call("DELETE", f"/api/v1/twins/{tid}")
        self.finish()
        self.result["wall_s"] = round(time.monotonic() - self.created, 1)
        return self.result


def score_estimate(mv, tv, truth_t):
    """The measured twin's estimate.sea against the truth's sea_effective."""
    truth = tv["sea_effective"]
    est = (mv.get("estimate") or {}).get("sea")
    out = {"truth_t_s": truth_t, "sea_estimation": mv["config"].get("sea_estimation"),
           "truth": {"omega0_rad_s": truth.get("omega0_rad_s"),
                                           "kw_fin": kw_fin_of(truth),
                                           "kw_fin_from_view": truth.get("kw_fin") is not None,
                                           "hs_m": truth.get("hs_m"), "t1_s": truth.get("t1_s")},
           "sea": est, "tracking": (mv.get("estimate") or {}).get("tracking"),
           "updates": (mv.get("estimate") or {}).get("updates")}
    for name, sd_name in (("omega0_rad_s", "omega0_sd_rad_s"), ("kw_fin", "kw_fin_sd")):
        truth_v = out["truth"][name]
        v = None if est is None else est.get(name)
        sd = None if est is None else est.get(sd_name)
        if v is None or not truth_v:
            out[name] = None
            continue
        err = v - truth_v
        out[name] = {"estimate": v, "sd": sd, "truth": truth_v, "error_pct": 100.0 * err / truth_v,
                     "z": None if not sd else err / sd}
    if est is not None:
        rm = est.get("roll_mode") or {}
        out["roll_mode"] = {k: rm.get(k) for k in ("estimated", "restoring_scale",
                                                   "damping_scale", "natural_frequency_rad_s",
                                                   "damping_ratio")}
    return out


# ------------------------------------------------------------------------------------------------
# the tables


def verdict(ok):
    return "n/a " if ok is None else ("PASS" if ok else "FAIL")


def fmt(v, spec="+6.1f"):
    return "   n/a" if v is None else format(v, spec)


def summarise(args, results):
    nominal = [r for r in results if r["kind"] == "nominal"]
    mismatch = [r for r in results if r["kind"] == "mismatch"]
    summary = {"targets": {}}

    def errs(r, name):
        e = r.get("estimate") or {}
        return e.get(name)

    # per case
    cases = []
    for ss, angle in sorted({(r["sea_state"], r["angle_deg"]) for r in nominal}):
        rs = [r for r in nominal if r["sea_state"] == ss and r["angle_deg"] == angle]
        row = {"case": f"SS{ss}/{angle}", "prior": f"SS{PRIOR[ss]}", "trials": len(rs)}
        for name, limit in (("omega0_rad_s", args.omega0_pct), ("kw_fin", args.kw_pct)):
            es = [errs(r, name) for r in rs]
            got = [e for e in es if e]
            row[name] = {"errors_pct": [None if e is None else e["error_pct"] for e in es],
                         "z": [None if e is None else e["z"] for e in es],
                         "worst_abs_pct": max((abs(e["error_pct"]) for e in got), default=None),
                         "pass": (len(got) == len(rs) and
                                  all(abs(e["error_pct"]) <= limit for e in got))}
        row["pass"] = row["omega0_rad_s"]["pass"] and row["kw_fin"]["pass"]
        # the sea in the user's terms (the chosen branch's Hs and T1; no target): error in %
        for name in ("hs_m", "t1_s"):
            got = []
            for r in rs:
                e = r.get("estimate") or {}
                v, t = (e.get("sea") or {}).get(name), (e.get("truth") or {}).get(name)
                got.append(None if v is None or not t else 100.0 * (v - t) / t)
            row[name] = {"errors_pct": got}
        row["branches"] = [len(((r.get("estimate") or {}).get("sea") or {}).get("branches")
                               or ()) for r in rs]
        row["rudder_observable"] = [((r.get("estimate") or {}).get("sea") or {}).get(
            "rudder_observable") for r in rs]
        cases.append(row)
    summary["cases"] = cases
    summary["targets"]["estimate_every_case"] = bool(cases) and all(c["pass"] for c in cases)

    # coverage
    cov = {}
    for name in ("omega0_rad_s", "kw_fin"):
        zs = [e["z"] for e in (errs(r, name) for r in nominal) if e and e["z"] is not None]
        n_all = len(nominal)
        cov[name] = {"trials": n_all, "with_sd": len(zs),
                     "within_z_pct": None if not n_all else
                     100.0 * sum(abs(z) <= args.coverage_z for z in zs) / n_all,
                     "within_1.28_pct": None if not n_all else
                     100.0 * sum(abs(z) <= 1.2816 for z in zs) / n_all,
                     "rms_z": None if not zs else math.sqrt(sum(z * z for z in zs) / len(zs))}
        cov[name]["pass"] = (cov[name]["within_z_pct"] is not None and
                             cov[name]["within_z_pct"] >= args.coverage_pct)
    summary["coverage"] = {"z": args.coverage_z, **cov}
    summary["targets"]["coverage"] = cov["omega0_rad_s"]["pass"] and cov["kw_fin"]["pass"]

    # forecast calibration
    fs = [r["forecast"] for r in nominal if r.get("forecast") and
          r["forecast"].get("abs_error_pct") is not None]
    cal = {"trials": len(fs), "asked": len(nominal),
           "in_band_pct": None if not fs else 100.0 * sum(f["in_band"] for f in fs) / len(fs),
           "mae_pct": None if not fs else sum(f["abs_error_pct"] for f in fs) / len(fs),
           "member0_mae_pct": None}
    m0 = [100.0 * abs(f["member0_rms_roll_deg"] - f["realised_rms_roll_deg"]) /
          f["realised_rms_roll_deg"] for f in fs if f.get("member0_rms_roll_deg") is not None]
    cal["member0_mae_pct"] = None if not m0 else sum(m0) / len(m0)
    cal["enough_trials"] = len(fs) >= 30
    cal["band_pass"] = (cal["enough_trials"] and cal["in_band_pct"] is not None and
                        args.band_lo <= cal["in_band_pct"] <= args.band_hi)
    cal["mae_pass"] = cal["enough_trials"] and cal["mae_pct"] is not None and \
        cal["mae_pct"] <= args.mae_pct
    summary["forecast"] = cal
    summary["targets"]["forecast_band"] = cal["band_pass"]
    summary["targets"]["forecast_mae"] = cal["mae_pass"]

    # course change
    cc = [r["course_change"] for r in nominal if r.get("course_change") and
          (r["course_change"].get("forecast") or {}).get("abs_error_pct") is not None and
          r["course_change"].get("persistence_abs_error_pct") is not None]
    ch = {"trials": len(cc), "asked": len(nominal),
          "ensemble_mae_pct": None if not cc else
          sum(c["forecast"]["abs_error_pct"] for c in cc) / len(cc),
          "persistence_mae_pct": None if not cc else
          sum(c["persistence_abs_error_pct"] for c in cc) / len(cc),
          "in_band_pct": None if not cc else
          100.0 * sum(c["forecast"]["in_band"] for c in cc) / len(cc),
          "ensemble_better_pct": None if not cc else
          100.0 * sum(c["forecast"]["abs_error_pct"] < c["persistence_abs_error_pct"]
                      for c in cc) / len(cc)}
    ch["pass"] = bool(cc) and ch["ensemble_mae_pct"] < ch["persistence_mae_pct"]
    summary["course_change"] = ch
    summary["targets"]["course_change"] = ch["pass"]

    # mismatch
    pats = []
    for p in PATTERNS:
        rs = [r for r in mismatch if tuple(r["scale"][k] for k in ("roll_damping",
                                                                  "roll_restoring",
                                                                  "roll_inertia")) == p]
        if not rs:
            continue
        row = {"pattern": dict(zip(("roll_damping", "roll_restoring", "roll_inertia"), p)),
               "trials": len(rs), "cases": [r["case"] for r in rs]}
        for name, limit in (("omega0_rad_s", args.mismatch_omega0_pct),
                            ("kw_fin", args.mismatch_kw_pct)):
            got = [errs(r, name) for r in rs]
            row[name] = {"errors_pct": [None if e is None else e["error_pct"] for e in got],
                         "worst_abs_pct": max((abs(e["error_pct"]) for e in got if e),
                                              default=None)}
            row[name]["pass"] = (all(got) and row[name]["worst_abs_pct"] <= limit)
        row["pass"] = row["omega0_rad_s"]["pass"] and row["kw_fin"]["pass"]
        pats.append(row)
    summary["mismatch"] = pats
    summary["targets"]["mismatch"] = bool(pats) and all(p["pass"] for p in pats)
    return summary


def print_tables(args, meta, summary, results):
    p = print
    p(f"\ntwin experiment: {meta['nominal_trials']} nominal trials ({meta['seeds']} seed(s) per "
      f"case), {meta['mismatch_trials']} mismatch trials, estimate at {args.estimate_at:g} s, "
      f"forecasts {args.horizon:g} s x {args.ensemble} members, speed {args.speed:g} m/s, "
      f"--seed {args.seed}, wall {meta['wall_s']:.0f} s, load {meta['loadavg_end']}")
    p(f"corruption: noise {', '.join(f'{c} {SIGMA[c]:g}' for c in meta['channels'])}; bias "
      f"+-{BIAS['phi_deg']:g} deg roll, +-{BIAS['psi_deg']:g} deg heading; {args.sample_hz:g} Hz, "
      f"jitter +-{1e3 * args.jitter_s:g} ms, dropout {100 * args.dropout:g} %, latency "
      f"{1e3 * args.latency_s:g} ms; items sent {meta['items_sent']}, accepted "
      f"{meta['items_accepted']}, rejected {meta['items_rejected']} {meta['rejected_reasons']}")
    p(f"\nestimate after {args.estimate_at:g} s (nominal model; target |omega0| <= "
      f"{args.omega0_pct:g} %, |kw_fin| <= {args.kw_pct:g} % in every trial)")
    p(f"  {'case':9} {'prior':5} {'omega0 err % per trial':32} {'z':22} "
      f"{'kw_fin err % per trial':32} {'z':22}")
    for c in summary["cases"]:
        def row(name):
            e, z = c[name]["errors_pct"], c[name]["z"]
            return (" ".join(fmt(x) for x in e).ljust(32),
                    " ".join(fmt(x, "+5.1f") for x in z).ljust(22))
        o, k = row("omega0_rad_s"), row("kw_fin")
        p(f"  {c['case']:9} {c['prior']:5} {o[0]} {o[1]} {k[0]} {k[1]} "
          f"{verdict(c['omega0_rad_s']['pass'])}/{verdict(c['kw_fin']['pass'])}")
    p(f"  every case: {verdict(summary['targets']['estimate_every_case'])}")
    p("\nthe sea in the user's terms (the chosen branch's Hs and T1 against the truth's preset; "
      "no target)")
    p(f"  {'case':9} {'Hs err % per trial':32} {'T1 err % per trial':32} branches  "
      "rudder observable")
    for c in summary["cases"]:
        if "hs_m" not in c:
            continue
        p(f"  {c['case']:9} {' '.join(fmt(x) for x in c['hs_m']['errors_pct']):32} "
          f"{' '.join(fmt(x) for x in c['t1_s']['errors_pct']):32} "
          f"{' '.join(str(b) for b in c['branches']):9} "
          f"{' '.join('-' if o is None else 'yes' if o else 'no' for o in c['rudder_observable'])}")
    cv = summary["coverage"]
    level = 100 * math.erf(cv["z"] / math.sqrt(2))
    p(f"\ncoverage (the reported sd; PASS on |z| <= {cv['z']:g}, the ~{level:.0f} % interval;"
      f" |z| <= 1.28 is the 80 % interval of a calibrated sd; target >= "
      f"{args.coverage_pct:g} % of trials)")
    for name in ("omega0_rad_s", "kw_fin"):
        x = cv[name]
        p(f"  {name:13} |z| <= {cv['z']:g}: {fmt(x['within_z_pct'], '5.1f')} %, |z| <= 1.28: "
          f"{fmt(x['within_1.28_pct'], '5.1f')} %, RMS z {fmt(x['rms_z'], '5.2f')} "
          f"({x['with_sd']} of {x['trials']} with an sd)  {verdict(x['pass'])}")
    f = summary["forecast"]
    p(f"\nforecast calibration ({args.horizon:g} s roll RMS from {args.estimate_at:g} s, "
      f"{args.ensemble} members; targets: realised in p10-p90 in "
      f"{args.band_lo:g}-{args.band_hi:g} % of >= 30 trials, MAE of the mean <= "
      f"{args.mae_pct:g} %)")
    p(f"  trials {f['trials']} of {f['asked']}{'' if f['enough_trials'] else ' (fewer than 30)'}: "
      f"in band {fmt(f['in_band_pct'], '5.1f')} % {verdict(f['band_pass'])}, MAE "
      f"{fmt(f['mae_pct'], '5.1f')} % {verdict(f['mae_pass'])} (member 0 alone: "
      f"{fmt(f['member0_mae_pct'], '5.1f')} %)")
    ch = summary["course_change"]
    p(f"\ncourse change (+{args.turn_deg:g} deg, the waves kept in space; {args.horizon:g} s after "
      f"it; target: the ensemble's MAE below persistence's)")
    p(f"  trials {ch['trials']} of {ch['asked']}: ensemble MAE "
      f"{fmt(ch['ensemble_mae_pct'], '5.1f')} %, persistence MAE "
      f"{fmt(ch['persistence_mae_pct'], '5.1f')} %, ensemble better in "
      f"{fmt(ch['ensemble_better_pct'], '5.1f')} % of trials, in band "
      f"{fmt(ch['in_band_pct'], '5.1f')} %  {verdict(ch['pass'])}")
    p(f"\nmismatch (vessel.scale on the truth, estimate after {args.estimate_at:g} s; worst "
      f"|error| over the cases; targets omega0 <= {args.mismatch_omega0_pct:g} %, kw_fin <= "
      f"{args.mismatch_kw_pct:g} %)")
    p(f"  {'damping restoring inertia':26} {'omega0 worst %':>14} {'kw_fin worst %':>14}  "
      f"errors % per case (omega0 | kw_fin)")
    for m in summary["mismatch"]:
        pt = m["pattern"]
        p(f"  {pt['roll_damping']:7.1f} {pt['roll_restoring']:9.1f} {pt['roll_inertia']:8.1f}  "
          f"{fmt(m['omega0_rad_s']['worst_abs_pct'], '14.1f')} "
          f"{fmt(m['kw_fin']['worst_abs_pct'], '14.1f')}  "
          f"{' '.join(fmt(x) for x in m['omega0_rad_s']['errors_pct'])} | "
          f"{' '.join(fmt(x) for x in m['kw_fin']['errors_pct'])}  {verdict(m['pass'])}")
    p(f"  every pattern: {verdict(summary['targets']['mismatch'])}")
    t = summary["targets"]
    p("\ntargets: " + ", ".join(f"{k} {verdict(v)}" for k, v in t.items()))
    errors = [(r["truth_id"], e) for r in results for e in r["errors"]]
    if errors:
        p(f"errors ({len(errors)} trials' first): " + "; ".join(f"{i}: {e}" for i, e in errors[:5]))


# ------------------------------------------------------------------------------------------------


def make_trials(args):
    cases = QUICK_CASES if args.quick else CASES
    seeds = 1 if args.quick else args.seeds
    nominal = [Trial(args, "n", ss, a, k) for ss, a in cases for k in range(seeds)]
    mm_cases = (cases if args.mismatch_all else [(5, 90)] if args.quick else
                [(5, a) for a in (45, 90, 135)])
    patterns = PATTERNS[::3] if args.quick else PATTERNS
    mismatch = [Trial(args, "s", ss, a, i, p) for ss, a in mm_cases
                for i, p in enumerate(patterns) if not args.no_mismatch]
    # interleaved, so that the nominal trials' forecasts (the server's CPU) are spread out
    out, i, j = [], 0, 0
    while i < len(nominal) or j < len(mismatch):
        if i < len(nominal):
            out.append(nominal[i])
            i += 1
        if j < len(mismatch) and (i >= len(nominal) or j * len(nominal) <= i * len(mismatch)):
            out.append(mismatch[j])
            j += 1
    return out


async def run_all(args, host, port):
    api = Api(host, port)
    ws_base = f"ws://{host}:{port}"
    await api.json("GET", "/api/v1/version")
    trials = make_trials(args)
    log(f"{len(trials)} trials, started {args.stagger_s:g} s apart")
    t0 = time.monotonic()
    feed = TruthFeed(host, port, args.pace_s)
    feed_task = asyncio.ensure_future(feed.run())
    progress = asyncio.ensure_future(report_progress(trials, t0))
    results = await asyncio.gather(*(tr.run(api, ws_base, feed, i * args.stagger_s)
                                     for i, tr in enumerate(trials)), return_exceptions=True)
    progress.cancel()
    feed.stop()
    try:
        await asyncio.wait_for(feed_task, 5)
    except (asyncio.TimeoutError, Exception):  # noqa: BLE001
        feed_task.cancel()
    log(f"truth feed: {feed.counts}")
    out = []
    for tr, r in zip(trials, results):
        if isinstance(r, BaseException):
            log(f"{tr.tid}: the trial failed: {r!r}")
            tr.error(f"trial failed: {r!r}")
            tr.finish()
            out.append(tr.result)
        else:
            out.append(r)
    api.pool.shutdown(wait=False)
    return out, time.monotonic() - t0, trials, feed


async def report_progress(trials, t0):
    while True:
        await asyncio.sleep(60)
        stages = collections.Counter(tr.stage for tr in trials)
        t_max = max((tr.t[-1] for tr in trials if len(tr.t)), default=0.0)
        log(f"[{time.monotonic() - t0:6.0f} s] stages {dict(stages)}, truth time up to "
            f"{t_max:.0f} s, client CPU {time.process_time():.1f} s")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build", "release"))
    ap.add_argument("--server-bin", help="the shiptwin-server to run (default BUILD/server/…)")
    ap.add_argument("--url", help="use a running server (http://HOST:PORT) instead")
    ap.add_argument("--server-arg", action="append", default=[])
    ap.add_argument("--seed", type=int, default=1, help="every draw derives from it")
    ap.add_argument("--seeds", type=int, default=4, help="trials per nominal case")
    ap.add_argument("--quick", action="store_true", help="1 seed, 3 cases, 3 mismatch patterns "
                    "at SS5 90 deg, 120 s phases (a smoke run, ~6 min)")
    ap.add_argument("--mismatch-all", action="store_true", help="the mismatch set in every case")
    ap.add_argument("--no-mismatch", action="store_true")
    ap.add_argument("--roll-mode", choices=["default", "on", "off"], default="default",
                    help="sea_estimation.roll_mode of the measured twins (default: the server's)")
    ap.add_argument("--speed", type=float, default=7.0)
    ap.add_argument("--estimate-at", type=float, help="truth seconds (300; quick 120)")
    ap.add_argument("--horizon", type=float, help="forecast seconds (600; quick 120)")
    ap.add_argument("--ensemble", type=int, default=20)
    ap.add_argument("--turn-deg", type=float, default=45.0)
    ap.add_argument("--fin-channel", choices=["force", "angle"], default="force")
    ap.add_argument("--sample-hz", type=float, default=10.0)
    ap.add_argument("--jitter-s", type=float, default=0.01)
    ap.add_argument("--dropout", type=float, default=0.02)
    ap.add_argument("--latency-s", type=float, default=0.1)
    ap.add_argument("--pace-s", type=float, default=0.02,
                    help="the truths' fleet stream is read this often")
    ap.add_argument("--stagger-s", type=float, default=1.5, help="between trial starts")
    ap.add_argument("--forecast-wait-s", type=float, default=120.0,
                    help="how long a forecast is asked again after 429s")
    ap.add_argument("--coverage-z", type=float, default=2.0)
    ap.add_argument("--coverage-pct", type=float, default=80.0)
    ap.add_argument("--omega0-pct", type=float, default=10.0)
    ap.add_argument("--kw-pct", type=float, default=15.0)
    ap.add_argument("--mismatch-omega0-pct", type=float, default=15.0)
    ap.add_argument("--mismatch-kw-pct", type=float, default=25.0)
    ap.add_argument("--band-lo", type=float, default=65.0)
    ap.add_argument("--band-hi", type=float, default=95.0)
    ap.add_argument("--mae-pct", type=float, default=12.0)
    ap.add_argument("--json")
    ap.add_argument("--tables-from", metavar="JSON", help="print the tables of a saved run "
                    "(its --json) again, with this version's summary, and run nothing")
    args = ap.parse_args()
    if args.tables_from:
        with open(args.tables_from) as f:
            saved = json.load(f)
        for k, v in saved["meta"]["args"].items():
            if k not in ("tables_from", "json"):
                setattr(args, k, v)
        summary = summarise(args, saved["trials"])
        print_tables(args, saved["meta"], summary, saved["trials"])
        print(f"client CPU {saved['meta']['client_cpu_s']} s over {saved['meta']['wall_s']:.0f} "
              "s of wall time")
        if args.json:
            with open(args.json, "w") as f:
                json.dump({**saved, "summary": summary}, f, indent=1)
        return 0
    if args.estimate_at is None:
        args.estimate_at = 120.0 if args.quick else 300.0
    if args.horizon is None:
        args.horizon = 120.0 if args.quick else 600.0
    if not 1 <= args.seeds <= 20 or not 10 <= args.estimate_at <= 3600 or \
            not 10 <= args.horizon <= 3600 or not 1 <= args.ensemble <= 100:
        ap.error("--seeds in [1, 20], --estimate-at and --horizon in [10, 3600] s, --ensemble "
                 "in [1, 100]")
    if not 0 <= args.dropout < 1 or not 0 <= args.jitter_s < 0.5 / args.sample_hz or \
            not 0 <= args.latency_s <= 5:
        ap.error("--dropout in [0, 1), --jitter-s below half the sample period, --latency-s "
                 "in [0, 5]")
    server = None
    if args.url:
        u = urllib.parse.urlsplit(args.url)
        host, port = u.hostname, u.port or 80
    else:
        binary = args.server_bin or os.path.join(args.build, "server", "shiptwin-server")
        # the truth's stream is resumed from the history after a drop: a minute is plenty
        server = Server(binary, ["--no-demo", "--log-level", "warn", "--history-s", "60",
                                 *args.server_arg])
        host, port = "127.0.0.1", server.port
    try:
        results, wall, trials, feed = asyncio.run(run_all(args, host, port))
    finally:
        if server is not None:
            server.stop()
    summary = summarise(args, results)
    meta = {"nominal_trials": sum(r["kind"] == "nominal" for r in results),
            "mismatch_trials": sum(r["kind"] == "mismatch" for r in results),
            "seeds": 1 if args.quick else args.seeds, "wall_s": wall, "loadavg_end": loadavg(),
            "channels": trials[0].channels if trials else [],
            "items_sent": sum(tr.counts["sent"] for tr in trials),
            "items_accepted": sum(tr.counts["accepted"] for tr in trials),
            "items_rejected": sum(tr.counts["rejected"] for tr in trials),
            "rejected_reasons": dict(sum((collections.Counter(tr.rejected_reasons)
                                          for tr in trials), collections.Counter())),
            "client_cpu_s": round(time.process_time(), 1),
            "truth_feed": {**feed.counts, "errors": feed.errors},
            "args": vars(args)}
    print_tables(args, meta, summary, results)
    print(f"client CPU {meta['client_cpu_s']} s over {wall:.0f} s of wall time")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"meta": meta, "summary": summary, "trials": results}, f, indent=1)
    complete = all(not r["errors"] for r in results)
    return 0 if complete else 1


if __name__ == "__main__":
    sys.exit(main())
