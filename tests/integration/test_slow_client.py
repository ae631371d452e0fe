#!/usr/bin/python3
"""A subscriber that stops reading cannot grow the server's memory (docs/api.md "WebSocket"): a client with a
4 KiB receive buffer opens a stream of a 50 Hz twin and never reads. The test watches the server
through /metrics and /proc: the kernel buffers fill, then the connection's queue reaches its cap
(64 frames), the drop counter rises (newest frame wins), and after --stall-timeout-s without
progress the server closes the connection with 1008 — which the client sees once it reads again.
Meanwhile the server's RSS grows by less than 2 MB and a healthy client of the same twin keeps
its rate within 10 % with consecutive seqs."""
import asyncio
import json
import os
import sys
import time
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "probe"))
from harness import SANITIZED, Server, connect, main, recv_json, run  # noqa: E402

import rawws  # noqa: E402

STALL_S = 4


def rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS"):
                return int(line.split()[1])
    raise AssertionError("no VmRSS")


def scrape(s):
    out = {}
    for line in s.request("GET", "/metrics")[2].decode().splitlines():
        if line and not line.startswith("#") and "{" not in line:
            k, v = line.split()
            out[k] = float(v)
    return out


class SlowClient(unittest.TestCase):
    def test_a_stalled_reader_is_bounded_counted_and_closed_with_1008(self):
        with Server("--no-demo", "--stall-timeout-s", str(STALL_S)) as s:
            tid = s.create({"seed": 3, "telemetry_hz": 50})["id"]
            healthy_frames = []
            report = {}

            async def healthy(stop):
                async with connect(f"{s.ws_base}/api/v1/twins/{tid}/stream") as ws:
                    await recv_json(ws)  # hello
                    t0 = time.monotonic()
                    while not stop.is_set():
                        try:
                            m = await recv_json(ws, 2)
                        except asyncio.TimeoutError:
                            continue
                        if m["type"] == "telemetry":
                            healthy_frames.append((time.monotonic(), m["seq"]))
                    report["healthy_wall"] = time.monotonic() - t0

            async def stalled(stop):
                sock, status, _, rest = rawws.upgrade(s.port, f"/api/v1/twins/{tid}/stream",
                                                      rcvbuf=4096)
                self.assertEqual(status, 101)
                await asyncio.sleep(1.0)
                r0 = rss_kb(s.proc.pid)
                peak = r0
                m0 = scrape(s)
                depth_max, drops, closes = 0, [], 0
                t0 = time.monotonic()
                # Never read until the server gives up on us (bounded).
                while time.monotonic() - t0 < STALL_S + 25:
                    await asyncio.sleep(0.25)
                    peak = max(peak, rss_kb(s.proc.pid))
                    m = scrape(s)
                    depth_max = max(depth_max, m["shiptwin_stream_queue_depth_max"])
                    drops.append(m["shiptwin_stream_frames_dropped_total"]
                                 - m0["shiptwin_stream_frames_dropped_total"])
                    closes = m["shiptwin_stream_stall_closes_total"]
                    if closes >= 1:
                        break
                report["closed_after_s"] = time.monotonic() - t0
                # Read again: what the kernel held, then the close frame.
                reader = rawws.FrameReader(sock, rest)
                loop = asyncio.get_running_loop()
                report["close_code"] = await loop.run_in_executor(None, reader.close_code, 10.0)
                sock.close()
                report.update(rss_start_kb=r0, rss_peak_kb=peak, depth_max=depth_max,
                              drops=drops, stall_closes=closes)
                await asyncio.sleep(2.0)  # the healthy client keeps going after the close
                stop.set()

            async def both():
                stop = asyncio.Event()
                await asyncio.gather(healthy(stop), stalled(stop))

            run(both(), 90)
            grow_mb = (report["rss_peak_kb"] - report["rss_start_kb"]) / 1024
            rate = 0.0
            if len(healthy_frames) > 1:
                rate = (len(healthy_frames) - 1) / (healthy_frames[-1][0] - healthy_frames[0][0])
            seqs = [q for _, q in healthy_frames]
            print(json.dumps({"queue_depth_max": report["depth_max"],
                              "drops_seen": report["drops"][-1] if report["drops"] else 0,
                              "closed_after_s": round(report["closed_after_s"], 2),
                              "close_code": report["close_code"],
                              "rss_growth_mb": round(grow_mb, 3),
                              "healthy_rate_hz": round(rate, 2),
                              "healthy_frames": len(seqs)}), file=sys.stderr)
            self.assertEqual(report["stall_closes"], 1, "the stalled client was not closed")
            self.assertEqual(report["close_code"], 1008)
            self.assertEqual(report["depth_max"], 64, "the queue did not reach its cap")
            drops = report["drops"]
            self.assertGreater(drops[-1], 0, "no drops counted")
            self.assertTrue(all(b >= a for a, b in zip(drops, drops[1:])))
            self.assertGreater(len([d for d in drops if d > 0]), 1, "the drop counter did not rise")
            self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))), "healthy client gap")
            if not SANITIZED:
                self.assertLess(grow_mb, 2.0)
                self.assertLess(abs(rate - 50) / 50, 0.10, f"healthy rate {rate:.1f} Hz")
                self.assertGreater(report["closed_after_s"], STALL_S - 1)


if __name__ == "__main__":
    main()
