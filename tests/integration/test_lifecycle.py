#!/usr/bin/python3
"""The server process: start-up banner (secrets redacted), the demo twin, SHIPTWIN_* environment,
JSON logs with request ids, --probe/--version/bad flags, and SIGTERM as the contract says
(/readyz 503 at once, serving through --drain-delay-s, WebSockets closed with 1001, exit 0 within
--shutdown-timeout-s, also with a client that stopped reading)."""
import asyncio
import base64
import json
import os
import resource
import signal
import socket
import subprocess
import threading
import time
import unittest

import websockets

from harness import BIN, Server, connect, main, recv_json, run


class Lifecycle(unittest.TestCase):
    def test_banner_demo_twin_and_redaction(self):
        api_key, read_key = "hunter2-secret-0123456789", "r3ad-secret-0123456789"
        with Server("--api-key", api_key, "--read-key", read_key) as s:
            out = "\n".join(s.stdout_lines)
            self.assertIn("effective configuration", out)
            for flag in ("--host", "--port", "--sim-threads", "--history-s", "--api-key",
                         "--state-dir", "--log-format", "--max-connections", "--max-sim-load"):
                self.assertIn(flag, out)
            self.assertRegex(s.stdout_lines[-1], r"^listening http://127\.0\.0\.1:\d+$")
            self.assertEqual(s.request("GET", "/api/v1/twins/demo")[0], 401)
            auth = {"Authorization": "Bearer " + read_key}
            v = s.json("GET", "/api/v1/twins/demo", headers=auth, expect=200)[2]
            self.assertEqual(v["config"]["sea"]["sea_state"], 5)
            self.assertEqual(v["config"]["sea"]["encounter_angle_deg"], 135)
            self.assertEqual(v["config"]["controller"]["mode"], "vsc")
            t0 = v["t_s"]
            time.sleep(0.5)
            self.assertGreater(s.json("GET", "/api/v1/twins/demo", headers=auth)[2]["t_s"], t0)
            # Every flag is enforced now: no "not enforced" warning, and the keys are on.
            self.assertFalse(any("not enforced" in l for l in s.stderr_lines))
            self.assertTrue(any("keys=required" in l for l in s.stderr_lines))
            # A key in a query string is not logged either.
            s.request("GET", f"/api/v1/twins/demo/stream?access_token={read_key}")
            time.sleep(0.1)
        everything = "\n".join(s.stdout_lines + s.stderr_lines)
        self.assertNotIn("hunter2-secret", everything)
        self.assertNotIn("r3ad-secret", everything)
        self.assertIn("access_token=REDACTED", everything)

    def test_environment_and_json_logs(self):
        env = {"SHIPTWIN_NO_DEMO": "1", "SHIPTWIN_LOG_FORMAT": "json", "SHIPTWIN_HISTORY_S": "7"}
        with Server(env=env) as s:
            self.assertEqual(s.request("GET", "/api/v1/twins/demo")[0], 404)
            self.assertIn("--history-s           7", "\n".join(s.stdout_lines))
            s.request("GET", "/api/v1/twins", headers={"X-Request-Id": "json-log-1"})
            time.sleep(0.1)
            records = [json.loads(l) for l in s.stderr_lines if l.startswith("{")]
            self.assertTrue(records)
            req = [r for r in records if r.get("request_id") == "json-log-1"]
            self.assertEqual(len(req), 1)
            self.assertEqual(req[0]["status"], 200)
            self.assertEqual(req[0]["route"], "/api/v1/twins")
        # The flag beats the environment.
        with Server("--history-s", "9", env={"SHIPTWIN_HISTORY_S": "7", "SHIPTWIN_NO_DEMO": "1"}) as s:
            self.assertIn("--history-s           9", "\n".join(s.stdout_lines))

    def test_probe_version_and_bad_flags(self):
        with Server("--no-demo") as s:
            ok = subprocess.run([BIN, "--probe", f"{s.base}/livez"], timeout=10)
            self.assertEqual(ok.returncode, 0)
            missing = subprocess.run([BIN, "--probe", f"{s.base}/nope"], timeout=10,
                                     capture_output=True)
            self.assertEqual(missing.returncode, 1)
            port = s.port
        closed = subprocess.run([BIN, "--probe", f"http://127.0.0.1:{port}/livez"], timeout=10,
                                capture_output=True)
        self.assertEqual(closed.returncode, 1)
        v = subprocess.run([BIN, "--version"], timeout=10, capture_output=True, text=True)
        self.assertEqual(v.returncode, 0)
        self.assertIn("version", json.loads(v.stdout))
        bad = subprocess.run([BIN, "--port", "99999"], timeout=10, capture_output=True, text=True)
        self.assertEqual(bad.returncode, 2)
        self.assertIn("--port", bad.stderr)

    def test_sigterm_drains_closes_1001_and_exits_0(self):
        s = Server("--no-demo", "--drain-delay-s", "1.5", "--shutdown-timeout-s", "6")
        tid = s.create({"seed": 1})["id"]
        result = {}

        async def watch():
            async with connect(f"{s.ws_base}/api/v1/twins/{tid}/stream") as ws:
                await recv_json(ws)
                result["opened"] = time.monotonic()
                try:
                    while True:
                        await asyncio.wait_for(ws.recv(), 10)
                except websockets.exceptions.ConnectionClosed as e:
                    result["code"] = e.code
                    result["closed"] = time.monotonic()

        t = threading.Thread(target=lambda: run(watch(), 20))
        t.start()
        while "opened" not in result:
            time.sleep(0.05)
        sent = time.monotonic()
        s.proc.send_signal(signal.SIGTERM)
        time.sleep(0.3)
        st, hdrs, _ = s.request("GET", "/readyz")
        self.assertEqual(st, 503)
        self.assertTrue(hdrs["content-type"].startswith("application/problem+json"))
        # Still serving during the drain delay.
        self.assertEqual(s.request("GET", f"/api/v1/twins/{tid}")[0], 200)
        self.assertEqual(s.request("GET", "/livez")[0], 200)
        s.proc.wait(10)
        exited = time.monotonic()
        t.join(10)
        self.assertEqual(s.proc.returncode, 0, s.output())
        self.assertEqual(result.get("code"), 1001)
        self.assertGreaterEqual(result["closed"] - sent, 1.4)  # not before the drain delay
        self.assertLess(exited - sent, 6.5)
        with self.assertRaises(OSError):
            s.request("GET", "/livez", timeout=2)

    def test_sigterm_with_a_stalled_client_still_exits_in_time(self):
        s = Server("--no-demo", "--shutdown-timeout-s", "4")
        tid = s.create({"seed": 2, "telemetry_hz": 50})["id"]
        sock = socket.create_connection(("127.0.0.1", s.port))
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        key = base64.b64encode(os.urandom(16)).decode()
        sock.sendall((f"GET /api/v1/twins/{tid}/stream HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\n"
                      f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                      "Sec-WebSocket-Version: 13\r\n\r\n").encode())
        # An idle keep-alive HTTP connection too.
        idle = socket.create_connection(("127.0.0.1", s.port))
        time.sleep(2.0)
        sent = time.monotonic()
        s.proc.send_signal(signal.SIGTERM)
        s.proc.wait(10)
        self.assertEqual(s.proc.returncode, 0, s.output())
        self.assertLess(time.monotonic() - sent, 4.5)
        sock.close()
        idle.close()


    def test_sigterm_during_a_long_forecast_exits_within_the_timeout(self):
        # A budget large enough to admit a 3600 s CVODE forecast (~20 s of CPU): the point is a
        # forecast still running at SIGTERM.
        s = Server("--no-demo", "--shutdown-timeout-s", "2", "--forecast-cpu-budget-s", "1000",
                   "--max-forecast-cpu-s", "1000")
        tid = s.create({"seed": 3, "integrator": "cvode"})["id"]
        answer = {}

        def forecast():
            try:
                answer["status"] = s.request("POST", f"/api/v1/twins/{tid}/forecast",
                                             json.dumps({"horizon_s": 3600}),
                                             {"Content-Type": "application/json"}, timeout=30)[0]
            except OSError as e:
                answer["error"] = str(e)

        t = threading.Thread(target=forecast)
        t.start()
        time.sleep(0.5)
        self.assertTrue(t.is_alive(), "the forecast finished too fast to test this")
        sent = time.monotonic()
        s.proc.send_signal(signal.SIGTERM)
        s.proc.wait(10)
        self.assertEqual(s.proc.returncode, 0, s.output())
        self.assertLess(time.monotonic() - sent, 2.6)
        t.join(10)

    def test_out_of_descriptors_is_survived(self):
        limit = lambda: resource.setrlimit(resource.RLIMIT_NOFILE, (48, 48))
        with Server("--no-demo", "--sim-threads", "1", preexec_fn=limit) as s:
            socks = []
            for _ in range(80):
                try:
                    socks.append(socket.create_connection(("127.0.0.1", s.port), timeout=2))
                except OSError:
                    break
            time.sleep(0.5)
            self.assertTrue(any("accept failed" in l for l in s.stderr_lines), "no EMFILE hit")
            for sock in socks:
                sock.close()
            deadline = time.monotonic() + 10
            status = None
            while time.monotonic() < deadline and status != 200:
                try:
                    status = s.request("GET", "/livez", timeout=2)[0]
                except OSError:
                    time.sleep(0.2)
            self.assertEqual(status, 200)

if __name__ == "__main__":
    main()
