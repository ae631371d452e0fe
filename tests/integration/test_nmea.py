#!/usr/bin/python3
"""NMEA 0183 out (docs/api.md "NMEA 0183"), against the real server:

- every sentence shiptwin writes is framed as NMEA 0183 says (checksum computed here, CR LF,
  82 characters) and, for the sentences Debian's python3-nmea2 knows (RMC, GGA, VTG, HDT, ROT,
  RSA, XDR, VHW), parsed by pynmea2 with its checksum check; THS, which pynmea2 does not know,
  is parsed here against its field layout;
- the values agree with the twin's own telemetry (position, heading, speed) and their signs
  follow the conventions when the twin turns to starboard (ROT > 0, RSA > 0, HDT growing);
- GET /api/v1/twins/{id}/nmea: a chunked text/plain stream read with a plain socket, its rate
  (`hz`), its refusals (400/404/422/429 problem+json), keys, the end of the stream when the twin
  is deleted or the server stops, the stall timeout, no request timeout, curl -N;
- --nmea-port: the same sentences over TCP, input ignored, the client limit, the end when the
  twin is deleted, loopback binding with keys.
Every wait is bounded; rates are checked with generous bounds (a loaded 2-core machine)."""
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
import unittest
from functools import reduce

import pynmea2

from harness import SANITIZED, Server, main

KEY = "nmea-api-key-0123456789"
READ_KEY = "nmea-read-key-0123456789"
KNOWN = {"RMC", "GGA", "VTG", "HDT", "ROT", "RSA", "XDR", "VHW"}
SET = ["GPRMC", "GPGGA", "GPVTG", "HEHDT", "HETHS", "TIROT", "IIRSA", "IIXDR", "IIVHW"]


def checksum(between):
    return "%02X" % reduce(lambda a, c: a ^ ord(c), between, 0)


def check_framing(test, line):
    """`line` with its CR LF; returns the fields (talker+type first)."""
    test.assertLessEqual(len(line), 82, line)
    test.assertTrue(line.startswith("$") and line.endswith("\r\n"), repr(line))
    m = re.fullmatch(r"\$([^*$]*)\*([0-9A-F]{2})\r\n", line)
    test.assertIsNotNone(m, repr(line))
    test.assertEqual(m.group(2), checksum(m.group(1)), line)
    test.assertTrue(all(0x20 <= ord(c) <= 0x7E for c in m.group(1)), repr(line))
    return m.group(1).split(",")


def parse_ths(test, line):
    """THS (true heading and status): $--THS,x.x,a*hh, a in A E M S V (gpsd NMEA Revealed)."""
    f = check_framing(test, line)
    test.assertEqual(len(f), 3, line)
    test.assertEqual(f[0][2:], "THS")
    test.assertIn(f[2], ("A", "E", "M", "S", "V"))
    heading = float(f[1]) if f[1] else None
    if heading is not None:
        test.assertTrue(re.fullmatch(r"\d{1,3}\.\d", f[1]), line)
        test.assertTrue(0 <= heading < 360, line)
    return heading, f[2]


class ChunkedReader:
    """GET on a plain socket; the head, then the chunks one by one (RFC 9112 §7.1)."""

    def __init__(self, port, target, headers=None, timeout=10.0, version="1.1"):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=timeout)
        h = {"Host": f"127.0.0.1:{port}"}
        h.update(headers or {})
        req = f"GET {target} HTTP/{version}\r\n" + "".join(f"{k}: {v}\r\n" for k, v in h.items())
        self.sock.sendall((req + "\r\n").encode())
        self.buf = b""
        head = self._until(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        self.status = int(lines[0].split(" ")[1])
        self.headers = {}
        for l in lines[1:]:
            if l:
                k, _, v = l.partition(":")
                self.headers[k.strip().lower()] = v.strip()
        self.ended = False

    def _fill(self):
        data = self.sock.recv(65536)
        if not data:
            raise EOFError("connection closed")
        self.buf += data

    def _until(self, sep):
        while sep not in self.buf:
            self._fill()
        i = self.buf.index(sep)
        out, self.buf = self.buf[:i], self.buf[i + len(sep):]
        return out

    def _exactly(self, n):
        while len(self.buf) < n:
            self._fill()
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def body(self):
        """The whole body of a refusal (Content-Length)."""
        return self._exactly(int(self.headers.get("content-length", "0")))

    def chunk(self):
        """The next chunk's bytes; None after the last chunk."""
        size = int(self._until(b"\r\n").split(b";")[0], 16)
        if size == 0:
            self._until(b"\r\n")
            self.ended = True
            return None
        data = self._exactly(size)
        assert self._exactly(2) == b"\r\n"
        return data

    def sets(self, seconds, most=10000):
        """Chunks (sentence sets, text) received within `seconds`."""
        out = []
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and len(out) < most:
            self.sock.settimeout(max(0.05, deadline - time.monotonic()) + 5)
            c = self.chunk()
            if c is None:
                break
            out.append(c.decode("ascii"))
        return out

    def close(self):
        self.sock.close()


def lines_of(text):
    out = re.findall(r"[^\r\n]*\r\n", text)
    assert "".join(out) == text, repr(text)
    return out


def by_type(set_text):
    return {l[3:6]: l for l in lines_of(set_text)}


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class NmeaSentencesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = Server("--no-demo")
        cls.s.json("PUT", "/api/v1/twins/nmea-a", {
            "seed": 3, "sea": {"sea_state": 0}, "speed_mps": 7,
            "position": {"lat_deg": -33.85, "lon_deg": 151.2}}, expect=201)

    @classmethod
    def tearDownClass(cls):
        cls.s.stop()

    def stream(self, query="", **kw):
        return ChunkedReader(self.s.port, "/api/v1/twins/nmea-a/nmea" + query, **kw)

    def test_every_sentence_parses(self):
        r = self.stream()
        try:
            self.assertEqual(r.status, 200)
            self.assertEqual(r.headers["content-type"], "text/plain; charset=us-ascii")
            self.assertEqual(r.headers["transfer-encoding"], "chunked")
            self.assertEqual(r.headers["x-accel-buffering"], "no")
            self.assertIn("no-cache", r.headers["cache-control"])
            sets = r.sets(2.0)
        finally:
            r.close()
        self.assertGreaterEqual(len(sets), 5)
        parsed = 0
        for text in sets:
            lines = lines_of(text)
            self.assertEqual([l[1:6] for l in lines], SET)
            for line in lines:
                f = check_framing(self, line)
                kind = f[0][2:]
                if kind in KNOWN:
                    msg = pynmea2.parse(line.rstrip("\r\n"), check=True)
                    self.assertEqual(msg.sentence_type, kind)
                    self.assertEqual(msg.talker, f[0][:2])
                    parsed += 1
                else:
                    self.assertEqual(kind, "THS")
                    heading, mode = parse_ths(self, line)
                    self.assertEqual(mode, "S")
                    self.assertIsNotNone(heading)
            t = by_type(text)
            rmc = pynmea2.parse(t["RMC"].rstrip(), check=True)
            self.assertEqual(rmc.status, "A")
            self.assertEqual(rmc.data[11], "S")  # NMEA 2.3 mode indicator: simulator
            gga = pynmea2.parse(t["GGA"].rstrip(), check=True)
            self.assertEqual(gga.gps_qual, 8)  # simulation mode
            vtg = pynmea2.parse(t["VTG"].rstrip(), check=True)
            self.assertEqual(vtg.faa_mode, "S")
            # pynmea2's checksum check is real: a flipped digit fails it.
            bad = t["HDT"].rstrip()[:-1] + ("0" if t["HDT"].rstrip()[-1] != "0" else "1")
            with self.assertRaises(pynmea2.ChecksumError):
                pynmea2.parse(bad, check=True)
        self.assertEqual(parsed, 8 * len(sets))

    def test_values_match_the_twins_telemetry(self):
        r = self.stream()
        try:
            sets = r.sets(1.5, most=3)
        finally:
            r.close()
        view = self.s.json("GET", "/api/v1/twins/nmea-a", expect=200)[2]["state"]
        t = by_type(sets[-1])
        rmc = pynmea2.parse(t["RMC"].rstrip(), check=True)
        self.assertAlmostEqual(rmc.latitude, view["lat_deg"], delta=1e-3)
        self.assertAlmostEqual(rmc.longitude, view["lon_deg"], delta=1e-3)
        self.assertLess(rmc.latitude, 0)  # S
        self.assertEqual(rmc.lat_dir, "S")
        self.assertEqual(rmc.lon_dir, "E")
        self.assertAlmostEqual(rmc.spd_over_grnd, view["sog_mps"] * 3600 / 1852, delta=0.2)
        gga = pynmea2.parse(t["GGA"].rstrip(), check=True)
        self.assertAlmostEqual(gga.latitude, rmc.latitude, places=6)
        vhw = pynmea2.parse(t["VHW"].rstrip(), check=True)
        self.assertAlmostEqual(float(vhw.water_speed_knots), 7 * 3600 / 1852, delta=0.02)
        self.assertAlmostEqual(float(vhw.water_speed_km), 7 * 3.6, delta=0.02)
        hdt = pynmea2.parse(t["HDT"].rstrip(), check=True)
        self.assertAlmostEqual(float(hdt.heading), view["psi_deg"] % 360, delta=1.0)
        # The UTC date and time of RMC are the wall clock's (within the test's own seconds).
        stamp = rmc.datetime.replace(tzinfo=None)
        now = time.gmtime()
        self.assertEqual((stamp.year, stamp.month, stamp.day)[:2], (now.tm_year, now.tm_mon))
        self.assertLess(abs(time.time() - rmc.datetime.timestamp()), 30)

    def test_signs_of_a_turn_to_starboard(self):
        self.s.json("PUT", "/api/v1/twins/nmea-b", {
            "seed": 4, "sea": {"sea_state": 0}, "heading": {"setpoint_deg": 0}}, expect=201)
        try:
            self.s.json("PUT", "/api/v1/twins/nmea-b/heading", {"setpoint_deg": 60}, expect=200)
            time.sleep(2.0)  # the rudder moves at its rate limit; the turn builds up
            r = ChunkedReader(self.s.port, "/api/v1/twins/nmea-b/nmea?hz=10")
            try:
                sets = r.sets(3.0)
            finally:
                r.close()
            self.assertGreaterEqual(len(sets), 10)
            rot, rsa, hdt = [], [], []
            for text in sets:
                t = by_type(text)
                rot.append(float(pynmea2.parse(t["ROT"].rstrip(), check=True).rate_of_turn))
                rsa.append(float(pynmea2.parse(t["RSA"].rstrip(), check=True).rsa_starboard))
                hdt.append(float(pynmea2.parse(t["HDT"].rstrip(), check=True).heading))
                heading, _ = parse_ths(self, t["THS"])
                self.assertEqual(heading, hdt[-1])
            # Turning to starboard: bow to starboard (ROT > 0), the rudder to starboard
            # (RSA > 0), the heading growing (from 0 toward 60: no wrap).
            late = len(sets) // 2
            self.assertTrue(all(x > 0 for x in rot[late:]), rot)
            self.assertGreater(sum(x > 0 for x in rsa), len(rsa) // 2, rsa)
            self.assertGreater(hdt[-1], hdt[0] + 0.5, hdt)
            self.assertTrue(all(b >= a for a, b in zip(hdt[late:], hdt[late + 1:])), hdt)
        finally:
            self.s.request("DELETE", "/api/v1/twins/nmea-b")

    def test_rate(self):
        if SANITIZED:
            self.skipTest("rates are not asserted under sanitizers")
        for hz, seconds, low, high in ((2, 3.0, 3, 9), (10, 2.0, 10, 30), (0.5, 4.5, 1, 4)):
            r = self.stream(f"?hz={hz}")
            try:
                n = len(r.sets(seconds))
            finally:
                r.close()
            self.assertTrue(low <= n <= high, f"hz={hz}: {n} sets in {seconds} s")

    def test_refusals(self):
        cases = [("?hz=0", 422), ("?hz=0.05", 422), ("?hz=51", 422), ("?hz=-2", 422),
                 ("?hz=1e999", 400), ("?hz=ten", 400), ("?hz=", 400), ("?hz=1&hz=2", 422),
                 ("?since_seq=3", 422), ("?bogus=1", 422), ("?%zz", 400)]
        for query, status in cases:
            r = self.stream(query)
            try:
                self.assertEqual(r.status, status, query)
                self.assertEqual(r.headers["content-type"], "application/problem+json", query)
                problem = json.loads(r.body())
                self.assertEqual(problem["status"], status)
            finally:
                r.close()
        r = ChunkedReader(self.s.port, "/api/v1/twins/nope/nmea")
        self.assertEqual(r.status, 404)
        r.close()
        status, headers, body = self.s.request("HEAD", "/api/v1/twins/nmea-a/nmea")
        self.assertEqual(status, 200)
        self.assertEqual(headers["content-type"], "text/plain; charset=us-ascii")
        self.assertEqual(body, b"")
        status, _, _ = self.s.request("POST", "/api/v1/twins/nmea-a/nmea", {})
        self.assertEqual(status, 405)

    def test_http_1_0_is_close_delimited(self):
        r = self.stream("?hz=5", version="1.0")
        try:
            self.assertEqual(r.status, 200)
            self.assertNotIn("transfer-encoding", r.headers)
            deadline = time.monotonic() + 10
            while r.buf.count(b"$GPRMC") < 2 and time.monotonic() < deadline:
                r._fill()
            text = r.buf.decode("ascii")
            first = text.index("$GPRMC")
            for line in lines_of(text[first:text.rindex("\r\n") + 2]):
                f = check_framing(self, line)
                if f[0][2:] in KNOWN:
                    pynmea2.parse(line.rstrip(), check=True)
        finally:
            r.close()

    def test_deleting_the_twin_ends_the_stream(self):
        self.s.json("PUT", "/api/v1/twins/nmea-gone", {"seed": 1}, expect=201)
        r = ChunkedReader(self.s.port, "/api/v1/twins/nmea-gone/nmea")
        try:
            self.assertGreaterEqual(len(r.sets(0.5)), 1)
            self.assertEqual(self.s.request("DELETE", "/api/v1/twins/nmea-gone")[0], 204)
            r.sets(10.0)
            self.assertTrue(r.ended, "no last chunk after the twin was deleted")
            r.sock.settimeout(5)
            self.assertEqual(r.sock.recv(100), b"")  # and the connection is closed
        finally:
            r.close()

    def test_curl_n(self):
        curl = shutil.which("curl")
        if not curl:
            self.skipTest("curl not installed")
        p = subprocess.run([curl, "-sS", "-N", "--max-time", "2",
                            f"{self.s.base}/api/v1/twins/nmea-a/nmea"],
                           capture_output=True, text=True, timeout=30)
        self.assertEqual(p.returncode, 28, p.stderr)  # ended by --max-time, not by an error
        lines = [l + "\n" for l in p.stdout.split("\n") if l]
        self.assertGreaterEqual(sum(l.startswith("$GPRMC,") for l in lines), 3)
        for line in lines[:-1]:
            check_framing(self, line.replace("\n", "").replace("\r", "") + "\r\n")


class NmeaStreamLimitsTest(unittest.TestCase):
    def test_keys(self):
        with Server("--no-demo", "--api-key", KEY, "--read-key", READ_KEY) as s:
            s.json("PUT", "/api/v1/twins/k", {"seed": 1},
                   headers={"Authorization": f"Bearer {KEY}"}, expect=201)
            for headers, status in (({}, 401), ({"Authorization": "Bearer wrong-key-0123456789"}, 401),
                                    ({"Authorization": f"Bearer {READ_KEY}"}, 200),
                                    ({"Authorization": f"Bearer {KEY}"}, 200)):
                r = ChunkedReader(s.port, "/api/v1/twins/k/nmea", headers=headers)
                try:
                    self.assertEqual(r.status, status, headers)
                    if status == 200:
                        self.assertGreaterEqual(len(r.sets(0.5, most=2)), 1)
                    else:
                        self.assertIn("www-authenticate", r.headers)
                        self.assertNotIn(KEY.encode(), r.body())
                finally:
                    r.close()
            # The key does not travel in the query here (that is for WebSocket upgrades).
            r = ChunkedReader(s.port, f"/api/v1/twins/k/nmea?access_token={READ_KEY}")
            self.assertEqual(r.status, 401)
            r.close()

    def test_subscriber_limit_and_no_request_timeout(self):
        with Server("--no-demo", "--max-subscribers-per-twin", "2", "--request-timeout-s", "1",
                    "--idle-timeout-s", "1") as s:
            s.json("PUT", "/api/v1/twins/l", {"seed": 1}, expect=201)
            first = ChunkedReader(s.port, "/api/v1/twins/l/nmea")
            second = ChunkedReader(s.port, "/api/v1/twins/l/nmea")
            try:
                self.assertEqual((first.status, second.status), (200, 200))
                third = ChunkedReader(s.port, "/api/v1/twins/l/nmea")
                self.assertEqual(third.status, 429)
                self.assertEqual(third.headers.get("retry-after"), "5")
                third.close()
                # Far past --request-timeout-s and --idle-timeout-s, still streaming.
                sets = first.sets(3.0)
                self.assertGreaterEqual(len(sets), 10)
                self.assertFalse(first.ended)
            finally:
                first.close()
                second.close()
            # A closed stream frees its subscription.
            deadline = time.monotonic() + 10
            while True:
                r = ChunkedReader(s.port, "/api/v1/twins/l/nmea")
                status = r.status
                r.close()
                if status == 200 or time.monotonic() > deadline:
                    break
                time.sleep(0.1)
            self.assertEqual(status, 200)

    def test_a_client_that_does_not_read_is_dropped(self):
        with Server("--no-demo", "--stall-timeout-s", "1") as s:
            s.json("PUT", "/api/v1/twins/st", {"seed": 1, "control_hz": 50, "telemetry_hz": 50},
                   expect=201)
            sock = socket.socket()
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            sock.settimeout(10)
            sock.connect(("127.0.0.1", s.port))
            sock.sendall(b"GET /api/v1/twins/st/nmea?hz=50 HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            started = time.monotonic()
            try:
                deadline = time.monotonic() + 60
                closed = False
                while time.monotonic() < deadline:
                    metrics = s.request("GET", "/metrics")[2].decode()
                    m = re.search(r"^shiptwin_stream_stall_closes_total (\d+)", metrics, re.M)
                    if m and int(m.group(1)) >= 1:
                        closed = True
                        break
                    time.sleep(0.5)
                self.assertTrue(closed, "the stalled NMEA client was not dropped")
                dropped_after = time.monotonic() - started
                # What was buffered drains, then the connection ends.
                total = 0
                while True:
                    try:
                        data = sock.recv(65536)
                    except ConnectionResetError:
                        break
                    if not data:
                        break
                    total += len(data)
                self.assertGreater(total, 0)
                metrics = s.request("GET", "/metrics")[2].decode()
                drops = re.search(r"^shiptwin_stream_frames_dropped_total (\d+)", metrics, re.M)
                print(f"nmea stall: dropped {dropped_after:.1f} s after the client stopped "
                      f"reading, {total} bytes were buffered, {drops.group(1)} sets dropped",
                      file=sys.stderr)
            finally:
                sock.close()

    def test_shutdown_ends_the_stream(self):
        s = Server("--no-demo")
        try:
            s.json("PUT", "/api/v1/twins/sd", {"seed": 1}, expect=201)
            r = ChunkedReader(s.port, "/api/v1/twins/sd/nmea")
            self.assertGreaterEqual(len(r.sets(0.5)), 1)
            code = s.stop()
            self.assertEqual(code, 0)
            r.sets(5.0)
            self.assertTrue(r.ended, "no last chunk on shutdown")
            r.close()
        finally:
            if s.proc.poll() is None:
                s.kill()


def tcp_read(sock, seconds):
    data = b""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        sock.settimeout(max(0.05, deadline - time.monotonic()))
        try:
            chunk = sock.recv(65536)
        except socket.timeout:
            break
        if not chunk:
            break
        data += chunk
    return data


def wait_closed(sock, seconds):
    """True when the peer closes within `seconds` (data before the close is drained)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        sock.settimeout(max(0.05, deadline - time.monotonic()))
        try:
            if not sock.recv(65536):
                return True
        except socket.timeout:
            return False
        except ConnectionResetError:
            return True
    return False


class NmeaTcpTest(unittest.TestCase):
    def test_tcp_port_streams_the_demo_twin(self):
        port = free_port()
        with Server("--nmea-port", str(port), "--nmea-max-clients", "2") as s:
            self.assertIn(f"listening nmea tcp://127.0.0.1:{port}", s.stdout_lines)
            # GET /api/v1/nmea says where the port is and what it streams.
            info = s.json("GET", "/api/v1/nmea", expect=200)[2]
            self.assertEqual(info["tcp"], {"host": "127.0.0.1", "port": port, "twin": "demo",
                                           "hz": 10})
            self.assertEqual((info["default_hz"], info["min_hz"], info["max_hz"]), (10, 0.1, 50))
            a = socket.create_connection(("127.0.0.1", port), timeout=10)
            b = socket.create_connection(("127.0.0.1", port), timeout=10)
            try:
                # Input is ignored (read into a bounded buffer and dropped).
                a.sendall(b"$GPXXX,garbage*00\r\n" * 5000 + bytes(range(256)) * 100)
                text = tcp_read(a, 2.0).decode("ascii")
                lines = lines_of(text[text.index("$GPRMC"):text.rindex("\r\n") + 2])
                self.assertGreaterEqual(sum(l.startswith("$GPRMC,") for l in lines), 5)
                for line in lines:
                    f = check_framing(self, line)
                    if f[0][2:] in KNOWN:
                        pynmea2.parse(line.rstrip(), check=True)
                    else:
                        self.assertEqual(parse_ths(self, line)[1], "S")
                self.assertGreater(len(tcp_read(b, 1.0)), 0)
                # A third client is over --nmea-max-clients: closed at once.
                c = socket.create_connection(("127.0.0.1", port), timeout=10)
                self.assertTrue(wait_closed(c, 5.0))
                c.close()
            finally:
                a.close()
                b.close()
            # Freed slots take new clients.
            deadline = time.monotonic() + 10
            while True:
                d = socket.create_connection(("127.0.0.1", port), timeout=10)
                got = tcp_read(d, 1.0)
                d.close()
                if got or time.monotonic() > deadline:
                    break
            self.assertIn(b"$HETHS,", got)
            self.assertEqual(s.stop(), 0)

    def test_named_twin_deleted_and_missing(self):
        port = free_port()
        with Server("--no-demo", "--nmea-port", str(port), "--nmea-twin", "bench",
                    "--nmea-hz", "5") as s:
            # No twin yet: the client is closed at once.
            c = socket.create_connection(("127.0.0.1", port), timeout=10)
            self.assertTrue(wait_closed(c, 5.0))
            c.close()
            self.assertEqual(s.json("GET", "/api/v1/nmea", expect=200)[2]["tcp"],
                             {"host": "127.0.0.1", "port": port, "twin": "bench", "hz": 5})
            s.json("PUT", "/api/v1/twins/bench", {"seed": 2}, expect=201)
            c = socket.create_connection(("127.0.0.1", port), timeout=10)
            try:
                n = tcp_read(c, 2.2).count(b"$GPRMC,")
                if not SANITIZED:
                    self.assertTrue(5 <= n <= 16, n)  # --nmea-hz 5
                self.assertEqual(s.request("DELETE", "/api/v1/twins/bench")[0], 204)
                self.assertTrue(wait_closed(c, 10.0), "the client outlived its twin")
            finally:
                c.close()

    def test_keys_bind_loopback(self):
        port = free_port()
        with Server("--api-key", KEY, "--nmea-port", str(port)) as s:
            self.assertIn(f"listening nmea tcp://127.0.0.1:{port}", s.stdout_lines)
            c = socket.create_connection(("127.0.0.1", port), timeout=10)
            try:
                self.assertIn(b"$GPRMC,", tcp_read(c, 1.5))  # no key on raw TCP
            finally:
                c.close()

    def test_bad_flags(self):
        bin_ = os.environ["SHIPTWIN_SERVER_BIN"]
        for args in (["--nmea-port", "70000"], ["--nmea-hz", "0"], ["--nmea-hz", "51"],
                     ["--nmea-twin", "Not An Id"], ["--nmea-max-clients", "0"]):
            p = subprocess.run([bin_, "--port", "0", *args], capture_output=True, text=True,
                               timeout=30)
            self.assertEqual(p.returncode, 2, args)
            self.assertIn(args[0], p.stderr)


if __name__ == "__main__":
    main()
