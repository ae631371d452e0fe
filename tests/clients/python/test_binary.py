#!/usr/bin/python3
"""The shiptwin.bin.v1 decoder: on frames built by hand from docs/api.md's layout (padding,
sizes, refusals), and on the live server: a binary and a JSON stream of the same twin at the
same time, every frame of one seq compared value for value (JSON null = NaN/inf in binary)."""
import asyncio
import math
import struct
import unittest

from clienttest import Server, main, shiptwin
from shiptwin.binary import FIELDS, FrameError, decode_frame, encode_frame


def frame_by_hand(twin, seq, wall, status, values):
    """docs/api.md's table, written out independently of encode_frame."""
    l = len(twin)
    h = (7 + l + 7) // 8 * 8
    b = bytes([0x53, 1, 1, status]) + struct.pack("<H", 20) + bytes([l]) + twin.encode()
    b += bytes(h - len(b))
    return b + struct.pack("<Q", seq) + struct.pack("<q", wall) + struct.pack("<20d", *values)


class Decoder(unittest.TestCase):
    def test_layout(self):
        self.assertEqual(len(FIELDS), 20)
        self.assertEqual(FIELDS[0], "t_s")
        self.assertEqual(FIELDS[-1], "rsr_roll_rate_pct")
        for twin, size in (("my-ship", 192), ("abcdefghij", 200), ("a", 184), ("abcdefgh", 192), ("abcdefghi", 192)):
            vals = [i * 1.5 - 3 for i in range(20)]
            b = frame_by_hand(twin, 2 ** 40 + 7, -5, 2, vals)
            self.assertEqual(len(b), size, twin)
            f = decode_frame(b)
            self.assertEqual((f["type"], f["twin"], f["seq"], f["tick_wall_unix_ns"], f["status"]),
                             ("telemetry", twin, 2 ** 40 + 7, -5, "faulted"))
            self.assertEqual([f[k] for k in FIELDS], vals)
            self.assertEqual(encode_frame(f), b)

    def test_non_finite_values(self):
        vals = [0.0] * 20
        vals[1], vals[2], vals[3] = math.nan, math.inf, -math.inf
        f = decode_frame(frame_by_hand("x", 1, 0, 0, vals))
        self.assertTrue(math.isnan(f["phi_deg"]))
        self.assertEqual((f["p_deg_s"], f["psi_deg"], f["status"]), (math.inf, -math.inf, "running"))

    def test_refusals(self):
        good = frame_by_hand("my-ship", 1, 0, 1, [0.0] * 20)
        for bad in (good[:7], b"T" + good[1:], good[:1] + b"\2" + good[2:],
                    good[:2] + b"\2" + good[3:], good[:4] + struct.pack("<H", 21) + good[6:],
                    good[:-8], good + b"\0", good[:3] + b"\7" + good[4:]):
            with self.assertRaises(FrameError):
                decode_frame(bad)


class AgainstJson(unittest.TestCase):
    def test_same_seq_same_values(self):
        async def collect(twin, binary, n):
            out = {}
            async with twin.astream(binary=binary, types={"telemetry"}) as st:
                while len(out) < n:
                    msg = await asyncio.wait_for(st.__anext__(), 10)
                    out[msg["seq"]] = msg
                return out, st.subprotocol

        async def both(twin):
            return await asyncio.gather(collect(twin, True, 30), collect(twin, False, 30))

        with Server("--no-demo") as s:
            client = shiptwin.Client(s.base)
            twin = client.create_twin(id="bin-json", sea={"sea_state": 5}, seed=3,
                                      controller={"mode": "vsc"})
            (binf, binproto), (jsonf, jsonproto) = asyncio.run(asyncio.wait_for(both(twin), 60))
            self.assertEqual((binproto, jsonproto), ("shiptwin.bin.v1", "shiptwin.json.v1"))
            common = sorted(set(binf) & set(jsonf))
            self.assertGreaterEqual(len(common), 20)
            moving = 0
            for seq in common:
                b, j = binf[seq], jsonf[seq]
                for k in ("twin", "seq", "tick_wall_unix_ns", "status"):
                    self.assertEqual(b[k], j[k], (seq, k))
                for k in FIELDS:
                    if j[k] is None:
                        self.assertFalse(math.isfinite(b[k]), (seq, k))
                    else:
                        self.assertEqual(b[k], j[k], (seq, k))  # bit for bit, not approximately
                moving += b["phi_deg"] != 0.0
            self.assertGreater(moving, 10)  # real values, not zeros
            twin.delete()

    def test_fleet_stream_binary(self):
        with Server("--no-demo") as s:
            client = shiptwin.Client(s.base)
            for t in ("fa", "fb"):
                client.create_twin(id=t, seed=2)
            with client.fleet_stream(["fa", "fb"], binary=True, types={"telemetry"}) as st:
                frames = [st.next_message(timeout=10) for _ in range(20)]
                self.assertEqual(st.subprotocol, shiptwin.SUBPROTOCOL)
            self.assertEqual({f["twin"] for f in frames}, {"fa", "fb"})
            for twin in ("fa", "fb"):
                seqs = [f["seq"] for f in frames if f["twin"] == twin]
                self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))), twin)
            self.assertTrue(all(set(shiptwin.BINARY_FIELDS) <= set(f) for f in frames))


if __name__ == "__main__":
    main()
