#!/usr/bin/python3
"""Who may do what (docs/api.md "Security" and the limits of "The server"), against the real binary:

- --api-key: every mutation needs `Authorization: Bearer KEY` (or ?access_token= on an upgrade);
  missing or wrong: 401 with WWW-Authenticate; reads stay open;
- --read-key: reads need a key too; the read key on a mutation: 403; the keys never reach the
  logs, not even from a query string;
- WebSocket Origins: none (a non-browser client) and the same origin are allowed, localhost by
  default, others only from --allowed-origins;
- CORS: off by default (no headers, preflights refused, cross-origin mutations 403); on for
  --cors-origins (preflight 204 with the methods and headers, answers carry the origin);
- --rate-limit-rps per client, X-Forwarded-For believed only from --trusted-proxy;
- limits with clear answers: --max-twins, --max-sim-load, --max-subscribers-per-twin (429).
"""
import asyncio
import json
import os
import sys
import time
import unittest

import websockets
import websockets.exceptions

from harness import Server, connect, main, recv_json, run

API = "api-key-for-tests-0123456789"
READ = "read-key-for-tests-0123456789"


def bearer(key):
    return {"Authorization": f"Bearer {key}"}


class Keys(unittest.TestCase):
    def test_api_key_closes_mutations(self):
        with Server("--no-demo", "--api-key", API) as s:
            st, h, body = s.request("POST", "/api/v1/twins", "{}",
                                    {"Content-Type": "application/json"})
            self.assertEqual(st, 401)
            self.assertEqual(h["www-authenticate"], 'Bearer realm="shiptwin"')
            self.assertEqual(json.loads(body)["status"], 401)
            st, h, _ = s.request("POST", "/api/v1/twins", "{}",
                                 {"Content-Type": "application/json", **bearer("x" * 30)})
            self.assertEqual(st, 401)
            self.assertIn('error="invalid_token"', h["www-authenticate"])
            tid = s.json("POST", "/api/v1/twins", {"seed": 1}, headers=bearer(API),
                         expect=201)[2]["id"]
            # Reads stay open without --read-key.
            self.assertEqual(s.request("GET", f"/api/v1/twins/{tid}")[0], 200)
            self.assertEqual(s.request("GET", "/metrics")[0], 200)
            for method, path, body in (("DELETE", f"/api/v1/twins/{tid}", None),
                                       ("PUT", f"/api/v1/twins/{tid}/heading", {"setpoint_deg": 1}),
                                       ("PATCH", f"/api/v1/twins/{tid}", {"name": "n"}),
                                       ("POST", f"/api/v1/twins/{tid}/pause", None),
                                       ("POST", f"/api/v1/twins/{tid}/forecast", {"horizon_s": 1})):
                self.assertEqual(s.json(method, path, body)[0], 401, f"{method} {path}")
            self.assertEqual(s.request("DELETE", f"/api/v1/twins/{tid}", headers=bearer(API))[0],
                             204)
        log = "\n".join(s.stdout_lines + s.stderr_lines)
        self.assertNotIn(API, log)

    def test_read_key_closes_reads_and_cannot_write(self):
        with Server("--api-key", API, "--read-key", READ) as s:
            for path in ("/api/v1/twins", "/api/v1/twins/demo", "/api/v1/twins/demo/telemetry",
                         "/api/v1/version", "/metrics"):
                self.assertEqual(s.request("GET", path)[0], 401, path)
                self.assertEqual(s.request("GET", path, headers=bearer(READ))[0], 200, path)
                self.assertEqual(s.request("GET", path, headers=bearer(API))[0], 200, path)
            # Probes and the dashboard's files stay open (health checks, the page itself).
            for path in ("/livez", "/readyz", "/", "/js/main.js"):
                self.assertEqual(s.request("GET", path)[0], 200, path)
            st, h, _ = s.request("POST", "/api/v1/twins/demo/pause", headers=bearer(READ))
            self.assertEqual(st, 403)
            self.assertIn("insufficient_scope", h["www-authenticate"])
            self.assertEqual(s.request("POST", "/api/v1/twins/demo/pause",
                                       headers=bearer(API))[0], 200)

            # Streams: the key as ?access_token= (browsers), or the header.
            async def stream(query="", headers=None):
                url = f"{s.ws_base}/api/v1/twins/demo/stream{query}"
                async with connect(url, extra_headers=headers or {}) as ws:
                    return (await recv_json(ws))["type"]

            with self.assertRaises(websockets.exceptions.InvalidStatusCode) as e:
                run(stream())
            self.assertEqual(e.exception.status_code, 401)
            with self.assertRaises(websockets.exceptions.InvalidStatusCode) as e:
                run(stream("?access_token=wrong-key-0123456789"))
            self.assertEqual(e.exception.status_code, 401)
            self.assertEqual(run(stream(f"?access_token={READ}")), "hello")
            self.assertEqual(run(stream("?hz=2&access_token=" + READ)), "hello")
            self.assertEqual(run(stream("", bearer(READ))), "hello")
            # access_token is only taken on upgrades.
            self.assertEqual(s.request("GET", f"/api/v1/twins?access_token={READ}")[0], 401)
            time.sleep(0.2)
        log = "\n".join(s.stdout_lines + s.stderr_lines)
        self.assertNotIn(API, log)
        self.assertNotIn(READ, log)
        self.assertIn("access_token=REDACTED", log)


class Origins(unittest.TestCase):
    def upgrade_status(self, s, origin):
        async def go():
            headers = {"Origin": origin} if origin else {}
            try:
                async with connect(f"{s.ws_base}/api/v1/stream", extra_headers=headers,
                                   origin=None) as ws:
                    await recv_json(ws)
                    return 101
            except websockets.exceptions.InvalidStatusCode as e:
                return e.status_code
        return run(go())

    def test_websocket_origins(self):
        with Server("--no-demo") as s:
            self.assertEqual(self.upgrade_status(s, None), 101)  # not a browser
            self.assertEqual(self.upgrade_status(s, f"http://127.0.0.1:{s.port}"), 101)  # same
            self.assertEqual(self.upgrade_status(s, "http://localhost:5173"), 101)  # default
            self.assertEqual(self.upgrade_status(s, "https://evil.example"), 403)
            self.assertEqual(self.upgrade_status(s, "null"), 403)
        with Server("--no-demo", "--allowed-origins", "https://ops.example") as s:
            self.assertEqual(self.upgrade_status(s, "https://ops.example"), 101)
            self.assertEqual(self.upgrade_status(s, "http://localhost:5173"), 403)
            self.assertEqual(self.upgrade_status(s, f"http://127.0.0.1:{s.port}"), 101)

    def test_cors(self):
        pre = {"Origin": "https://ops.example", "Access-Control-Request-Method": "POST",
               "Access-Control-Request-Headers": "content-type, authorization"}
        with Server("--no-demo") as s:
            st, h, _ = s.request("OPTIONS", "/api/v1/twins", headers=pre)
            self.assertEqual(st, 403)
            self.assertNotIn("access-control-allow-origin", h)
            st, h, _ = s.request("GET", "/api/v1/twins", headers={"Origin": "https://ops.example"})
            self.assertEqual(st, 200)
            self.assertNotIn("access-control-allow-origin", h)
            # A cross-origin mutation is refused; the same origin's is not.
            self.assertEqual(s.request("POST", "/api/v1/twins", "{}",
                                       {"Content-Type": "application/json",
                                        "Origin": "https://evil.example"})[0], 403)
            self.assertEqual(s.request("POST", "/api/v1/twins", "{}",
                                       {"Content-Type": "application/json",
                                        "Origin": f"http://127.0.0.1:{s.port}"})[0], 201)
        with Server("--no-demo", "--cors-origins", "https://ops.example") as s:
            st, h, _ = s.request("OPTIONS", "/api/v1/twins", headers=pre)
            self.assertEqual(st, 204)
            self.assertEqual(h["access-control-allow-origin"], "https://ops.example")
            self.assertIn("POST", h["access-control-allow-methods"])
            self.assertIn("Authorization", h["access-control-allow-headers"])
            st, h, _ = s.request("POST", "/api/v1/twins", "{}",
                                 {"Content-Type": "application/json",
                                  "Origin": "https://ops.example"})
            self.assertEqual(st, 201)
            self.assertEqual(h["access-control-allow-origin"], "https://ops.example")
            self.assertIn("Location", h["access-control-expose-headers"])
            self.assertEqual(s.request("OPTIONS", "/api/v1/twins",
                                       headers={**pre, "Origin": "https://evil.example"})[0], 403)


class RateLimit(unittest.TestCase):
    def test_per_client_and_proxy_aware(self):
        with Server("--no-demo", "--rate-limit-rps", "5", "--trusted-proxy", "127.0.0.1") as s:
            def burst(n, headers=None):
                out = []
                for _ in range(n):
                    st, h, _ = s.request("GET", "/api/v1/twins", headers=headers)
                    out.append((st, h.get("retry-after")))
                return out
            # Behind the trusted proxy (127.0.0.1 here), clients are told apart by X-Forwarded-For.
            a = burst(8, {"X-Forwarded-For": "203.0.113.1"})
            self.assertEqual([st for st, _ in a[:5]], [200] * 5)
            self.assertEqual(a[-1][0], 429)
            self.assertGreaterEqual(int(a[-1][1]), 1)
            b = burst(3, {"X-Forwarded-For": "203.0.113.1, 203.0.113.2"})
            self.assertEqual([st for st, _ in b], [200] * 3)  # another client
            # Probes are never limited.
            self.assertEqual(s.request("GET", "/livez", headers={"X-Forwarded-For": "203.0.113.1"})[0],
                             200)
            time.sleep(1.1)
            self.assertEqual(burst(1, {"X-Forwarded-For": "203.0.113.1"})[0][0], 200)
            metrics = s.request("GET", "/metrics", headers={"X-Forwarded-For": "198.51.100.9"})[2]
            self.assertIn(b"shiptwin_rate_limited_total", metrics)
        with Server("--no-demo", "--rate-limit-rps", "5") as s:
            # No trusted proxy: a forged X-Forwarded-For does not buy a new bucket.
            got = []
            for i in range(8):
                got.append(s.request("GET", "/api/v1/twins",
                                     headers={"X-Forwarded-For": f"198.51.100.{i}"})[0])
            self.assertEqual(got[:5], [200] * 5)
            self.assertIn(429, got[5:])


class Limits(unittest.TestCase):
    def test_limits_answer_429_with_a_reason(self):
        with Server("--no-demo", "--max-twins", "3", "--max-sim-load", "400",
                    "--max-subscribers-per-twin", "2") as s:
            a = s.create({"seed": 1})["id"]  # 50 ticks/s
            st, _, p = s.json("POST", "/api/v1/twins", {"time_scale": 8, "control_hz": 50})
            self.assertEqual(st, 429)  # 50 + 400 > 400
            self.assertIn("--max-sim-load", p["detail"])
            self.assertEqual(p["errors"][0]["pointer"], "/time_scale")
            st, _, p = s.json("PATCH", f"/api/v1/twins/{a}", {"time_scale": 9},
                              headers={"Content-Type": "application/merge-patch+json"})
            self.assertEqual(st, 429)
            self.assertEqual(s.json("GET", f"/api/v1/twins/{a}")[2]["config"]["time_scale"], 1)
            s.create({"seed": 2})
            s.create({"seed": 3})
            st, _, p = s.json("POST", "/api/v1/twins", {"seed": 4})
            self.assertEqual(st, 429)
            self.assertIn("--max-twins", p["detail"])
            self.assertIn("shiptwin_sim_load 150", s.request("GET", "/metrics")[2].decode())

            async def subscribers():
                url = f"{s.ws_base}/api/v1/twins/{a}/stream"
                async with connect(url) as w1, connect(url) as w2:
                    await recv_json(w1)
                    await recv_json(w2)
                    try:
                        async with connect(url):
                            return None
                    except websockets.exceptions.InvalidStatusCode as e:
                        return e.status_code
            self.assertEqual(run(subscribers()), 429)

            async def fleet():
                async with connect(f"{s.ws_base}/api/v1/stream") as f1, \
                        connect(f"{s.ws_base}/api/v1/stream") as f2, \
                        connect(f"{s.ws_base}/api/v1/stream") as f3:
                    for f in (f1, f2, f3):
                        await recv_json(f)
                    await f1.send(json.dumps({"op": "subscribe", "twins": [a]}))
                    await f2.send(json.dumps({"op": "subscribe", "twins": [a]}))
                    await asyncio.sleep(0.2)
                    await f3.send(json.dumps({"op": "subscribe", "twins": [a]}))
                    while True:
                        m = await recv_json(f3)
                        if m["type"] == "error":
                            return m["problem"]
            problem = run(fleet())
            self.assertEqual(problem["status"], 429)
            self.assertEqual(problem["errors"][-1]["pointer"], "/twins/0")


if __name__ == "__main__":
    main()
