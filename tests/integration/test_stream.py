#!/usr/bin/python3
"""WebSocket streams over real sockets: hello, telemetry at the set rate, seq continuity, events,
set_rate, resume since_seq (replay and gap), ping/pong, errors, delete closing with 1000, the
multiplexed fleet stream, and a stalled client that cannot hold the others back."""
import asyncio
import json
import socket
import base64
import os
import time
import unittest

import websockets

from harness import SANITIZED, Server, collect, connect, main, recv_json, recv_until, run


def frames_of(msgs, twin=None):
    return [m for m in msgs if m.get("type") == "telemetry" and (twin is None or m["twin"] == twin)]


class Stream(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # Two I/O threads: connections run on their strands concurrently.
        cls.s = Server("--no-demo", "--history-s", "3", "--io-threads", "2")

    @classmethod
    def tearDownClass(cls):
        code = cls.s.stop()
        if code != 0:
            raise AssertionError(f"server exited {code}:\n{cls.s.output()}")

    def url(self, tid, query=""):
        return f"{self.s.ws_base}/api/v1/twins/{tid}/stream{query}"

    def test_hello_then_frames_at_the_set_rate(self):
        tid = self.s.create({"seed": 1, "telemetry_hz": 10})["id"]

        async def go():
            async with connect(self.url(tid)) as ws:
                hello = await recv_json(ws)
                self.assertEqual(hello["type"], "hello")
                self.assertEqual(hello["twin"]["id"], tid)
                self.assertNotIn("state", hello["twin"])
                self.assertIn("schema_version", hello)
                self.assertIsInstance(hello["server_time_unix_ns"], int)
                # The view GET answers (timing included), without state; the config is the same.
                view = self.s.json("GET", f"/api/v1/twins/{tid}", expect=200)[2]
                self.assertEqual(set(hello["twin"]), set(view) - {"state"})
                self.assertIsInstance(hello["twin"]["real_time_factor"], (int, float))
                self.assertIsInstance(hello["twin"]["tick_lateness_max_s"], (int, float))
                self.assertEqual(hello["twin"]["config"], view["config"])
                await ws.send(json.dumps({"op": "set_rate", "hz": 5}))
                await asyncio.sleep(0.5)  # let frames queued before set_rate pass
                await collect(ws, 0.01)
                t0 = time.monotonic()
                msgs = await collect(ws, 6.0)
                return msgs, time.monotonic() - t0

        msgs, wall = run(go())
        frames = frames_of(msgs)
        seqs = [f["seq"] for f in frames]
        self.assertEqual(seqs, sorted(seqs))
        self.assertTrue(all(b - a == 2 for a, b in zip(seqs, seqs[1:])), seqs)  # 10 Hz / 5 Hz
        if not SANITIZED:
            self.assertLessEqual(abs(len(frames) - 5 * wall), 0.1 * 5 * wall, (len(frames), wall))
            dt = frames[-1]["t_s"] - frames[0]["t_s"]
            span = (frames[-1]["tick_wall_unix_ns"] - frames[0]["tick_wall_unix_ns"]) * 1e-9
            self.assertLessEqual(abs(dt - span), 0.05 * span, (dt, span))
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_time_scale_and_a_keeping_up_client_sees_no_gaps(self):
        tid = self.s.create({"seed": 2, "telemetry_hz": 50, "time_scale": 2})["id"]

        async def go():
            async with connect(self.url(tid)) as ws:
                await recv_json(ws)  # hello
                t0 = time.monotonic()
                msgs = await collect(ws, 5.0)
                return msgs, time.monotonic() - t0

        msgs, wall = run(go())
        frames = frames_of(msgs)
        seqs = [f["seq"] for f in frames]
        self.assertGreater(len(seqs), 10)
        self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))), "seq gap")
        ts = [f["t_s"] for f in frames]
        self.assertEqual(ts, sorted(ts))
        if not SANITIZED:
            # 50 Hz of simulated time at time_scale 2: 100 frames per wall second.
            self.assertLessEqual(abs(len(frames) - 100 * wall), 0.1 * 100 * wall)
            self.assertLessEqual(abs((ts[-1] - ts[0]) - 2 * wall), 0.05 * 2 * wall + 0.1)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_changes_show_as_events_and_in_the_telemetry(self):
        tid = self.s.create({"seed": 3})["id"]

        async def go():
            async with connect(self.url(tid)) as ws:
                await recv_json(ws)
                loop = asyncio.get_running_loop()
                J = {"Content-Type": "application/json"}
                out = {}

                async def rest(method, path, body=None):
                    return await loop.run_in_executor(
                        None, lambda: self.s.request(method, path, json.dumps(body) if body else None,
                                                     J if body else None))

                await rest("PUT", f"/api/v1/twins/{tid}/heading", {"setpoint_deg": 10})
                ev, _ = await recv_until(ws, lambda m: m.get("type") == "event")
                out["heading"] = ev
                fr, _ = await recv_until(ws, lambda m: m.get("type") == "telemetry")
                out["psi_d"] = fr["psi_d_deg"]
                await rest("PUT", f"/api/v1/twins/{tid}/sea-state", {"sea_state": 3})
                out["sea"], _ = await recv_until(ws, lambda m: m.get("type") == "event")
                await rest("PUT", f"/api/v1/twins/{tid}/controller", {"mode": "baseline"})
                out["controller"], _ = await recv_until(ws, lambda m: m.get("type") == "event")
                for op in ("pause", "resume", "reset"):
                    await rest("POST", f"/api/v1/twins/{tid}/{op}")
                    out[op], _ = await recv_until(ws, lambda m: m.get("type") == "event")
                fr, _ = await recv_until(ws, lambda m: m.get("type") == "telemetry")
                out["after_reset"] = fr
                return out

        out = run(go())
        self.assertEqual(out["heading"]["kind"], "setpoint_changed")
        self.assertEqual(out["heading"]["details"]["setpoint_deg"], 10)
        for key in ("twin", "t_s", "seq"):
            self.assertIn(key, out["heading"])
        self.assertEqual(out["psi_d"], 10)
        self.assertEqual(out["sea"]["kind"], "sea_changed")
        self.assertEqual(out["sea"]["details"]["sea"]["sea_state"], 3)
        self.assertEqual(out["controller"]["kind"], "controller_changed")
        self.assertEqual(out["controller"]["details"]["controller"]["mode"], "baseline")
        self.assertEqual([out[k]["kind"] for k in ("pause", "resume", "reset")],
                         ["paused", "resumed", "reset"])
        self.assertLess(out["after_reset"]["t_s"], 0.5)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_resume_replays_and_reports_a_gap(self):
        tid = self.s.create({"seed": 4, "telemetry_hz": 10})["id"]

        async def go():
            async with connect(self.url(tid)) as ws:
                await recv_json(ws)
                frames = frames_of(await collect(ws, 1.0))
            last = frames[-1]["seq"]
            await asyncio.sleep(1.0)  # offline; 3 s of history keeps these frames
            async with connect(self.url(tid)) as ws:
                await recv_json(ws)
                await ws.send(json.dumps({"op": "resume", "since_seq": last}))
                short = await collect(ws, 1.5)
            await asyncio.sleep(0.5)
            # Long gone: history is 3 s, asking since the very start gives a gap first.
            async with connect(self.url(tid, "?since_seq=1")) as ws:
                await recv_json(ws)
                long = await collect(ws, 1.0)
            return last, short, long

        last, short, long = run(go())
        # After the resume the frames from last+1 come in order, then live frames continue;
        # frames sent before the resume request was read may come first (dedupe by seq).
        seqs = [f["seq"] for f in frames_of(short)]
        after = seqs[seqs.index(last + 1):] if last + 1 in seqs else []
        self.assertTrue(after, f"no replay from {last + 1}: {seqs[:12]}")
        self.assertEqual(after, list(range(last + 1, last + 1 + len(after))))
        self.assertGreaterEqual(len(after), 15)  # ~1 s offline + 1.5 s live at 10 Hz
        self.assertFalse([m for m in short if m.get("type") == "gap"])
        gaps = [m for m in long if m.get("type") == "gap"]
        self.assertEqual(len(gaps), 1, long[:3])
        self.assertEqual(gaps[0]["from_seq"], 2)
        self.assertEqual(gaps[0]["twin"], tid)
        first = frames_of(long)[0]["seq"]
        self.assertEqual(first, gaps[0]["to_seq"] + 1)
        self.assertTrue(long.index(gaps[0]) < long.index(frames_of(long)[0]))
        lseqs = [f["seq"] for f in frames_of(long)]
        self.assertEqual(lseqs, list(range(first, first + len(lseqs))))
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_ping_and_errors(self):
        tid = self.s.create({"seed": 5})["id"]

        async def go():
            async with connect(self.url(tid)) as ws:
                await recv_json(ws)
                await ws.send(json.dumps({"op": "ping"}))
                pong, _ = await recv_until(ws, lambda m: m.get("type") == "pong")
                await ws.send(json.dumps({"op": "fly"}))
                bad_op, _ = await recv_until(ws, lambda m: m.get("type") == "error")
                await ws.send("{nope")
                malformed, _ = await recv_until(ws, lambda m: m.get("type") == "error")
                await ws.send(json.dumps({"op": "set_rate", "hz": 0}))
                bad_hz, _ = await recv_until(ws, lambda m: m.get("type") == "error")
                await ws.send(json.dumps({"op": "subscribe", "twins": [tid]}))
                wrong_stream, _ = await recv_until(ws, lambda m: m.get("type") == "error")
                return pong, bad_op, malformed, bad_hz, wrong_stream

        pong, bad_op, malformed, bad_hz, wrong_stream = run(go())
        self.assertIsInstance(pong["server_time_unix_ns"], int)
        self.assertEqual(bad_op["problem"]["status"], 422)
        self.assertIn("/op", [e["pointer"] for e in bad_op["problem"]["errors"]])
        self.assertEqual(malformed["problem"]["status"], 400)
        self.assertIn("/hz", [e["pointer"] for e in bad_hz["problem"]["errors"]])
        self.assertIn("/op", [e["pointer"] for e in wrong_stream["problem"]["errors"]])
        # Unknown twin: the upgrade itself is refused with 404.
        with self.assertRaises(websockets.exceptions.InvalidStatusCode) as ctx:
            run(self._open(self.url("no-such-twin")))
        self.assertEqual(ctx.exception.status_code, 404)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    async def _open(self, url):
        async with connect(url):
            pass

    def test_delete_sends_deleted_then_closes_1000(self):
        tid = self.s.create({"seed": 6})["id"]

        async def go():
            async with connect(self.url(tid)) as ws:
                await recv_json(ws)
                loop = asyncio.get_running_loop()
                await loop.run_in_executor(None, lambda: self.s.request("DELETE", f"/api/v1/twins/{tid}"))
                msgs = []
                try:
                    while True:
                        msgs.append(json.loads(await asyncio.wait_for(ws.recv(), 5)))
                except websockets.exceptions.ConnectionClosed as e:
                    return msgs, e.code

        msgs, code = run(go())
        self.assertEqual(code, 1000)
        events = [m for m in msgs if m.get("type") == "event"]
        self.assertEqual(events[-1]["kind"], "deleted")
        self.assertEqual(msgs[-1], events[-1])  # nothing after `deleted`

    def test_fleet_stream_subscribe_unsubscribe(self):
        a = self.s.create({"seed": 7, "telemetry_hz": 10})["id"]
        b = self.s.create({"seed": 8, "telemetry_hz": 10})["id"]

        async def go():
            async with connect(f"{self.s.ws_base}/api/v1/stream") as ws:
                hello = await recv_json(ws)
                await ws.send(json.dumps({"op": "subscribe", "twins": [a, b, "ghost"], "hz": 5}))
                first = await collect(ws, 2.2)
                await ws.send(json.dumps({"op": "unsubscribe", "twins": [a]}))
                await asyncio.sleep(0.3)
                await collect(ws, 0.01)
                second = await collect(ws, 1.5)
                await ws.send(json.dumps({"op": "set_rate", "hz": 10}))
                await asyncio.sleep(0.3)
                await collect(ws, 0.01)
                third = await collect(ws, 1.5)
                await ws.send(json.dumps({"op": "resume", "twin": b, "since_seq": 1}))
                fourth = await collect(ws, 0.8)
                return hello, first, second, third, fourth

        hello, first, second, third, fourth = run(go())
        self.assertEqual(hello["type"], "hello")
        self.assertNotIn("twin", hello)
        hellos = [m for m in first if m.get("type") == "hello"]
        self.assertEqual(sorted(h["twin"]["id"] for h in hellos), sorted([a, b]))
        errors = [m for m in first if m.get("type") == "error"]
        self.assertEqual(len(errors), 1)
        self.assertIn("/twins/2", [e["pointer"] for e in errors[0]["problem"]["errors"]])
        for t in (a, b):
            seqs = [f["seq"] for f in frames_of(first, t)]
            self.assertGreaterEqual(len(seqs), 8, (t, seqs))
            self.assertTrue(all(y - x == 2 for x, y in zip(seqs, seqs[1:])), seqs)
        self.assertEqual(frames_of(second, a), [])
        self.assertGreaterEqual(len(frames_of(second, b)), 5)
        seqs = [f["seq"] for f in frames_of(third, b)]
        self.assertTrue(all(y - x == 1 for x, y in zip(seqs, seqs[1:])), seqs)
        self.assertTrue([m for m in fourth if m.get("type") == "gap" and m["twin"] == b])
        for t in (a, b):
            self.s.request("DELETE", f"/api/v1/twins/{t}")

    def test_a_stalled_client_does_not_hold_back_a_healthy_one(self):
        # 100 Hz at time_scale 5: ~280 KB/s per client, more than the kernel buffers hold.
        tid = self.s.create({"seed": 9, "telemetry_hz": 100, "control_hz": 100,
                             "time_scale": 5})["id"]
        stalled = []
        for _ in range(3):
            sock = socket.create_connection(("127.0.0.1", self.s.port))
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            key = base64.b64encode(os.urandom(16)).decode()
            sock.sendall((f"GET /api/v1/twins/{tid}/stream HTTP/1.1\r\nHost: localhost\r\n"
                          "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                          f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
            stalled.append(sock)  # never read

        def dropped():
            text = self.s.request("GET", "/metrics")[2].decode()
            for line in text.splitlines():
                if line.startswith("shiptwin_stream_frames_dropped_total "):
                    return float(line.split()[1])
            raise AssertionError("no drop counter")

        before = dropped()

        async def go():
            async with connect(self.url(tid)) as ws:
                await recv_json(ws)
                t0 = time.monotonic()
                msgs = await collect(ws, 5.0)
                return msgs, time.monotonic() - t0

        msgs, wall = run(go())
        frames = frames_of(msgs)
        seqs = [f["seq"] for f in frames]
        self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))), "healthy client saw a gap")
        if not SANITIZED:
            self.assertGreaterEqual(len(frames), 0.9 * 500 * wall)
        self.assertGreater(dropped(), before)  # the stalled ones lose frames, counted
        for sock in stalled:
            sock.close()
        self.s.request("DELETE", f"/api/v1/twins/{tid}")


if __name__ == "__main__":
    main()
