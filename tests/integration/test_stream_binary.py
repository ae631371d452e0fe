#!/usr/bin/python3
"""The binary telemetry subprotocol over real sockets (docs/api.md "Binary telemetry frames"):
a client offering shiptwin.bin.v1 gets it selected, hello/event/gap/error/pong as JSON text and
telemetry as binary messages whose values (decoded here with struct, independently of the
server's code) equal the same seq's JSON frame from a JSON subscriber and from
GET /twins/{id}/telemetry; seqs consecutive, strides after set_rate, resume since_seq replayed in
binary (and a gap as text), the fleet stream with two twins, ?access_token= unchanged, a stalled
binary client closed with 1008, and a client offering only unknown protocols answered without
Sec-WebSocket-Protocol and streamed JSON."""
import asyncio
import json
import math
import os
import struct
import sys
import time
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "probe"))
from harness import Server, collect_raw, connect, main, run  # noqa: E402

import rawws  # noqa: E402

BIN = "shiptwin.bin.v1"
JSON_PROTO = "shiptwin.json.v1"
# docs/api.md: the float64 values, in order.
FIELDS = ["t_s", "phi_deg", "p_deg_s", "psi_deg", "r_deg_s", "v_mps", "psi_d_deg",
          "delta_cmd_deg", "delta_deg", "fin_force_cmd_n", "fin_force_n", "fin_angle_deg",
          "w_rudder_deg", "w_fin_n", "s1", "s2", "eta", "phi_shadow_deg", "rsr_roll_pct",
          "rsr_roll_rate_pct"]
# JSON telemetry fields added after shiptwin.bin.v1 was frozen (the binary frame omits them).
LATER_JSON = ["rot_deg_s", "u_mps", "lat_deg", "lon_deg", "cog_deg", "sog_mps",
              # a measured twin's estimator (docs/api.md "Telemetry of a measured twin")
              "tracking", "nis", "nis_dof", "sd_v_mps", "sd_p_deg_s", "sd_r_deg_s",
              "sd_phi_deg", "sd_psi_deg", "phi_meas_deg", "psi_meas_deg",
              "advised_delta_deg", "advised_fin_force_n"]
STATUS = {0: "running", 1: "paused", 2: "faulted"}


def decode(b):
    """One binary telemetry frame -> a dict shaped like the JSON frame (values may be NaN/inf)."""
    magic, version, kind, status, n, idlen = struct.unpack_from("<BBBBHB", b, 0)
    assert (magic, version, kind) == (0x53, 1, 1), (magic, version, kind)
    h = (7 + idlen + 7) // 8 * 8
    assert len(b) == h + 16 + 8 * n, (len(b), h, n)
    assert b[7 + idlen:h] == bytes(h - 7 - idlen), "padding not zero"
    seq, tick = struct.unpack_from("<Qq", b, h)
    values = struct.unpack_from(f"<{n}d", b, h + 16)
    assert n == len(FIELDS), n
    out = {"type": "telemetry", "twin": b[7:7 + idlen].decode("ascii"), "seq": seq,
           "status": STATUS[status], "tick_wall_unix_ns": tick}
    out.update(zip(FIELDS, values))
    return out


def same_values(test, binary, js):
    """Every field of the binary frame equals the JSON frame's (JSON null = non-finite)."""
    for k in ["twin", "seq", "status", "tick_wall_unix_ns"]:
        test.assertEqual(binary[k], js[k], k)
    for k in FIELDS:
        if js[k] is None:
            test.assertFalse(math.isfinite(binary[k]), k)
        else:
            test.assertEqual(binary[k], js[k], (k, binary["seq"]))


async def gather_msgs(ws, seconds):
    """(kind, message) for every message over `seconds`: ('bin', decoded) or ('text', json)."""
    return [("bin", decode(m)) if isinstance(m, bytes) else ("text", json.loads(m))
            for m in await collect_raw(ws, seconds)]


async def recv_text(ws, timeout=5.0):
    m = await asyncio.wait_for(ws.recv(), timeout)
    assert isinstance(m, str), f"expected a text message, got {len(m)} bytes"
    return json.loads(m)


async def recv_text_until(ws, pred, timeout=10.0):
    """Skips binary telemetry (decoded) until a text message matching pred."""
    deadline = time.monotonic() + timeout
    frames = []
    while True:
        m = await asyncio.wait_for(ws.recv(), max(0.01, deadline - time.monotonic()))
        if isinstance(m, bytes):
            frames.append(decode(m))
            continue
        msg = json.loads(m)
        if pred(msg):
            return msg, frames


def binary_frames(msgs, twin=None):
    return [m for k, m in msgs if k == "bin" and (twin is None or m["twin"] == twin)]


def texts(msgs, type_=None):
    return [m for k, m in msgs if k == "text" and (type_ is None or m.get("type") == type_)]


class BinaryStream(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = Server("--no-demo", "--history-s", "3", "--io-threads", "2")

    @classmethod
    def tearDownClass(cls):
        code = cls.s.stop()
        if code != 0:
            raise AssertionError(f"server exited {code}:\n{cls.s.output()}")

    def url(self, tid, query=""):
        return f"{self.s.ws_base}/api/v1/twins/{tid}/stream{query}"

    def test_binary_frames_carry_the_json_frames_values(self):
        tid = self.s.create({"seed": 11, "telemetry_hz": 10})["id"]

        async def go():
            async with connect(self.url(tid), subprotocols=[BIN]) as wb, \
                    connect(self.url(tid)) as wj:
                self.assertEqual(wb.subprotocol, BIN)
                self.assertIsNone(wj.subprotocol)
                hello = await recv_text(wb)  # the hello is JSON text
                self.assertEqual(hello["type"], "hello")
                self.assertEqual(hello["twin"]["id"], tid)
                await recv_text(wj)
                b, j = await asyncio.gather(gather_msgs(wb, 2.5), gather_msgs(wj, 2.5))
                return b, j

        b, j = run(go())
        self.assertEqual(texts(b), [], "telemetry came as text on the binary stream")
        frames = binary_frames(b)
        seqs = [f["seq"] for f in frames]
        self.assertGreaterEqual(len(seqs), 15)
        self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))), "seq gap")
        jframes = {m["seq"]: m for m in texts(j, "telemetry")}
        # The JSON frame's numeric fields are the binary frame's, in the same order, then the
        # fields added after the binary layout was frozen.
        any_json = next(iter(jframes.values()))
        self.assertEqual([k for k in any_json if k not in
                          ("type", "twin", "seq", "status", "tick_wall_unix_ns")],
                         FIELDS + LATER_JSON)
        common = [f for f in frames if f["seq"] in jframes]
        self.assertGreaterEqual(len(common), 15)
        for f in common:
            same_values(self, f, jframes[f["seq"]])
        self.assertTrue(all(f["status"] == "running" for f in frames))
        # And the REST history holds the same numbers.
        _, _, hist = self.s.json("GET", f"/api/v1/twins/{tid}/telemetry?last_s=2.5", expect=200)
        held = {m["seq"]: m for m in hist["items"]}
        checked = [f for f in frames if f["seq"] in held]
        self.assertGreaterEqual(len(checked), 10)
        for f in checked:
            same_values(self, f, held[f["seq"]])
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_control_messages_stay_text_and_rates_apply(self):
        tid = self.s.create({"seed": 12, "telemetry_hz": 10})["id"]

        async def go():
            out = {}
            async with connect(self.url(tid), subprotocols=["chat", BIN]) as ws:
                out["proto"] = ws.subprotocol
                await recv_text(ws)
                await ws.send(json.dumps({"op": "ping"}))
                out["pong"], _ = await recv_text_until(ws, lambda m: m.get("type") == "pong")
                await ws.send(json.dumps({"op": "fly"}))
                out["bad_op"], _ = await recv_text_until(ws, lambda m: m.get("type") == "error")
                await ws.send(b"\x53\x01")  # client messages are JSON text
                out["bin_msg"], _ = await recv_text_until(ws, lambda m: m.get("type") == "error")
                await ws.send(json.dumps({"op": "set_rate", "hz": 5}))
                await asyncio.sleep(0.5)
                await gather_msgs(ws, 0.01)
                out["strided"] = await gather_msgs(ws, 2.0)
                loop = asyncio.get_running_loop()
                await loop.run_in_executor(None, lambda: self.s.request(
                    "PUT", f"/api/v1/twins/{tid}/heading", json.dumps({"setpoint_deg": 10}),
                    {"Content-Type": "application/json"}))
                out["event"], _ = await recv_text_until(ws, lambda m: m.get("type") == "event")
                out["after"] = await gather_msgs(ws, 0.8)
            return out

        out = run(go())
        self.assertEqual(out["proto"], BIN)
        self.assertIsInstance(out["pong"]["server_time_unix_ns"], int)
        self.assertEqual(out["bad_op"]["problem"]["status"], 422)
        self.assertEqual(out["bin_msg"]["problem"]["status"], 400)
        seqs = [f["seq"] for f in binary_frames(out["strided"])]
        self.assertGreaterEqual(len(seqs), 6)
        self.assertTrue(all(b - a == 2 for a, b in zip(seqs, seqs[1:])), seqs)  # 10 Hz / 5 Hz
        self.assertTrue(all(q % 2 == 0 for q in seqs), seqs)
        self.assertEqual(out["event"]["kind"], "setpoint_changed")
        after = binary_frames(out["after"])
        self.assertTrue(after)
        self.assertEqual(after[-1]["psi_d_deg"], 10.0)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_resume_replays_in_binary_and_reports_a_gap_as_text(self):
        tid = self.s.create({"seed": 13, "telemetry_hz": 10})["id"]

        async def go():
            async with connect(self.url(tid), subprotocols=[BIN]) as ws:
                await recv_text(ws)
                first = binary_frames(await gather_msgs(ws, 1.0))
            last = first[-1]["seq"]
            await asyncio.sleep(1.0)  # offline; 3 s of history keeps these frames
            async with connect(self.url(tid), subprotocols=[BIN]) as ws:
                await recv_text(ws)
                await ws.send(json.dumps({"op": "resume", "since_seq": last}))
                short = await gather_msgs(ws, 1.5)
            await asyncio.sleep(0.5)
            async with connect(self.url(tid, "?since_seq=1"), subprotocols=[BIN]) as ws:
                self.assertEqual(ws.subprotocol, BIN)
                await recv_text(ws)
                long = await gather_msgs(ws, 1.0)
            return last, short, long

        last, short, long = run(go())
        seqs = [f["seq"] for f in binary_frames(short)]
        after = seqs[seqs.index(last + 1):] if last + 1 in seqs else []
        self.assertTrue(after, f"no replay from {last + 1}: {seqs[:12]}")
        self.assertEqual(after, list(range(last + 1, last + 1 + len(after))))
        self.assertGreaterEqual(len(after), 15)
        self.assertEqual(texts(short, "gap"), [])
        self.assertEqual(texts(short), [], "telemetry came as text")
        gaps = texts(long, "gap")
        self.assertEqual(len(gaps), 1, long[:3])
        self.assertEqual((gaps[0]["twin"], gaps[0]["from_seq"]), (tid, 2))
        # The gap (text) comes before the first (binary) frame, which follows it.
        kinds = [k for k, _ in long]
        self.assertEqual(kinds[0], "text")
        lseqs = [f["seq"] for f in binary_frames(long)]
        self.assertEqual(lseqs[0], gaps[0]["to_seq"] + 1)
        self.assertEqual(lseqs, list(range(lseqs[0], lseqs[0] + len(lseqs))))
        self.s.request("DELETE", f"/api/v1/twins/{tid}")

    def test_fleet_stream_of_two_twins_in_binary(self):
        a = self.s.create({"seed": 14, "telemetry_hz": 10})["id"]
        b = self.s.create({"seed": 15, "telemetry_hz": 10})["id"]

        async def go():
            async with connect(f"{self.s.ws_base}/api/v1/stream", subprotocols=[BIN]) as ws, \
                    connect(f"{self.s.ws_base}/api/v1/stream") as wj:
                proto = ws.subprotocol
                hello = await recv_text(ws)
                await recv_text(wj)
                sub = json.dumps({"op": "subscribe", "twins": [a, b], "hz": 5})
                await ws.send(sub)
                await wj.send(sub)
                first, jfirst = await asyncio.gather(gather_msgs(ws, 2.2), gather_msgs(wj, 2.2))
                await asyncio.sleep(1.5)  # b's first frames leave the 3 s history
                await ws.send(json.dumps({"op": "resume", "twin": b, "since_seq": 1}))
                second = await gather_msgs(ws, 0.8)
                return proto, hello, first, jfirst, second

        proto, hello, first, jfirst, second = run(go())
        self.assertEqual(proto, BIN)
        self.assertEqual(hello["type"], "hello")
        self.assertNotIn("twin", hello)
        self.assertEqual(sorted(h["twin"]["id"] for h in texts(first, "hello")), sorted([a, b]))
        self.assertEqual(texts(first, "telemetry"), [])
        jframes = {(m["twin"], m["seq"]): m for m in texts(jfirst, "telemetry")}
        for t in (a, b):
            frames = binary_frames(first, t)
            seqs = [f["seq"] for f in frames]
            self.assertGreaterEqual(len(seqs), 8, (t, seqs))
            self.assertTrue(all(y - x == 2 for x, y in zip(seqs, seqs[1:])), seqs)
            common = [f for f in frames if (t, f["seq"]) in jframes]
            self.assertGreaterEqual(len(common), 6)
            for f in common:
                same_values(self, f, jframes[(t, f["seq"])])
        gaps = [m for m in texts(second, "gap") if m["twin"] == b]
        self.assertEqual(len(gaps), 1)
        # The replay (binary, strided like the live frames: even seqs) starts right after it.
        replayed = [f["seq"] for f in binary_frames(second, b)]
        oldest = gaps[0]["to_seq"] + 1
        self.assertTrue(replayed)
        self.assertEqual(min(replayed), oldest + oldest % 2, (gaps[0], replayed[:5]))
        for t in (a, b):
            self.s.request("DELETE", f"/api/v1/twins/{t}")

    def test_unknown_or_json_subprotocols_stream_json(self):
        tid = self.s.create({"seed": 16, "telemetry_hz": 10})["id"]

        async def go(protocols):
            async with connect(self.url(tid), subprotocols=protocols) as ws:
                return ws.subprotocol, await gather_msgs(ws, 1.0)

        proto, msgs = run(go(["chat.v2", "shiptwin.bin.v2"]))
        self.assertIsNone(proto)
        self.assertEqual(binary_frames(msgs), [])
        self.assertGreaterEqual(len(texts(msgs, "telemetry")), 5)
        proto, msgs = run(go([JSON_PROTO, BIN]))  # the client's first choice wins
        self.assertEqual(proto, JSON_PROTO)
        self.assertEqual(binary_frames(msgs), [])
        self.assertGreaterEqual(len(texts(msgs, "telemetry")), 5)
        # On the wire: no Sec-WebSocket-Protocol for unknown tokens; ours when offered, even in
        # a second header line.
        for extra, want in [("Sec-WebSocket-Protocol: chat.v2\r\n", None),
                            ("", None),
                            ("Sec-WebSocket-Protocol: chat.v2, shiptwin.bin.v1\r\n", BIN),
                            ("Sec-WebSocket-Protocol: chat.v2\r\n"
                             "Sec-WebSocket-Protocol: shiptwin.bin.v1\r\n", BIN)]:
            sock, status, headers, _ = rawws.upgrade(self.s.port, f"/api/v1/twins/{tid}/stream",
                                                     extra)
            sock.close()
            self.assertEqual(status, 101, extra)
            self.assertEqual(headers.get("sec-websocket-protocol"), want, extra)
        self.s.request("DELETE", f"/api/v1/twins/{tid}")


class BinaryStreamEdges(unittest.TestCase):
    def test_access_token_works_with_the_subprotocol(self):
        read = "read-key-0123456789abcdef"
        with Server("--no-demo", "--api-key", "api-key-0123456789abcdef", "--read-key", read) as s:
            st, _, body = s.request("PUT", "/api/v1/twins/tok", {"seed": 1},
                                    headers={"Authorization": "Bearer api-key-0123456789abcdef"})
            self.assertEqual(st, 201, body)

            async def go():
                url = f"{s.ws_base}/api/v1/twins/tok/stream?hz=5&access_token={read}"
                async with connect(url, subprotocols=[BIN]) as ws:
                    return ws.subprotocol, await recv_text(ws), await gather_msgs(ws, 1.0)

            proto, hello, msgs = run(go())
            self.assertEqual(proto, BIN)
            self.assertEqual(hello["type"], "hello")
            self.assertGreaterEqual(len(binary_frames(msgs)), 3)
            sock, status, _, _ = rawws.upgrade(s.port, "/api/v1/twins/tok/stream",
                                               "Sec-WebSocket-Protocol: shiptwin.bin.v1\r\n")
            sock.close()
            self.assertEqual(status, 401)

    def test_a_stalled_binary_client_is_closed_with_1008(self):
        with Server("--no-demo", "--stall-timeout-s", "2") as s:
            # 1,000 frames/s of ~200 bytes: the kernel buffers fill within a second.
            tid = s.create({"seed": 17, "telemetry_hz": 100, "control_hz": 100,
                            "time_scale": 10})["id"]
            sock, status, headers, rest = rawws.upgrade(
                s.port, f"/api/v1/twins/{tid}/stream",
                "Sec-WebSocket-Protocol: shiptwin.bin.v1\r\n", rcvbuf=4096)
            self.assertEqual(status, 101)
            self.assertEqual(headers.get("sec-websocket-protocol"), BIN)

            def metric(name):
                for line in s.request("GET", "/metrics")[2].decode().splitlines():
                    if line.startswith(name + " "):
                        return float(line.split()[1])
                raise AssertionError(name)

            deadline = time.monotonic() + 30
            while metric("shiptwin_stream_stall_closes_total") < 1:
                self.assertLess(time.monotonic(), deadline, "the stalled client was not closed")
                time.sleep(0.25)
            self.assertGreater(metric("shiptwin_stream_frames_dropped_total"), 0)
            reader = rawws.FrameReader(sock, rest)
            _, op, payload = reader.next()
            self.assertEqual(op, 1)  # the hello, text
            self.assertEqual(json.loads(payload)["type"], "hello")
            _, op, payload = reader.next()
            self.assertEqual(op, 2)  # then binary telemetry
            self.assertEqual(decode(payload)["twin"], tid)
            self.assertEqual(reader.close_code(10.0), 1008)
            sock.close()


if __name__ == "__main__":
    main()
