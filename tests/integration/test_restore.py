#!/usr/bin/python3
"""--state-dir against the real binary (docs/api.md "Snapshots"):

- bit for bit: a paused twin is forecast 3 s ahead (with its trajectory) by the uninterrupted
  server; the server is stopped (SIGTERM: final snapshot) and started again on the same folder;
  the restored twin has the same state to the last bit, answers the same forecast, and once
  resumed its live telemetry equals the forecast's trajectory frame for frame;
- a running twin continues from the simulated time it had, with its seq, name, configuration and
  event log, plus a `restored` event; /readyz only turns 200 after the restore;
- kill -9 loses at most one --snapshot-interval-s;
- a damaged record is reported and skipped, the damaged file is kept aside, the other twins come
  back and the server starts; a file of garbage does not stop it either.
"""
import json
import os
import shutil
import signal
import sys
import tempfile
import time
import unittest

from harness import SANITIZED, Server, connect, main, recv_json, run

SNAPSHOT = "twins.snapshot"


def read(path):
    with open(path, "rb") as f:
        return f.read()


def write(path, data):
    with open(path, "wb") as f:
        f.write(data)


def twin(s, tid):
    return s.json("GET", f"/api/v1/twins/{tid}", expect=200)[2]


def wait_for(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


class Restore(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="shiptwin-restore-")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def server(self, *args):
        return Server("--no-demo", "--state-dir", self.dir, "--history-s", "60", *args)

    def test_a_restored_twin_continues_bit_for_bit(self):
        horizon = 3.0
        with self.server() as s:
            tid = s.create({"name": "exact", "seed": 77, "telemetry_hz": 50,
                            "sea": {"sea_state": 5, "encounter_angle_deg": 90}})["id"]
            time.sleep(1.0)
            s.json("PUT", f"/api/v1/twins/{tid}/heading", {"setpoint_deg": 15}, expect=200)
            time.sleep(0.5)
            s.json("POST", f"/api/v1/twins/{tid}/pause", expect=200)
            before = twin(s, tid)
            events_before = s.json("GET", f"/api/v1/twins/{tid}/events")[2]["items"]
            forecast = s.json("POST", f"/api/v1/twins/{tid}/forecast",
                              {"horizon_s": horizon, "include_trajectory": True}, expect=200)[2]
            self.assertEqual(s.stop(), 0)
        with self.server() as s:
            after = twin(s, tid)
            # Same state to the last printed digit (shortest round-trip: equal text = equal bits).
            for key in ("t_s", "seq", "status", "config", "state", "name", "metrics"):
                self.assertEqual(after[key], before[key], key)
            events = s.json("GET", f"/api/v1/twins/{tid}/events")[2]["items"]
            self.assertEqual(events[:len(events_before)], events_before)
            self.assertEqual(events[-1]["kind"], "restored")
            self.assertEqual(events[-1]["event_id"], events_before[-1]["event_id"] + 1)
            again = s.json("POST", f"/api/v1/twins/{tid}/forecast",
                           {"horizon_s": horizon, "include_trajectory": True}, expect=200)[2]
            for key in ("t_s", "seq", "state", "metrics", "trajectory"):
                self.assertEqual(again[key], forecast[key], key)
            # Resumed, the live twin produces exactly the predicted trajectory.
            s.json("POST", f"/api/v1/twins/{tid}/resume", expect=200)
            end_seq = forecast["seq"]
            wait_for(lambda: twin(s, tid)["seq"] >= end_seq, horizon * (10 if SANITIZED else 3) + 10,
                     "the live twin to pass the horizon")
            items = s.json("GET", f"/api/v1/twins/{tid}/telemetry?last_s=60")[2]["items"]
            live = {f["t_s"]: f for f in items if before["seq"] < f["seq"] <= end_seq}
            compared = 0
            points = [p for p in forecast["trajectory"] if p["t_s"] > before["t_s"]]
            for point in points:
                f = live.get(point["t_s"])
                self.assertIsNotNone(f, f"no live frame at t {point['t_s']}")
                for key, value in point.items():
                    if key in f:
                        self.assertEqual(f[key], value, f"{key} at t {point['t_s']}")
                        compared += 1
            self.assertGreaterEqual(len(points), int(horizon * 50) - 1)
            print(f"bit-exact: {len(points)} frames, {compared} values equal "
                  f"after the restart", file=sys.stderr)

    def test_running_twins_come_back_where_they_were_and_readiness_waits(self):
        with self.server() as s:
            a = s.create({"name": "running one", "seed": 1, "time_scale": 2})["id"]
            b = s.create({"name": "faulty?", "seed": 2})["id"]
            time.sleep(1.0)
            va = twin(s, a)
            self.assertEqual(s.stop(), 0)
            t_stop = va["t_s"]
        with self.server() as s:
            ra = twin(s, a)
            self.assertGreaterEqual(ra["t_s"], t_stop)
            self.assertEqual(ra["name"], "running one")
            self.assertEqual(ra["config"], va["config"])
            self.assertEqual(ra["status"], "running")
            self.assertEqual(twin(s, b)["name"], "faulty?")
            kinds = [e["kind"] for e in s.json("GET", f"/api/v1/twins/{a}/events")[2]["items"]]
            self.assertEqual(kinds[-1], "restored")
            # The stream carries on from the restored seq (no gap, no repeat).
            async def frames():
                async with connect(f"{s.ws_base}/api/v1/twins/{a}/stream") as ws:
                    hello = await recv_json(ws)
                    first = await recv_json(ws)
                    return hello, first
            hello, first = run(frames())
            self.assertEqual(first["type"], "telemetry")
            self.assertGreater(first["seq"], va["seq"])
            self.assertEqual(hello["twin"]["t_s"] >= t_stop, True)
            metrics = s.request("GET", "/metrics")[2].decode()
            self.assertIn("shiptwin_twins_restored_total 2", metrics)
            self.assertTrue(any("restored twins from snapshot" in l and "twins=2" in l
                                for l in s.stderr_lines))

    def test_kill_9_loses_at_most_one_interval(self):
        interval = 1.0
        with self.server("--snapshot-interval-s", str(interval)) as s:
            tid = s.create({"name": "crash", "seed": 9, "time_scale": 4})["id"]
            time.sleep(3.3)
            t_kill = twin(s, tid)["t_s"]
            s.proc.send_signal(signal.SIGKILL)
            s.proc.wait(5)
            s._close_pipes()
        with self.server() as s:
            t_back = twin(s, tid)["t_s"]
            lost_sim_s = t_kill - t_back
            # At most one interval of wall time, at time_scale 4, plus what one snapshot takes.
            bound = 4 * (interval + (0.5 if SANITIZED else 0.15))
            print(f"kill -9: restored at t {t_back} s, killed at {t_kill} s: lost "
                  f"{lost_sim_s:.2f} simulated s = {lost_sim_s / 4:.2f} wall s "
                  f"(interval {interval} s)", file=sys.stderr)
            self.assertGreater(t_back, 0)
            self.assertLessEqual(lost_sim_s, bound)
            self.assertGreaterEqual(lost_sim_s, 0)

    def test_damaged_snapshots_are_reported_skipped_and_kept_aside(self):
        with self.server() as s:
            ids = [s.create({"name": f"t{i}", "seed": i})["id"] for i in range(3)]
            self.assertEqual(s.stop(), 0)
        path = os.path.join(self.dir, SNAPSHOT)
        data = bytearray(read(path))
        record = (len(data) - 28) // 3
        data[28 + record + record // 2] ^= 0xFF  # the middle record's payload
        write(path, bytes(data))
        with self.server() as s:
            back = [tid for tid in ids if s.request("GET", f"/api/v1/twins/{tid}")[0] == 200]
            self.assertEqual(len(back), 2)
            self.assertTrue(any("snapshot record skipped" in l for l in s.stderr_lines))
            aside = [f for f in os.listdir(self.dir) if f.startswith(SNAPSHOT + ".bad-")]
            self.assertEqual(len(aside), 1)
            self.assertEqual(read(os.path.join(self.dir, aside[0])), bytes(data))
            self.assertEqual(s.request("GET", "/readyz")[0], 200)
            self.assertEqual(s.stop(), 0)
        # The next good snapshot replaced the damaged one: a clean start now.
        with self.server() as s:
            self.assertEqual(sum(s.request("GET", f"/api/v1/twins/{t}")[0] == 200 for t in ids), 2)
            self.assertFalse(any("skipped" in l for l in s.stderr_lines))
            self.assertEqual(s.stop(), 0)
        # Truncated in the middle of the last record, then garbage: the start never fails.
        write(path, read(path)[:-50])
        with self.server() as s:
            self.assertEqual(s.request("GET", "/readyz")[0], 200)
            self.assertEqual(s.stop(), 0)
        write(path, os.urandom(5000))
        with self.server() as s:
            self.assertEqual(s.request("GET", "/readyz")[0], 200)
            self.assertEqual(s.json("GET", "/api/v1/twins")[2]["items"], [])
        self.assertGreaterEqual(len([f for f in os.listdir(self.dir) if ".bad-" in f]), 2)

    def test_a_second_server_cannot_share_the_folder(self):
        with self.server() as s:
            with self.assertRaises(RuntimeError) as ctx:
                self.server()
            self.assertIn("another shiptwin-server", str(ctx.exception))
            self.assertEqual(s.request("GET", "/readyz")[0], 200)


if __name__ == "__main__":
    main()
