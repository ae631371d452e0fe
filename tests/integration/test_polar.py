#!/usr/bin/python3
"""Polar jobs against the live server (docs/api.md "Polar jobs"): 202 with a Location, progress
on the twin's stream as `job` messages ending in `done`, a result whose cells a forecast with the
cell's changes reproduces (the roll RMS of its trajectory over the statistics interval), the same
numbers for the same request from the same state, a measured twin's polar from its estimate,
cancellation, the --max-jobs bound (429), the body's 422s and the job counters."""
import json
import math
import time
import unittest

from harness import Server, connect, main, recv_until, run, wait_for


class Polar(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = Server("--no-demo", "--max-jobs", "2", "--job-threads", "2",
                       "--forecast-cpu-budget-s", "60", "--max-forecast-cpu-s", "120")

    @classmethod
    def tearDownClass(cls):
        code = cls.s.stop()
        if code != 0:
            raise AssertionError(f"server exited {code}:\n{cls.s.output()}")

    def paused_twin(self, **extra):
        body = {"seed": 31, "sea": {"sea_state": 5, "encounter_angle_deg": 135}}
        body.update(extra)
        tid = self.s.create(body)["id"]
        time.sleep(0.3)
        self.s.json("POST", f"/api/v1/twins/{tid}/pause", expect=200)
        return tid

    def start(self, tid, body, expect=202):
        status, hdrs, view = self.s.json("POST", f"/api/v1/twins/{tid}/polar", body)
        self.assertEqual(status, expect, view)
        return status, hdrs, view

    def wait_done(self, job, timeout=120):
        views = []

        def done():
            views.append(self.s.json("GET", f"/api/v1/jobs/{job}", expect=200)[2])
            return views[-1]["status"] in ("done", "failed", "cancelled")

        wait_for(done, timeout, f"job {job} to finish", interval=0.2)
        return views[-1]

    def test_job_streams_progress_and_its_cells_are_forecasts(self):
        tid = self.paused_twin()
        body = {"headings_deg": [0, 90, 180, 270], "speeds_mps": [4, 8], "horizon_s": 60,
                "seeds": 2, "criteria": {"roll_rms_deg": 3}}

        async def watch():
            async with connect(f"{self.s.ws_base}/api/v1/twins/{tid}/stream") as ws:
                await recv_until(ws, lambda m: m.get("type") == "hello")
                status, hdrs, view = self.start(tid, body)
                self.assertEqual(hdrs["location"], f"/api/v1/jobs/{view['id']}")
                self.assertEqual(view["status"], "queued")
                self.assertEqual(view["kind"], "polar")
                self.assertEqual(view["progress"]["cells_total"], 8)
                self.assertEqual(view["request"]["controller"], "vsc")
                messages = []
                done, _ = await recv_until(
                    ws, lambda m: m.get("type") == "job" and (messages.append(m) or
                                                             m["status"] == "done"), timeout=90)
                return view, messages

        view, messages = run(watch(), timeout=120)
        job = view["id"]
        self.assertTrue(all(m["job"] == job and m["twin"] == tid for m in messages))
        self.assertEqual(messages[0]["status"], "running")
        done_counts = [m["progress"]["cells_done"] for m in messages]
        self.assertEqual(done_counts, sorted(done_counts))
        self.assertEqual(messages[-1]["progress"]["cells_done"], 8)
        # Progress is not an event: the twin's event log has only the pause.
        kinds = [e["kind"] for e in self.s.json("GET", f"/api/v1/twins/{tid}/events")[2]["items"]]
        self.assertNotIn("job", kinds)

        final = self.s.json("GET", f"/api/v1/jobs/{job}", expect=200)[2]
        self.assertEqual(final["status"], "done")
        self.assertEqual(final["progress"]["eta_s"], 0)
        r = final["result"]
        self.assertEqual(len(r["cells"]), 8)
        self.assertEqual(r["headings_deg"], [0, 90, 180, 270])
        self.assertEqual(len(r["seeds"]), 2)
        for c in r["cells"]:
            self.assertEqual(c["feasible"], c["roll_rms_deg"]["mean"] <= 3 and not c["faulted"])
            self.assertIsNotNone(c["roll_rms_deg"]["se"])
        # chi = beta - course: course 90 meets the waves at beta - 90.
        beta = r["wave_direction_deg"]
        chi = (beta - 90 + 180) % 360 - 180
        self.assertAlmostEqual(r["cells"][2]["encounter_angle_deg"], chi if chi != -180 else 180,
                               places=6)
        if r["recommended"] is not None:
            self.assertTrue(r["cells"][r["recommended"]["cell"]]["feasible"])

        # Realisation 1 of cell 3 (course 90, 8 m/s) is a forecast with the cell's changes.
        cell = r["cells"][3]
        changes = dict(r["changes"])
        changes["heading"] = {"setpoint_deg": 90}
        changes["speed_mps"] = 8
        changes["seed"] = r["seeds"][0]
        one = self.start(tid, {"headings_deg": [90], "speeds_mps": [8], "horizon_s": 60,
                               "seeds": 1, "criteria": {"roll_rms_deg": 3}})[2]
        single = self.wait_done(one["id"])["result"]["cells"][0]
        self.assertEqual(single["settle_s"][0], cell["settle_s"][0])
        horizon = single["settle_s"][0] + 60
        f = self.s.json("POST", f"/api/v1/twins/{tid}/forecast",
                        {"horizon_s": horizon, "changes": changes, "include_trajectory": True,
                         "output_interval_s": 0.02}, expect=200)[2]
        stats = f["trajectory"][-3000:]  # the last 60 s of 50 Hz ticks
        rms = math.sqrt(sum(p["phi_deg"] ** 2 for p in stats) / len(stats))
        self.assertAlmostEqual(rms / single["roll_rms_deg"]["mean"], 1.0, delta=1e-9)

        # The same request from the same state gives the same numbers.
        again = self.start(tid, body)[2]
        self.assertEqual(self.wait_done(again["id"])["result"], r)

    def test_a_measured_twin_polars_from_its_estimate(self):
        src = self.s.create({"seed": 5, "sea": {"sea_state": 4}})["id"]
        tid = self.s.create({"source": "measured", "feed_from": src})["id"]
        wait_for(lambda: self.s.json("GET", f"/api/v1/twins/{tid}")[2]["t_s"] > 5, 30,
                 "the measured twin to follow its source")
        view = self.start(tid, {"headings_deg": [45], "speeds_mps": [6], "horizon_s": 30,
                                "seeds": 1, "controller": "baseline",
                                "criteria": {"rudder_rms_deg": 10}})[2]
        done = self.wait_done(view["id"])
        self.assertEqual(done["status"], "done")
        cell = done["result"]["cells"][0]
        self.assertGreater(cell["roll_rms_deg"]["mean"], 0)
        self.assertIsNone(cell["roll_rms_deg"]["se"])
        self.assertEqual(done["result"]["controller"], "baseline")

    def test_cancel_limits_and_refusals(self):
        tid = self.paused_twin()
        big = {"headings_deg": [0, 90], "speeds_mps": [3, 10], "horizon_s": 3600, "seeds": 32,
               "criteria": {"roll_rms_deg": 4}}
        a = self.start(tid, big)[2]
        b = self.start(tid, big)[2]
        status, hdrs, problem = self.start(tid, big, expect=429)
        self.assertIn("--max-jobs", problem["detail"])
        self.assertIn("retry-after", hdrs)
        listed = [j["id"] for j in self.s.json("GET", "/api/v1/jobs", expect=200)[2]["items"]]
        self.assertEqual(listed[:2], [b["id"], a["id"]])  # newest first
        for j in (a, b):
            cancelled = self.s.json("DELETE", f"/api/v1/jobs/{j['id']}", expect=200)[2]
            self.assertEqual(cancelled["status"], "cancelled")
        self.assertEqual(self.s.request("DELETE", f"/api/v1/jobs/{a['id']}")[0], 204)
        self.assertEqual(self.s.request("GET", f"/api/v1/jobs/{a['id']}")[0], 404)
        self.assertEqual(self.s.json("GET", f"/api/v1/jobs/{b['id']}")[2]["status"], "cancelled")
        # Room again after the cancels.
        c = self.start(tid, {"headings_deg": [0], "speeds_mps": [7], "horizon_s": 10,
                             "seeds": 1, "criteria": {"roll_max_deg": 10}})[2]
        self.assertEqual(self.wait_done(c["id"])["status"], "done")
        # The body's rules, the twin and the job ids.
        for body, pointer in (({"controller": "off"}, "/controller"),
                              ({"heading_step_deg": 7}, "/heading_step_deg"),
                              ({"speeds_mps": [2]}, "/speeds_mps/0"),
                              ({"seeds": 33}, "/seeds"),
                              ({"headings_deg": [1e9] * 2000}, "/headings_deg"),
                              ({"speeds_mps": [5]}, "/criteria"),
                              ({"criteria": {}}, "/criteria")):
            status, _, p = self.start(tid, body, expect=422)
            self.assertIn(pointer, [e["pointer"] for e in p["errors"]], p)
        too_long = {"heading_step_deg": 5, "speeds_mps": list(range(3, 11)), "horizon_s": 3600,
                    "seeds": 32, "criteria": {"roll_rms_deg": 4}}
        status, _, p = self.start(tid, too_long, expect=422)
        self.assertIn("--max-job-cpu-s", p["detail"])
        self.assertEqual(self.s.request("POST", "/api/v1/twins/nobody/polar", {})[0], 404)
        self.assertEqual(self.s.request("GET", "/api/v1/jobs/j-000000000000")[0], 404)
        metrics = self.s.request("GET", "/metrics")[2].decode()
        self.assertRegex(metrics, r"\nshiptwin_jobs_total [1-9]")
        self.assertRegex(metrics, r"\nshiptwin_job_cells_total [1-9]")
        self.assertIn("\nshiptwin_jobs_active 0", metrics)


if __name__ == "__main__":
    main()
