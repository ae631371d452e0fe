#!/usr/bin/python3
"""Streams that survive a dropped connection: the client talks to the server through a loopback
proxy that cuts every connection mid-stream and refuses new ones for a second (the server goes
on producing frames meanwhile). The stream must reconnect, send {"op": "resume", "since_seq": N}
with N the last seq it yielded, and yield every seq exactly once, in order — without the resume
the frames of the outage would be missing. Also: a `gap` message when the server no longer
holds the frames (--history-s 0), the fleet stream (re-subscribe and resume per twin, async),
the binary subprotocol across a reconnect, and the end of a stream when its twin is deleted."""
import asyncio
import tempfile
import time
import unittest

from clienttest import DropProxy, Server, main, shiptwin


def outage(proxy, seconds=1.0):
    proxy.refusing = True
    cut = proxy.drop_all()
    time.sleep(seconds)
    proxy.refusing = False
    return cut


class Resume(unittest.TestCase):
    def check_contiguous(self, seqs):
        self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))), seqs)

    def test_twin_stream_resumes_after_drop(self):
        with Server("--no-demo") as s, DropProxy(s.port) as proxy:
            client = shiptwin.Client(proxy.base)
            twin = client.create_twin(id="r1", seed=1)
            with twin.stream(types={"telemetry", "gap"}) as st:
                seqs = [st.next_message(timeout=10)["seq"] for _ in range(10)]
                self.assertEqual(st.connects, 1)
                self.assertEqual(st.resumes, [])
                before = seqs[-1]
                self.assertGreaterEqual(outage(proxy), 1)
                t_back = time.monotonic()
                for _ in range(25):
                    msg = st.next_message(timeout=15)
                    self.assertEqual(msg["type"], "telemetry", msg)
                    seqs.append(msg["seq"])
                self.check_contiguous(seqs)
                self.assertGreaterEqual(st.connects, 2)
                self.assertEqual(st.resumes[0], {"op": "resume", "since_seq": before})
                # Frames of the outage came as replays (faster than live), then live ones.
                live_seq = client.get_twin("r1").seq
                self.assertGreater(live_seq, before + 8)
                self.assertLess(time.monotonic() - t_back, 10)

    def test_gap_when_frames_are_gone(self):
        with Server("--no-demo", "--history-s", "0") as s, DropProxy(s.port) as proxy:
            twin = shiptwin.Client(proxy.base).create_twin(id="g1", seed=1)
            with twin.stream(types={"telemetry", "gap"}) as st:
                last = [st.next_message(timeout=10) for _ in range(5)][-1]["seq"]
                outage(proxy)
                msg = st.next_message(timeout=15)
                self.assertEqual(msg["type"], "gap", msg)
                self.assertEqual(msg["from_seq"], last + 1)
                self.assertGreater(msg["to_seq"], last + 5)
                nxt = st.next_message(timeout=10)
                self.assertEqual(nxt["type"], "telemetry")
                self.assertGreater(nxt["seq"], last)

    def test_binary_stream_resumes(self):
        with Server("--no-demo") as s, DropProxy(s.port) as proxy:
            twin = shiptwin.Client(proxy.base).create_twin(id="b1", seed=1)
            with twin.stream(binary=True, types={"telemetry"}) as st:
                seqs = [st.next_message(timeout=10)["seq"] for _ in range(5)]
                self.assertEqual(st.subprotocol, shiptwin.SUBPROTOCOL)
                outage(proxy)
                seqs += [st.next_message(timeout=15)["seq"] for _ in range(20)]
                self.check_contiguous(seqs)
                self.assertGreaterEqual(st.connects, 2)

    def test_fleet_stream_async(self):
        async def run(client):
            frames = {"f1": [], "f2": []}
            st = client.afleet_stream(["f1", "f2"], types={"telemetry", "gap"})
            async with st:
                async def take(n):
                    got = 0
                    while got < n:
                        msg = await asyncio.wait_for(st.__anext__(), 15)
                        self.assertEqual(msg["type"], "telemetry", msg)
                        frames[msg["twin"]].append(msg["seq"])
                        got += 1
                await take(20)
                await asyncio.get_running_loop().run_in_executor(None, outage, proxy)
                await take(40)
            return frames, st

        with Server("--no-demo") as s, DropProxy(s.port) as proxy:
            client = shiptwin.Client(proxy.base)
            for t in ("f1", "f2"):
                client.create_twin(id=t, seed=1)
            frames, st = asyncio.run(asyncio.wait_for(run(client), 60))
            for t, seqs in frames.items():
                self.assertGreater(len(seqs), 10, t)
                self.check_contiguous(seqs)
            self.assertEqual(sorted(op["twin"] for op in st.resumes), ["f1", "f2"])
            self.assertTrue(all(op["op"] == "resume" and op["since_seq"] >= 0 for op in st.resumes))

    def test_server_restart(self):
        # SIGTERM closes the stream (1001); the restarted server restores the twin from its
        # snapshot (seq continues, no history): every seq is then yielded or inside a gap.
        with tempfile.TemporaryDirectory() as state:
            s1 = Server("--no-demo", "--state-dir", state)
            try:
                with DropProxy(s1.port) as proxy:
                    twin = shiptwin.Client(proxy.base).create_twin(id="rs", seed=1)
                    with twin.stream(types={"telemetry", "gap"}, max_reconnects=20) as st:
                        msgs = [st.next_message(timeout=10) for _ in range(10)]
                        self.assertEqual(s1.stop(), 0)
                        s2 = Server("--no-demo", "--state-dir", state)
                        try:
                            proxy.target_port = s2.port
                            msgs += [st.next_message(timeout=30) for _ in range(10)]
                        finally:
                            s2.stop()
                        self.assertGreaterEqual(st.connects, 2)
            finally:
                s1.kill()
        covered = []
        for m in msgs:
            if m["type"] == "gap":
                covered += range(m["from_seq"], m["to_seq"] + 1)
            else:
                covered.append(m["seq"])
        self.check_contiguous(covered)

    def test_deleted_twin_ends_the_stream(self):
        with Server("--no-demo") as s:
            client = shiptwin.Client(s.base)
            twin = client.create_twin(id="d1")
            with twin.stream() as st:
                self.assertEqual(st.next_message(timeout=10)["type"], "hello")
                twin.delete()
                kinds = []
                deadline = time.monotonic() + 10
                with self.assertRaises(StopIteration):
                    while time.monotonic() < deadline:
                        msg = st.next_message(timeout=10)
                        kinds.append(msg.get("kind"))
                self.assertIn("deleted", kinds)
                with self.assertRaises(StopIteration):  # ended for good: no reconnect
                    st.next_message(timeout=5)
                self.assertEqual(st.connects, 1)


if __name__ == "__main__":
    main()
