#!/usr/bin/python3
"""REST over real sockets on loopback: every endpoint of the contract (except the reliability
issue's), and every error status as application/problem+json naming the field."""
import csv
import io
import json
import time
import unittest

from harness import Server, main

PROBLEM = "application/problem+json"


class Rest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = Server("--no-demo", "--max-twins", "30", "--history-s", "60")

    @classmethod
    def tearDownClass(cls):
        code = cls.s.stop()
        if code != 0:
            raise AssertionError(f"server exited {code}:\n{cls.s.output()}")

    def problem(self, method, path, body=None, status=None, pointer=None, headers=None, raw=None):
        st, hdrs, data = self.s.request(method, path, raw if raw is not None else body, headers)
        self.assertEqual(st, status, f"{method} {path}: {data[:300]!r}")
        self.assertTrue(hdrs.get("content-type", "").startswith(PROBLEM), hdrs)
        p = json.loads(data)
        for key in ("type", "title", "status", "detail"):
            self.assertIn(key, p)
        self.assertEqual(p["status"], status)
        if pointer is not None:
            self.assertIn(pointer, [e["pointer"] for e in p.get("errors", [])], p)
        return hdrs, p

    # --- create / read / list / delete -------------------------------------------------------
    def test_create_post_put_get_list_delete(self):
        st, hdrs, v = self.s.json("POST", "/api/v1/twins",
                                  {"name": "rest", "sea": {"sea_state": 4}, "seed": 12}, expect=201)
        tid = v["id"]
        self.assertEqual(hdrs["location"], f"/api/v1/twins/{tid}")
        self.assertEqual(v["config"]["seed"], 12)
        self.assertEqual(v["status"], "running")
        for key in ("id", "name", "status", "fault_reason", "t_s", "seq", "config", "state", "metrics"):
            self.assertIn(key, v)
        got = self.s.json("GET", f"/api/v1/twins/{tid}", expect=200)[2]
        self.assertEqual(got["config"]["sea"]["sea_state"], 4)
        # X-Twin-Id picks the id on POST.
        st, hdrs, v = self.s.json("POST", "/api/v1/twins", {}, headers={"X-Twin-Id": "by-header"},
                                  expect=201)
        self.assertEqual(v["id"], "by-header")
        # PUT: 201, then 200 for the same configuration, 409 for another.
        body = {"name": "put-me", "seed": 5, "heading": {"setpoint_deg": 3}}
        st, hdrs, _ = self.s.json("PUT", "/api/v1/twins/put-me", body, expect=201)
        self.assertEqual(hdrs["location"], "/api/v1/twins/put-me")
        self.s.json("PUT", "/api/v1/twins/put-me", body, expect=200)
        self.problem("PUT", "/api/v1/twins/put-me", {"seed": 6}, 409, "/id")
        self.problem("POST", "/api/v1/twins", {}, 409, "/id", headers={"X-Twin-Id": "put-me"})
        # List without state, paged.
        ids = []
        cursor = None
        for _ in range(20):
            q = "?limit=1" + (f"&cursor={cursor}" if cursor else "")
            page = self.s.json("GET", "/api/v1/twins" + q, expect=200)[2]
            for item in page["items"]:
                self.assertNotIn("state", item)
                ids.append(item["id"])
            cursor = page["next_cursor"]
            if cursor is None:
                break
        for want in (tid, "by-header", "put-me"):
            self.assertIn(want, ids)
        self.assertEqual(ids, sorted(ids))
        # Delete.
        st, _, data = self.s.request("DELETE", f"/api/v1/twins/{tid}")
        self.assertEqual(st, 204)
        self.assertEqual(data, b"")
        self.problem("GET", f"/api/v1/twins/{tid}", status=404)
        self.problem("DELETE", f"/api/v1/twins/{tid}", status=404)
        for t in ("by-header", "put-me"):
            self.assertEqual(self.s.request("DELETE", f"/api/v1/twins/{t}")[0], 204)

    # --- runtime changes -----------------------------------------------------------------------
    def test_heading_sea_controller_patch_and_events(self):
        tid = self.s.create({"name": "changes", "seed": 1})["id"]
        v = self.s.json("PUT", f"/api/v1/twins/{tid}/heading", {"setpoint_deg": 10}, expect=200)[2]
        self.assertEqual(v["config"]["heading"]["setpoint_deg"], 10)
        v = self.s.json("PUT", f"/api/v1/twins/{tid}/sea-state",
                        {"hs_m": 1.5, "t1_s": 7, "encounter_angle_deg": 45}, expect=200)[2]
        self.assertEqual(v["config"]["sea"]["hs_m"], 1.5)
        self.assertEqual(v["config"]["sea"]["encounter_angle_deg"], 45)
        v = self.s.json("PUT", f"/api/v1/twins/{tid}/controller",
                        {"mode": "vsc", "vsc": {"lambda_roll_per_s": 2}}, expect=200)[2]
        self.assertEqual(v["config"]["controller"]["vsc"]["lambda_roll_per_s"], 2)
        v = self.s.json("PATCH", f"/api/v1/twins/{tid}",
                        json.dumps({"name": "patched", "time_scale": 2, "telemetry_hz": 25,
                                    "speed_mps": 6}),
                        headers={"Content-Type": "application/merge-patch+json"}, expect=200)[2]
        self.assertEqual((v["name"], v["config"]["time_scale"], v["config"]["telemetry_hz"],
                          v["config"]["speed_mps"]), ("patched", 2, 25, 6))
        ev = self.s.json("GET", f"/api/v1/twins/{tid}/events", expect=200)[2]
        kinds = [e["kind"] for e in ev["items"]]
        self.assertEqual(kinds, ["setpoint_changed", "sea_changed", "controller_changed"])
        for e in ev["items"]:
            self.assertEqual(e["type"], "event")
            self.assertEqual(e["twin"], tid)
        # The setpoint shows in the telemetry the twin produces afterwards.
        time.sleep(0.6)
        tel = self.s.json("GET", f"/api/v1/twins/{tid}/telemetry?last_s=0.2", expect=200)[2]
        self.assertTrue(tel["items"])
        self.assertEqual(tel["items"][-1]["psi_d_deg"], 10)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_pause_resume_reset(self):
        tid = self.s.create({"seed": 2})["id"]
        time.sleep(0.5)
        v = self.s.json("POST", f"/api/v1/twins/{tid}/pause", expect=200)[2]
        self.assertEqual(v["status"], "paused")
        t_paused = v["t_s"]
        time.sleep(0.5)
        self.assertEqual(self.s.json("GET", f"/api/v1/twins/{tid}")[2]["t_s"], t_paused)
        v = self.s.json("POST", f"/api/v1/twins/{tid}/resume", expect=200)[2]
        self.assertEqual(v["status"], "running")
        time.sleep(0.5)
        self.assertGreater(self.s.json("GET", f"/api/v1/twins/{tid}")[2]["t_s"], t_paused)
        v = self.s.json("POST", f"/api/v1/twins/{tid}/reset", expect=200)[2]
        self.assertLess(v["t_s"], 0.1)
        self.assertGreater(v["seq"], 0)  # seq continues across a reset
        self.assertEqual(v["metrics"]["since_reset"]["duration_s"], v["t_s"])
        kinds = [e["kind"] for e in self.s.json("GET", f"/api/v1/twins/{tid}/events")[2]["items"]]
        self.assertEqual(kinds, ["paused", "resumed", "reset"])
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    # --- fork, forecast, telemetry, metrics ----------------------------------------------------
    def test_fork(self):
        tid = self.s.create({"seed": 3})["id"]
        self.s.json("POST", f"/api/v1/twins/{tid}/pause", expect=200)
        src = self.s.json("GET", f"/api/v1/twins/{tid}")[2]
        st, hdrs, f = self.s.json("POST", f"/api/v1/twins/{tid}/fork",
                                  {"name": "forked", "changes": {"heading": {"setpoint_deg": 20}}},
                                  expect=201)
        self.assertEqual(hdrs["location"], f"/api/v1/twins/{f['id']}")
        self.assertEqual(f["name"], "forked")
        self.assertEqual((f["t_s"], f["seq"]), (src["t_s"], src["seq"]))
        self.assertEqual(f["config"]["heading"]["setpoint_deg"], 20)
        self.assertEqual(src["config"]["heading"]["setpoint_deg"], 0)
        # Without changes the fork's state is the source's, bit for bit.
        g = self.s.json("POST", f"/api/v1/twins/{tid}/fork", None, expect=201)[2]
        self.assertEqual(g["state"], src["state"])
        for x in (tid, f["id"], g["id"]):
            self.assertEqual(self.s.request("DELETE", f"/api/v1/twins/{x}")[0], 204)

    def test_forecast_shape_and_errors(self):
        tid = self.s.create({"seed": 4})["id"]
        f = self.s.json("POST", f"/api/v1/twins/{tid}/forecast",
                        {"horizon_s": 10, "changes": {"sea": {"sea_state": 6}},
                         "include_trajectory": True, "output_interval_s": 1}, expect=200)[2]
        for key in ("horizon_s", "t_s", "seq", "status", "metrics", "state", "trajectory"):
            self.assertIn(key, f)
        self.assertEqual(len(f["trajectory"]), 11)
        self.assertAlmostEqual(f["t_s"] - f["from_t_s"], 10, places=6)
        self.problem("POST", f"/api/v1/twins/{tid}/forecast", {"horizon_s": 3601}, 422, "/horizon_s")
        self.problem("POST", f"/api/v1/twins/{tid}/forecast", {"horizon_s": "long"}, 400, "/horizon_s")
        self.problem("POST", "/api/v1/twins/nope/forecast", {"horizon_s": 1}, 404)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_telemetry_json_csv_and_metrics(self):
        tid = self.s.create({"seed": 5, "telemetry_hz": 10})["id"]
        time.sleep(1.6)
        tel = self.s.json("GET", f"/api/v1/twins/{tid}/telemetry?last_s=1", expect=200)[2]
        frames = tel["items"]
        self.assertGreaterEqual(len(frames), 10)
        self.assertLessEqual(len(frames), 11)
        seqs = [f["seq"] for f in frames]
        self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))))
        self.assertEqual(tel["history_s"], 60)
        st, hdrs, data = self.s.request("GET", f"/api/v1/twins/{tid}/telemetry?last_s=1&format=csv")
        self.assertEqual(st, 200)
        self.assertTrue(hdrs["content-type"].startswith("text/csv"))
        rows = list(csv.DictReader(io.StringIO(data.decode())))
        self.assertGreaterEqual(len(rows), 10)
        for col in ("twin", "seq", "t_s", "phi_deg", "psi_deg", "psi_d_deg", "delta_deg",
                    "fin_force_n", "eta", "phi_shadow_deg", "rsr_roll_pct", "tick_wall_unix_ns"):
            self.assertIn(col, rows[0])
        st, hdrs, data2 = self.s.request("GET", f"/api/v1/twins/{tid}/telemetry?last_s=1",
                                         headers={"Accept": "text/csv"})
        self.assertTrue(hdrs["content-type"].startswith("text/csv"))
        m = self.s.json("GET", f"/api/v1/twins/{tid}/metrics", expect=200)[2]
        for block in ("since_reset", "window"):
            for key in ("rms_roll_deg", "rsr_roll_pct", "rudder_max_deg", "fin_force_max_n",
                        "heading_error_rms_deg", "eta_max", "duration_s"):
                self.assertIn(key, m[block])
        self.problem("GET", f"/api/v1/twins/{tid}/telemetry?format=xml", status=422,
                     pointer="/query/format")
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    # --- meta ----------------------------------------------------------------------------------
    def test_probes_metrics_openapi_version_static(self):
        self.assertEqual(self.s.request("GET", "/livez")[0], 200)
        self.assertEqual(self.s.request("GET", "/readyz")[0], 200)
        st, hdrs, data = self.s.request("GET", "/metrics")
        self.assertEqual(st, 200)
        self.assertTrue(hdrs["content-type"].startswith("text/plain; version=0.0.4"))
        text = data.decode()
        for family in ("shiptwin_twins", "shiptwin_connections", "shiptwin_ticks_total",
                       "shiptwin_tick_lateness_seconds", "shiptwin_tick_overruns_total",
                       "shiptwin_stream_frames_sent_total", "shiptwin_stream_frames_dropped_total",
                       "shiptwin_http_requests_total"):
            self.assertIn(f"# TYPE {family} ", text)
        self.assertIn('route="/readyz",code="200"', text)
        doc = self.s.json("GET", "/api/v1/openapi.json", expect=200)[2]
        self.assertTrue(doc["openapi"].startswith("3"))
        self.assertIn("/api/v1/twins/{id}/forecast", doc["paths"])
        v = self.s.json("GET", "/api/v1/version", expect=200)[2]
        self.assertIn("version", v)
        self.assertIn("schema_version", v)
        st, hdrs, data = self.s.request("GET", "/")
        self.assertEqual(st, 200)
        self.assertTrue(hdrs["content-type"].startswith("text/html"))
        # Path tricks are refused before the file system is touched (docs/api.md).
        self.assertEqual(self.s.request("GET", "/../../etc/passwd")[0], 400)
        self.assertEqual(self.s.request("GET", "/%2e%2e/%2e%2e/etc/passwd")[0], 400)
        self.assertEqual(self.s.request("GET", "/no-such-file.js")[0], 404)
        # The dashboard's security headers.
        self.assertIn("script-src 'self'", hdrs["content-security-policy"])
        self.assertNotIn("unsafe-inline", hdrs["content-security-policy"])
        self.assertEqual(hdrs["x-content-type-options"], "nosniff")
        self.assertEqual(hdrs["referrer-policy"], "no-referrer")

    def test_request_id_echoed_or_made(self):
        st, hdrs, _ = self.s.request("GET", "/livez", headers={"X-Request-Id": "trace-42"})
        self.assertEqual(hdrs["x-request-id"], "trace-42")
        st, hdrs, _ = self.s.request("GET", "/livez")
        self.assertRegex(hdrs["x-request-id"], r"^[0-9a-f]{32}$")
        st, hdrs, _ = self.s.request("GET", "/api/v1/twins", headers={"X-Request-Id": "req-log-7"})
        time.sleep(0.1)
        self.assertTrue(any("req-log-7" in l for l in self.s.stderr_lines), "request id not logged")

    # --- every error status --------------------------------------------------------------------
    def test_error_statuses(self):
        tid = self.s.create({"seed": 6})["id"]
        self.problem("POST", "/api/v1/twins", raw="{not json", status=400,
                     headers={"Content-Type": "application/json"})
        self.problem("POST", "/api/v1/twins", {"speed_mps": "fast"}, 400, "/speed_mps")
        self.problem("POST", "/api/v1/twins", {"speed_mps": -3}, 422, "/speed_mps")
        self.problem("POST", "/api/v1/twins", {"sea": {"sea_state": 9}}, 422, "/sea/sea_state")
        self.problem("POST", "/api/v1/twins", {"control_hz": 50, "telemetry_hz": 7}, 422,
                     "/telemetry_hz")
        self.problem("POST", "/api/v1/twins", {"nonsense": True}, 422, "/nonsense")
        self.problem("PUT", f"/api/v1/twins/{tid}/heading", {"setpoint_deg": "north"}, 400,
                     "/setpoint_deg")
        self.problem("PUT", f"/api/v1/twins/{tid}/sea-state", {"hs_m": 2}, 422)
        self.problem("PUT", f"/api/v1/twins/{tid}/controller", {"mode": "pid"}, 422, "/mode")
        self.problem("GET", "/api/v1/twins/nope", status=404)
        self.problem("GET", "/api/v1/nowhere", status=404)
        hdrs, _ = self.problem("DELETE", "/api/v1/twins", status=405)
        self.assertIn("GET", hdrs["allow"])
        self.assertIn("POST", hdrs["allow"])
        hdrs, _ = self.problem("POST", f"/api/v1/twins/{tid}/telemetry", {}, 405)
        self.assertEqual(hdrs["allow"], "GET, HEAD")
        self.problem("PUT", "/api/v1/twins/x1", raw="{}", status=415,
                     headers={"Content-Type": "text/plain"})
        self.problem("PATCH", f"/api/v1/twins/{tid}", raw='{"name":"x"}', status=415,
                     headers={"Content-Type": "text/plain"})
        big = json.dumps({"name": "x" * 70000})
        self.problem("POST", "/api/v1/twins", raw=big, status=413,
                     headers={"Content-Type": "application/json"})
        self.problem("PATCH", f"/api/v1/twins/{tid}", raw='{"time_scale":null}', status=422,
                     pointer="/time_scale", headers={"Content-Type": "application/merge-patch+json"})
        self.problem("GET", "/api/v1/twins?limit=1000", status=422, pointer="/query/limit")
        self.problem("GET", f"/api/v1/twins/{tid}/stream", status=426)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_max_twins_answers_429(self):
        have = len(self.s.json("GET", "/api/v1/twins?limit=500")[2]["items"])
        made = []
        for _ in range(30 - have):
            made.append(self.s.create({})["id"])
        self.problem("POST", "/api/v1/twins", {}, 429)
        self.problem("POST", f"/api/v1/twins/{made[0]}/fork", {}, 429)
        for t in made:
            self.assertEqual(self.s.request("DELETE", f"/api/v1/twins/{t}")[0], 204)

    def test_keep_alive_serves_many_requests_on_one_connection(self):
        import http.client
        conn = http.client.HTTPConnection("127.0.0.1", self.s.port, timeout=10)
        for _ in range(20):
            conn.request("GET", "/livez")
            r = conn.getresponse()
            r.read()
            self.assertEqual(r.status, 200)
        conn.close()


if __name__ == "__main__":
    main()
