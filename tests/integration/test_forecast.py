#!/usr/bin/python3
"""Forecast and fork against the live server: a forecast with no changes equals the live twin at
t + horizon bit for bit (compared with the frame the live twin later produces at that seq) and
leaves the live twin untouched; a forecast with changes differs; forecasts run off the I/O
thread, so the server keeps answering while one runs; a fork continues from the exact state;
an ensemble answers its members' statistics beside the plain forecast (docs/api.md "Forecast"),
422 outside [1, 100], and a measured twin's forecast is an ensemble of 20 by default."""
import json
import math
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

    def forecast(self, tid, body, expect=200):
        return self.s.json("POST", f"/api/v1/twins/{tid}/forecast", body, expect=expect)[2]

    def check_ensemble(self, answer, n, horizon_s):
        ens = answer["ensemble"]
        self.assertEqual(ens["n"], n)
        self.assertEqual(len(ens["seeds"]), n)
        self.assertEqual(len(set(ens["seeds"])), n)
        names = set(answer["metrics"]["window"])
        self.assertEqual(set(answer["horizon"]), names)
        self.assertEqual(set(ens["metrics"]), names)
        for name, stats in ens["metrics"].items():
            self.assertEqual(set(stats), {"mean", "sd", "p10", "p90"}, name)
            self.assertLessEqual(stats["p10"], stats["p90"], name)
            self.assertGreaterEqual(stats["sd"], 0, name)
        self.assertAlmostEqual(answer["horizon"]["duration_s"], horizon_s, places=9)
        self.assertAlmostEqual(ens["metrics"]["duration_s"]["mean"], horizon_s, places=9)
        roll = ens["metrics"]["rms_roll_deg"]
        if n > 1:
            self.assertGreater(roll["sd"], 0)
            self.assertLess(roll["p10"], roll["p90"])

    def test_an_ensemble_answers_the_members_statistics_beside_the_plain_forecast(self):
        tid = self.s.create({"seed": 24, "sea": {"sea_state": 5}})["id"]
        time.sleep(0.3)
        self.s.json("POST", f"/api/v1/twins/{tid}/pause", expect=200)
        plain = self.forecast(tid, {"horizon_s": 5})
        # A simulated twin's answer without `ensemble` is the plain forecast's, as before.
        self.assertNotIn("ensemble", plain)
        self.assertNotIn("horizon", plain)
        ens = self.forecast(tid, {"horizon_s": 5, "ensemble": 6})
        self.check_ensemble(ens, 6, 5.0)
        self.assertEqual(ens["ensemble"]["seeds"][0], 24)
        # Member 0 is the plain forecast (the twin is paused: both start from one state).
        self.assertEqual(ens["state"], plain["state"])
        self.assertEqual(ens["metrics"], plain["metrics"])
        self.assertEqual(ens["horizon"]["rms_roll_deg"],
                         self.forecast(tid, {"horizon_s": 5, "ensemble": 1})["horizon"]["rms_roll_deg"])
        # The same request, the same answer.
        self.assertEqual(self.forecast(tid, {"horizon_s": 5, "ensemble": 6})["ensemble"],
                         ens["ensemble"])
        # N = 1: the statistics are member 0's horizon values.
        one = self.forecast(tid, {"horizon_s": 5, "ensemble": 1})
        self.check_ensemble(one, 1, 5.0)
        for name, value in one["horizon"].items():
            st = one["ensemble"]["metrics"][name]
            self.assertEqual((st["mean"], st["p10"], st["p90"], st["sd"]), (value, value, value, 0),
                             name)
        for bad in (0, 101, 2.5):
            p = self.forecast(tid, {"horizon_s": 5, "ensemble": bad}, expect=422)
            self.assertIn("/ensemble", [e["pointer"] for e in p["errors"]], p)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_a_measured_twins_forecast_is_an_ensemble_of_20_by_default(self):
        tid = self.s.create({"source": "measured", "sensors": {"stale_after_s": 600},
                             "sea": {"sea_state": 5}})["id"]
        items = [{"t_s": 50 + 0.1 * k, "phi_deg": 2.0 * math.sin(0.6 * k * 0.1),
                  "r_deg_s": 0.1, "psi_deg": 10.0} for k in range(60)]
        self.s.json("POST", f"/api/v1/twins/{tid}/measurements", {"items": items}, expect=202)
        answer = self.forecast(tid, {"horizon_s": 5})
        self.check_ensemble(answer, 20, 5.0)
        self.assertEqual(answer["config"]["source"], "simulated")
        # The starts are drawn from the posterior: the members' roll at the start spreads, so
        # even the first seconds' RMS roll differ between members.
        small = self.forecast(tid, {"horizon_s": 0.5, "ensemble": 5})
        self.check_ensemble(small, 5, 0.5)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")


if __name__ == "__main__":
    main()
