#!/usr/bin/python3
"""Measured twins over real sockets (docs/api.md "Measured twins"): batches in JSON, CSV and NMEA
0183 accepted; bad items rejected one by one with their reason and counted in /metrics, a
rejected item never changing the twin; the refusals (409 simulated or paused, 415, 422 feed_from);
the WebSocket `measure` op and Signal K deltas in, with the write key when keys are set;
staleness; a measured twin following a simulated one (feed_from) until it tracks it; restore
after a restart; a fork into a simulated twin from the estimate."""
import asyncio
import datetime
import json
import math
import os
import re
import shutil
import sys
import tempfile
import time
import unittest
import uuid

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from harness import (SANITIZED, Server, connect, main, recv_json, recv_until, run,  # noqa: E402
                     wait_for)

import websockets  # noqa: E402

API = "measured-api-key-0123456789"
READ = "measured-read-key-0123456789"
NAMESPACE = uuid.UUID("a1f0c4d2-5e3b-4c7a-9b1d-2f6e8a0c3d57")  # docs/api.md "Signal K"


def context(twin_id):
    return f"vessels.urn:mrn:signalk:uuid:{uuid.uuid5(NAMESPACE, twin_id)}"


def nmea(between):
    check = 0
    for ch in between.encode():
        check ^= ch
    return f"${between}*{check:02X}\r\n"


def item(t, phi=0.5, r=0.1, psi=10.0, **extra):
    out = {"t_s": t, "phi_deg": phi, "r_deg_s": r, "psi_deg": psi}
    out.update(extra)
    return out


def metric(s, name, labels):
    text = s.request("GET", "/metrics")[2].decode()
    m = re.search(r"^" + re.escape(name) + r"\{" + re.escape(labels) + r"\} (\S+)$", text, re.M)
    return float(m.group(1)) if m else None


class Measured(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = Server("--no-demo")

    @classmethod
    def tearDownClass(cls):
        code = cls.s.stop()
        if code != 0:
            raise AssertionError(f"server exited {code}:\n{cls.s.output()}")

    def measured(self, **config):
        body = {"source": "measured"}
        body.update(config)
        return self.s.create(body)["id"]

    def view(self, tid):
        return self.s.json("GET", f"/api/v1/twins/{tid}", expect=200)[2]

    def post(self, tid, body, content_type="application/json", expect=202):
        data = json.dumps(body) if isinstance(body, (dict, list)) else body
        status, _, answer = self.s.request("POST", f"/api/v1/twins/{tid}/measurements", data,
                                           {"Content-Type": content_type})
        self.assertEqual(status, expect, answer[:400])
        return json.loads(answer) if answer else None

    def test_json_csv_and_nmea_batches_are_accepted(self):
        tid = self.measured()
        before = metric(self.s, "shiptwin_measurements_accepted_total", 'path="rest"') or 0
        ack = self.post(tid, {"items": [item(1000 + 0.1 * k) for k in range(20)]})
        self.assertEqual(ack["accepted"], 20)
        self.assertEqual(ack["rejected"], [])
        self.assertAlmostEqual(ack["t_s"], 1.9, places=6)  # the first item set the origin
        self.assertIn(ack["tracking"], ("converging", "tracking", "degraded"))
        view = self.view(tid)
        self.assertEqual(view["config"]["source"], "measured")
        self.assertAlmostEqual(view["t_s"], 1.9, places=6)
        self.assertAlmostEqual(view["estimate"]["origin_s"], 1000, places=6)
        # The first item initialises the filter; each later one is an update.
        self.assertIn(view["estimate"]["updates"], (19, 20))
        # The server's clock offset: arrival Unix time minus ship time, about now - 1000 s.
        self.assertAlmostEqual(view["estimate"]["clock_offset_s"], time.time() - 1001.9, delta=30)
        self.assertLess(view["estimate"]["last_item_age_s"], 30)
        # CSV: any subset of the names with t_s, any order, empty cell = absent.
        csv = "psi_deg,t_s,phi_deg\n" + "".join(
            f"10.0,{1002 + 0.1 * k:.1f},{'' if k % 2 else '0.4'}\n" for k in range(10))
        ack = self.post(tid, csv, "text/csv")
        self.assertEqual((ack["accepted"], ack["rejected"]), (10, []))
        self.assertAlmostEqual(ack["t_s"], 2.9, places=6)
        # NMEA: one body is one sample, stamped on arrival (ship time = arrival - offset).
        lines = nmea("HEHDT,10.0,T") + nmea("IIXDR,A,0.5,D,ROLL") + nmea("TIROT,6.0,A")
        time.sleep(0.2)
        ack = self.post(tid, lines, "text/plain")
        self.assertEqual(ack["accepted"], 1, ack)
        self.assertGreater(ack["t_s"], 2.9)
        after = metric(self.s, "shiptwin_measurements_accepted_total", 'path="rest"')
        self.assertEqual(after - before, 31)

    def test_bad_items_are_rejected_one_by_one_and_counted(self):
        tid = self.measured()
        self.post(tid, {"items": [item(50.0)]})
        counted = {r: metric(self.s, "shiptwin_measurements_rejected_total", f'reason="{r}"') or 0
                   for r in ("out_of_order", "duplicate")}
        batch = [item(50.1),                 # 0 good
                 item(50.1),                 # 1 duplicate
                 item(49.0),                 # 2 out of order
                 item(50.2, phi=95.0),       # 3 out of range (roll within +-60 deg)
                 {"phi_deg": 1.0},           # 4 no t_s
                 item(50.3, r="fast"),       # 5 not a number
                 item(50.4, speed_mps=-1),   # 6 out of range
                 item(50.5, bogus=1),        # 7 unknown field
                 item(50.6)]                 # 8 good
        ack = self.post(tid, {"items": batch})
        self.assertEqual(ack["accepted"], 2, ack)
        rejected = {r["index"]: r for r in ack["rejected"]}
        self.assertEqual(sorted(rejected), [1, 2, 3, 4, 5, 6, 7], ack)
        self.assertEqual(rejected[1]["reason"], "duplicate")
        self.assertEqual(rejected[2]["reason"], "out_of_order")
        for k, r in rejected.items():
            self.assertTrue(r["pointer"].startswith(f"/items/{k}"), r)
            self.assertTrue(r["reason"] and r["detail"], r)
        self.assertEqual([r["index"] for r in ack["rejected"]], sorted(rejected))
        for reason in ("out_of_order", "duplicate"):
            now = metric(self.s, "shiptwin_measurements_rejected_total", f'reason="{reason}"')
            self.assertEqual(now - counted[reason], 1, reason)
        for r in rejected.values():
            self.assertGreaterEqual(
                metric(self.s, "shiptwin_measurements_rejected_total", f'reason="{r["reason"]}"'),
                1, r["reason"])
        # Every label value is listed from the start, and never one a client made up.
        text = self.s.request("GET", "/metrics")[2].decode()
        self.assertIn('shiptwin_measurements_rejected_total{reason="not_measured"}', text)
        self.assertNotIn("bogus", text)
        self.assertIn("shiptwin_estimator_update_seconds_count", text)
        self.assertIn("shiptwin_measurement_latency_seconds_bucket", text)
        self.assertIn('shiptwin_measured_twins{tracking="converging"}', text)

    def test_a_rejected_item_never_changes_the_twin(self):
        tid = self.measured(sensors={"stale_after_s": 600})
        self.post(tid, {"items": [item(10 + 0.1 * k) for k in range(30)]})
        for batch in ([item(12.9)], [item(12.0), item(5.0)],
                      [item(13.0, phi=100.0), item(13.1, psi=float("1e9")), {"t_s": -4}]):
            before = self.view(tid)
            ack = self.post(tid, {"items": batch})
            self.assertEqual(ack["accepted"], 0, ack)
            self.assertEqual(len(ack["rejected"]), len(batch), ack)
            after = self.view(tid)
            self.assertEqual(after["t_s"], before["t_s"], batch)
            self.assertEqual(after["state"], before["state"], batch)
            self.assertEqual(after["estimate"]["updates"], before["estimate"]["updates"], batch)
        # NMEA: a bad checksum, an unknown sentence and an over-long line change nothing either.
        before = self.view(tid)
        bad = ("$HEHDT,10.0,T*00\r\n", nmea("GPXYZ,1,2,3"), nmea("HEHDT," + "1" * 90 + ",T"))
        for body in bad:
            ack = self.post(tid, body, "text/plain")
            self.assertEqual(ack["accepted"], 0, (body, ack))
            self.assertTrue(ack["rejected"], (body, ack))
        after = self.view(tid)
        self.assertEqual((after["t_s"], after["state"]), (before["t_s"], before["state"]))

    def test_refusals(self):
        sim = self.s.create({})["id"]
        status, _, body = self.s.request("POST", f"/api/v1/twins/{sim}/measurements",
                                         json.dumps({"items": [item(1.0)]}),
                                         {"Content-Type": "application/json"})
        self.assertEqual(status, 409, body)
        self.assertIn("not a measured twin", json.loads(body)["detail"])
        tid = self.measured()
        for ctype in ("application/xml", "application/x-www-form-urlencoded", ""):
            status, _, body = self.s.request("POST", f"/api/v1/twins/{tid}/measurements",
                                             json.dumps({"items": [item(1.0)]}),
                                             {"Content-Type": ctype} if ctype else {})
            self.assertEqual(status, 415, (ctype, body))
        self.s.json("POST", f"/api/v1/twins/{tid}/pause", expect=200)
        before = metric(self.s, "shiptwin_measurements_rejected_total", 'reason="paused"')
        self.post(tid, {"items": [item(1.0), item(1.1)]}, expect=409)
        self.assertEqual(
            metric(self.s, "shiptwin_measurements_rejected_total", 'reason="paused"') - before, 2)
        self.s.json("POST", f"/api/v1/twins/{tid}/resume", expect=200)
        self.assertEqual(self.post(tid, {"items": [item(1.0)]})["accepted"], 1)
        status, _, _ = self.s.request("POST", "/api/v1/twins/nobody/measurements",
                                      json.dumps({"items": []}),
                                      {"Content-Type": "application/json"})
        self.assertEqual(status, 404)
        # A batch that is not a batch is refused whole.
        for body in ("{", json.dumps({"items": 3}), json.dumps([item(1)]), ""):
            self.post(tid, body, expect=400)
        # feed_from: a simulated source of this server only; never itself, never a measured twin.
        for feed in ("nobody", tid):
            status, _, body = self.s.request(
                "POST", "/api/v1/twins", json.dumps({"source": "measured", "feed_from": feed}),
                {"Content-Type": "application/json"})
            self.assertEqual(status, 422, body)
            self.assertIn("/feed_from", body.decode())
        status, _, body = self.s.request(
            "POST", "/api/v1/twins",
            json.dumps({"id": "selfish", "source": "measured", "feed_from": "selfish"}),
            {"Content-Type": "application/json"})
        self.assertEqual(status, 422, body)

    def test_stale_after_the_configured_time_then_cleared_by_the_next_item(self):
        tid = self.measured(sensors={"stale_after_s": 0.5})
        self.post(tid, {"items": [item(100 + 0.1 * k) for k in range(5)]})
        self.assertNotEqual(self.view(tid)["estimate"]["tracking"], "stale")
        wait_for(lambda: self.view(tid)["estimate"]["tracking"] == "stale", 10, "stale")
        ack = self.post(tid, {"items": [item(101.0)]})
        self.assertNotEqual(ack["tracking"], "stale")
        self.assertNotEqual(self.view(tid)["estimate"]["tracking"], "stale")

    def test_the_stream_op_measure(self):
        tid = self.measured()

        async def go():
            async with connect(f"{self.s.ws_base}/api/v1/twins/{tid}/stream") as ws:
                await recv_json(ws)  # hello
                await ws.send(json.dumps({"op": "measure",
                                          "items": [item(7.0), item(7.1), item(7.0)]}))
                ack, _ = await recv_until(ws, lambda m: m.get("type") == "measure_ack")
                return ack
        ack = run(go())
        self.assertEqual(ack["accepted"], 2)
        self.assertEqual([(r["index"], r["reason"]) for r in ack["rejected"]],
                         [(2, "out_of_order")])
        self.assertTrue(ack["rejected"][0]["pointer"].startswith("/items/2"))
        self.assertAlmostEqual(ack["t_s"], 0.1, places=6)
        self.assertGreaterEqual(metric(self.s, "shiptwin_measurements_accepted_total",
                                       'path="ws"'), 2)

    def test_a_signalk_delta_in(self):
        tid = self.measured()
        before = metric(self.s, "shiptwin_measurements_accepted_total", 'path="signalk"') or 0
        stamp = datetime.datetime.now(datetime.timezone.utc)

        def iso(t):
            return t.strftime("%Y-%m-%dT%H:%M:%S.") + f"{t.microsecond // 1000:03d}Z"

        async def go():
            async with connect(f"{self.s.ws_base}/signalk/v1/stream?subscribe=none") as ws:
                await recv_json(ws)  # hello
                for k in range(5):
                    t = stamp + datetime.timedelta(seconds=0.1 * k)
                    await ws.send(json.dumps({
                        "context": context(tid),
                        "updates": [{"timestamp": iso(t), "values": [
                            {"path": "navigation.attitude", "value": {"roll": 0.01}},
                            {"path": "navigation.headingTrue", "value": 0.5}]}]}))
                # A context naming no vessel of this server is answered, nothing applied.
                await ws.send(json.dumps({"context": "vessels.urn:mrn:signalk:uuid:nobody",
                                          "updates": [{"values": []}]}))
                return await recv_json(ws)
        answer = run(go())
        self.assertIn("context", answer.get("message", ""), answer)
        wait_for(lambda: metric(self.s, "shiptwin_measurements_accepted_total",
                                'path="signalk"') - before == 5, 10, "5 updates applied")
        view = self.view(tid)
        self.assertAlmostEqual(view["t_s"], 0.4, places=2)
        self.assertAlmostEqual(view["estimate"]["origin_s"], stamp.timestamp(), delta=0.01)

    def test_fork_into_a_simulated_twin_from_the_estimate(self):
        tid = self.measured(sensors={"stale_after_s": 600})
        self.post(tid, {"items": [item(20 + 0.1 * k, phi=2.0) for k in range(40)]})
        src = self.view(tid)
        status, _, body = self.s.request("POST", f"/api/v1/twins/{tid}/fork", "{}",
                                         {"Content-Type": "application/json"})
        self.assertEqual(status, 201, body)
        fork = json.loads(body)
        self.assertEqual(fork["config"]["source"], "simulated")
        self.assertEqual(fork["forked_from"], tid)
        self.assertAlmostEqual(fork["t_s"], src["t_s"], places=6)
        self.assertAlmostEqual(fork["state"]["phi_deg"], src["state"]["phi_deg"], places=6)
        # It runs on the clock.
        wait_for(lambda: self.view(fork["id"])["t_s"] > src["t_s"] + 0.5, 10, "the fork running")
        # The forecast of a measured twin starts from the estimate too.
        status, _, body = self.s.request("POST", f"/api/v1/twins/{tid}/forecast",
                                         json.dumps({"horizon_s": 2}),
                                         {"Content-Type": "application/json"})
        self.assertEqual(status, 200, body)
        self.assertAlmostEqual(json.loads(body)["from_t_s"], src["t_s"], places=6)


class MeasuredKeys(unittest.TestCase):
    def test_the_write_key_is_needed_on_both_streams(self):
        with Server("--no-demo", "--api-key", API, "--read-key", READ) as s:
            auth = {"Authorization": "Bearer " + API, "Content-Type": "application/json"}
            status, _, body = s.request("POST", "/api/v1/twins", json.dumps({"source": "measured"}),
                                        auth)
            self.assertEqual(status, 201, body)
            tid = json.loads(body)["id"]
            status, _, _ = s.request("POST", f"/api/v1/twins/{tid}/measurements",
                                     json.dumps({"items": [item(1.0)]}),
                                     {"Authorization": "Bearer " + READ,
                                      "Content-Type": "application/json"})
            self.assertEqual(status, 403)

            async def op(key):
                async with connect(f"{s.ws_base}/api/v1/twins/{tid}/stream?access_token={key}") as ws:
                    await recv_json(ws)
                    await ws.send(json.dumps({"op": "measure", "items": [item(1.0)]}))
                    m, _ = await recv_until(ws, lambda m: m.get("type") in ("measure_ack", "error"))
                    return m

            async def delta(key):
                async with connect(f"{s.ws_base}/signalk/v1/stream?subscribe=none&access_token="
                                   f"{key}") as ws:
                    await recv_json(ws)
                    await ws.send(json.dumps({"context": context(tid), "updates": [{
                        "timestamp": "2026-01-01T00:00:05.000Z",
                        "values": [{"path": "navigation.headingTrue", "value": 0.5}]}]}))
                    try:
                        return await recv_json(ws, 2.0)
                    except asyncio.TimeoutError:
                        return None
            self.assertEqual(run(op(READ))["type"], "error")
            self.assertIsNotNone(run(delta(READ)))
            view = s.json("GET", f"/api/v1/twins/{tid}",
                          headers={"Authorization": "Bearer " + READ}, expect=200)[2]
            self.assertIsNone(view["estimate"]["origin_s"])  # nothing applied
            self.assertEqual(run(op(API))["accepted"], 1)
            self.assertIsNone(run(delta(API)))  # applied: no answer
            view = s.json("GET", f"/api/v1/twins/{tid}",
                          headers={"Authorization": "Bearer " + READ}, expect=200)[2]
            self.assertEqual(view["estimate"]["origin_s"], 1.0)
            # The delta's time, 2026-01-01T00:00:05Z, on the ship's clock.
            self.assertAlmostEqual(view["t_s"], 1767225605.0 - 1.0, places=3)


class Feed(unittest.TestCase):
    def test_a_measured_twin_follows_a_simulated_one(self):
        with Server("--no-demo") as s:
            ship = s.create({"id": "ship", "seed": 5, "telemetry_hz": 10,
                             "sea": {"sea_state": 5, "encounter_angle_deg": 90}})["id"]
            twin = s.create({"id": "follower", "source": "measured", "feed_from": ship,
                             "seed": 9, "telemetry_hz": 10})["id"]
            # A ship whose stabiliser is off: the follower's VSC advises what that ship does not
            # do; its rudder and fins are measured, and they are the follower's input.
            drifter = s.create({"id": "drifter", "seed": 6, "telemetry_hz": 10,
                                "controller": {"mode": "off"},
                                "sea": {"sea_state": 5, "encounter_angle_deg": 90}})["id"]
            adviser = s.create({"id": "adviser", "source": "measured", "feed_from": drifter,
                                "seed": 10, "telemetry_hz": 10})["id"]
            timeout = 240 if SANITIZED else 90
            for t in (twin, adviser):
                wait_for(lambda: s.json("GET", f"/api/v1/twins/{t}")[2]["estimate"]["tracking"]
                         == "tracking", timeout, f"{t} tracking")
            frame = s.json("GET", f"/api/v1/twins/{adviser}/telemetry?last_s=1")[2]["items"][-1]
            # The drifter's rudder is 0: the measured command is its noise (sigma 0.1 deg by
            # default), the advice the VSC's.
            self.assertLess(abs(frame["delta_cmd_deg"]), 1.0, frame)
            self.assertNotEqual(frame["advised_delta_deg"], frame["delta_cmd_deg"])
            time.sleep(20)
            origin = s.json("GET", f"/api/v1/twins/{twin}")[2]["estimate"]["origin_s"]
            src = s.json("GET", f"/api/v1/twins/{ship}/telemetry?last_s=20")[2]["items"]
            est = s.json("GET", f"/api/v1/twins/{twin}/telemetry?last_s=20")[2]["items"]
            truth = {round(f["t_s"], 3): f["phi_deg"] for f in src}
            pairs = [(truth[round(f["t_s"] + origin, 3)], f["phi_deg"]) for f in est
                     if round(f["t_s"] + origin, 3) in truth]
            self.assertGreater(len(pairs), 50, (len(src), len(est)))
            rms_err = math.sqrt(sum((a - b) ** 2 for a, b in pairs) / len(pairs))
            rms_roll = math.sqrt(sum(a * a for a, _ in pairs) / len(pairs))
            print(f"feed: {len(pairs)} frames, roll RMS {rms_roll:.3f} deg, "
                  f"error RMS {rms_err:.3f} deg", file=sys.stderr)
            self.assertLess(rms_err, max(0.25 * rms_roll, 0.1))
            self.assertGreater(metric(s, "shiptwin_measurements_accepted_total", 'path="feed"'),
                               100)
            # The source deleted: the follower goes stale.
            s.request("DELETE", f"/api/v1/twins/{ship}")
            wait_for(lambda: s.json("GET", f"/api/v1/twins/{twin}")[2]["estimate"]["tracking"]
                     == "stale", 10, "stale without its source")


class SeaEstimation(unittest.TestCase):
    def test_the_sea_is_estimated_and_forks_take_it(self):
        # A ship in SS6 quartering seas (10x real time); the follower's prior is SS5.
        with Server("--no-demo") as s:
            ship = s.create({"id": "ss6", "seed": 15, "telemetry_hz": 10, "time_scale": 10,
                             "sea": {"sea_state": 6, "encounter_angle_deg": 60}})
            twin = s.create({"id": "sea-follower", "source": "measured", "feed_from": "ss6",
                             "telemetry_hz": 10,
                             "sea": {"sea_state": 5, "encounter_angle_deg": 60}})
            self.assertEqual(twin["config"]["sea_estimation"],
                             {"enabled": True, "roll_mode": False})
            self.assertNotIn("sea_estimation", ship["config"])
            timeout = 600 if SANITIZED else 120
            wait_for(lambda: s.json("GET", "/api/v1/twins/sea-follower")[2]["t_s"] > 200,
                     timeout, "200 s of ship time")
            view = s.json("GET", "/api/v1/twins/sea-follower")[2]
            sea = view["estimate"]["sea"]
            truth = s.json("GET", "/api/v1/twins/ss6")[2]["sea_effective"]
            print(f"sea: omega0 {sea['omega0_rad_s']:.4f} (prior {sea['prior']['omega0_rad_s']:.4f},"
                  f" ship {truth['omega0_rad_s']:.4f}), K_w,fin {sea['kw_fin']:.0f} (prior "
                  f"{sea['prior']['kw_fin']:.0f}, ship {truth['kw_fin']:.0f}), Hs {sea['hs_m']:.2f}"
                  f" m, T1 {sea['t1_s']:.2f} s, {len(sea['branches'])} branches",
                  file=sys.stderr)
            # Nearer the ship's sea than the prior is, in both.
            for key in ("omega0_rad_s", "kw_fin"):
                self.assertLess(abs(math.log(sea[key] / truth[key])),
                                abs(math.log(sea["prior"][key] / truth[key])), key)
            self.assertGreaterEqual(len(sea["branches"]), 2)  # following seas
            self.assertEqual(sea["hs_m"], sea["branches"][sea["branch"]]["hs_m"])
            self.assertEqual(sea["branch_rule"], "nearest_prior_t1")
            # The fork's sea is the estimate's, as a custom Hs/T1 (the estimate moves on
            # between the two requests: a few per cent).
            status, _, body = s.request("POST", "/api/v1/twins/sea-follower/fork", "{}",
                                        {"Content-Type": "application/json"})
            self.assertEqual(status, 201, body)
            fork = json.loads(body)
            self.assertNotIn("sea_estimation", fork["config"])
            self.assertAlmostEqual(fork["config"]["sea"]["hs_m"] / sea["hs_m"], 1, delta=0.05)
            self.assertAlmostEqual(fork["sea_effective"]["omega0_rad_s"] / sea["omega0_rad_s"],
                                   1, delta=0.05)
            # The estimated sea is off when asked, and refused on a simulated twin.
            off = s.create({"id": "no-sea", "source": "measured",
                            "sea_estimation": {"enabled": False}})
            self.assertNotIn("sea", off["estimate"])
            status, _, body = s.request("POST", "/api/v1/twins",
                                        json.dumps({"sea_estimation": {"enabled": True}}),
                                        {"Content-Type": "application/json"})
            self.assertEqual(status, 422, body)
            self.assertIn("/sea_estimation", body.decode())


class Restore(unittest.TestCase):
    def test_a_measured_twin_survives_a_restart(self):
        folder = tempfile.mkdtemp(prefix="shiptwin-measured-")
        try:
            with Server("--no-demo", "--state-dir", folder) as s:
                tid = s.create({"source": "measured", "sensors": {"stale_after_s": 600}})["id"]
                status, _, _ = s.request(
                    "POST", f"/api/v1/twins/{tid}/measurements",
                    json.dumps({"items": [item(500 + 0.1 * k) for k in range(30)]}),
                    {"Content-Type": "application/json"})
                self.assertEqual(status, 202)
                before = s.json("GET", f"/api/v1/twins/{tid}", expect=200)[2]
                self.assertEqual(s.stop(), 0)
            with Server("--no-demo", "--state-dir", folder) as s:
                after = s.json("GET", f"/api/v1/twins/{tid}", expect=200)[2]
                self.assertEqual(after["config"]["source"], "measured")
                for key in ("t_s", "state"):
                    self.assertEqual(after[key], before[key], key)
                for key in ("origin_s", "updates", "nis"):
                    self.assertEqual(after["estimate"][key], before["estimate"][key], key)
                # It continues where it was: an older item is out of order, a newer one applies.
                status, _, body = s.request(
                    "POST", f"/api/v1/twins/{tid}/measurements",
                    json.dumps({"items": [item(502.0), item(503.0)]}),
                    {"Content-Type": "application/json"})
                ack = json.loads(body)
                self.assertEqual(ack["accepted"], 1, ack)
                self.assertEqual(ack["rejected"][0]["reason"], "out_of_order")
                self.assertAlmostEqual(ack["t_s"], 3.0, places=6)
        finally:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
