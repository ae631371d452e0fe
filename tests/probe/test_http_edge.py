#!/usr/bin/python3
"""The HTTP edge's rules over raw sockets against the real server (docs/reliability.md, "The
HTTP edge"): request framing by Transfer-Encoding (RFC 9112 §6: only exactly `chunked`, no
smuggled second request), the Host rules (exactly one in HTTP/1.1; --allowed-hosts against DNS
rebinding, checked before the Origin rule on REST requests and upgrades; /livez and /readyz
exempt), HEAD on every GET route, the dashboard's asset types only, bounded problem answers,
and the budget of unwritten answers (--max-answer-bytes, 503) with the write deadline
(--request-timeout-s)."""
import json
import os
import socket
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
from harness import SANITIZED, Server, main  # noqa: E402

import rawws  # noqa: E402

REQUEST_TIMEOUT = 4 if SANITIZED else 2

TWIN = b'{"name": "keep me"}'


def chunked(body):
    return b"%x\r\n%s\r\n0\r\n\r\n" % (len(body), body)


def read_head(sock, timeout=5.0, leftover=b""):
    """The answer to a HEAD: (status, headers, rest) without reading any body."""
    sock.settimeout(timeout)
    data = leftover
    deadline = time.monotonic() + timeout
    while b"\r\n\r\n" not in data:
        if time.monotonic() > deadline:
            raise TimeoutError("no response head")
        chunk = sock.recv(65536)
        if not chunk:
            return None
        data += chunk
    head, rest = data.split(b"\r\n\r\n", 1)
    lines = head.decode("latin-1").split("\r\n")
    headers = {}
    for line in lines[1:]:
        k, _, v = line.partition(":")
        headers[k.strip().lower()] = v.strip()
    return int(lines[0].split()[1]), headers, rest


def metric(server, name):
    text = server.request("GET", "/metrics")[2].decode()
    for line in text.splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    raise AssertionError(f"{name} not in /metrics")


class Edge(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = Server("--no-demo", "--request-timeout-s", str(REQUEST_TIMEOUT))
        cls.port = cls.s.port
        cls.host = f"127.0.0.1:{cls.port}".encode()

    @classmethod
    def tearDownClass(cls):
        code = cls.s.stop()
        if code != 0:
            raise AssertionError(f"server exited {code}:\n{cls.s.output()}")

    def tearDown(self):
        self.assertEqual(self.s.request("GET", "/livez")[0], 200)

    def raw(self, data, timeout=5.0):
        s = rawws.connect(self.port, timeout=timeout)
        try:
            s.sendall(data)
            first = rawws.read_http_response(s, timeout=timeout)
            second = None
            if first is not None:
                try:
                    second = rawws.read_http_response(s, timeout=1.5, leftover=first[3])
                except (TimeoutError, socket.timeout, OSError):
                    second = None
            closed = rawws.closed_by_peer(s, 3) if second is None else False
            return first, second, closed
        finally:
            s.close()

    def twin_exists(self, tid):
        return self.s.request("GET", f"/api/v1/twins/{tid}")[0] == 200

    # --- Transfer-Encoding (request smuggling) -------------------------------------------------

    def smuggle(self, head_lines, body, version=b"HTTP/1.1"):
        """A POST with the given framing headers whose body is a DELETE of twin `victim`."""
        self.s.json("PUT", "/api/v1/twins/victim", {"name": "v"})
        self.assertTrue(self.twin_exists("victim"))
        head = (b"POST /api/v1/twins " + version + b"\r\nHost: " + self.host +
                b"\r\nContent-Type: application/json\r\n" + head_lines + b"\r\n")
        return self.raw(head + body)

    def test_transfer_codings_other_than_exactly_chunked_are_refused_and_nothing_runs(self):
        smuggled = (b"DELETE /api/v1/twins/victim HTTP/1.1\r\nHost: " + self.host +
                    b"\r\nContent-Length: 0\r\n\r\n")
        cases = {
            400: [b"gzip", b"identity", b"compress", b"deflate", b"x-foo", b"GZIP", b"Identity",
                  b"chunked, identity", b"chunked, chunked", b"chunked,chunked", b"CHUNKED, Chunked",
                  b"chunked;q=1", b"chunked , gzip", b"chunkedx", b", chunked", b"chunked,",
                  b"gzip\r\n chunked",           # obs-fold: "gzip chunked" is not a coding
                  b"chunked\r\n\tidentity",
                  b"chunked\r\nTransfer-Encoding: chunked",  # two lines are one list
                  b"chunked\r\nTransfer-Encoding: identity"],
            501: [b"gzip, chunked", b"x-foo, chunked", b"identity,chunked", b"Deflate ,\tCHUNKED",
                  b"gzip\r\nTransfer-Encoding: chunked"],
        }
        for status, codings in cases.items():
            for te in codings:
                with self.subTest(te=te):
                    first, second, closed = self.smuggle(b"Transfer-Encoding: " + te + b"\r\n",
                                                         chunked(TWIN) + smuggled)
                    self.assertIsNotNone(first)
                    self.assertEqual(first[0], status, first[2][:200])
                    self.assertIn("problem+json", first[1].get("content-type", ""))
                    self.assertIsNone(second, "a second answer: the body ran as a request")
                    self.assertTrue(closed, "connection left open after a framing error")
                    self.assertTrue(self.twin_exists("victim"), "the smuggled DELETE ran")
        # Also when the "body" is not chunked at all: the bytes after the head are never a request.
        for te in (b"gzip", b"identity", b"x-foo"):
            first, second, closed = self.smuggle(b"Transfer-Encoding: " + te + b"\r\n", smuggled)
            self.assertEqual(first[0], 400)
            self.assertIsNone(second)
            self.assertTrue(self.twin_exists("victim"))
        self.assertGreaterEqual(metric(self.s, "shiptwin_http_framing_refused_total"), 25)

    def test_transfer_encoding_with_content_length_or_in_http_1_0_is_refused(self):
        smuggled = b"DELETE /api/v1/twins/victim HTTP/1.1\r\nHost: " + self.host + b"\r\n\r\n"
        for lines in (b"Content-Length: 40\r\nTransfer-Encoding: chunked\r\n",
                      b"Transfer-Encoding: chunked\r\nContent-Length: 40\r\n",
                      b"Transfer-Encoding: gzip\r\nContent-Length: 40\r\n",
                      b"Transfer-Encoding: identity\r\nContent-Length: 0\r\n"):
            with self.subTest(lines=lines):
                first, second, closed = self.smuggle(lines, chunked(TWIN) + smuggled)
                self.assertEqual(first[0], 400)
                self.assertIsNone(second)
                self.assertTrue(closed)
                self.assertTrue(self.twin_exists("victim"))
        for te in (b"chunked", b"gzip", b"identity"):
            first, second, closed = self.smuggle(b"Transfer-Encoding: " + te + b"\r\n",
                                                 chunked(TWIN) + smuggled, version=b"HTTP/1.0")
            self.assertEqual(first[0], 400, te)
            self.assertIsNone(second)
            self.assertTrue(self.twin_exists("victim"))

    def test_exactly_chunked_in_any_case_or_spacing_is_read_as_chunked(self):
        for te in (b"chunked", b"CHUNKED", b"Chunked", b" \tchunked\t ",
                   b"\r\n chunked"):  # obs-fold before the value: replaced by a space
            with self.subTest(te=te):
                # A pipelined second request after the chunked body is answered as itself.
                after = b"GET /livez HTTP/1.1\r\nHost: " + self.host + b"\r\nConnection: close\r\n\r\n"
                first, second, _ = self.smuggle(b"Transfer-Encoding:" + te + b"\r\n",
                                                chunked(TWIN) + after)
                self.assertEqual(first[0], 201, first[2][:200])
                self.assertEqual(json.loads(first[2])["name"], "keep me")
                self.assertIsNotNone(second)
                self.assertEqual(second[0], 200)
                self.assertEqual(second[2], b'{"status":"live"}\n')

    # --- Host ----------------------------------------------------------------------------------

    def head_for(self, method, path, host, extra=b"", body=b""):
        lines = b"" if host is None else b"".join(b"Host: " + h + b"\r\n" for h in host)
        data = (method + b" " + path + b" HTTP/1.1\r\n" + lines + extra +
                b"Content-Length: %d\r\nConnection: close\r\n\r\n" % len(body) + body)
        first, _, _ = self.raw(data)
        return first

    def test_hosts_not_allowed_may_not_mutate_read_or_upgrade(self):
        self.s.json("PUT", "/api/v1/twins/home", {"name": "home"})
        p = str(self.port).encode()
        refused = [b"rebind.evil.example:" + p, b"rebind.evil.example", b"REBIND.EVIL.EXAMPLE:" + p,
                   b"localhost.evil.example:" + p, b"evil.localhost:" + p, b"127.0.0.2:" + p,
                   b"127.1:" + p, b"2130706433:" + p, b"0.0.0.0:" + p, b"[::]:" + p,
                   b"[::2]:" + p, b"[::ffff:127.0.0.1]:" + p, b"[fd00::1]", b"10.0.0.5:" + p,
                   b"example.org:80"]
        for host in refused:
            with self.subTest(host=host):
                origin = b"Origin: http://" + host + b"\r\n"
                body = b'{"setpoint_deg": 33}'
                r = self.head_for(b"PUT", b"/api/v1/twins/home/heading", [host],
                                  origin + b"Content-Type: application/json\r\n", body)
                self.assertEqual(r[0], 421, r[2][:200])
                self.assertIn("problem+json", r[1]["content-type"])
                self.assertIn("--allowed-hosts", json.loads(r[2])["detail"])
                self.assertEqual(self.head_for(b"DELETE", b"/api/v1/twins/home", [host], origin)[0],
                                 421)
                self.assertEqual(self.head_for(b"GET", b"/api/v1/twins", [host], origin)[0], 421)
                self.assertEqual(self.head_for(b"GET", b"/metrics", [host])[0], 421)
                self.assertEqual(self.head_for(b"GET", b"/", [host])[0], 421)
                up = (b"Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\n"
                      b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n")
                s = rawws.connect(self.port)
                s.sendall(b"GET /api/v1/twins/home/stream HTTP/1.1\r\nHost: " + host + b"\r\n" +
                          origin + up + b"\r\n")
                r = rawws.read_http_response(s)
                s.close()
                self.assertEqual(r[0], 421)
                # A refused HEAD has no body either (the answer's head, then the close).
                s = rawws.connect(self.port)
                s.sendall(b"HEAD /api/v1/twins HTTP/1.1\r\nHost: " + host + b"\r\n\r\n")
                status, headers, rest = read_head(s)
                self.assertEqual((status, rest), (421, b""))
                self.assertGreater(int(headers["content-length"]), 0)
                self.assertTrue(rawws.closed_by_peer(s, 3))
                s.close()
                # Health checks address the server by whatever name: exempt.
                self.assertEqual(self.head_for(b"GET", b"/livez", [host])[0], 200)
                self.assertEqual(self.head_for(b"GET", b"/readyz", [host])[0], 200)
        view = self.s.json("GET", "/api/v1/twins/home", expect=200)[2]
        self.assertNotEqual(view["config"]["heading"]["setpoint_deg"], 33)
        self.assertGreaterEqual(metric(self.s, "shiptwin_host_refused_total"), len(refused) * 7)

    def test_localhost_names_in_any_form_and_port_are_allowed(self):
        p = str(self.port).encode()
        for host in (b"localhost:" + p, b"LOCALHOST:" + p, b"localhost", b"localhost.:" + p,
                     b"127.0.0.1:" + p, b"127.0.0.1", b"127.0.0.1:1", b"[::1]:" + p, b"[::1]",
                     b"[0:0:0:0:0:0:0:1]:" + p, b"[0000::0001]"):
            with self.subTest(host=host):
                origin = b"Origin: http://" + host + b"\r\n"
                r = self.head_for(b"POST", b"/api/v1/twins", [host],
                                  origin + b"Content-Type: application/json\r\n", b"{}")
                self.assertEqual(r[0], 201, r[2][:200])
                tid = json.loads(r[2])["id"]
                self.assertEqual(self.head_for(b"DELETE", b"/api/v1/twins/" + tid.encode(), [host],
                                               origin)[0], 204)
        s, status, _, _ = rawws.upgrade(self.port, "/api/v1/stream",
                                        f"Origin: http://localhost:{self.port}\r\n")
        s.close()
        self.assertEqual(status, 101)

    def test_http_1_1_needs_exactly_one_host(self):
        for hosts in (None, [self.host, self.host], [self.host, b"rebind.evil.example"],
                      [b"localhost", b"127.0.0.1"]):
            for path in (b"/livez", b"/api/v1/twins", b"/"):
                with self.subTest(hosts=hosts, path=path):
                    r = self.head_for(b"GET", path, hosts)
                    self.assertEqual(r[0], 400, r[2][:200])
        for host in (b"user@localhost", b"[::1", b"localhost:99999", b"local host", b"a,b"):
            self.assertEqual(self.head_for(b"GET", b"/api/v1/twins", [host])[0], 400, host)
        # HTTP/1.0 needs none (and is answered), but not two.
        first, _, _ = self.raw(b"GET /api/v1/twins HTTP/1.0\r\n\r\n")
        self.assertEqual(first[0], 200)
        first, _, _ = self.raw(b"GET /livez HTTP/1.0\r\nHost: a\r\nHost: b\r\n\r\n")
        self.assertEqual(first[0], 400)
        first, _, _ = self.raw(b"GET /api/v1/twins HTTP/1.0\r\nHost: rebind.evil.example\r\n\r\n")
        self.assertEqual(first[0], 421)

    def test_allowed_hosts_flag_environment_and_wildcard(self):
        with Server("--no-demo", "--allowed-hosts", "twins.example.org, [fd00::5]") as listed:
            def status(server, host):
                return server.request("GET", "/api/v1/twins", headers={"Host": host})[0]
            self.assertEqual(status(listed, "twins.example.org"), 200)
            self.assertEqual(status(listed, "Twins.Example.Org:8443"), 200)
            self.assertEqual(status(listed, "[fd00:0::5]:80"), 200)
            self.assertEqual(status(listed, f"localhost:{listed.port}"), 421)  # the list replaces
            self.assertEqual(status(listed, "evil.twins.example.org"), 421)
            self.assertEqual(listed.request("GET", "/readyz", headers={"Host": "10.9.8.7:8080"})[0],
                             200)
        with Server("--no-demo", env={"SHIPTWIN_ALLOWED_HOSTS": "ops.example"}) as env:
            self.assertEqual(status(env, "ops.example:1"), 200)
            self.assertEqual(status(env, "127.0.0.1"), 421)
        with Server("--no-demo", "--allowed-hosts", "*") as anyhost:
            self.assertEqual(status(anyhost, "rebind.evil.example:9"), 200)
            self.assertEqual(status(anyhost, "bad host"), 400)

    # --- HEAD ----------------------------------------------------------------------------------

    def test_head_answers_every_get_route_like_get_without_the_body(self):
        self.s.json("PUT", "/api/v1/twins/headed", {"name": "h"})
        paths = ["/livez", "/readyz", "/metrics", "/", "/index.html", "/style.css",
                 "/js/main.js", "/favicon.svg", "/api/v1/twins", "/api/v1/twins/headed",
                 "/api/v1/twins/headed/events", "/api/v1/twins/headed/metrics",
                 "/api/v1/openapi.json", "/api/v1/version", "/nope.js", "/CMakeLists.txt",
                 "/api/v1/twins/missing", "/api/v1/nothing", "/api/v1/twins?limit=0",
                 "/api/v1/twins?bogus=1"]
        # Answers whose text changes between the GET and the HEAD (live state, the scrape).
        varying = {"/metrics", "/api/v1/twins", "/api/v1/twins/headed",
                   "/api/v1/twins/headed/metrics", "/api/v1/twins?limit=0"}
        for path in paths:
            with self.subTest(path=path):
                get = rawws.connect(self.port)
                get.sendall(f"GET {path} HTTP/1.1\r\nHost: localhost\r\n\r\n".encode())
                g = rawws.read_http_response(get)
                get.close()
                s = rawws.connect(self.port)
                # Two HEADs pipelined: the second is answered right after the first's head,
                # so the first had no body.
                s.sendall(f"HEAD {path} HTTP/1.1\r\nHost: localhost\r\n\r\n"
                          f"HEAD /livez HTTP/1.1\r\nHost: localhost\r\n\r\n".encode())
                h = read_head(s)
                self.assertIsNotNone(h)
                status, headers, rest = h
                second = read_head(s, leftover=rest)
                s.close()
                self.assertEqual(status, g[0])
                self.assertEqual(headers.get("content-type"), g[1].get("content-type"))
                if path not in varying:
                    self.assertEqual(int(headers["content-length"]), len(g[2]))
                self.assertGreater(int(headers["content-length"]), 0)
                self.assertEqual(second[0], 200)
                self.assertTrue(second[2] == b"", f"bytes after a HEAD answer: {second[2][:80]!r}")
        # The counters name the method.
        self.assertIn('method="HEAD"', self.s.request("GET", "/metrics")[2].decode())

    def test_allow_lists_head_wherever_it_lists_get(self):
        for method, path in (("DELETE", "/api/v1/twins"), ("POST", "/livez"), ("PUT", "/readyz"),
                             ("DELETE", "/metrics"), ("POST", "/index.html"), ("PUT", "/"),
                             ("DELETE", "/nope.js"), ("POST", "/api/v1/twins/a/events"),
                             ("BREW", "/api/v1/twins")):
            with self.subTest(method=method, path=path):
                status, headers, _ = self.s.request(method, path, body=b"")
                self.assertEqual(status, 405)
                allow = [m.strip() for m in headers["allow"].split(",")]
                self.assertIn("GET", allow)
                self.assertIn("HEAD", allow)
                self.assertEqual(len(allow), len(set(allow)))
        status, headers, _ = self.s.request("GET", "/api/v1/twins/a/pause")
        self.assertEqual(status, 405)
        self.assertNotIn("HEAD", headers["allow"])  # a POST-only route: no GET, so no HEAD

    # --- Static files: the dashboard's asset types only ---------------------------------------

    def test_source_files_of_the_dashboard_folder_are_not_served(self):
        # The ctest runs serve the source folder web_static/, which holds the build's files.
        for path in ("/CMakeLists.txt", "/assemble.cmake", "/ASSEMBLE.CMAKE", "/vendor/uPlot.LICENSE",
                     "/CMakeLists.txt%20", "/./CMakeLists.txt"):
            self.assertIn(self.s.request("GET", path)[0], (400, 404), path)
        for path in ("/", "/index.html", "/style.css", "/favicon.svg", "/js/main.js", "/js/"):
            status = self.s.request("GET", path)[0]
            self.assertIn(status, (200, 404), path)
        self.assertEqual(self.s.request("GET", "/index.html")[0], 200)

    def test_only_the_dashboards_asset_types_are_served_from_any_folder(self):
        with tempfile.TemporaryDirectory() as d:
            served = {"index.html": "<p>x</p>", "a.js": "1", "b.mjs": "2", "c.css": "p{}",
                      "d.svg": "<svg/>", "e.png": "png", "f.ico": "ico", "g.woff2": "w",
                      "UPPER.JS": "3", "sub/index.html": "<p>s</p>", "sub/h.js": "4"}
            hidden = {"CMakeLists.txt": "x", "build.cmake": "x", "README.md": "x",
                      "package.json": "{}", "package-lock.json": "{}", "secret.txt": "s3cret",
                      "noext": "x", "key.pem": "x", "data.csv": "x", ".env": "K=V",
                      ".git/config": "x", ".hidden.js": "x", "sub/.x.js": "x", "core.cpp": "x",
                      "s.map": "{}", "t.json": "{}", "run.sh": "x", "a.js.bak": "x",
                      "index.html~": "x", "snap.bin": "x"}
            for name, text in {**served, **hidden}.items():
                os.makedirs(os.path.join(d, os.path.dirname(name)), exist_ok=True)
                with open(os.path.join(d, name), "w") as f:
                    f.write(text)
            os.symlink(os.path.join(d, "secret.txt"), os.path.join(d, "link.js"))
            os.makedirs(os.path.join(d, "nodir"))
            with Server("--no-demo", "--static-dir", d) as s:
                for name, text in served.items():
                    status, headers, body = s.request("GET", "/" + name)
                    self.assertEqual((status, body.decode()), (200, text), name)
                self.assertEqual(s.request("GET", "/sub/")[0], 200)
                for name in [*hidden, "link.js", "nodir", "nodir/", "sub/nothing.js"]:
                    status, headers, body = s.request("GET", "/" + name)
                    self.assertEqual(status, 404, name)
                    self.assertNotIn(b"s3cret", body)
                    self.assertEqual(s.request("HEAD", "/" + name)[0], 404, name)

    def test_run_sh_serves_the_assembled_dashboard(self):
        root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
        with open(os.path.join(root, "scripts", "run.sh")) as f:
            words = f.read().replace("\\\n", " ").split()
        given = [words[i + 1] for i, w in enumerate(words) if w == "--static-dir"]
        self.assertEqual(given, ["build/release/web_static/dist"], "run.sh serves another folder")
        dist = os.environ.get("SHIPTWIN_DIST_DIR", "")
        if not os.path.isdir(dist):
            self.skipTest("the web_static target has not assembled the dashboard (build it)")
        served = (".html", ".js", ".mjs", ".css", ".svg", ".png", ".ico", ".woff2")
        names = []
        for d, _, files in os.walk(dist):
            names += [os.path.relpath(os.path.join(d, f), dist) for f in files]
        self.assertIn("index.html", names)
        self.assertIn(os.path.join("vendor", "uPlot.iife.min.js"), names)
        for name in names:
            self.assertTrue(name.lower().endswith(served) or name == "vendor/uPlot.LICENSE", name)
        with Server("--no-demo", "--static-dir", dist) as s:
            for path in ("/", "/js/main.js", "/vendor/uPlot.iife.min.js", "/vendor/uPlot.min.css",
                         "/style.css", "/favicon.svg"):
                self.assertEqual(s.request("GET", path)[0], 200, path)
            for path in ("/CMakeLists.txt", "/assemble.cmake", "/vendor/uPlot.LICENSE"):
                self.assertEqual(s.request("GET", path)[0], 404, path)

    # --- Bounded problem answers ---------------------------------------------------------------

    def test_problem_answers_stay_small_whatever_the_request_holds(self):
        self.s.json("PUT", "/api/v1/twins/bounded", {"name": "b"})
        queries = {
            "1500 unknown": "&".join(f"p{i}=1" for i in range(1500)),
            "300 repeated": "&".join("limit=1" for _ in range(300)),
            "long names": "&".join(("n%d" % i) + "x" * 3000 for i in range(4)),
        }
        for name, query in queries.items():
            for path in ("/api/v1/twins", "/api/v1/twins/bounded/telemetry"):
                with self.subTest(query=name, path=path):
                    status, headers, body = self.s.request("GET", f"{path}?{query}")
                    self.assertIn(status, (400, 422))
                    # Pointers are never cut (they name their field), so the bound grows with
                    # one name, not with their number.
                    self.assertLess(len(body), 4 * 1024 + len(query), f"{len(body)} bytes")
                    problem = json.loads(body)
                    self.assertLessEqual(len(problem.get("errors", [])), 20)
                    for e in problem.get("errors", []):
                        self.assertTrue(e["pointer"].startswith("/query/"))
        status, _, body = self.s.request("GET", "/api/v1/twins?" + queries["1500 unknown"])
        problem = json.loads(body)
        self.assertEqual(status, 422)
        self.assertEqual(len(problem["errors"]) + problem["errors_omitted"], 1500)
        self.assertIn(f"{problem['errors_omitted']} more", problem["detail"])
        doc = json.loads(self.s.request("GET", "/api/v1/openapi.json")[2])
        self.assertIn("errors_omitted", doc["components"]["schemas"]["Problem"]["properties"])
        # A body with many bad fields, within the 64 KiB body limit.
        many = {f"unknown_{i}": i for i in range(2500)}
        status, _, body = self.s.request("POST", "/api/v1/twins", body=many)
        self.assertEqual(status, 422)
        self.assertLess(len(body), 12 * 1024)
        problem = json.loads(body)
        self.assertEqual(len(problem["errors"]) + problem["errors_omitted"], 2500)
        # Long pointers: listed whole while they add up to 16 KiB, the rest counted.
        long_keys = {"sea": {"x" * 2000 + str(i): 1 for i in range(25)}}
        status, _, body = self.s.request("POST", "/api/v1/twins", body=long_keys)
        self.assertEqual(status, 422)
        problem = json.loads(body)
        self.assertLess(len(body), 24 * 1024)
        self.assertGreater(problem["errors_omitted"], 0)
        self.assertEqual(len(problem["errors"]) + problem["errors_omitted"], 25)
        self.assertTrue(all(len(e["pointer"]) > 2000 for e in problem["errors"]))
        status, _, body = self.s.request("PUT", "/api/v1/twins/bounded/sea-state",
                                         body={"sea_state": "x" * 30000, **{f"u{i}": 1 for i in range(900)}})
        self.assertIn(status, (400, 422))
        self.assertLess(len(body), 12 * 1024)


class AnswerBudget(unittest.TestCase):
    """Unwritten answers count against --max-answer-bytes; a client that does not read is closed
    after --request-timeout-s and its bytes are freed."""

    SIZE = 6 << 20

    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.TemporaryDirectory()
        with open(os.path.join(cls.dir.name, "big.js"), "wb") as f:
            f.write(b"/" * cls.SIZE)
        with open(os.path.join(cls.dir.name, "index.html"), "w") as f:
            f.write("<p>x</p>")

    @classmethod
    def tearDownClass(cls):
        cls.dir.cleanup()

    def stuck(self, port, path="/big.js"):
        s = rawws.connect(port, rcvbuf=4096)
        s.sendall(f"GET {path} HTTP/1.1\r\nHost: localhost\r\n\r\n".encode())
        return s

    def wait_metric(self, server, name, predicate, seconds):
        deadline = time.monotonic() + seconds
        value = metric(server, name)
        while not predicate(value) and time.monotonic() < deadline:
            time.sleep(0.1)
            value = metric(server, name)
        return value

    def test_answers_beyond_the_budget_get_503_and_the_bytes_are_freed(self):
        # Two unread 6 MiB answers fit in 16 MiB; the third would not.
        with Server("--no-demo", "--static-dir", self.dir.name, "--max-answer-bytes",
                    str(16 << 20), "--request-timeout-s", "60") as s:
            self.assertEqual(metric(s, "shiptwin_http_answer_bytes_budget"), 16 << 20)
            held = [self.stuck(s.port), self.stuck(s.port)]
            queued = self.wait_metric(s, "shiptwin_http_answer_bytes_queued",
                                      lambda v: v >= 2 * self.SIZE, 10)
            self.assertGreaterEqual(queued, 2 * self.SIZE)
            refused = []
            for _ in range(3):
                status, headers, body = s.request("GET", "/big.js")
                refused.append(status)
                if status == 503:
                    self.assertEqual(headers.get("retry-after"), "1")
                    self.assertIn("--max-answer-bytes", json.loads(body)["detail"])
            self.assertEqual(refused, [503, 503, 503])
            # Small answers still fit.
            self.assertEqual(s.request("GET", "/index.html")[0], 200)
            self.assertEqual(s.request("GET", "/api/v1/twins")[0], 200)
            self.assertGreaterEqual(metric(s, "shiptwin_http_answers_refused_total"), 3)
            self.assertGreaterEqual(metric(s, "shiptwin_http_answer_bytes_queued_connection_max"),
                                    self.SIZE)
            for h in held:
                h.close()
            freed = self.wait_metric(s, "shiptwin_http_answer_bytes_queued", lambda v: v < 1e5, 20)
            self.assertLess(freed, 1e5)
            status, _, body = s.request("GET", "/big.js")
            self.assertEqual((status, len(body)), (200, self.SIZE))

    def test_a_client_that_does_not_read_its_answer_is_closed_after_the_request_timeout(self):
        with Server("--no-demo", "--static-dir", self.dir.name, "--request-timeout-s",
                    str(REQUEST_TIMEOUT)) as s:
            held = [self.stuck(s.port) for _ in range(3)]
            self.wait_metric(s, "shiptwin_http_answer_bytes_queued", lambda v: v >= self.SIZE, 10)
            t0 = time.monotonic()
            freed = self.wait_metric(s, "shiptwin_http_answer_bytes_queued", lambda v: v < 1e5,
                                     REQUEST_TIMEOUT + 20)
            took = time.monotonic() - t0
            self.assertLess(freed, 1e5, "unread answers still held")
            if not SANITIZED:
                self.assertLess(took, REQUEST_TIMEOUT + 10)
            for h in held:
                # The server gave up: what arrives is less than the answer, then the end.
                got = 0
                h.settimeout(5)
                try:
                    while True:
                        chunk = h.recv(1 << 20)
                        if not chunk:
                            break
                        got += len(chunk)
                except (ConnectionResetError, socket.timeout):
                    pass
                h.close()
                self.assertLess(got, self.SIZE)


if __name__ == "__main__":
    main()
