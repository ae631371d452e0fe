#!/usr/bin/python3
"""Error mapping: every non-2xx answer is one shiptwin.ApiError with the problem's status, title,
detail, type, every field pointer and detail, errors_omitted and Retry-After — first from a fake
server on loopback answering crafted problems (and a non-JSON error page), then from the real
server (422 pointers, 404, 409, 401/403 with keys, a refused stream upgrade)."""
import json
import threading
import unittest
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from clienttest import Server, main, shiptwin

PROBLEM_422 = {"type": "about:blank", "title": "Unprocessable Content", "status": 422,
               "detail": "3 fields are invalid (2 more errors not listed)",
               "errors": [{"pointer": "/sea/sea_state", "detail": "must be in [0, 6]"},
                          {"pointer": "/query/limit", "detail": "must be in [1, 500]"},
                          {"pointer": "/items/3/t_s", "detail": "required"}],
               "errors_omitted": 2}
PROBLEM_429 = {"type": "about:blank", "title": "Too Many Requests", "status": 429,
               "detail": "too many forecasts in flight"}


class Fake(BaseHTTPRequestHandler):
    def log_message(self, *a):
        pass

    def _send(self, status, body, ctype, headers=()):
        data = body.encode()
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(data)))
        for k, v in headers:
            self.send_header(k, v)
        self.end_headers()
        self.wfile.write(data)

    def do_GET(self):
        if self.path.startswith("/api/v1/twins/x/telemetry"):
            self._send(422, json.dumps(PROBLEM_422), "application/problem+json")
        elif self.path == "/api/v1/twins/x":
            self._send(404, json.dumps({"type": "about:blank", "title": "Not Found", "status": 404,
                                        "detail": "no twin x"}), "application/problem+json")
        elif self.path == "/api/v1/version":
            self._send(502, "<html>Bad Gateway</html>", "text/html")
        else:
            self._send(200, "{}", "application/json")

    posts = 0

    def do_POST(self):
        self.rfile.read(int(self.headers.get("Content-Length", 0)))
        if self.path == "/api/v1/twins/busy/forecast":  # 429 twice (Retry-After: 0), then 200
            Fake.posts += 1
            if Fake.posts <= 2:
                self._send(429, json.dumps(PROBLEM_429), "application/problem+json",
                           [("Retry-After", "0")])
            else:
                self._send(200, json.dumps({"twin": "busy", "horizon_s": 60}), "application/json")
            return
        self._send(429, json.dumps(PROBLEM_429), "application/problem+json",
                   [("Retry-After", "1")])


class FakeServerMapping(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Fake)
        threading.Thread(target=cls.httpd.serve_forever, daemon=True).start()
        cls.client = shiptwin.Client(f"http://127.0.0.1:{cls.httpd.server_address[1]}", timeout=5)

    @classmethod
    def tearDownClass(cls):
        cls.httpd.shutdown()
        cls.httpd.server_close()

    def test_every_field_pointer(self):
        with self.assertRaises(shiptwin.ApiError) as cm:
            self.client.twin("x").telemetry(limit=9999)
        e = cm.exception
        self.assertEqual((e.status, e.title, e.type), (422, "Unprocessable Content", "about:blank"))
        self.assertEqual(e.detail, PROBLEM_422["detail"])
        self.assertEqual(e.pointers, ["/sea/sea_state", "/query/limit", "/items/3/t_s"])
        self.assertEqual([f.detail for f in e.errors], ["must be in [0, 6]", "must be in [1, 500]",
                                                        "required"])
        self.assertEqual(e.errors_omitted, 2)
        self.assertIsNone(e.retry_after)
        self.assertEqual(e.body, PROBLEM_422)
        self.assertEqual(e.method, "GET")
        self.assertIn("/query/limit: must be in [1, 500]", str(e))

    def test_retry_after(self):
        with self.assertRaises(shiptwin.ApiError) as cm:
            self.client.twin("x").forecast(60)
        e = cm.exception
        self.assertEqual((e.status, e.detail, e.retry_after, e.errors), (429, PROBLEM_429["detail"],
                                                                          1.0, []))

    def test_retries_wait_retry_after(self):
        Fake.posts = 0
        with self.assertRaises(shiptwin.ApiError) as cm:  # the default: no retry
            self.client.twin("busy").forecast(60)
        self.assertEqual((cm.exception.status, Fake.posts), (429, 1))
        Fake.posts = 0
        retrying = shiptwin.Client(self.client.base_url, retries=2, timeout=5)
        self.assertEqual(retrying.twin("busy").forecast(60).twin, "busy")
        self.assertEqual(Fake.posts, 3)
        Fake.posts = 0
        with self.assertRaises(shiptwin.ApiError):
            shiptwin.Client(self.client.base_url, retries=1, timeout=5).twin("busy").forecast(60)
        self.assertEqual(Fake.posts, 2)
        with self.assertRaises(shiptwin.ApiError):  # a 404 is never retried
            retrying.get_twin("x")

    def test_not_found_is_the_same_type(self):
        with self.assertRaises(shiptwin.ApiError) as cm:
            self.client.get_twin("x")
        self.assertEqual((cm.exception.status, cm.exception.detail), (404, "no twin x"))
        self.assertFalse(self.client.twin("x").exists())

    def test_non_problem_body(self):
        with self.assertRaises(shiptwin.ApiError) as cm:
            self.client.version()
        e = cm.exception
        self.assertEqual((e.status, e.title), (502, "Bad Gateway"))
        self.assertIn("Bad Gateway", e.detail)
        self.assertEqual(e.errors, [])


class LiveServerMapping(unittest.TestCase):
    def test_problems_of_the_real_server(self):
        with Server("--no-demo") as s:
            c = shiptwin.Client(s.base)
            with self.assertRaises(shiptwin.ApiError) as cm:
                c.create_twin(sea={"sea_state": 9, "encounter_angle_deg": 400}, speed_mps=-3)
            e = cm.exception
            self.assertEqual(e.status, 422)
            self.assertEqual(sorted(e.pointers),
                             ["/sea/encounter_angle_deg", "/sea/sea_state", "/speed_mps"])
            self.assertTrue(all(f.detail for f in e.errors))
            with self.assertRaises(shiptwin.ApiError) as cm:
                c.twin("nope").get()
            self.assertEqual(cm.exception.status, 404)
            t = c.put_twin("e1", seed=1)
            self.assertEqual(c.put_twin("e1", seed=1).id, "e1")  # same configuration: 200
            with self.assertRaises(shiptwin.ApiError) as cm:
                c.put_twin("e1", seed=2)
            self.assertEqual(cm.exception.status, 409)
            with self.assertRaises(shiptwin.ApiError) as cm:
                t.telemetry(limit=0)
            self.assertEqual(cm.exception.pointers, ["/query/limit"])
            with self.assertRaises(shiptwin.ApiError) as cm:
                t.send_measurements([{"t_s": 1}])  # not a measured twin
            self.assertEqual(cm.exception.status, 409)
            with self.assertRaises(shiptwin.ApiError) as cm:
                next(iter(c.twin("nope").stream(reconnect=False)))
            self.assertEqual(cm.exception.status, 404)

    def test_keys(self):
        write, read = "w" * 24, "r" * 24
        with Server("--no-demo", env={"SHIPTWIN_API_KEY": write, "SHIPTWIN_READ_KEY": read}) as s:
            with self.assertRaises(shiptwin.ApiError) as cm:
                shiptwin.Client(s.base).list_twins()
            self.assertEqual(cm.exception.status, 401)
            reader = shiptwin.Client(s.base, read_key=read)
            self.assertEqual(reader.list_twins(), [])
            with self.assertRaises(shiptwin.ApiError) as cm:
                reader.create_twin()
            self.assertEqual(cm.exception.status, 403)
            both = shiptwin.Client(s.base, api_key=write, read_key=read)
            t = both.create_twin(id="k1")
            with t.stream(types={"telemetry"}) as frames:
                self.assertEqual(frames.next_message(timeout=10)["twin"], "k1")
            with self.assertRaises(shiptwin.ApiError) as cm:
                next(iter(shiptwin.Client(s.base).twin("k1").stream(reconnect=False)))
            self.assertEqual(cm.exception.status, 401)
            t.delete()


if __name__ == "__main__":
    main()
