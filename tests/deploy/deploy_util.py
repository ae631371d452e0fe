"""Helpers shared by the deployment tests (tests/deploy): loopback HTTP, WebSocket reads, bounded
waits, free ports. Standard library plus Debian's python3-websockets (asyncio client, 10.4).
Everything talks to 127.0.0.1 only and every loop has a deadline."""

import asyncio
import http.client
import json
import socket
import time


class Failures:
    """Collects failed expectations so one run reports all of them, not only the first."""

    def __init__(self):
        self.items = []

    def check(self, ok, message):
        if not ok:
            self.items.append(message)
            print(f"FAIL: {message}", flush=True)
        return ok

    def report(self):
        if self.items:
            print(f"{len(self.items)} expectation(s) failed:")
            for m in self.items:
                print(f"  - {m}")
            return 1
        return 0


def free_port():
    """A TCP port that was free on 127.0.0.1 a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def request(port, method, path, body=None, headers=None, timeout=10.0):
    """One HTTP/1.1 request to 127.0.0.1:port; returns (status, headers dict lower-case, body bytes).
    Connection errors come back as status 0 with the error text as body."""
    h = {"Content-Type": "application/json"} if body is not None else {}
    h.update(headers or {})
    data = json.dumps(body).encode() if isinstance(body, (dict, list)) else body
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        conn.request(method, path, body=data, headers=h)
        r = conn.getresponse()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
    except OSError as e:
        return 0, {}, str(e).encode()
    finally:
        conn.close()


def get_json(port, path, headers=None):
    st, hd, b = request(port, "GET", path, headers=headers)
    try:
        return st, hd, json.loads(b) if b else None
    except ValueError:
        return st, hd, None


def wait_ready(port, seconds, path="/readyz"):
    """True once GET path answers 200 within `seconds`."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if request(port, "GET", path, timeout=2.0)[0] == 200:
            return True
        time.sleep(0.1)
    return False


def list_ids(port):
    """Every twin id a server lists (follows next_cursor, at most 100 pages)."""
    ids, cursor = [], None
    for _ in range(100):
        path = "/api/v1/twins?limit=500" + (f"&cursor={cursor}" if cursor else "")
        st, _, doc = get_json(port, path)
        if st != 200 or doc is None:
            raise RuntimeError(f"GET {path} on port {port} answered {st}")
        ids += [t["id"] for t in doc["items"]]
        cursor = doc.get("next_cursor")
        if not cursor:
            return ids
    raise RuntimeError("more than 100 pages of twins")


async def _read_stream(url, seconds, headers):
    import websockets  # Debian's python3-websockets

    out = {"hello": None, "frames": [], "error": None}
    try:
        async with websockets.connect(url, open_timeout=10, close_timeout=2,
                                      extra_headers=headers or {}, max_size=2**22) as ws:
            deadline = time.monotonic() + seconds
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                try:
                    msg = json.loads(await asyncio.wait_for(ws.recv(), timeout=left))
                except asyncio.TimeoutError:
                    break
                if msg.get("type") == "hello":
                    out["hello"] = msg
                elif msg.get("type") == "telemetry":
                    out["frames"].append(msg)
    except Exception as e:  # noqa: BLE001 - reported as data, the caller decides
        out["error"] = f"{type(e).__name__}: {e}"
    return out


def read_streams(urls, seconds, headers=None):
    """Opens every WebSocket URL at once and reads for `seconds`; returns one dict per URL:
    {"hello": message or None, "frames": [telemetry...], "error": text or None}."""

    async def run():
        return await asyncio.gather(*(_read_stream(u, seconds, headers) for u in urls))

    return asyncio.run(run())


def twin_time(port, twin_id):
    """(status, t_s, twin view) of one twin."""
    st, _, doc = get_json(port, f"/api/v1/twins/{twin_id}")
    return st, (doc or {}).get("t_s"), doc
