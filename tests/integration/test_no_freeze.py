"""No twin, request or job can stall the server (docs/reliability.md "Nothing holds the server").

Each class of finding is tried with the instance that froze the previous release and with
variants: tiny time scales on create, PUT and PATCH; CVODE twins and forecasts that cost hundreds
of RK4 ticks each, admitted by cost or faulted for overload when the admission is switched off;
forecasts whose client goes away; unread large answers. Throughout, /livez and the twins' REST
answers must keep coming, and SIGTERM must end the process within --shutdown-timeout-s.
"""
import json
import os
import re
import socket
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
from harness import SANITIZED, Server  # noqa: E402

LIVEZ_BOUND_S = 1.0 if SANITIZED else 0.25


def metric(srv, name, labels=""):
    text = srv.request("GET", "/metrics")[2].decode()
    pat = re.compile(r"^" + re.escape(name) + (r"\{" + re.escape(labels) + r"\}" if labels else "")
                     + r" (\S+)$", re.M)
    m = pat.search(text)
    return float(m.group(1)) if m else None


def livez_latencies(srv, seconds):
    """GET /livez in a loop for `seconds`; returns the latencies (s). Bounded."""
    out = []
    end = time.monotonic() + seconds
    while time.monotonic() < end and len(out) < 10000:
        t0 = time.monotonic()
        st = srv.request("GET", "/livez", timeout=10)[0]
        out.append(time.monotonic() - t0)
        assert st == 200, st
        time.sleep(0.01)
    return out


def p99(values):
    v = sorted(values)
    return v[min(len(v) - 1, int(0.99 * len(v)))]


class StopInTime:
    """Asserts that SIGTERM ends the server within its --shutdown-timeout-s."""

    def assert_stops(self, srv, timeout_s):
        t0 = time.monotonic()
        code = srv.stop(timeout=timeout_s + 5)
        took = time.monotonic() - t0
        self.assertIsNotNone(code, "SIGTERM did not end the server:\n" + srv.output())
        self.assertLess(took, timeout_s + (3 if SANITIZED else 1), srv.output())
        return code


class TinyTimeScale(unittest.TestCase, StopInTime):
    def test_tiny_time_scales_are_refused_everywhere_and_the_server_stays_alive(self):
        with Server("--no-demo", "--shutdown-timeout-s", "4") as srv:
            tiny = ["1e-13", "5e-324", "1e-300", "1e-12", "0.0009", "2.2250738585072014e-308"]
            for i, t in enumerate(tiny):
                body = '{"time_scale": %s}' % t
                st, _, data = srv.request("PUT", f"/api/v1/twins/tiny{i}", body,
                                          {"Content-Type": "application/json"})
                self.assertEqual(st, 422, (t, data))
                self.assertEqual(json.loads(data)["errors"][0]["pointer"], "/time_scale")
                st, _, _ = srv.request("POST", "/api/v1/twins", body,
                                       {"Content-Type": "application/json"})
                self.assertEqual(st, 422, t)
            running = srv.create({"id": "running"})["id"]
            for t in tiny:
                st, _, _ = srv.request("PATCH", f"/api/v1/twins/{running}", '{"time_scale": %s}' % t,
                                       {"Content-Type": "application/merge-patch+json"})
                self.assertEqual(st, 422, t)
                # and in a fork's or forecast's changes it is not a runtime change at all
                st, _, _ = srv.request("POST", f"/api/v1/twins/{running}/fork",
                                       '{"changes": {"time_scale": %s}}' % t,
                                       {"Content-Type": "application/json"})
                self.assertEqual(st, 422, t)
            # The slowest time scale admitted works: a tick every 20 s of wall time at 50 Hz.
            slow = srv.create({"id": "slow", "time_scale": 0.001})
            self.assertEqual(slow["config"]["time_scale"], 0.001)
            st, _, _ = srv.request("PATCH", f"/api/v1/twins/{running}", '{"time_scale": 0.001}',
                                   {"Content-Type": "application/merge-patch+json"})
            self.assertEqual(st, 200)
            lat = livez_latencies(srv, 1.5)
            self.assertLess(max(lat), LIVEZ_BOUND_S, lat)
            self.assertEqual(srv.json("GET", "/api/v1/twins/slow")[2]["status"], "running")
            self.assertEqual(self.assert_stops(srv, 4), 0)


class CostlyTwins(unittest.TestCase, StopInTime):
    def test_cvode_twins_are_weighed_by_their_cost(self):
        # A limit of 40,000 RK4 ticks/s: an RK4 twin at 100 Hz x 100 (10,000) fits; the same
        # CVODE twin (10,000 x its weight, more than 10 on any build) does not; a CVODE twin in
        # real time (50 x the weight) does, and raising its time scale to 100 does not.
        with Server("--no-demo", "--max-sim-load", "40000") as srv:
            cost = metric(srv, "shiptwin_tick_cost_seconds", 'integrator="cvode"')
            rk4 = metric(srv, "shiptwin_tick_cost_seconds", 'integrator="rk4"')
            self.assertGreater(cost / rk4, 10)
            self.assertLess(cost / rk4, 800)
            rk = srv.create({"control_hz": 100, "time_scale": 100})["id"]
            heavy = {"integrator": "cvode", "control_hz": 100, "time_scale": 100}
            p = srv.json("POST", "/api/v1/twins", heavy, expect=429)[2]
            self.assertEqual(p["errors"][0]["pointer"], "/time_scale")
            self.assertIn("cvode", p["detail"])
            srv.json("DELETE", f"/api/v1/twins/{rk}", expect=204)
            tid = srv.create({"integrator": "cvode"})["id"]
            st, _, data = srv.request("PATCH", f"/api/v1/twins/{tid}", '{"time_scale": 100}',
                                      {"Content-Type": "application/merge-patch+json"})
            self.assertEqual(st, 429, data)

    def test_an_overloaded_twin_is_faulted_and_nobody_else_waits(self):
        # With admission switched off (a huge --max-sim-load) the scheduler still protects the
        # server: the I/O thread is never starved, and the twins asking for more than a twin may
        # use are faulted with the reason.
        with Server("--no-demo", "--sim-threads", "1", "--max-sim-load", "1e12",
                    "--shutdown-timeout-s", "4") as srv:
            healthy = [srv.create({"id": f"h{i}"})["id"] for i in range(20)]
            heavy = [srv.create({"id": f"cv{i}", "integrator": "cvode", "control_hz": 100,
                                 "time_scale": 100})["id"] for i in range(3)]
            lat = []
            faulted = set()
            end = time.monotonic() + (30 if SANITIZED else 12)
            while time.monotonic() < end and len(faulted) < 3:
                lat += livez_latencies(srv, 0.5)
                for tid in heavy:
                    t0 = time.monotonic()
                    v = srv.json("GET", f"/api/v1/twins/{tid}", expect=200)[2]
                    lat.append(time.monotonic() - t0)
                    if v["status"] == "faulted":
                        self.assertIn("overloaded", v["fault_reason"])
                        faulted.add(tid)
            self.assertEqual(len(faulted), 3, srv.output())
            if not SANITIZED:
                self.assertLess(p99(lat), 0.1, sorted(lat)[-10:])
            self.assertLess(max(lat), 2.0)
            for tid in healthy:
                self.assertEqual(srv.json("GET", f"/api/v1/twins/{tid}")[2]["status"], "running")
            self.assertGreaterEqual(metric(srv, "shiptwin_twin_overloads_total"), 3)
            # a reset twin runs again (and would fault again, which is its owner's call)
            srv.json("POST", f"/api/v1/twins/{heavy[0]}/reset", expect=200)
            self.assertEqual(self.assert_stops(srv, 4), 0)

    def test_sigterm_ends_a_server_whose_worker_is_saturated(self):
        with Server("--no-demo", "--sim-threads", "1", "--max-sim-load", "1e12",
                    "--shutdown-timeout-s", "3") as srv:
            for i in range(4):
                srv.create({"integrator": "cvode", "control_hz": 100, "time_scale": 100})
            time.sleep(0.5)
            self.assert_stops(srv, 3)


def raw_request(port, method, path, body=b"", headers=None):
    """Sends a request on a new socket and returns it, unread."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    h = {"Host": "127.0.0.1", "Content-Length": str(len(body))}
    if body:
        h["Content-Type"] = "application/json"
    h.update(headers or {})
    head = f"{method} {path} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in h.items()) + "\r\n"
    s.sendall(head.encode() + body)
    return s


class CostlyForecasts(unittest.TestCase):
    def test_forecasts_are_admitted_by_cost_and_cheap_ones_still_get_through(self):
        with Server("--no-demo", "--forecast-cpu-budget-s", "10", "--max-forecast-cpu-s", "12") as srv:
            cv = srv.create({"integrator": "cvode", "seed": 3})["id"]
            rk = srv.create({"seed": 3})["id"]
            p = srv.json("POST", f"/api/v1/twins/{cv}/forecast", {"horizon_s": 3600}, expect=422)[2]
            self.assertEqual(p["errors"][0]["pointer"], "/horizon_s")
            tick = metric(srv, "shiptwin_tick_cost_seconds", 'integrator="cvode"')
            horizon = min(3600, max(1, int(0.7 * 10 / tick / 50)))  # ~7 s of CPU each
            socks = [raw_request(srv.port, "POST", f"/api/v1/twins/{cv}/forecast",
                                 json.dumps({"horizon_s": horizon}).encode()) for _ in range(3)]
            time.sleep(0.5)
            # at most one of the three fits in 12 s: the others were answered 429 at once
            answered = []
            for s in socks:
                s.settimeout(0.5)
                try:
                    answered.append(s.recv(64))
                except socket.timeout:
                    pass
            self.assertEqual(len(answered), 2, answered)
            self.assertTrue(all(b" 429 " in a for a in answered), answered)
            # a cheap forecast gets in beside the expensive one and answers quickly
            t0 = time.monotonic()
            srv.json("POST", f"/api/v1/twins/{rk}/forecast", {"horizon_s": 600}, expect=200)
            self.assertLess(time.monotonic() - t0, 10 if SANITIZED else 3)
            # the client of the expensive one goes away: the job stops and gives its cost back
            for s in socks:
                s.close()
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and metric(srv, "shiptwin_forecasts_in_flight"):
                time.sleep(0.1)
            self.assertEqual(metric(srv, "shiptwin_forecasts_in_flight"), 0)
            self.assertEqual(metric(srv, "shiptwin_forecast_cpu_in_flight_seconds"), 0)
            self.assertGreaterEqual(metric(srv, "shiptwin_forecasts_cancelled_total"), 1)

    def test_an_unread_forecast_answer_keeps_counting_until_written(self):
        timeout_s = 20 if SANITIZED else 3
        with Server("--no-demo", "--request-timeout-s", str(timeout_s)) as srv:
            tid = srv.create({"seed": 4})["id"]
            body = json.dumps({"horizon_s": 3600, "include_trajectory": True,
                               "output_interval_s": 0.18}).encode()  # 20,000 points: ~11 MB
            s = raw_request(srv.port, "POST", f"/api/v1/twins/{tid}/forecast", body)
            # computed: the answer's bytes wait in the edge's budget, stuck writing
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                if (metric(srv, "shiptwin_http_answer_bytes_queued") or 0) > 10e6:
                    break
                time.sleep(0.1)
            self.assertGreater(metric(srv, "shiptwin_http_answer_bytes_queued"), 10e6)
            self.assertEqual(metric(srv, "shiptwin_forecasts_in_flight"), 1)
            # the write times out after --request-timeout-s and the slot is given back
            deadline = time.monotonic() + timeout_s + 10
            while time.monotonic() < deadline and metric(srv, "shiptwin_forecasts_in_flight"):
                time.sleep(0.2)
            self.assertEqual(metric(srv, "shiptwin_forecasts_in_flight"), 0)
            s.close()
            # read in full, the 20,000-point answer arrives (no longer refused off by one)
            f = srv.json("POST", f"/api/v1/twins/{tid}/forecast", json.loads(body), expect=200)[2]
            self.assertEqual(len(f["trajectory"]), 20001)


class PagedTelemetry(unittest.TestCase):
    def test_a_full_history_comes_in_bounded_pages(self):
        with Server("--no-demo", "--history-s", "30") as srv:
            tid = srv.create({"control_hz": 100, "telemetry_hz": 100, "time_scale": 20})["id"]
            time.sleep(2.0)  # 40 s simulated: the ring (3000 frames) is full
            st, hdrs, data = srv.request("GET", f"/api/v1/twins/{tid}/telemetry")
            page = json.loads(data)
            self.assertLessEqual(len(page["items"]), 2000)
            self.assertIsNotNone(page["next_cursor"])
            # a page is bounded by its frames: 2000 of about 1.1 kB (the telemetry fields)
            self.assertLess(len(data), 2000 * 1500)
            seqs = [f["seq"] for f in page["items"]]
            cursor = page["next_cursor"]
            for _ in range(20):
                if cursor is None:
                    break
                page = srv.json("GET", f"/api/v1/twins/{tid}/telemetry?limit=500&cursor={cursor}",
                                expect=200)[2]
                seqs += [f["seq"] for f in page["items"]]
                cursor = page["next_cursor"]
            self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))))
            self.assertGreaterEqual(len(seqs), 3000)
            st, hdrs, _ = srv.request("GET", f"/api/v1/twins/{tid}/telemetry?format=csv&limit=5")
            self.assertEqual(st, 200)
            self.assertIn("x-next-cursor", hdrs)
            for bad in ["limit=5001", "limit=0", "cursor=x", "cursor=-3"]:
                self.assertEqual(srv.request("GET", f"/api/v1/twins/{tid}/telemetry?{bad}")[0], 422,
                                 bad)


class ReplayBudget(unittest.TestCase):
    def test_a_resume_of_a_long_history_holds_a_bounded_replay(self):
        import asyncio

        import websockets

        with Server("--no-demo", "--history-s", "300") as srv:
            # 5,000 ticks/s: far from the overload fault even at a sanitized tick's cost
            tid = srv.create({"control_hz": 100, "telemetry_hz": 100, "time_scale": 50})["id"]
            deadline = time.monotonic() + (90 if SANITIZED else 30)
            while time.monotonic() < deadline:
                if srv.json("GET", f"/api/v1/twins/{tid}")[2]["t_s"] > 320:
                    break
                time.sleep(0.5)
            srv.json("POST", f"/api/v1/twins/{tid}/pause", expect=200)

            async def resume():
                async with websockets.connect(srv.ws_base + f"/api/v1/twins/{tid}/stream?since_seq=0",
                                              max_size=None) as ws:
                    msgs = []
                    # 20,000 frames of about 1.1 kB each to parse: bounded, with room for a
                    # loaded machine
                    end = time.monotonic() + (120 if SANITIZED else 60)
                    while time.monotonic() < end:
                        try:
                            m = json.loads(await asyncio.wait_for(ws.recv(), 10))
                        except asyncio.TimeoutError:
                            break
                        msgs.append(m)
                        if m["type"] == "telemetry" and len([x for x in msgs if x["type"] == "telemetry"]) >= 20000:
                            break
                    return msgs

            msgs = asyncio.run(asyncio.wait_for(resume(), 180))
            gaps = [m for m in msgs if m["type"] == "gap"]
            frames = [m for m in msgs if m["type"] == "telemetry"]
            self.assertEqual(len(gaps), 1, [m["type"] for m in msgs[:5]])
            self.assertEqual(len(frames), 20000)  # the per-connection replay budget
            self.assertEqual(gaps[0]["from_seq"], 1)
            self.assertEqual(gaps[0]["to_seq"] + 1, frames[0]["seq"])
            self.assertEqual([f["seq"] for f in frames], list(range(frames[0]["seq"], frames[0]["seq"] + 20000)))
            self.assertGreaterEqual(metric(srv, "shiptwin_stream_replay_records_refused_total"), 9000)
            self.assertEqual(metric(srv, "shiptwin_stream_replay_records"), 0)


class FleetBurst(unittest.TestCase):
    def test_large_fleet_subscriptions_do_not_stall_livez(self):
        import asyncio

        import websockets

        # 30 fleet subscriptions to 2,000 twins each: 60,000 hellos of tens of us each. Handled
        # in one go per message they held the I/O thread for seconds.
        with Server("--no-demo") as srv:
            ids = [srv.create({"id": f"f{i}"})["id"] for i in range(2000)]
            lat = []
            stop = threading.Event()

            def probe():
                while not stop.is_set() and len(lat) < 20000:
                    t0 = time.monotonic()
                    srv.request("GET", "/livez", timeout=10)
                    lat.append(time.monotonic() - t0)
                    time.sleep(0.005)

            t = threading.Thread(target=probe, daemon=True)
            t.start()

            async def burst():
                socks = [await websockets.connect(srv.ws_base + "/api/v1/stream", max_size=None)
                         for _ in range(30)]
                for ws in socks:
                    await ws.send(json.dumps({"op": "subscribe", "twins": ids, "hz": 1}))
                await asyncio.sleep(4.0 if not SANITIZED else 10.0)
                for ws in socks:
                    await ws.close()

            asyncio.run(asyncio.wait_for(burst(), 60))
            stop.set()
            t.join(15)
            self.assertGreater(len(lat), 20)
            if not SANITIZED:
                self.assertLess(max(lat), 0.5, sorted(lat)[-5:])


if __name__ == "__main__":
    unittest.main(verbosity=2)
