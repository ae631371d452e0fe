#!/usr/bin/python3
"""shiptwin against a real third-party consumer: signalk-server 2.23.0 (npm), run headless.

One shiptwin-server (loopback, a free port, `--nmea-port` on another free port, the demo twin as
Signal K self and NMEA twin, plus a second twin) feeds one signalk-server through three piped
providers of its settings.json (@signalk/streams 6.0 "providers/simple"):

- `shiptwin-sk`: type `SignalK`, subOptions `{type: "ws", host, port, selfHandling:
  "useRemoteSelf", subscription}`. signalk-server's WebSocket client (@signalk/client 2.4) opens
  `/signalk/v1/stream?subscribe=none` when a subscription is configured (`?subscribe=all`
  otherwise; it cannot ask for `?subscribe=self`) and then sends the subscription, here
  `{"context": "vessels.self", "subscribe": [{"path": "*", "period": <telemetry period>}]}`;
  `useRemoteSelf` reads shiptwin's `GET /signalk/v1/api/self` and files deltas of that context
  under signalk-server's own `vessels.self` (without it they would land in a vessel of their own,
  as below).
- `shiptwin-nmea`: type `NMEA0183`, subOptions `{type: "tcp", host, port}`: the NMEA 0183 TCP
  port. Sentences carry no context, so signalk-server files them under its `vessels.self`.
- `shiptwin-all`: type `SignalK` `ws` with neither subscription nor self handling:
  `?subscribe=all`, every twin a vessel `vessels.urn:mrn:signalk:uuid:<twin UUID>` of its own.

So signalk-server's self carries the demo twin twice, once per path; its REST API answers a
value with `values` keyed by source (`shiptwin-sk.XX`, `shiptwin-nmea.<talker>`),
and the test reads each path's value per source.

After a course change to starboard (`PUT /heading`, 40° to starboard), the test reads
signalk-server's `GET /signalk/v1/api/vessels/self` and shiptwin's own telemetry history and
checks, for each value signalk-server holds, that it equals the SI-converted value of a telemetry
frame of the twin: over Signal K, a frame within one telemetry period of the value's timestamp
(shiptwin's delta timestamp); over NMEA, whose HDT, ROT and RSA carry no time (signalk-server
stamps them when it parses them), a frame from at most one telemetry period plus the sentence
interval plus a delivery bound before that stamp, within the sentences' decimal resolution.
Signs: rate of turn > 0 and rudder angle > 0 (Signal K and NMEA both take rudder positive to
starboard; the model's delta is negative then), heading in [0, 2 pi).

signalk-server's NMEA 0183 parser (@signalk/nmea0183-signalk 3.20) has no hook for THS or XDR:
the test shows that shiptwin sends both on the TCP port and that signalk-server files neither
(no such sentence in its sources, no attitude from the NMEA provider), and that roll reaches it
over Signal K instead (`navigation.attitude.roll` = +phi).

signalk-server listens on 0.0.0.0 unless given a socket: the test binds 127.0.0.1 itself and hands
the listener over as systemd socket activation (`LISTEN_FDS=1`, descriptor 3), so nothing listens
beyond loopback; its other listeners (NMEA 0183 and Signal K TCP servers, the MFD multicast, mDNS,
the app store) are switched off in settings.json.

Environment: SHIPTWIN_SERVER_BIN, SHIPTWIN_STATIC_DIR (as the integration tests),
SIGNALK_SERVER_DIR (the npm prefix holding node_modules/signalk-server; scripts/test.sh --interop
installs it there).
"""
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.request

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
from harness import Server  # noqa: E402

SK_DIR = os.environ.get("SIGNALK_SERVER_DIR", "")
SK_VERSION = "2.23.0"
TWIN = "demo"
OTHER = "interop-second"
TURN_DEG = 40.0
# NMEA sentence resolution, half a unit of the last decimal shiptwin writes (docs/api.md, NMEA
# 0183): heading, course, rudder 0.1 deg; rate of turn 0.1 deg/min; latitude/longitude 0.0001
# minute; speeds 0.01 knot.
NMEA_HALF_UNIT = {"heading": math.radians(0.05) + 1e-9, "rot": math.radians(0.05) / 60 + 1e-9,
                  "rudder": math.radians(0.05) + 1e-9, "pos_deg": 0.00005 / 60 + 1e-9,
                  "speed_mps": 0.005 * 1852 / 3600 + 1e-9}
# signalk-server stamps HDT/ROT/RSA when it parses them: allow this much wall time between the
# frame's tick and that stamp (sentence interval + TCP + signalk-server's pipeline on a loaded
# 2-core machine) on top of one telemetry period.
NMEA_DELIVERY_S = 2.0
ROUNDS = 5


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def http_json(url, timeout=10.0):
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return r.status, r.headers.get("Content-Type", ""), json.loads(r.read())


def angle_diff(a, b):
    """Smallest signed difference a - b of two angles in radians."""
    return (a - b + math.pi) % (2 * math.pi) - math.pi


def iso_to_unix(ts):
    """ISO 8601 UTC timestamp (…Z, optional fraction) -> Unix seconds."""
    from datetime import datetime, timezone
    t = ts.rstrip("Z")
    if "." in t:
        head, frac = t.split(".", 1)
    else:
        head, frac = t, "0"
    dt = datetime.strptime(head, "%Y-%m-%dT%H:%M:%S").replace(tzinfo=timezone.utc)
    return dt.timestamp() + float("0." + frac)


def by_source(leaf):
    """{source id: {"value", "timestamp", ...}} of a Signal K full-model leaf (the REST answer)."""
    if not isinstance(leaf, dict):
        return {}
    out = dict(leaf.get("values") or {})
    if "$source" in leaf and "value" in leaf:
        out[leaf["$source"]] = {k: leaf[k] for k in ("value", "timestamp", "sentence") if k in leaf}
    return out


def leaf_at(tree, path):
    node = tree
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


class SignalKServer:
    """One signalk-server process with its own configuration folder."""

    def __init__(self, config, defaults=None, ready_timeout=120.0):
        self.dir = tempfile.mkdtemp(prefix="shiptwin-signalk-")
        with open(os.path.join(self.dir, "settings.json"), "w") as f:
            json.dump(config, f, indent=2)
        if defaults:
            with open(os.path.join(self.dir, "defaults.json"), "w") as f:
                json.dump(defaults, f, indent=2)
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(128)
        self.port = self.sock.getsockname()[1]
        fd = self.sock.fileno()
        env = dict(os.environ, LISTEN_FDS="1", EXTERNALHOST="127.0.0.1",
                   EXTERNALPORT=str(self.port), SKIP_ADMINUI_VERSION_CHECK="1")
        env.pop("LISTEN_PID", None)
        self.log_path = os.path.join(self.dir, "server.log")
        self.log = open(self.log_path, "w")
        bin_js = os.path.join(SK_DIR, "node_modules", "signalk-server", "bin", "signalk-server")
        self.proc = subprocess.Popen(
            ["node", bin_js, "-c", self.dir], env=env, stdout=self.log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, pass_fds=(3,), preexec_fn=lambda: os.dup2(fd, 3),
            start_new_session=True)
        deadline = time.monotonic() + ready_timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"signalk-server exited {self.proc.returncode}:\n{self.output()}")
            try:
                if http_json(self.url("/signalk"), timeout=5)[0] == 200:
                    return
            except OSError:
                pass
            time.sleep(0.25)
        self.stop()
        raise RuntimeError("signalk-server did not answer /signalk:\n" + self.output())

    def url(self, path):
        return f"http://127.0.0.1:{self.port}{path}"

    def api(self, path):
        return http_json(self.url("/signalk/v1/api/" + path.lstrip("/")))[2]

    def output(self):
        try:
            with open(self.log_path) as f:
                return f.read()[-6000:]
        except OSError:
            return ""

    def stop(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        self.log.close()
        self.sock.close()
        shutil.rmtree(self.dir, ignore_errors=True)


def provider(pid, data_type, **sub):
    return {"id": pid, "enabled": True, "pipeElements": [
        {"type": "providers/simple",
         "options": {"logging": False, "type": data_type, "subOptions": sub}}]}


class SignalKServerInterop(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        pkg = os.path.join(SK_DIR, "node_modules", "signalk-server", "package.json")
        if not SK_DIR or not os.path.exists(pkg):
            raise RuntimeError(f"signalk-server is not installed under SIGNALK_SERVER_DIR={SK_DIR!r} "
                               "(scripts/test.sh --interop installs it)")
        with open(pkg) as f:
            version = json.load(f)["version"]
        if version != SK_VERSION:
            raise RuntimeError(f"signalk-server {version} installed, the test is for {SK_VERSION}")
        cls.nmea_port = free_port()
        cls.st = Server("--nmea-port", str(cls.nmea_port))
        cls.sk = None
        cls.snapshots = []
        try:
            cls._start()
        except BaseException:
            cls._stop()
            raise

    @classmethod
    def _start(cls):
        st = cls.st
        st.json("PUT", f"/api/v1/twins/{OTHER}",
                {"name": "second twin", "seed": 7, "sea": {"sea_state": 3}}, expect=201)
        view = st.json("GET", f"/api/v1/twins/{TWIN}", expect=200)[2]
        cls.telemetry_hz = float(view["config"]["telemetry_hz"])
        cls.period_s = 1.0 / cls.telemetry_hz
        # The rate of turn both interfaces export is the heading rate psi_dot: r cos(phi) with
        # the paper's kinematics, r with MSS's (docs/physics.md).
        cls.paper_kinematics = view["config"]["model_variant"] == "paper"
        status, ctype, self_ctx = http_json(st.base + "/signalk/v1/api/self")
        assert status == 200 and "application/json" in ctype, (status, ctype)
        cls.self_ctx = self_ctx
        # Twin id -> vessel key (urn:mrn:signalk:uuid:…): self is the demo twin, the other key
        # of shiptwin's two vessels the second twin.
        vessels = http_json(st.base + "/signalk/v1/api/vessels")[2]
        self_key = self_ctx[len("vessels."):]
        assert self_ctx.startswith("vessels.") and self_key in vessels, (self_ctx, list(vessels))
        others = [k for k in vessels if k != self_key]
        assert len(others) == 1, list(vessels)
        cls.contexts = {TWIN: self_key, OTHER: others[0]}
        period_ms = max(1, round(1000 * cls.period_s))
        subscription = {"context": "vessels.self",
                        "subscribe": [{"path": "*", "period": period_ms}]}
        config = {
            "interfaces": {"mfd_webapp": False, "nmea-tcp": False, "tcp": False,
                           "appstore": False, "wasm": False},
            "mdns": False, "ssl": False,
            "pipedProviders": [
                provider("shiptwin-sk", "SignalK", type="ws", host="127.0.0.1", port=st.port,
                         selfHandling="useRemoteSelf", subscription=json.dumps(subscription)),
                provider("shiptwin-nmea", "NMEA0183", type="tcp", host="127.0.0.1",
                         port=cls.nmea_port),
                provider("shiptwin-all", "SignalK", type="ws", host="127.0.0.1", port=st.port),
            ]}
        cls.sk = SignalKServer(config, defaults={"vessels": {"self": {"name": "bridge"}}})
        # signalk-server names a Signal K provider's values by the delta's `source` object, its
        # label replaced by the provider id: "shiptwin-sk.XX" (XX: no talker).
        cls.sk_source = "shiptwin-sk.XX"
        # Both feeds of self arrive (bounded): a heading from each provider.
        deadline = time.monotonic() + 90
        while True:
            srcs = {}
            try:
                srcs = by_source(cls.sk.api("vessels/self/navigation/headingTrue"))
            except OSError:
                pass
            if cls.sk_source in srcs and any(s.startswith("shiptwin-nmea.") for s in srcs):
                break
            if time.monotonic() > deadline:
                raise AssertionError(f"signalk-server has no heading from both providers: {srcs}\n"
                                     f"{cls.sk.output()}\n{st.output()}")
            time.sleep(0.5)
        # The course change: 40 degrees to starboard of the heading now.
        psi = view["state"]["psi_deg"]
        target = (psi + TURN_DEG + 180.0) % 360.0 - 180.0
        st.json("PUT", f"/api/v1/twins/{TWIN}/heading", {"setpoint_deg": target}, expect=200)
        cls.turn_wall_s = time.time()
        deadline = time.monotonic() + 60
        while True:
            state = st.json("GET", f"/api/v1/twins/{TWIN}", expect=200)[2]["state"]
            if state["r_deg_s"] > 0.5 and state["delta_deg"] < -2.0:
                break
            if time.monotonic() > deadline:
                raise AssertionError(f"the twin does not turn to starboard: {state}")
            time.sleep(0.2)
        # Well into the turn (the values signalk-server holds are at most a second or two old):
        # ROUNDS reads of signalk-server's self tree, each followed by shiptwin's history.
        time.sleep(1.0)
        cls.snapshots = []
        for _ in range(ROUNDS):
            tree = cls.sk.api("vessels/self")
            body = st.json("GET", f"/api/v1/twins/{TWIN}/telemetry?last_s=60", expect=200)[2]
            cls.snapshots.append((tree, [(f["tick_wall_unix_ns"] / 1e9, f) for f in body["items"]]))
            time.sleep(0.3)

    @classmethod
    def _stop(cls):
        if cls.sk is not None:
            cls.sk.stop()
        code = cls.st.stop()
        if code != 0:
            raise AssertionError(f"shiptwin-server exited {code}:\n{cls.st.output()}")

    @classmethod
    def tearDownClass(cls):
        cls._stop()

    # ---- helpers

    def frames(self, twin=TWIN):
        body = self.st.json("GET", f"/api/v1/twins/{twin}/telemetry?last_s=60", expect=200)[2]
        out = [(f["tick_wall_unix_ns"] / 1e9, f) for f in body["items"]]
        self.assertTrue(out, "no telemetry history")
        return out

    def check(self, what, value, ts_unix, frames, expected, tol, before_s, after_s, angle=False):
        """value must equal expected(frame) within tol for a frame whose tick lies in
        [ts - before_s, ts + after_s]; returns the closest frame's error."""
        cands = [f for w, f in frames if ts_unix - before_s <= w <= ts_unix + after_s]
        self.assertTrue(cands, f"{what}: no telemetry frame in [{ts_unix - before_s:.3f}, "
                               f"{ts_unix + after_s:.3f}] (frames {frames[0][0]:.3f}..{frames[-1][0]:.3f})")
        errs = [abs(angle_diff(value, expected(f)) if angle else value - expected(f)) for f in cands]
        best = min(errs)
        self.assertLessEqual(best, tol, f"{what}: {value} matches no frame within {tol} "
                                        f"(closest off by {best}; candidates "
                                        f"{[expected(f) for f in cands][:8]})")
        return best

    def rounds(self):
        """The reads taken during the turn: signalk-server's self tree, then shiptwin's history."""
        self.assertEqual(len(self.snapshots), ROUNDS)
        for tree, frames in self.snapshots:
            self.assertTrue(frames, "no telemetry history")
            yield tree, frames

    def values(self, tree, path, prefix):
        found = {s: v for s, v in by_source(leaf_at(tree, path)).items() if s.startswith(prefix)}
        self.assertTrue(found, f"signalk-server holds no {path} from {prefix}*: "
                               f"{leaf_at(tree, path)}")
        for src, v in found.items():
            ts = iso_to_unix(v["timestamp"])
            self.assertGreater(ts, self.turn_wall_s, f"{path} from {src} is older than the turn: {v}")
        return found

    def psi_dot(self, f):
        r = math.radians(f["r_deg_s"])
        return r * math.cos(math.radians(f["phi_deg"])) if self.paper_kinematics else r

    # ---- the checks

    def test_signal_k_path_values_units_signs_and_timing(self):
        T = self.period_s
        rad = math.radians
        checks = [
            ("navigation.headingTrue", lambda f: rad(f["psi_deg"] % 360.0), 1e-6, True),
            ("navigation.rateOfTurn", self.psi_dot, 1e-6, False),
            ("steering.rudderAngle", lambda f: -rad(f["delta_deg"]), 1e-6, False),
            ("navigation.courseOverGroundTrue", lambda f: rad(f["cog_deg"]), 1e-6, True),
            ("navigation.speedOverGround", lambda f: f["sog_mps"], 1e-6, False),
            ("navigation.speedThroughWater", lambda f: f["u_mps"], 1e-6, False),
        ]
        rolls = []
        for tree, frames in self.rounds():
            for path, expected, tol, angle in checks:
                v = self.values(tree, path, self.sk_source)[self.sk_source]
                ts = iso_to_unix(v["timestamp"])
                self.check(path, v["value"], ts, frames, expected, tol, T, T, angle)
                if path == "navigation.headingTrue":
                    self.assertTrue(0 <= v["value"] < 2 * math.pi, v)
                if path in ("navigation.rateOfTurn", "steering.rudderAngle"):
                    self.assertGreater(v["value"], 0, f"{path} after a turn to starboard: {v}")
            pos = self.values(tree, "navigation.position", self.sk_source)[self.sk_source]
            ts = iso_to_unix(pos["timestamp"])
            self.check("latitude", pos["value"]["latitude"], ts, frames, lambda f: f["lat_deg"],
                       1e-7, T, T)
            self.check("longitude", pos["value"]["longitude"], ts, frames, lambda f: f["lon_deg"],
                       1e-7, T, T)
            att = self.values(tree, "navigation.attitude", self.sk_source)[self.sk_source]
            ts = iso_to_unix(att["timestamp"])
            self.check("attitude.roll", att["value"]["roll"], ts, frames,
                       lambda f: rad(f["phi_deg"]), 1e-6, T, T)
            rolls.append(att["value"]["roll"])
        # The roll values matched +phi to 1e-6 rad; at least one was far enough from 0 for the
        # match to decide the sign.
        self.assertGreater(max(abs(r) for r in rolls), 1e-4, rolls)

    def test_nmea_path_values_units_and_signs(self):
        T = self.period_s
        rad = math.radians
        before = T + NMEA_DELIVERY_S
        checks = [
            ("navigation.headingTrue", lambda f: rad(f["psi_deg"] % 360.0),
             NMEA_HALF_UNIT["heading"], True),
            ("navigation.rateOfTurn", self.psi_dot, NMEA_HALF_UNIT["rot"], False),
            ("steering.rudderAngle", lambda f: -rad(f["delta_deg"]), NMEA_HALF_UNIT["rudder"],
             False),
            ("navigation.courseOverGroundTrue", lambda f: rad(f["cog_deg"]),
             NMEA_HALF_UNIT["heading"], True),
            ("navigation.speedOverGround", lambda f: f["sog_mps"], NMEA_HALF_UNIT["speed_mps"],
             False),
            ("navigation.speedThroughWater", lambda f: f["u_mps"], NMEA_HALF_UNIT["speed_mps"],
             False),
        ]
        for tree, frames in self.rounds():
            for path, expected, tol, angle in checks:
                for src, v in self.values(tree, path, "shiptwin-nmea.").items():
                    ts = iso_to_unix(v["timestamp"])
                    self.check(f"{path} ({src})", v["value"], ts, frames, expected, tol, before, T,
                               angle)
                    if path in ("navigation.rateOfTurn", "steering.rudderAngle"):
                        self.assertGreater(v["value"], 0, f"{path} after a turn to starboard: {v}")
            for src, v in self.values(tree, "navigation.position", "shiptwin-nmea.").items():
                # RMC and GGA (one source, talker GP) stamp the position with the sentence's
                # own UTC time; signalk-server's GGA hook drops its fraction of a second, so the
                # frame may be up to 1 s after that stamp.
                ts = iso_to_unix(v["timestamp"])
                tol = NMEA_HALF_UNIT["pos_deg"]
                self.check(f"latitude ({src})", v["value"]["latitude"], ts, frames,
                           lambda f: f["lat_deg"], tol, before, T + 1.0)
                self.check(f"longitude ({src})", v["value"]["longitude"], ts, frames,
                           lambda f: f["lon_deg"], tol, before, T + 1.0)

    def test_roll_reaches_signalk_server_over_signal_k_not_nmea(self):
        # shiptwin writes THS and XDR roll on the TCP port ...
        seen = set()
        with socket.create_connection(("127.0.0.1", self.nmea_port), timeout=10) as s:
            s.settimeout(10)
            buf = b""
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and not {"THS", "XDR", "HDT"} <= seen:
                chunk = s.recv(65536)
                if not chunk:
                    break
                buf += chunk
                *lines, buf = buf.split(b"\r\n")
                for line in lines:
                    text = line.decode("ascii", "replace")
                    if text.startswith("$") and len(text) > 6:
                        seen.add(text[3:6])
                        if text[3:6] == "XDR":
                            self.assertIn(",ROLL", text)
        self.assertTrue({"THS", "XDR", "HDT"} <= seen, seen)
        # ... signalk-server's NMEA 0183 parser has no hook for either: it files no THS or XDR
        # sentence among the NMEA provider's sources and no attitude from that provider ...
        sources = self.sk.api("sources")
        nmea_sentences = set()
        for talker in (sources.get("shiptwin-nmea") or {}).values():
            if isinstance(talker, dict):
                nmea_sentences |= set((talker.get("sentences") or {}).keys())
        self.assertIn("HDT", nmea_sentences, sources.get("shiptwin-nmea"))
        self.assertFalse({"THS", "XDR"} & nmea_sentences, nmea_sentences)
        tree = self.sk.api("vessels/self")
        att = by_source(leaf_at(tree, "navigation.attitude"))
        self.assertFalse([s for s in att if s.startswith("shiptwin-nmea.")], att)
        # ... so roll arrives over Signal K (its value is checked against phi in the test above).
        self.assertIn(self.sk_source, att)
        self.assertIn("roll", att[self.sk_source]["value"])

    def test_subscribe_all_brings_every_twin_as_its_own_vessel(self):
        T = self.period_s
        rad = math.radians
        for twin in (TWIN, OTHER):
            key = self.contexts[twin]
            deadline = time.monotonic() + 30
            while True:
                leaf = self.sk.api(f"vessels/{key}/navigation/headingTrue") if key in \
                    self.sk.api("vessels") else None
                srcs = by_source(leaf)
                if any(s.startswith("shiptwin-all.") for s in srcs):
                    break
                self.assertLess(time.monotonic(), deadline,
                                f"signalk-server has no vessel {key} ({twin}) from shiptwin-all")
                time.sleep(0.5)
            frames = self.frames(twin)
            for src, v in srcs.items():
                if src.startswith("shiptwin-all."):
                    self.check(f"{twin} headingTrue", v["value"], iso_to_unix(v["timestamp"]),
                               frames, lambda f: rad(f["psi_deg"] % 360.0), 1e-6, T, T, True)


if __name__ == "__main__":
    if not os.environ.get("SHIPTWIN_SERVER_BIN"):
        print("SHIPTWIN_SERVER_BIN is not set", file=sys.stderr)
        sys.exit(2)
    unittest.main(verbosity=2)
