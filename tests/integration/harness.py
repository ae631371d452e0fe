"""Test harness for shiptwin-server integration tests: starts the real binary on a free loopback
port (--port 0, the port parsed from `listening http://HOST:PORT` on stdout), talks HTTP with
http.client and WebSocket with python3-websockets (asyncio), and stops the server with SIGTERM,
returning its exit code. Every wait is bounded.

Environment: SHIPTWIN_SERVER_BIN (the binary), SHIPTWIN_STATIC_DIR (dashboard folder),
SHIPTWIN_SANITIZER (non-empty in sanitizer builds: timing assertions are relaxed there).
"""
import asyncio
import http.client
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

import websockets

BIN = os.environ.get("SHIPTWIN_SERVER_BIN", "")
STATIC_DIR = os.environ.get("SHIPTWIN_STATIC_DIR", "web_static")
# Sanitizer builds (the ctest presets export SHIPTWIN_SANITIZED=1; the CMake cache passes
# SHIPTWIN_SANITIZER): only ordering and seq continuity are asserted, not rates or timing.
SANITIZED = bool(os.environ.get("SHIPTWIN_SANITIZER", "") or os.environ.get("SHIPTWIN_SANITIZED", ""))


class Server:
    """One shiptwin-server process. Use as a context manager."""

    def __init__(self, *args, env=None, ready_timeout=20.0, preexec_fn=None):
        if not BIN or not os.path.exists(BIN):
            raise RuntimeError(f"SHIPTWIN_SERVER_BIN not set or missing: {BIN!r}")
        self.args = [BIN, "--host", "127.0.0.1", "--port", "0", "--static-dir", STATIC_DIR, *args]
        full_env = dict(os.environ)
        full_env.update(env or {})
        self.proc = subprocess.Popen(self.args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     env=full_env, text=True, errors="replace",
                                     preexec_fn=preexec_fn)
        self.stdout_lines = []
        self.stderr_lines = []
        self._listening = threading.Event()
        self.port = None
        self.host = None
        self._pumps = [
            threading.Thread(target=self._pump, args=(self.proc.stdout, self.stdout_lines, True),
                             daemon=True),
            threading.Thread(target=self._pump, args=(self.proc.stderr, self.stderr_lines, False),
                             daemon=True)]
        for p in self._pumps:
            p.start()
        if not self._listening.wait(ready_timeout):
            self.kill()
            raise RuntimeError("server did not print its listening line:\n" + self.output())
        deadline = time.monotonic() + ready_timeout
        while time.monotonic() < deadline:
            try:
                if self.request("GET", "/readyz")[0] == 200:
                    return
            except OSError:
                pass
            time.sleep(0.05)
        self.kill()
        raise RuntimeError("server never became ready:\n" + self.output())

    def _pump(self, stream, sink, watch):
        for line in stream:
            sink.append(line.rstrip("\n"))
            if watch:
                m = re.match(r"listening http://(\S+):(\d+)$", line.strip())
                if m:
                    self.host, self.port = m.group(1), int(m.group(2))
                    self._listening.set()

    @property
    def base(self):
        return f"http://127.0.0.1:{self.port}"

    @property
    def ws_base(self):
        return f"ws://127.0.0.1:{self.port}"

    def output(self):
        return "\n".join(["--- stdout"] + self.stdout_lines + ["--- stderr"] + self.stderr_lines[-60:])

    def request(self, method, path, body=None, headers=None, timeout=30.0):
        """-> (status, headers dict (lower-case names), body bytes)."""
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
        try:
            h = dict(headers or {})
            if isinstance(body, (dict, list)):
                body = json.dumps(body)
                h.setdefault("Content-Type", "application/json")
            conn.request(method, path, body=body, headers=h)
            r = conn.getresponse()
            data = r.read()
            return r.status, {k.lower(): v for k, v in r.getheaders()}, data
        finally:
            conn.close()

    def json(self, method, path, body=None, headers=None, expect=None):
        status, hdrs, data = self.request(method, path, body, headers)
        if expect is not None and status != expect:
            raise AssertionError(f"{method} {path} answered {status}, not {expect}: {data[:400]!r}")
        return status, hdrs, (json.loads(data) if data else None)

    def create(self, body=None, expect=201):
        return self.json("POST", "/api/v1/twins", body or {}, expect=expect)[2]

    def stop(self, timeout=15.0):
        """SIGTERM; returns the exit code (None when it had to be killed)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.kill()
                return None
        self._close_pipes()
        return self.proc.returncode

    def _close_pipes(self):
        for p in self._pumps:
            p.join(2)
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream and not stream.closed:
                stream.close()

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)
        self._close_pipes()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def histogram_quantile(b0, b1, q):
    """Quantile q of the observations between two scrapes of a cumulative histogram, each a list
    of (le, cumulative count) (Prometheus' histogram_quantile: linear inside the bucket)."""
    diff = [(le, c1 - c0) for (le, c0), (_, c1) in zip(b0, b1)]
    total = diff[-1][1] if diff else 0
    if total <= 0:
        return 0.0
    rank = q * total
    prev_le, prev_c = 0.0, 0.0
    for le, c in diff:
        if c >= rank:
            if le == float("inf"):
                return prev_le
            return prev_le + (le - prev_le) * (rank - prev_c) / max(c - prev_c, 1e-12)
        prev_le, prev_c = le, c
    return prev_le


def wait_for(predicate, timeout, what, interval=0.1):
    """Calls predicate() every `interval` s until it returns something true, which it returns;
    AssertionError naming `what` after `timeout` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out waiting for {what}")


def run(coro, timeout=60.0):
    """Runs an asyncio coroutine with an overall bound."""
    return asyncio.run(asyncio.wait_for(coro, timeout))


async def recv_json(ws, timeout=5.0):
    return json.loads(await asyncio.wait_for(ws.recv(), timeout))


async def recv_until(ws, predicate, timeout=10.0):
    """Receives messages until predicate(msg) is true; returns (msg, skipped messages)."""
    skipped = []
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise AssertionError(f"no matching message in {timeout} s; got {len(skipped)} others, "
                                 f"last: {skipped[-1] if skipped else None}")
        msg = await recv_json(ws, left)
        if predicate(msg):
            return msg, skipped
        skipped.append(msg)


async def collect_raw(ws, seconds):
    """All messages (str for text, bytes for binary) received over `seconds` of wall time."""
    out = []
    deadline = time.monotonic() + seconds
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return out
        try:
            out.append(await asyncio.wait_for(ws.recv(), left))
        except asyncio.TimeoutError:
            return out


async def collect(ws, seconds):
    """All messages received over `seconds` of wall time, parsed as JSON."""
    return [json.loads(m) for m in await collect_raw(ws, seconds)]


def connect(url, **kw):
    kw.setdefault("max_size", 2 ** 24)
    kw.setdefault("open_timeout", 10)
    return websockets.connect(url, **kw)


def main():
    """unittest entry point that fails clearly when the binary is missing."""
    import unittest
    if not BIN:
        print("SHIPTWIN_SERVER_BIN is not set", file=sys.stderr)
        sys.exit(2)
    unittest.main(verbosity=2)
