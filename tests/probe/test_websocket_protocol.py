#!/usr/bin/python3
"""RFC 6455 probes over raw sockets against the real server (docs/api.md "WebSocket", close codes): each protocol violation
a client can commit gets the close code the RFC asks for —

  unmasked client frame, RSV bits set, unknown opcode, fragmented or oversized control frame,
  a continuation without a start, a new message inside a fragmented one, invalid close codes
  (0, 999, 1004, 1005, 1006, 1015, 1016, 2999) or a 1-byte close payload -> 1002 (protocol error)
  invalid UTF-8 in a text message                                    -> 1007 (invalid payload)
  invalid UTF-8 in a close reason                                    -> 1002 (Beast's choice; the
      RFC only says "fail the connection", and Autobahn's case 7.5.1 accepts 1002 or 1007)
  a message over the limit (16 KiB)                                  -> 1009 (message too big)

— and a valid close is answered in kind, handshakes that are not WebSocket ones are refused with
an HTTP answer, an Origin not on the allow-list gets 403, and after every probe the server still
streams to a well-behaved client."""
import asyncio
import json
import os
import sys
import time
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
from harness import Server, connect, main, recv_json, run  # noqa: E402

import rawws  # noqa: E402
from rawws import frame, close_payload  # noqa: E402

TEXT, BINARY, CLOSE, PING, PONG, CONT = 0x1, 0x2, 0x8, 0x9, 0xA, 0x0


class WebSocketProtocol(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = Server("--no-demo")
        cls.port = cls.s.port
        cls.tid = cls.s.create({"seed": 4, "telemetry_hz": 10})["id"]
        cls.codes = {}

    @classmethod
    def tearDownClass(cls):
        code = cls.s.stop()
        print("websocket probes, close codes:",
              ", ".join(f"{n} x {k}" for k, n in sorted(cls.codes.items(), key=str)),
              file=sys.stderr)
        if code != 0:
            raise AssertionError(f"server exited {code}:\n{cls.s.output()}")

    def tearDown(self):
        # A well-behaved client still gets its hello and frames.
        async def ok():
            async with connect(f"{self.s.ws_base}/api/v1/twins/{self.tid}/stream") as ws:
                hello = await recv_json(ws)
                frame_ = await recv_json(ws)
                return hello["type"], frame_["type"]
        self.assertEqual(run(ok(), 20), ("hello", "telemetry"))

    def open(self):
        sock, status, _, rest = rawws.upgrade(self.port, f"/api/v1/twins/{self.tid}/stream")
        self.assertEqual(status, 101)
        return sock, rawws.FrameReader(sock, rest)

    def violation(self, data, expect, label):
        sock, reader = self.open()
        try:
            reader.next()  # hello
            sock.sendall(data)
            code = reader.close_code(timeout=5)
        finally:
            sock.close()
        self.codes[expect] = self.codes.get(expect, 0) + 1
        self.assertEqual(code, expect, label)

    def test_unmasked_client_frame(self):
        self.violation(frame(TEXT, b'{"op":"ping"}', mask=False), 1002, "unmasked")

    def test_rsv_bits(self):
        for rsv in (1, 2, 4, 7):
            self.violation(frame(TEXT, b'{"op":"ping"}', rsv=rsv), 1002, f"rsv {rsv}")

    def test_unknown_opcodes(self):
        for op in (0x3, 0x7, 0xB, 0xF):
            self.violation(frame(op, b"x"), 1002, f"opcode {op:#x}")

    def test_fragmented_control_frame(self):
        self.violation(frame(PING, b"abc", fin=False), 1002, "fragmented ping")
        self.violation(frame(CLOSE, close_payload(1000), fin=False), 1002, "fragmented close")

    def test_oversized_control_frame(self):
        self.violation(frame(PING, b"p" * 126), 1002, "ping of 126 bytes")
        self.violation(frame(CLOSE, close_payload(1000, b"r" * 124)), 1002, "close of 126 bytes")

    def test_continuation_without_start_and_interleaved_messages(self):
        self.violation(frame(CONT, b"orphan"), 1002, "continuation first")
        self.violation(frame(TEXT, b'{"op":', fin=False) + frame(TEXT, b'"ping"}'), 1002,
                       "a new text frame inside a fragmented message")

    def test_invalid_close_codes(self):
        for code in (0, 999, 1004, 1005, 1006, 1015, 1016, 2999):
            self.violation(frame(CLOSE, close_payload(code)), 1002, f"close code {code}")
        # 3000-4999 are for libraries and applications: a valid close, answered in kind.
        sock, reader = self.open()
        reader.next()
        sock.sendall(frame(CLOSE, close_payload(4000)))
        self.assertEqual(reader.close_code(), 4000)
        sock.close()
        self.violation(frame(CLOSE, b"\x03"), 1002, "1-byte close payload")

    def test_invalid_utf8(self):
        for bad in (b'{"op":"\xff"}', b'{"op":"\xc0\xaf"}', b'{"op":"\xed\xa0\x80"}',
                    b'{"op":"\xf4\x90\x80\x80"}', b'{"op":"\xe2\x82'):
            self.violation(frame(TEXT, bad), 1007, f"text {bad!r}")
        # Split across fragments: the sequence is broken at the end of the message.
        self.violation(frame(TEXT, b'{"op":"\xe2', fin=False) + frame(CONT, b'x"}'), 1007,
                       "invalid UTF-8 across fragments")
        self.violation(frame(CLOSE, close_payload(1000, b"\xff\xfe")), 1002, "close reason")

    def test_message_over_the_limit(self):
        self.violation(frame(TEXT, b'{"op":"ping","pad":"' + b"x" * 17000 + b'"}'), 1009,
                       "17 KB text")
        # Fragments that add up to too much.
        parts = frame(TEXT, b"x" * 9000, fin=False) + frame(CONT, b"x" * 9000)
        self.violation(parts, 1009, "two fragments of 9000")
        # A header announcing 2^40 bytes: refused without waiting for them.
        self.violation(frame(BINARY, b"", length_override=2 ** 40)[:14], 1009, "announced 2^40")

    def test_valid_close_is_answered_and_bad_json_is_an_error_not_a_close(self):
        sock, reader = self.open()
        reader.next()
        sock.sendall(frame(TEXT, b"not json"))
        # An error message naming the problem; the stream stays open.
        while True:
            _, op, payload = reader.next()
            if op == TEXT and b'"error"' in payload:
                self.assertEqual(json.loads(payload)["problem"]["status"], 400)
                break
        sock.sendall(frame(PING, b"hi"))
        while True:
            _, op, payload = reader.next()
            if op == PONG:
                self.assertEqual(payload, b"hi")
                break
        sock.sendall(frame(CLOSE, close_payload(1000, b"bye")))
        self.assertEqual(reader.close_code(), 1000)
        self.assertTrue(rawws.closed_by_peer(sock, 3))
        sock.close()
        self.codes[1000] = self.codes.get(1000, 0) + 1

    def test_handshakes_that_are_not_websocket_ones(self):
        p = f"/api/v1/twins/{self.tid}/stream"
        s, status, headers, _ = rawws.upgrade(self.port, p, "Origin: https://evil.example\r\n")
        s.close()
        self.assertEqual(status, 403)
        s, status, _, _ = rawws.upgrade(self.port, p, "Origin: http://localhost:5173\r\n")
        s.close()
        self.assertEqual(status, 101)  # localhost is allowed by default
        s, status, _, _ = rawws.upgrade(self.port, "/api/v1/twins/nope/stream")
        s.close()
        self.assertEqual(status, 404)
        s, status, _, _ = rawws.upgrade(self.port, p + "?hz=500")
        s.close()
        self.assertEqual(status, 422)
        # Wrong version: Beast answers 426 with the version it speaks.
        sock = rawws.connect(self.port)
        sock.sendall((f"GET {p} HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 8\r\n"
                      "\r\n").encode())
        r = rawws.read_http_response(sock)
        sock.close()
        self.assertIn(r[0], (400, 426))
        # No key.
        sock = rawws.connect(self.port)
        sock.sendall((f"GET {p} HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                      "Sec-WebSocket-Version: 13\r\n\r\n").encode())
        r = rawws.read_http_response(sock)
        sock.close()
        self.assertEqual(r[0], 400)

    def test_a_message_flood_is_throttled(self):
        sock, reader = self.open()
        reader.next()
        sock.sendall(b"".join(frame(TEXT, b'{"op":"ping"}') for _ in range(300)))
        pongs, throttled = 0, False
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and not throttled:
            _, op, payload = reader.next()
            if op == TEXT and b'"pong"' in payload:
                pongs += 1
            if op == TEXT and b'"error"' in payload:
                throttled = json.loads(payload)["problem"]["status"] == 429
        sock.close()
        self.assertTrue(throttled)
        self.assertLess(pongs, 300)


if __name__ == "__main__":
    main()
