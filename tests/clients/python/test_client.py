#!/usr/bin/python3
"""The client's operations against the real server, one by one: twin lifecycle and control
(with the events they leave), paging (telemetry and the twin list across pages), telemetry as
rows and CSV, as_dataframe() with and without pandas, measurements (JSON, CSV, NMEA, and the
stream's measure op), the stream's set_rate, and tolerant typed results (unknown members kept)."""
import asyncio
import importlib.util
import unittest

from clienttest import Server, main, shiptwin
from shiptwin import models


class Offline(unittest.TestCase):
    def test_unknown_members_are_kept(self):
        v = models.from_json(models.TwinView, {"id": "a", "name": "n", "status": "running",
                                               "seq": 3, "limits": {"rudder_max_deg": 40, "new": 1},
                                               "brand_new": [1]})
        self.assertEqual((v.id, v.seq, v.limits.rudder_max_deg), ("a", 3, 40))
        self.assertEqual(v.extra, {"brand_new": [1]})
        self.assertEqual(v.limits.extra, {"new": 1})
        self.assertEqual(v.to_dict()["brand_new"], [1])
        self.assertEqual(v.to_dict()["limits"]["new"], 1)

    def test_bad_base_url(self):
        for bad in ("localhost:8080", "ftp://x", "http://"):
            with self.assertRaises(ValueError):
                shiptwin.Client(bad)
        self.assertEqual(shiptwin.Client("http://h:1/").base_url, "http://h:1")

    def test_as_dataframe(self):
        rows = shiptwin.TelemetryRows([{"seq": 1, "phi_deg": 0.5}, {"seq": 2, "phi_deg": 0.25}])
        if importlib.util.find_spec("pandas") is None:
            with self.assertRaisesRegex(ImportError, "python3-pandas"):
                rows.as_dataframe()
        else:
            df = rows.as_dataframe()
            self.assertEqual(list(df["seq"]), [1, 2])
            self.assertEqual(list(df.columns), ["seq", "phi_deg"])

    def test_measurements_need_one_form(self):
        t = shiptwin.Client("http://127.0.0.1:9").twin("x")
        for kw in ({}, {"items": [], "csv": "t_s\n"}):
            with self.assertRaises(ValueError):
                t.send_measurements(**kw)


class Live(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = Server("--no-demo")
        cls.client = shiptwin.Client(cls.server.base)

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_lifecycle_and_events(self):
        t = self.client.create_twin(id="life", name="life", seed=4, time_scale=5)
        self.assertEqual((t.view.status, t.view.config["seed"]), ("running", 4))
        self.assertEqual(t.patch(time_scale=2, name="renamed").name, "renamed")
        self.assertEqual(t.set_heading(15).config["heading"]["setpoint_deg"], 15)
        self.assertEqual(t.set_sea_state(sea_state=3, encounter_angle_deg=90).config["sea"]["sea_state"], 3)
        self.assertEqual(t.set_controller("baseline").config["controller"]["mode"], "baseline")
        self.assertEqual(t.pause().status, "paused")
        self.assertEqual(t.resume().status, "running")
        self.assertEqual(t.reset().t_s, 0)
        kinds = [e.kind for e in t.events()]
        for k in ("setpoint_changed", "sea_changed", "controller_changed", "paused", "resumed",
                  "reset"):
            self.assertIn(k, kinds)
        self.assertIsInstance(t.events()[0], shiptwin.Event)
        f = t.fork(id="life-fork", changes={"controller": {"mode": "off"}})
        self.assertEqual((f.id, f.view.forked_from, f.view.config["controller"]["mode"]),
                         ("life-fork", "life", "off"))
        r = t.forecast(30, include_trajectory=True, output_interval_s=1)
        self.assertEqual((r.twin, r.horizon_s), ("life", 30))
        self.assertGreaterEqual(len(r.trajectory), 30)
        self.assertIn("rsr_roll_pct", r.metrics.since_reset.to_dict())
        for x in (f, t):
            x.delete()
            self.assertFalse(x.exists())

    def test_polar_job_with_progress(self):
        t = self.client.create_twin(id="polar", seed=9, sea={"sea_state": 5})
        seen = []
        job = t.polar([0, 90, 180], speeds_mps=[5, 8], horizon_s=20, seeds=2,
                      criteria={"roll_rms_deg": 4}, on_progress=seen.append, timeout_s=120)
        self.assertIsInstance(job, shiptwin.Job)
        self.assertEqual((job.status, job.twin, job.kind), ("done", "polar", "polar"))
        self.assertEqual(len(job.result["cells"]), 6)
        self.assertTrue(seen and seen[-1].status == "done")
        self.assertEqual(seen[-1].progress["cells_done"], 6)
        self.assertEqual([j.progress["cells_done"] for j in seen],
                         sorted(j.progress["cells_done"] for j in seen))
        self.assertIn(job.id, [j.id for j in self.client.list_jobs()])
        self.assertEqual(self.client.get_job(job.id).result, job.result)
        self.assertIsNone(self.client.cancel_job(job.id))  # finished: forgotten
        with self.assertRaises(shiptwin.ApiError) as e:
            self.client.get_job(job.id)
        self.assertEqual(e.exception.status, 404)
        running = t.polar(heading_step_deg=90, horizon_s=3600, seeds=4,
                          criteria={"roll_rms_deg": 4})
        self.assertEqual(self.client.cancel_job(running.id).status, "cancelled")
        with self.assertRaises(shiptwin.ApiError) as e:
            t.polar(controller="off", criteria={"roll_rms_deg": 4})
        self.assertEqual(e.exception.status, 422)
        self.assertIn("/controller", [f.pointer for f in e.exception.errors])
        t.delete()

    def test_paging(self):
        for i in range(3):
            self.client.create_twin(id=f"page-{i}", time_scale=20)
        try:
            ids = [v.id for v in self.client.list_twins(limit=1)]
            self.assertEqual([i for i in ids if i.startswith("page-")], ["page-0", "page-1", "page-2"])
            t = self.client.twin("page-0")
            from clienttest import wait_for
            wait_for(lambda: t.get().seq >= 40, 20, "40 frames of page-0")
            rows = t.telemetry(limit=7)  # several pages of 7
            seqs = [r["seq"] for r in rows]
            self.assertGreater(len(seqs), 14)
            self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))))
            self.assertEqual(len(t.telemetry(limit=7, max_frames=10)), 10)
            csv = t.telemetry_csv(last_s=1).splitlines()
            self.assertTrue(csv[0].startswith("twin,seq,t_s,"))
            self.assertTrue(all(l.startswith("page-0,") for l in csv[1:]))
            self.assertGreater(len(csv), 5)
        finally:
            for i in range(3):
                self.client.twin(f"page-{i}").delete()

    def test_measurements(self):
        m = self.client.create_twin(id="meas", source="measured")
        ack = m.send_measurements([{"t_s": 10.0, "phi_deg": 1.0, "psi_deg": 45.0},
                                   {"t_s": 10.1, "phi_deg": 1.1, "bogus": 1}])
        self.assertEqual(ack.accepted, 1)
        self.assertEqual([(r.index, r.pointer) for r in ack.rejected], [(1, "/items/1/bogus")])
        self.assertEqual(m.send_measurements(csv="t_s,phi_deg\n10.2,1.2\n10.3,1.3\n").accepted, 2)
        self.assertEqual(m.send_measurements(nmea=["$HEHDT,45.0,T*1E"]).accepted, 1)
        est = m.get().estimate  # the first item initialises the estimate; the others update it
        self.assertIsInstance(est, shiptwin.Estimate)
        self.assertGreaterEqual(est.updates, 3)

        async def over_stream():
            async with m.astream(types={"measure_ack"}) as st:
                await st.measure([{"t_s": 10.4, "phi_deg": 1.4}, {"t_s": 10.5, "phi_deg": 1.5}])
                return await asyncio.wait_for(st.__anext__(), 10)
        ack = asyncio.run(asyncio.wait_for(over_stream(), 30))
        self.assertEqual((ack["type"], ack["accepted"], ack["rejected"]), ("measure_ack", 2, []))
        m.delete()

    def test_sync_stream_where_a_loop_runs(self):
        # As in a notebook cell: an event loop is running in this thread.
        t = self.client.create_twin(id="nb")

        async def cell():
            with t.stream(types={"telemetry"}) as st:
                return [st.next_message(timeout=10)["seq"] for _ in range(3)]
        seqs = asyncio.run(asyncio.wait_for(cell(), 30))
        self.assertEqual(seqs, list(range(seqs[0], seqs[0] + 3)))
        t.delete()

    def test_set_rate(self):
        t = self.client.create_twin(id="rate", time_scale=1)
        with t.stream(types={"telemetry"}) as st:
            st.next_message(timeout=10)
            st.set_rate(2)
            seqs = [st.next_message(timeout=10)["seq"] for _ in range(12)]
        # After the change, frames come every 5th seq (telemetry_hz 10 / 2 Hz).
        tail = seqs[-4:]
        self.assertTrue(all(s % 5 == 0 for s in tail), seqs)
        self.assertEqual([b - a for a, b in zip(tail, tail[1:])], [5, 5, 5])
        t.delete()


if __name__ == "__main__":
    main()
