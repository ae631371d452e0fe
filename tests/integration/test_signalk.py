#!/usr/bin/python3
"""The Signal K v1 interface over real sockets (docs/api.md "Signal K"): discovery (scheme and host
as the client addressed the server, https only from a trusted proxy), the REST data model (root,
vessels, one vessel, any depth below it, self, sources; application/json; 404 as JSON; login
501), the stream (hello, subscribe=self|all|none, meta delta before values, subscribe and
unsubscribe messages with period and path patterns, {} keepalives, answers to bad and unsupported
messages, stream options), deltas for every twin with subscribe=all (twins created after
connecting included, deleted ones stopping), the signs of a turn to starboard, and the keys (a
read key is enough; discovery and login stay open)."""
import asyncio
import json
import os
import re
import sys
import time
import unittest
import uuid

import websockets

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "probe"))
from harness import Server, collect, connect, main, recv_json, recv_until, run  # noqa: E402

import rawws  # noqa: E402

API = "signalk-api-key-0123456789"
READ = "signalk-read-key-0123456789"
STAMP = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z$")
URN = re.compile(r"^urn:mrn:signalk:uuid:[0-9a-f]{8}-[0-9a-f]{4}-5[0-9a-f]{3}-[89ab][0-9a-f]{3}-"
                 r"[0-9a-f]{12}$")


# docs/api.md "Signal K": a twin's vessel key is UUID v5 of its id in shiptwin's namespace.
NAMESPACE = uuid.UUID("a1f0c4d2-5e3b-4c7a-9b1d-2f6e8a0c3d57")


def context(twin_id):
    return f"vessels.urn:mrn:signalk:uuid:{uuid.uuid5(NAMESPACE, twin_id)}"


def deltas(msgs):
    return [m for m in msgs if "updates" in m]


def values_of(delta):
    return {v["path"]: v["value"] for u in delta["updates"] for v in u.get("values", [])}


def is_values(m):
    return "updates" in m and any(v["path"] for u in m["updates"] for v in u.get("values", []))


class SignalK(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = Server("--io-threads", "2")

    @classmethod
    def tearDownClass(cls):
        code = cls.s.stop()
        if code != 0:
            raise AssertionError(f"server exited {code}:\n{cls.s.output()}")

    def get(self, path, expect=200, headers=None):
        status, h, body = self.s.request("GET", path, headers=headers)
        self.assertEqual(status, expect, f"{path}: {body[:300]!r}")
        self.assertIn("json", h.get("content-type", ""), path)
        return json.loads(body)

    def ws(self, query=""):
        return connect(f"{self.s.ws_base}/signalk/v1/stream{query}")

    def self_context(self):
        return self.get("/signalk/v1/api/self")

    def test_discovery_names_the_endpoints_as_addressed(self):
        status, h, body = self.s.request("GET", "/signalk")
        self.assertEqual(status, 200)
        self.assertTrue(h["content-type"].startswith("application/json"))
        d = json.loads(body)
        v1 = d["endpoints"]["v1"]
        self.assertRegex(v1["version"], r"^1\.\d+\.\d+$")
        self.assertEqual(v1["signalk-http"], f"http://127.0.0.1:{self.s.port}/signalk/v1/api/")
        self.assertEqual(v1["signalk-ws"], f"ws://127.0.0.1:{self.s.port}/signalk/v1/stream")
        self.assertEqual(d["server"]["id"], "shiptwin")
        version = self.get("/api/v1/version")
        self.assertEqual(d["server"]["version"], version["version"])
        # A forwarded scheme from an untrusted peer is not believed.
        d = self.get("/signalk", headers={"X-Forwarded-Proto": "https"})
        self.assertTrue(d["endpoints"]["v1"]["signalk-ws"].startswith("ws://"))

    def test_discovery_behind_a_trusted_proxy(self):
        with Server("--no-demo", "--trusted-proxy", "127.0.0.1",
                    "--allowed-hosts", "ship.example") as s:
            st, _, body = s.request("GET", "/signalk", headers={"X-Forwarded-Proto": "https",
                                                               "Host": "ship.example"})
            self.assertEqual(st, 200, body)
            v1 = json.loads(body)["endpoints"]["v1"]
            self.assertEqual(v1["signalk-http"], "https://ship.example/signalk/v1/api/")
            self.assertEqual(v1["signalk-ws"], "wss://ship.example/signalk/v1/stream")

    def test_rest_model_to_any_depth(self):
        tid = self.s.create({"name": "Rest ship", "seed": 3})["id"]
        ctx = self.self_context()
        self.assertRegex(ctx, r"^vessels\.urn:mrn:signalk:uuid:")
        root = self.get("/signalk/v1/api/")
        self.assertEqual(root["self"], ctx)
        self.assertRegex(root["version"], r"^1\.")
        self.assertEqual(root["sources"]["shiptwin"]["type"], "simulator")
        names = {v["name"]: k for k, v in root["vessels"].items()}
        self.assertIn("Rest ship", names)
        self.assertIn(ctx[len("vessels."):], root["vessels"])  # the demo twin is self
        key = names["Rest ship"]
        self.assertRegex(key, URN)
        self.assertEqual(set(self.get("/signalk/v1/api/vessels")), set(root["vessels"]))
        vessel = self.get(f"/signalk/v1/api/vessels/{key}")
        self.assertEqual(vessel["uuid"], key)
        self.assertEqual(vessel["name"], "Rest ship")
        leaf = self.get(f"/signalk/v1/api/vessels/{key}/navigation/headingTrue")
        self.assertEqual(leaf["meta"]["units"], "rad")
        self.assertEqual(leaf["$source"], "shiptwin")
        self.assertRegex(leaf["timestamp"], STAMP)
        self.assertGreaterEqual(leaf["value"], 0)
        self.assertLess(leaf["value"], 6.2832)
        value = self.get(f"/signalk/v1/api/vessels/{key}/navigation/position/value")
        self.assertEqual(set(value), {"latitude", "longitude"})
        self.assertIn("rudderAngle", self.get(f"/signalk/v1/api/vessels/{key}/steering"))
        self.assertEqual(
            self.get(f"/signalk/v1/api/vessels/{key}/shiptwin/rollReduction/meta/units"), "ratio")
        self.assertEqual(ctx, context("demo"))
        self.assertEqual("vessels." + key, context(tid))
        self.assertEqual(self.get("/signalk/v1/api/vessels/self/name"),
                         root["vessels"][ctx[len("vessels."):]]["name"])
        self.assertEqual(self.get("/signalk/v1/api/sources")["shiptwin"]["label"], "shiptwin")
        # Unknown vessels and paths: 404 with a JSON problem body.
        for path in (f"/signalk/v1/api/vessels/{key}/navigation/nothing",
                     f"/signalk/v1/api/vessels/{key}/navigation/headingTrue/value/deeper",
                     "/signalk/v1/api/vessels/urn:mrn:signalk:uuid:00000000-0000-5000-8000-"
                     "000000000000",
                     "/signalk/v1/api/vessels/" + tid,
                     "/signalk/v1/nothing", "/signalk/v2/api/", "/signalk/v1/playback"):
            self.assertEqual(self.get(path, expect=404)["status"], 404)
        st, h, body = self.s.request("POST", "/signalk/v1/auth/login",
                                     {"username": "a", "password": "b"})
        self.assertEqual(st, 501, body)
        self.assertIn("json", h["content-type"])

    def test_hello_then_self_deltas_with_meta_first(self):
        async def go():
            async with self.ws() as ws:
                hello = await recv_json(ws)
                msgs = await collect(ws, 2.0)
                return hello, msgs
        hello, msgs = run(go())
        self.assertEqual(hello["name"], "shiptwin")
        self.assertEqual(hello["roles"], ["master", "main"])
        self.assertEqual(hello["self"], self.self_context())
        self.assertRegex(hello["timestamp"], STAMP)
        self.assertEqual(hello["version"], self.get("/signalk")["endpoints"]["v1"]["version"])
        ds = deltas(msgs)
        self.assertTrue(all(d["context"] == hello["self"] for d in ds))
        meta = ds[0]["updates"][0]
        self.assertEqual(meta["values"][0]["path"], "")
        self.assertEqual(meta["values"][0]["value"]["name"], self.get("/api/v1/twins/demo")["name"])
        units = {m["path"]: m["value"].get("units") for m in meta["meta"]}
        self.assertEqual(units["navigation.rateOfTurn"], "rad/s")
        self.assertEqual(units["steering.rudderAngle"], "rad")
        self.assertEqual(units["shiptwin.fins.force"], "N")
        frames = [d for d in ds[1:] if is_values(d)]
        # The demo twin's telemetry rate (10 Hz) over 2 s, with wide bounds for a loaded machine.
        self.assertGreater(len(frames), 8)
        self.assertLess(len(frames), 40)
        v = values_of(frames[-1])
        for path in ("navigation.headingTrue", "navigation.rateOfTurn", "navigation.attitude",
                     "navigation.position", "navigation.courseOverGroundTrue",
                     "navigation.speedOverGround", "navigation.speedThroughWater",
                     "steering.rudderAngle", "steering.rudderAngleTarget",
                     "steering.autopilot.target.headingTrue", "shiptwin.rollReduction",
                     "shiptwin.fins.force", "shiptwin.sea.significantWaveHeight"):
            self.assertIn(path, v)
        self.assertNotIn("pitch", v["navigation.attitude"])
        u = frames[-1]["updates"][0]
        self.assertEqual(u["source"], {"label": "shiptwin", "type": "simulator"})
        self.assertRegex(u["timestamp"], STAMP)
        stamps = [f["updates"][0]["timestamp"] for f in frames]
        self.assertEqual(stamps, sorted(stamps))

    def test_subscribe_none_then_messages_keepalive_and_answers(self):
        async def go():
            async with self.ws("?subscribe=none") as ws:
                hello = await recv_json(ws)
                quiet = await collect(ws, 1.2)
                await ws.send("{}")  # keepalive: accepted silently
                await ws.send(json.dumps({"context": "vessels.self", "subscribe": [
                    {"path": "navigation.headingTrue", "period": 500, "policy": "fixed"},
                    {"path": "steering.*", "period": 500, "policy": "fixed"}]}))
                meta, _ = await recv_until(ws, lambda m: "updates" in m)
                await collect(ws, 0.5)
                got = await collect(ws, 3.0)
                await ws.send("not json")
                bad = await recv_until(ws, lambda m: "statusCode" in m)
                await ws.send(json.dumps({"requestId": "r-1", "put": {
                    "path": "steering.rudderAngle", "value": 0.1}}))
                put = await recv_until(ws, lambda m: "statusCode" in m)
                await ws.send(b"\x00\x01")
                binary = await recv_until(ws, lambda m: "statusCode" in m)
                await ws.send(json.dumps({"context": "*", "unsubscribe": [{"path": "*"}]}))
                await collect(ws, 0.5)
                after = await collect(ws, 1.5)
                await ws.send("{}")
                await ws.ping()
                return hello, quiet, meta, got, bad[0], put[0], binary[0], after
        hello, quiet, meta, got, bad, put, binary, after = run(go())
        self.assertIn("self", hello)
        self.assertEqual(quiet, [])
        self.assertEqual({m["path"] for m in meta["updates"][0]["meta"]},
                         {"navigation.headingTrue", "steering.rudderAngle",
                          "steering.rudderAngleTarget", "steering.autopilot.target.headingTrue"})
        frames = deltas(got)
        # period 500 ms, fixed: 2 Hz over 3 s.
        self.assertGreaterEqual(len(frames), 3)
        self.assertLessEqual(len(frames), 9)
        for f in frames:
            self.assertEqual(set(values_of(f)),
                             {"navigation.headingTrue", "steering.rudderAngle",
                              "steering.rudderAngleTarget",
                              "steering.autopilot.target.headingTrue"})
        self.assertEqual((bad["statusCode"], bad["state"]), (400, "COMPLETED"))
        self.assertEqual((put["statusCode"], put["requestId"]), (405, "r-1"))
        self.assertEqual(binary["statusCode"], 400)
        self.assertEqual(deltas(after), [])

    def test_subscribe_all_covers_every_twin_new_and_deleted(self):
        a = self.s.create({"name": "all-a", "telemetry_hz": 5})["id"]
        b = self.s.create({"name": "all-b", "telemetry_hz": 5})["id"]

        async def go():
            async with self.ws("?subscribe=all") as ws:
                await recv_json(ws)
                first = await collect(ws, 2.5)
                c = self.s.create({"name": "all-c", "telemetry_hz": 5})["id"]
                second = await collect(ws, 3.0)
                self.s.request("DELETE", f"/api/v1/twins/{a}")
                await collect(ws, 0.5)
                third = await collect(ws, 1.5)
                return first, c, second, third
        first, c, second, third = run(go())
        # Every twin alive while `first` was collected: a (deleted since), not c (created after).
        alive = ({t["id"] for t in self.get("/api/v1/twins?limit=500")["items"]} | {a}) - {c}
        seen = {d["context"] for d in deltas(first) if is_values(d)}
        self.assertEqual(seen, {context(t) for t in alive})  # every twin, a too (alive then)
        names = {d["updates"][0]["values"][0]["value"]["name"] for d in deltas(first)
                 if d["updates"][0].get("meta")}
        self.assertTrue({"all-a", "all-b"} <= names)
        self.assertIn(context(c), {d["context"] for d in deltas(second) if is_values(d)})
        gone = {d["context"] for d in deltas(third)}
        self.assertIn(context(b), gone)
        self.assertNotIn(context(a), gone)
        self.s.request("DELETE", f"/api/v1/twins/{b}")
        self.s.request("DELETE", f"/api/v1/twins/{c}")

    def test_context_patterns_and_min_period(self):
        tid = self.s.create({"name": "pattern", "telemetry_hz": 10})["id"]
        key = {v["name"]: k for k, v in self.get("/signalk/v1/api/vessels").items()}["pattern"]

        async def go():
            async with self.ws("?subscribe=none") as ws:
                await recv_json(ws)
                await ws.send(json.dumps({"context": f"vessels.{key}", "subscribe": [
                    {"path": "navigation.*", "policy": "instant", "minPeriod": 250}]}))
                await collect(ws, 0.6)
                got = await collect(ws, 3.0)
                return got
        got = deltas(run(go()))
        self.assertTrue(got)
        self.assertEqual({d["context"] for d in got}, {f"vessels.{key}"})
        self.assertTrue(all(set(values_of(d)) <= {
            "navigation.headingTrue", "navigation.rateOfTurn", "navigation.attitude",
            "navigation.position", "navigation.courseOverGroundTrue",
            "navigation.speedOverGround", "navigation.speedThroughWater"} for d in got))
        # minPeriod 250 ms of a 10 Hz twin: 4 Hz, not 10.
        self.assertLessEqual(len(got), 16)
        self.assertGreaterEqual(len(got), 6)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_a_paused_twin_is_resent_by_fixed_and_ideal_not_instant(self):
        tid = self.s.create({"name": "paused", "telemetry_hz": 10})["id"]
        self.s.json("POST", f"/api/v1/twins/{tid}/pause", expect=200)

        async def count(policy):
            async with self.ws("?subscribe=none") as ws:
                await recv_json(ws)
                await ws.send(json.dumps({"context": context(tid), "subscribe": [
                    {"path": "navigation.headingTrue", "policy": policy, "period": 300}]}))
                await collect(ws, 0.5)
                return deltas(await collect(ws, 2.4))
        async def cached(flag):
            async with self.ws(f"?subscribe=none&sendCachedValues={flag}") as ws:
                await recv_json(ws)
                await ws.send(json.dumps({"context": context(tid), "subscribe": [
                    {"path": "*", "policy": "instant"}]}))
                return [d for d in deltas(await collect(ws, 1.5)) if is_values(d)]
        try:
            fixed, ideal, instant = (run(count(p)) for p in ("fixed", "ideal", "instant"))
            with_cache, without = run(cached("true")), run(cached("false"))
        finally:
            self.s.request("DELETE", f"/api/v1/twins/{tid}")
        # The last values every 300 ms while nothing changes (about 8 in 2.4 s), the same
        # values each time; instant sends only changes, and a paused twin has none.
        for got in (fixed, ideal):
            self.assertGreaterEqual(len(got), 4)
            self.assertLessEqual(len(got), 12)
            self.assertEqual(len({json.dumps(d, sort_keys=True) for d in got}), 1)
        self.assertEqual(instant, [])
        # sendCachedValues: the values the paused twin has, once, after the meta delta.
        self.assertEqual(len(with_cache), 1)
        self.assertIn("navigation.position", values_of(with_cache[0]))
        self.assertEqual(without, [])

    def test_stream_options(self):
        def status(query):
            async def go():
                try:
                    async with self.ws(query) as ws:
                        await recv_json(ws)
                        return 101
                except websockets.exceptions.InvalidStatusCode as e:
                    return e.status_code
            return run(go())
        self.assertEqual(status("?subscribe=self&sendCachedValues=false&sendMeta=all"), 101)
        self.assertEqual(status("?subscribe=bogus"), 422)
        self.assertEqual(status("?startTime=2020-01-01T00:00:00Z"), 501)
        self.assertEqual(status("?playbackRate=2"), 501)
        self.assertEqual(status("?nope=1"), 422)
        st, _, _ = self.s.request("GET", "/signalk/v1/stream")
        self.assertEqual(st, 426)

    def test_turn_to_starboard_signs(self):
        tid = self.s.create({"name": "signs", "telemetry_hz": 10, "sea": {"sea_state": 0}})["id"]
        key = {v["name"]: k for k, v in self.get("/signalk/v1/api/vessels").items()}["signs"]

        async def go():
            async with self.ws("?subscribe=none") as ws:
                await recv_json(ws)
                await ws.send(json.dumps({"context": f"vessels.{key}",
                                          "subscribe": [{"path": "*", "policy": "instant"}]}))
                await recv_until(ws, lambda m: "updates" in m)  # meta
                self.s.json("PUT", f"/api/v1/twins/{tid}/heading", {"setpoint_deg": 30},
                            expect=200)
                return deltas(await collect(ws, 6.0))
        frames = [values_of(d) for d in run(go())]
        self.assertGreater(len(frames), 20)
        self.assertTrue(any(f["steering.rudderAngle"] > 0.01 for f in frames))
        self.assertTrue(any(f["steering.rudderAngleTarget"] > 0.01 for f in frames))
        self.assertTrue(any(f["navigation.rateOfTurn"] > 1e-3 for f in frames))
        self.assertAlmostEqual(frames[-1]["steering.autopilot.target.headingTrue"],
                               30 * 3.141592653589793 / 180, places=9)
        last = frames[-1]
        self.assertGreater(last["navigation.headingTrue"], 0.02)
        self.assertLess(last["navigation.headingTrue"], 1.0)
        self.assertAlmostEqual(last["navigation.attitude"]["yaw"], last["navigation.headingTrue"])
        view = self.get(f"/api/v1/twins/{tid}")
        self.assertGreater(view["state"]["psi_deg"], 0)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")


class SignalKKeys(unittest.TestCase):
    def test_a_read_key_is_enough_and_discovery_stays_open(self):
        with Server("--api-key", API, "--read-key", READ) as s:
            self.assertEqual(s.request("GET", "/signalk")[0], 200)
            self.assertEqual(s.request("POST", "/signalk/v1/auth/login", {})[0], 501)
            for path in ("/signalk/v1/api/", "/signalk/v1/api/vessels", "/signalk/v1/api/self",
                         "/signalk/v1/api/vessels/self/navigation"):
                self.assertEqual(s.request("GET", path)[0], 401, path)
                auth = {"Authorization": "Bearer " + READ}
                self.assertEqual(s.request("GET", path, headers=auth)[0], 200, path)

            async def hello(query="", headers=None):
                async with connect(f"{s.ws_base}/signalk/v1/stream{query}",
                                   extra_headers=headers or {}) as ws:
                    return (await recv_json(ws))["roles"]
            with self.assertRaises(websockets.exceptions.InvalidStatusCode) as e:
                run(hello())
            self.assertEqual(e.exception.status_code, 401)
            with self.assertRaises(websockets.exceptions.InvalidStatusCode) as e:
                run(hello("?access_token=wrong-key-0123456789"))
            self.assertEqual(e.exception.status_code, 401)
            self.assertEqual(run(hello("?access_token=" + READ)), ["master", "main"])
            self.assertEqual(run(hello("", {"Authorization": "Bearer " + READ})),
                             ["master", "main"])
            # Origin rules as for the other streams.
            with self.assertRaises(websockets.exceptions.InvalidStatusCode) as e:
                run(hello("?access_token=" + READ, {"Origin": "http://evil.example"}))
            self.assertEqual(e.exception.status_code, 403)

    def test_self_names_the_configured_twin(self):
        with Server("--no-demo", "--signalk-self", "bridge") as s:
            ctx = json.loads(s.request("GET", "/signalk/v1/api/self")[2])
            self.assertEqual(s.request("GET", "/signalk/v1/api/vessels/self")[0], 404)

            async def go():
                async with connect(f"{s.ws_base}/signalk/v1/stream") as ws:
                    hello = await recv_json(ws)
                    before = await collect(ws, 1.0)
                    s.json("PUT", "/api/v1/twins/bridge", {"name": "Bridge"}, expect=201)
                    # The self vessel appears once its twin exists (the next scan, <= 1 s).
                    after, _ = await recv_until(ws, is_values, timeout=10)
                    return hello, before, after
            hello, before, after = run(go())
            self.assertEqual(hello["self"], ctx)
            self.assertEqual(before, [])
            self.assertEqual(after["context"], ctx)
            st, _, body = s.request("GET", "/signalk/v1/api/vessels/self/name")
            self.assertEqual((st, json.loads(body)), (200, "Bridge"))


class SignalKStall(unittest.TestCase):
    def test_a_stalled_reader_is_closed_with_1008_and_others_go_on(self):
        stall_s = 3
        with Server("--no-demo", "--stall-timeout-s", str(stall_s)) as s:
            for i in range(4):
                s.create({"seed": i, "telemetry_hz": 50})

            def stall_closes():
                for line in s.request("GET", "/metrics")[2].decode().splitlines():
                    if line.startswith("shiptwin_stream_stall_closes_total "):
                        return float(line.split()[1])
                raise AssertionError("no stall counter")

            async def go():
                sock, status, _, rest = rawws.upgrade(s.port, "/signalk/v1/stream?subscribe=all",
                                                      rcvbuf=4096)
                self.assertEqual(status, 101)
                async with connect(f"{s.ws_base}/signalk/v1/stream?subscribe=all") as ws:
                    await recv_json(ws)
                    t0 = time.monotonic()
                    healthy = 0
                    while stall_closes() < 1 and time.monotonic() - t0 < stall_s + 25:
                        healthy += len(deltas(await collect(ws, 0.25)))
                    closed_after = time.monotonic() - t0
                    healthy_after = len(deltas(await collect(ws, 1.0)))
                reader = rawws.FrameReader(sock, rest)
                loop = asyncio.get_running_loop()
                code = await loop.run_in_executor(None, reader.close_code, 10.0)
                sock.close()
                return closed_after, code, healthy, healthy_after
            closed_after, code, healthy, healthy_after = run(go(), 90)
            self.assertEqual(stall_closes(), 1)
            self.assertEqual(code, 1008)
            self.assertGreater(closed_after, stall_s - 1)
            self.assertGreater(healthy, 50)
            self.assertGreater(healthy_after, 50)  # 4 twins x 50 Hz, still flowing


if __name__ == "__main__":
    main()
