#!/usr/bin/python3
"""Forecast and fork against the live server: a forecast with no changes equals the live twin at
t + horizon bit for bit (compared with the frame the live twin later produces at that seq) and
leaves the live twin untouched; a forecast with changes differs; forecasts run off the I/O
thread, so the server keeps answering while one runs; a fork continues from the exact state."""
import json
import threading
import time
import unittest

from harness import Server, main


class Forecast(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # A forecast CPU budget that admits the long CVODE forecast below even in sanitizer
        # builds (where a tick costs several times more).
        cls.s = Server("--no-demo", "--history-s", "30", "--forecast-cpu-budget-s", "300",
                       "--max-forecast-cpu-s", "600")

    @classmethod
    def tearDownClass(cls):
        code = cls.s.stop()
        if code != 0:
            raise AssertionError(f"server exited {code}:\n{cls.s.output()}")

    def frame_at(self, tid, seq, timeout=15.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            items = self.s.json("GET", f"/api/v1/twins/{tid}/telemetry?last_s=30")[2]["items"]
            for f in items:
                if f["seq"] == seq:
                    return f
            time.sleep(0.2)
        raise AssertionError(f"frame {seq} never appeared")

    def test_forecast_without_changes_equals_the_live_twin_bit_for_bit(self):
        # Every control tick a frame, so t + horizon is in the history whatever tick we start at.
        tid = self.s.create({"seed": 21, "telemetry_hz": 50, "sea": {"sea_state": 5}})["id"]
        time.sleep(0.5)
        f = self.s.json("POST", f"/api/v1/twins/{tid}/forecast", {"horizon_s": 2}, expect=200)[2]
        self.assertAlmostEqual(f["t_s"] - f["from_t_s"], 2.0, places=9)
        live = self.frame_at(tid, f["seq"])
        self.assertEqual(live["t_s"], f["t_s"])
        compared = 0
        for key, value in f["state"].items():
            if key in live:
                self.assertEqual(live[key], value, f"{key}: live {live[key]!r} forecast {value!r}")
                compared += 1
        self.assertGreaterEqual(compared, 18)
        # With a change, the prediction differs from what the live twin did.
        g = self.s.json("POST", f"/api/v1/twins/{tid}/forecast",
                        {"horizon_s": 2, "changes": {"controller": {"mode": "off"}}}, expect=200)[2]
        later = self.frame_at(tid, g["seq"])
        self.assertNotEqual(later["phi_deg"], g["state"]["phi_deg"])
        self.assertEqual(self.s.json("GET", f"/api/v1/twins/{tid}")[2]["config"]["controller"]["mode"],
                         "vsc")
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_a_long_forecast_does_not_block_other_requests(self):
        tid = self.s.create({"seed": 22, "integrator": "cvode"})["id"]
        done = {}

        def long_forecast():
            t0 = time.monotonic()
            done["status"] = self.s.request("POST", f"/api/v1/twins/{tid}/forecast",
                                            json.dumps({"horizon_s": 600}),
                                            {"Content-Type": "application/json"}, timeout=120)[0]
            done["took"] = time.monotonic() - t0

        t = threading.Thread(target=long_forecast)
        t.start()
        time.sleep(0.2)
        latencies = []
        while t.is_alive() and len(latencies) < 50:
            t0 = time.monotonic()
            self.assertEqual(self.s.request("GET", "/livez")[0], 200)
            latencies.append(time.monotonic() - t0)
            time.sleep(0.02)
        t.join(120)
        self.assertEqual(done["status"], 200)
        if done["took"] > 0.5:  # only meaningful when the forecast took a while
            self.assertGreater(len(latencies), 5)
            self.assertLess(max(latencies), 0.25, latencies)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_fork_continues_and_diverges_only_by_its_changes(self):
        tid = self.s.create({"seed": 23, "telemetry_hz": 50})["id"]
        time.sleep(0.3)
        self.s.json("POST", f"/api/v1/twins/{tid}/pause", expect=200)
        fork = self.s.json("POST", f"/api/v1/twins/{tid}/fork", {"id": f"{tid}-f"}, expect=201)[2]
        self.assertEqual(fork["status"], "paused")
        # Both paused at the same state: resume both and compare the same seq later.
        self.s.json("POST", f"/api/v1/twins/{tid}/resume", expect=200)
        self.s.json("POST", f"/api/v1/twins/{fork['id']}/resume", expect=200)
        target = fork["seq"] + 50
        a = self.frame_at(tid, target)
        b = self.frame_at(fork["id"], target)
        for key in ("t_s", "phi_deg", "psi_deg", "delta_deg", "fin_force_n", "phi_shadow_deg"):
            self.assertEqual(a[key], b[key], key)
        for x in (tid, fork["id"]):
            self.s.request("DELETE", f"/api/v1/twins/{x}")


if __name__ == "__main__":
    main()
