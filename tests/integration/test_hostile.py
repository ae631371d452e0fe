#!/usr/bin/python3
"""Bad input at the server's edge changes nothing (docs/reliability.md), over real sockets: a twin `a` is
paused (so nothing but a request could change it); then

- every request of the fuzz seed corpus (tests/fuzz/corpus/http_request: a valid request per
  route and the hostile-input table's bodies and queries, path tricks) is sent as real HTTP;
- server-edge requests the corpus cannot express: content types, announced oversize bodies,
  bad ids, path tricks written on a raw socket (backslashes, encoded slashes and NUL, absolute
  paths, a symlink out of the folder), bad UTF-8 in targets and headers;
- every WebSocket client message of the corpus (tests/fuzz/corpus/client_op) on a fleet stream;
- hostile Signal K stream options (upgrade queries) and stream messages (subscribe, unsubscribe,
  requests, malformed text) on /signalk/v1/stream, each answered while the stream stays open.

Every refusal is a 4xx problem+json (never a 5xx) and, after each one, twin `a`'s configuration,
state, seq, status and event log are what they were. Valid requests in the corpus are allowed to
act; the test then puts `a` back (same configuration, paused) and takes a new baseline.
Prints the answers by status."""
import asyncio
import glob
import json
import os
import re
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "probe"))
from harness import Server, connect, main, recv_json, run  # noqa: E402

import rawws  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
CORPUS = os.path.join(ROOT, "tests", "fuzz", "corpus")
A_CONFIG = {"seed": 7, "telemetry_hz": 10, "sea": {"sea_state": 4}}


def parse_raw(data):
    """A corpus file -> (method, target, headers, body) or None."""
    head, sep, body = data.partition(b"\r\n\r\n")
    if not sep:
        head, sep, body = data.partition(b"\n\n")
    lines = head.replace(b"\r\n", b"\n").split(b"\n")
    parts = lines[0].split(b" ")
    if len(parts) < 2:
        return None
    headers = {}
    for line in lines[1:]:
        k, colon, v = line.partition(b":")
        if colon:
            headers[k.strip().decode("latin-1")] = v.strip().decode("latin-1")
    return parts[0], parts[1], headers, body


def raw_request(port, method, target, headers, body):
    head = method + b" " + target + b" HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
    for k, v in headers.items():
        if k.lower() in ("host", "content-length", "connection", "transfer-encoding"):
            continue
        head += f"{k}: {v}\r\n".encode("latin-1")
    head += b"Content-Length: %d\r\n\r\n" % len(body)
    s = rawws.connect(port, timeout=30)
    try:
        s.sendall(head + body)
        r = rawws.read_http_response(s, timeout=30)
    finally:
        s.close()
    return r


class Hostile(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.static = tempfile.mkdtemp(prefix="shiptwin-static-")
        with open(os.path.join(cls.static, "index.html"), "w") as f:
            f.write("<!doctype html><title>t</title>")
        cls.secret = tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False)
        cls.secret.write("TOP-SECRET")
        cls.secret.close()
        os.symlink(cls.secret.name, os.path.join(cls.static, "link.txt"))
        cls.s = Server("--no-demo", "--history-s", "10", "--static-dir", cls.static)
        cls.by_status = {}
        cls.reset_world()

    @classmethod
    def tearDownClass(cls):
        code = cls.s.stop()
        os.unlink(os.path.join(cls.static, "link.txt"))
        os.unlink(os.path.join(cls.static, "index.html"))
        os.rmdir(cls.static)
        os.unlink(cls.secret.name)
        print("hostile requests by status: " + ", ".join(
            f"{n} x {k}" for k, n in sorted(cls.by_status.items(), key=str)), file=sys.stderr)
        if code != 0:
            raise AssertionError(f"server exited {code}:\n{cls.s.output()}")

    @classmethod
    def reset_world(cls):
        s = cls.s
        for item in s.json("GET", "/api/v1/twins?limit=500")[2]["items"]:
            s.request("DELETE", f"/api/v1/twins/{item['id']}")
        s.json("PUT", "/api/v1/twins/a", A_CONFIG, expect=201)
        s.json("POST", "/api/v1/twins/a/pause", expect=200)
        cls.baseline = cls.fingerprint()

    @classmethod
    def fingerprint(cls):
        st, _, v = cls.s.json("GET", "/api/v1/twins/a")
        if st != 200:
            return None
        events = cls.s.json("GET", "/api/v1/twins/a/events")[2]["items"]
        return json.dumps([v["config"], v["state"], v["seq"], v["t_s"], v["status"], v["name"],
                           events], sort_keys=True)

    def check(self, label, status, headers, body):
        self.by_status[status] = self.by_status.get(status, 0) + 1
        self.assertLess(status, 500, f"{label}: {body[:300]!r}")
        if status >= 400:
            self.assertIn("application/problem+json", headers.get("content-type", ""), label)
            doc = json.loads(body)
            self.assertEqual(doc["status"], status, label)
            for k in ("type", "title", "detail"):
                self.assertIsInstance(doc[k], str, label)
            self.assertEqual(self.fingerprint(), self.baseline, f"{label} changed twin a")
        else:
            self.reset_world()

    def test_the_fuzz_seed_corpus_over_real_sockets(self):
        files = sorted(glob.glob(os.path.join(CORPUS, "http_request", "*")))
        self.assertGreater(len(files), 400)
        refused = 0
        for path in files:
            with open(path, "rb") as f:
                req = parse_raw(f.read())
            if req is None:
                continue
            method, target, headers, body = req
            if len(body) > 1 << 20:
                continue
            label = os.path.basename(path)
            if target.endswith(b"/stream") or b"/stream?" in target:
                headers = dict(headers)  # a plain GET of a stream endpoint: 426 or a 4xx
            if method in (b"GET", b"HEAD") and re.fullmatch(rb"/api/v1/twins/a/nmea(\?hz=[0-9.]+)?",
                                                           target):
                continue  # a valid NMEA stream request streams (test_nmea.py reads those)
            r = raw_request(self.s.port, method, target, headers, body)
            self.assertIsNotNone(r, f"{label}: no answer")
            status, h, data, _ = r
            self.check(label, status, h, data)
            refused += status >= 400
        self.assertGreater(refused, 400)

    def test_hostile_measurements_change_nothing(self):
        """A measured twin `m` gets every hostile measurement body: the corpus's requests to a
        /measurements route and the bodies below (JSON, CSV, NMEA). Each answer is a 4xx problem
        or a 202 that applied nothing, and `m` stays as it was."""
        s = self.s
        s.json("POST", "/api/v1/twins", {"id": "m", "source": "measured",
                                         "sensors": {"stale_after_s": 3600}}, expect=201)
        good = {"items": [{"t_s": 100 + 0.1 * k, "phi_deg": 0.5, "psi_deg": 10} for k in range(10)]}
        s.json("POST", "/api/v1/twins/m/measurements", good, expect=202)

        def fingerprint():
            v = s.json("GET", "/api/v1/twins/m", expect=200)[2]
            return json.dumps([v["config"], v["state"], v["seq"], v["t_s"], v["status"],
                               v["estimate"]["updates"], v["estimate"]["nis"]], sort_keys=True)
        baseline = fingerprint()
        bodies = []
        for path in sorted(glob.glob(os.path.join(CORPUS, "http_request", "*"))):
            with open(path, "rb") as f:
                req = parse_raw(f.read())
            if req is None or b"/measurements" not in req[1] or "-ok-" in os.path.basename(path):
                continue
            ctype = {k.lower(): v for k, v in req[2].items()}.get("content-type",
                                                                  "application/json")
            bodies.append((os.path.basename(path), ctype, req[3]))
        j, c, t = "application/json", "text/csv", "text/plain"
        fixed = [
            (j, b'{"items": [{"t_s": 100.9, "phi_deg": 1}]}'),  # duplicate
            (j, b'{"items": [{"t_s": 50, "phi_deg": 1}, {"t_s": 99, "psi_deg": 3}]}'),
            (j, b'{"items": [{"t_s": 200, "phi_deg": NaN}]}'), (j, b'{"items": [{"t_s": 1e400}]}'),
            (j, b'{"items": [{"t_s": 200, "phi_deg": 61}, {"t_s": "201"}, [], null, 7]}'),
            (j, b'{"items": [{"t_s": 200, "fin_angle_deg": 1, "fin_force_n": 5}]}'),
            (j, b'{"items": [{"t_s": 200}]}'), (j, b'{"items": {}}'), (j, b'{"items": [' * 500),
            (j, b'{"items": [], "extra": 1}'), (j, b"\xff\xfe"), (j, b""),
            (c, b"phi_deg\n1\n"), (c, b"t_s,phi_deg\n200,abc\n201,1,2\n202,1e999\n50,1\n"),
            (c, b"t_s,t_s\n200,201\n"), (c, b"t_s,bogus\n200,1\n"), (c, b"\x00\x01,\n"),
            (t, b"$HEHDT,10.0,T*00\r\n"), (t, b"$HEHDT,10.0,T\r\n"),
            (t, b"$HEHDT," + b"1" * 90 + b",T*00\r\n"), (t, b"$GPXYZ,1*5B\r\n"), (t, b"$"),
            (t, b"$IIXDR,A,99.0,D,ROLL*4A\r\n"), (t, b"\x00" * 100), (t, b"$" * 1000),
        ]
        bodies += [(f"fixed-{i}", ct, b) for i, (ct, b) in enumerate(fixed)]
        self.assertGreater(len(bodies), len(fixed) - 1)
        for label, ctype, body in bodies:
            r = raw_request(s.port, b"POST", b"/api/v1/twins/m/measurements",
                            {"Content-Type": ctype}, body)
            self.assertIsNotNone(r, f"{label}: no answer")
            status, h, data, _ = r
            self.assertLess(status, 500, f"{label}: {data[:300]!r}")
            if status == 202:
                ack = json.loads(data)
                self.assertEqual(ack["accepted"], 0, f"{label}: {ack}")
            else:
                self.assertGreaterEqual(status, 400, label)
                self.assertIn("application/problem+json", h.get("content-type", ""), label)
            self.assertEqual(fingerprint(), baseline, f"{label} changed twin m")
        s.request("DELETE", "/api/v1/twins/m")

    def test_server_edge_requests(self):
        port = self.s.port
        cases = [
            (b"PUT", b"/api/v1/twins/a/heading", {"Content-Type": "text/plain"},
             b'{"setpoint_deg": 5}', 415),
            (b"PUT", b"/api/v1/twins/a/heading", {"Content-Type": "application/x-www-form-urlencoded"},
             b"setpoint_deg=5", 415),
            (b"PATCH", b"/api/v1/twins/a", {"Content-Type": "text/json"}, b'{"name": "x"}', 415),
            (b"PUT", b"/api/v1/twins/a/heading", {"Content-Type": "application/json"},
             b'{"setpoint_deg": "\xff"}', 400),
            (b"PUT", b"/api/v1/twins/a/heading", {"Content-Type": "application/json"},
             b'{"setpoint_deg": NaN}', 400),
            (b"PUT", b"/api/v1/twins/a/heading", {"Content-Type": "application/json"},
             b'{"setpoint_deg": 1e999}', 422),
            (b"PUT", b"/api/v1/twins/a/heading", {"Content-Type": "application/json"},
             b"{" + b'"x":' * 0 + b" " * 70000 + b"}", 413),
            (b"PUT", b"/api/v1/twins/A", {"Content-Type": "application/json"}, b"{}", 422),
            (b"PUT", b"/api/v1/twins/a%00", {"Content-Type": "application/json"}, b"{}", 422),
            (b"PUT", b"/api/v1/twins/%C3%A4", {"Content-Type": "application/json"}, b"{}", 422),
            (b"POST", b"/api/v1/twins", {"Content-Type": "application/json", "X-Twin-Id": "../a"},
             b"{}", 422),
            (b"POST", b"/api/v1/twins", {"Content-Type": "application/json", "X-Twin-Id": "a"},
             b"{}", 409),
            (b"GET", b"/api/v1/twins/a/telemetry?last_s=%FF", {}, b"", 400),
            (b"GET", b"/api/v1/twins/a/telemetry?last_s=1&last_s=2", {}, b"", 422),
            (b"GET", b"/api/v1/twins/a/telemetry?%", {}, b"", 400),
            (b"GET", b"/api/v1/twins/a/stream", {}, b"", 426),
            # The NMEA stream's options (docs/api.md "NMEA 0183"): refused before it starts.
            (b"GET", b"/api/v1/twins/a/nmea?hz=0", {}, b"", 422),
            (b"GET", b"/api/v1/twins/a/nmea?hz=50.5", {}, b"", 422),
            (b"GET", b"/api/v1/twins/a/nmea?hz=-1", {}, b"", 422),
            (b"GET", b"/api/v1/twins/a/nmea?hz=%FF", {}, b"", 400),
            (b"GET", b"/api/v1/twins/a/nmea?hz=1e999", {}, b"", 400),
            (b"GET", b"/api/v1/twins/a/nmea?hz=" + b"9" * 5000, {}, b"", 400),
            (b"GET", b"/api/v1/twins/a/nmea?hz=1&hz=2", {}, b"", 422),
            (b"GET", b"/api/v1/twins/a/nmea?hz=5&since_seq=0", {}, b"", 422),
            (b"GET", b"/api/v1/twins/a/nmea?%", {}, b"", 400),
            (b"GET", b"/api/v1/twins/a/nmea?hz%00=1", {}, b"", 422),
            (b"GET", b"/api/v1/twins/b/nmea", {}, b"", 404),
            (b"GET", b"/api/v1/twins/a/nmea/", {}, b"", 404),
            (b"PUT", b"/api/v1/twins/a/nmea", {"Content-Type": "application/json"}, b"{}", 405),
            (b"DELETE", b"/api/v1/twins/b", {}, b"", 404),
            (b"TRACE", b"/api/v1/twins/a", {}, b"", 405),
            (b"GET", b"/api/v2/twins", {}, b"", 404),
            # Path tricks on the static folder.
            (b"GET", b"/../../../../etc/passwd", {}, b"", 400),
            (b"GET", b"/%2e%2e/%2e%2e/etc/passwd", {}, b"", 400),
            (b"GET", b"/..%2f..%2fetc%2fpasswd", {}, b"", 400),
            (b"GET", b"/..%5c..%5cetc%5cpasswd", {}, b"", 400),
            (b"GET", b"/..\\..\\etc\\passwd", {}, b"", 400),
            (b"GET", b"//etc/passwd", {}, b"", 400),
            (b"GET", b"/" + self.secret.name.encode(), {}, b"", 400),  # "//tmp/...": absolute
            (b"GET", b"/index.html%00.js", {}, b"", 400),
            (b"GET", b"/link.txt", {}, b"", 404),
            (b"GET", b"/%", {}, b"", 400),
            (b"GET", b"/\xff\xfe", {}, b"", 404),
        ]
        for method, target, headers, body, expect in cases:
            label = f"{method.decode()} {target[:60]!r}"
            r = raw_request(port, method, target, headers, body)
            self.assertIsNotNone(r, label)
            status, h, data, _ = r
            self.assertEqual(status, expect, f"{label}: {data[:200]!r}")
            self.assertNotIn(b"TOP-SECRET", data)
            self.assertNotIn(b"root:", data)
            self.check(label, status, h, data)

    def test_websocket_client_messages(self):
        files = sorted(glob.glob(os.path.join(CORPUS, "client_op", "*")))
        self.assertGreater(len(files), 20)
        messages = []
        for path in files:
            with open(path, "rb") as f:
                messages.append((os.path.basename(path), f.read()))

        async def go():
            errors, others = {}, 0
            async with connect(f"{self.s.ws_base}/api/v1/stream", max_size=2 ** 24) as ws:
                await recv_json(ws)  # hello
                for name, data in messages:
                    try:
                        text = data.decode("utf-8")
                    except UnicodeDecodeError:
                        continue  # invalid UTF-8 is a 1007 close: the probe suite covers it
                    if len(data) > 16 * 1024:
                        continue  # over the limit is a 1009 close: the probe suite covers it
                    await ws.send(text)
                    await ws.send('{"op": "ping"}')
                    # Everything up to the pong answers this message.
                    while True:
                        m = await recv_json(ws, 10)
                        if m["type"] == "pong":
                            break
                        if m["type"] == "error":
                            st = m["problem"]["status"]
                            self.assertIn(st, (400, 404, 413, 422, 429), name)
                            errors[st] = errors.get(st, 0) + 1
                        else:
                            others += 1
                    await asyncio.sleep(0.12)  # below the message rate limit (20/s)
            return errors, others

        errors, _ = run(go(), 120)
        for st, n in errors.items():
            self.by_status[f"ws {st}"] = n
        self.assertGreater(sum(errors.values()), 15)
        self.assertEqual(self.fingerprint(), self.baseline)

    def test_signalk_stream_options_and_messages(self):
        key = "vessels.urn:mrn:signalk:uuid:00000000-0000-5000-8000-000000000000"
        queries = [("subscribe=bogus", 422), ("subscribe=", 422), ("subscribe=all&subscribe=all", 422),
                   ("sendCachedValues=maybe", 422), ("sendMeta=none", 422), ("hz=5", 422),
                   ("subscribe=%ZZ", 400),
                   # Playback options are valid names: a plain GET is still no upgrade (426);
                   # the upgrade's 501 is in test_signalk.py.
                   ("startTime=2020-01-01T00:00:00Z", 426), ("playbackRate=1e308", 426)]
        for query, expect in queries:
            r = raw_request(self.s.port, b"GET", b"/signalk/v1/stream?" + query.encode(), {}, b"")
            self.assertIsNotNone(r, query)
            status, h, data, _ = r
            # A plain GET of a good query is 426; a bad query is refused before that.
            self.assertEqual(status, expect, f"{query}: {data[:200]!r}")
            self.check(f"signalk ?{query}", status, h, data)
        messages = [
            "", "not json", "[]", "7", "null", '"subscribe"', '{"hello": 1}',
            '{"subscribe": []}', '{"subscribe": {}}', '{"subscribe": ["*"]}', '{"subscribe": [{}]}',
            '{"subscribe": [{"path": ""}]}', '{"subscribe": [{"path": 1}]}',
            '{"subscribe": [{"path": "' + "*" * 300 + '"}]}',
            '{"context": "' + "v" * 300 + '", "subscribe": [{"path": "*"}]}',
            '{"context": 5, "subscribe": [{"path": "*"}]}',
            '{"subscribe": [{"path": "*", "period": 0}]}',
            '{"subscribe": [{"path": "*", "period": -1}]}',
            '{"subscribe": [{"path": "*", "period": 1e308}]}',
            '{"subscribe": [{"path": "*", "minPeriod": 3}]}',
            '{"subscribe": [{"path": "*", "policy": "often"}]}',
            '{"subscribe": [{"path": "*", "format": "full"}]}',
            '{"subscribe": [{"path": "*"}], "unsubscribe": [{"path": "*"}]}',
            '{"requestId": "x", "put": {"path": "steering.rudderAngle", "value": 1}}',
            '{"context": "vessels.self", "updates": [{"values": [{"path": "a", "value": 1}]}]}',
            '{"login": {"username": "a", "password": "b"}}',
            "[" * 100 + "]" * 100,
            '{"subscribe": [' + ",".join(['{"path": "*"}'] * 100) + "]}",
            '{"a": 1, "a": 2}',
        ]

        async def go():
            answers = {}
            async with connect(f"{self.s.ws_base}/signalk/v1/stream?subscribe=none") as ws:
                hello = await recv_json(ws)
                self.assertEqual(hello["roles"], ["master", "main"])
                for text in messages:
                    await ws.send(text)
                    await ws.send("{}")  # keepalives are never answered
                    m = await recv_json(ws, 10)
                    answers[text[:40]] = m.get("statusCode")
                    await asyncio.sleep(0.06)  # below the message rate limit (20/s)
                # Still a working stream: an unsubscribe of nothing is no error, and a
                # subscription to twin a's vessel gets its meta delta.
                await ws.send(json.dumps({"context": key, "unsubscribe": [{"path": "*"}]}))
                await ws.send(json.dumps({"context": "vessels.*",
                                          "subscribe": [{"path": "navigation.headingTrue"}]}))
                meta = await recv_json(ws, 10)
            return answers, meta

        answers, meta = run(go(), 120)
        refused = list(answers.values())
        self.assertEqual(len(refused), len({m[:40] for m in messages}))
        self.assertTrue(all(st in (400, 405) for st in refused), answers)
        self.assertIn("updates", meta)
        for st in refused:
            self.by_status[f"signalk ws {st}"] = self.by_status.get(f"signalk ws {st}", 0) + 1
        self.assertEqual(self.fingerprint(), self.baseline)


if __name__ == "__main__":
    main()
