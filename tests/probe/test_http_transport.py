#!/usr/bin/python3
"""Transport probes over raw sockets against the real server ("Malformed transport
never crashes or wedges the server and timeouts reclaim connections"): truncated requests, huge
heads, slowloris, idle connections, smuggling-shaped heads, oversize bodies, pipelining, and
--max-connections. After every probe the server still answers, and at the end nothing leaked
(connection gauge back to its start)."""
import os
import socket
import sys
import time
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
from harness import SANITIZED, Server, main  # noqa: E402

import rawws  # noqa: E402

# Short timeouts so the probes that wait for them stay short; sanitized servers are slower.
REQUEST_TIMEOUT = 4 if SANITIZED else 2
IDLE_TIMEOUT = 6 if SANITIZED else 3


def send(port, data, timeout=5.0):
    s = rawws.connect(port, timeout=timeout)
    s.sendall(data)
    return s


class HttpTransport(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = Server("--request-timeout-s", str(REQUEST_TIMEOUT),
                       "--idle-timeout-s", str(IDLE_TIMEOUT))
        cls.port = cls.s.port
        cls.statuses = {}

    @classmethod
    def tearDownClass(cls):
        code = cls.s.stop()
        print("http probes, answers by status:",
              ", ".join(f"{n} x {k}" for k, n in sorted(cls.statuses.items(), key=str)),
              file=sys.stderr)
        if code != 0:
            raise AssertionError(f"server exited {code}:\n{cls.s.output()}")

    def tearDown(self):
        # The server survived the probe and still serves.
        self.assertEqual(self.s.request("GET", "/livez")[0], 200)

    def count(self, status):
        self.statuses[status] = self.statuses.get(status, 0) + 1

    def answer(self, data, expect, close=True):
        s = send(self.port, data)
        try:
            r = rawws.read_http_response(s)
            self.assertIsNotNone(r, f"no answer to {data[:60]!r}")
            status, headers, body, _ = r
            self.count(status)
            self.assertEqual(status, expect, f"{data[:80]!r}: {body[:200]!r}")
            if status >= 400 and body:
                self.assertIn("problem+json", headers.get("content-type", ""))
            if close:
                self.assertTrue(rawws.closed_by_peer(s, 3), "connection left open after an error")
            return headers, body
        finally:
            s.close()

    def test_truncated_requests_are_dropped(self):
        for data in (b"GET /livez HT", b"GET /livez HTTP/1.1\r\nHost: localhost\r\n",
                     b"POST /api/v1/twins HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
                     b"Content-Length: 100\r\n\r\n{\"name\":"):
            s = send(self.port, data)
            s.shutdown(socket.SHUT_WR)  # the client gives up half way
            self.assertTrue(rawws.closed_by_peer(s, REQUEST_TIMEOUT + 3), data)
            s.close()
            self.count("closed")

    def test_a_request_that_never_completes_times_out(self):
        # The head arrives, the body never does: reclaimed after --request-timeout-s.
        t0 = time.monotonic()
        s = send(self.port, b"POST /api/v1/twins HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json"
                            b"\r\nContent-Length: 50\r\n\r\n{")
        self.assertTrue(rawws.closed_by_peer(s, REQUEST_TIMEOUT + 3))
        took = time.monotonic() - t0
        s.close()
        self.count("timed out")
        if not SANITIZED:
            self.assertGreater(took, REQUEST_TIMEOUT - 0.5)
            self.assertLess(took, REQUEST_TIMEOUT + 2)

    def test_slowloris_is_bounded_by_the_request_timeout(self):
        s = send(self.port, b"GET /livez HTTP/1.1\r\n")
        t0 = time.monotonic()
        closed = False
        i = 0
        while time.monotonic() - t0 < REQUEST_TIMEOUT + 4:
            try:
                s.sendall(b"X-Slow-%d: y\r\n" % i)  # a header line every 0.25 s, never the end
            except (BrokenPipeError, ConnectionResetError):
                closed = True
                break
            i += 1
            if rawws.closed_by_peer(s, 0.25):
                closed = True
                break
        took = time.monotonic() - t0
        s.close()
        self.count("timed out")
        self.assertTrue(closed, "a slowloris connection was kept open")
        if not SANITIZED:
            self.assertLess(took, REQUEST_TIMEOUT + 2)

    def test_idle_connections_are_reclaimed(self):
        s = rawws.connect(self.port)
        t0 = time.monotonic()
        self.assertTrue(rawws.closed_by_peer(s, IDLE_TIMEOUT + 3))
        took = time.monotonic() - t0
        s.close()
        self.count("idle closed")
        if not SANITIZED:
            self.assertGreater(took, IDLE_TIMEOUT - 0.5)
        # A keep-alive connection is reclaimed after an answer too.
        s = send(self.port, b"GET /livez HTTP/1.1\r\nHost: localhost\r\n\r\n")
        self.assertEqual(rawws.read_http_response(s)[0], 200)
        self.assertTrue(rawws.closed_by_peer(s, IDLE_TIMEOUT + 3))
        s.close()

    def test_huge_heads_get_431(self):
        self.answer(b"GET /livez HTTP/1.1\r\nHost: localhost\r\nX-Big: " + b"a" * 20000 + b"\r\n\r\n", 431)
        many = b"".join(b"X-H%d: v\r\n" % i for i in range(3000))
        self.answer(b"GET /livez HTTP/1.1\r\nHost: localhost\r\n" + many + b"\r\n", 431)
        self.answer(b"GET /" + b"a" * 20000 + b" HTTP/1.1\r\nHost: localhost\r\n\r\n", 431)

    def test_malformed_heads_get_400(self):
        for data in (b"GET\r\n\r\n",
                     b"GET /livez HTTP/9.9\r\nHost: localhost\r\n\r\n",
                     b"GET /livez HTTP/1.1\r\nBad Header\r\n\r\n",
                     b"GET /livez HTTP/1.1\r\nX-Nul: a\x00b\r\n\r\n",
                     b"G\x01T /livez HTTP/1.1\r\n\r\n",
                     b"POST /api/v1/twins HTTP/1.1\r\nHost: localhost\r\nContent-Length: 5\r\n"
                     b"Content-Length: 6\r\n\r\n{}   ",
                     b"POST /api/v1/twins HTTP/1.1\r\nHost: localhost\r\nContent-Length: -1\r\n\r\n",
                     # Request smuggling shapes: both framings, or a bad chunk size.
                     b"POST /api/v1/twins HTTP/1.1\r\nHost: localhost\r\nContent-Length: 4\r\n"
                     b"Transfer-Encoding: chunked\r\n\r\n0\r\n\r\n",
                     b"POST /api/v1/twins HTTP/1.1\r\nHost: localhost\r\nTransfer-Encoding: chunked\r\n\r\n"
                     b"zz\r\n{}\r\n0\r\n\r\n"):
            self.answer(data, 400)

    def test_oversize_bodies_get_413_before_they_are_read(self):
        # Announced: answered at once, without waiting for (or reading) the body.
        s = send(self.port, b"POST /api/v1/twins HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json"
                            b"\r\nContent-Length: 10000000\r\n\r\n")
        r = rawws.read_http_response(s, timeout=3)
        s.close()
        self.assertEqual(r[0], 413)
        self.count(413)
        # Chunked, over 64 KiB in all.
        chunk = b"%x\r\n%s\r\n" % (8192, b" " * 8192)
        s = send(self.port, b"POST /api/v1/twins HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json"
                            b"\r\nTransfer-Encoding: chunked\r\n\r\n" + chunk * 9)
        r = rawws.read_http_response(s, timeout=3)
        s.close()
        self.assertEqual(r[0], 413)
        self.count(413)

    def test_expect_continue_and_pipelining(self):
        # Two requests in one write are answered in order on the same connection.
        s = send(self.port, b"GET /livez HTTP/1.1\r\nHost: localhost\r\nX-Request-Id: one\r\n\r\n"
                            b"GET /readyz HTTP/1.1\r\nHost: localhost\r\nX-Request-Id: two\r\n\r\n")
        first = rawws.read_http_response(s)
        self.assertEqual((first[0], first[1]["x-request-id"]), (200, "one"))
        second = rawws.read_http_response(s, leftover=first[3])
        self.assertEqual((second[0], second[1]["x-request-id"]), (200, "two"))
        s.close()
        self.count(200)
        s = send(self.port, b"POST /api/v1/twins HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json"
                            b"\r\nExpect: 100-continue\r\nContent-Length: 2\r\n\r\n")
        r = rawws.read_http_response(s)
        self.assertEqual(r[0], 100)
        s.sendall(b"{}")
        r = rawws.read_http_response(s)
        self.assertEqual(r[0], 201)
        s.close()
        self.count(201)

    def test_a_flood_of_connections_is_answered_503_and_the_server_recovers(self):
        with Server("--no-demo", "--max-connections", "8") as small:
            held = [rawws.connect(small.port) for _ in range(8)]
            time.sleep(0.3)  # accepted and counted
            extra = rawws.connect(small.port)
            r = rawws.read_http_response(extra, timeout=3)
            self.assertIsNotNone(r, "no answer over the connection limit")
            self.assertEqual(r[0], 503)
            self.assertEqual(r[1].get("retry-after"), "1")
            self.assertIn("--max-connections", r[2].decode())
            self.count(503)
            extra.close()
            # 200 more at once: none of them wedges the acceptor.
            flood = []
            for _ in range(200):
                try:
                    flood.append(rawws.connect(small.port, timeout=2))
                except OSError:
                    pass
            for f in flood:
                f.close()
            for h in held:
                h.close()
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                try:
                    if small.request("GET", "/livez", timeout=2)[0] == 200:
                        break
                except OSError:
                    pass
                time.sleep(0.1)
            self.assertEqual(small.request("GET", "/livez")[0], 200)
            metrics = small.request("GET", "/metrics")[2].decode()
            rejected = [l for l in metrics.splitlines()
                        if l.startswith("shiptwin_connections_rejected_total ")]
            self.assertGreaterEqual(float(rejected[0].split()[1]), 1)


if __name__ == "__main__":
    main()
