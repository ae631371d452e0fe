#!/usr/bin/python3
"""A fleet under load: N twins (default 100, env SHIPTWIN_LOAD_TWINS) at 50 Hz control and 10 Hz
telemetry, one fleet stream subscribed to all of them plus 20 per-twin streams, for
SHIPTWIN_LOAD_SECONDS (default 10). Reports twins created, frames per second delivered, drops,
the real-time factor and the tick lateness p50/p99 (from the /metrics histogram over the
measurement window) as one JSON line, and asserts that every client kept up without a seq gap,
nothing was dropped and the twins kept real time."""
import asyncio
import json
import os
import time
import unittest

from harness import SANITIZED, Server, connect, histogram_quantile, main, recv_json, run

N = int(os.environ.get("SHIPTWIN_LOAD_TWINS", "100"))
SECONDS = float(os.environ.get("SHIPTWIN_LOAD_SECONDS", "10"))
PER_TWIN_CLIENTS = 20


def scrape(server):
    text = server.request("GET", "/metrics")[2].decode()
    buckets, values = [], {}
    for line in text.splitlines():
        if line.startswith("#"):
            continue
        name, _, value = line.rpartition(" ")
        if name.startswith("shiptwin_tick_lateness_seconds_bucket"):
            le = name.split('le="')[1].rstrip('"}')
            buckets.append((float("inf") if le == "+Inf" else float(le), float(value)))
        else:
            values[name] = float(value)
    return buckets, values


class FleetLoad(unittest.TestCase):
    def test_fleet_under_load(self):
        with Server("--no-demo", "--max-twins", str(N + 10)) as s:
            t0 = time.monotonic()
            ids = [s.create({"name": f"load-{i}", "seed": i,
                             "sea": {"sea_state": 5, "encounter_angle_deg": 90}})["id"]
                   for i in range(N)]
            create_s = time.monotonic() - t0

            async def fleet_client(out):
                async with connect(f"{s.ws_base}/api/v1/stream") as ws:
                    await recv_json(ws)
                    await ws.send(json.dumps({"op": "subscribe", "twins": ids}))
                    await consume(ws, out)

            async def twin_client(tid, out):
                async with connect(f"{s.ws_base}/api/v1/twins/{tid}/stream") as ws:
                    await consume(ws, out)

            async def consume(ws, out):
                while time.monotonic() < out["until"]:
                    try:
                        m = json.loads(await asyncio.wait_for(ws.recv(), 1.0))
                    except asyncio.TimeoutError:
                        continue
                    if m.get("type") != "telemetry":
                        continue
                    if time.monotonic() < out["from"]:
                        out["last"][m["twin"]] = m["seq"]
                        continue
                    out["frames"] += 1
                    last = out["last"].get(m["twin"])
                    if last is not None and m["seq"] != last + 1:
                        out["gaps"] += 1
                    out["last"][m["twin"]] = m["seq"]

            async def go():
                start = time.monotonic()
                results = [{"frames": 0, "gaps": 0, "last": {}, "from": start + 2.0,
                            "until": start + 2.0 + SECONDS} for _ in range(PER_TWIN_CLIENTS + 1)]
                tasks = [fleet_client(results[0])]
                tasks += [twin_client(ids[i % N], results[i + 1]) for i in range(PER_TWIN_CLIENTS)]
                measure = asyncio.get_running_loop().run_in_executor(None, self.measure, s)
                await asyncio.gather(*tasks)
                return results, await measure

            results, (b0, v0, b1, v1, wall) = run(go(), timeout=SECONDS + 60)
            frames = sum(r["frames"] for r in results)
            gaps = sum(r["gaps"] for r in results)
            report = {
                "twins": N,
                "create_s": round(create_s, 2),
                "clients": PER_TWIN_CLIENTS + 1,
                "frames_per_s_delivered": round(frames / SECONDS, 1),
                "fleet_client_frames_per_s": round(results[0]["frames"] / SECONDS, 1),
                "seq_gaps": gaps,
                "frames_dropped": v1["shiptwin_stream_frames_dropped_total"]
                - v0["shiptwin_stream_frames_dropped_total"],
                "ticks_per_s": round((v1["shiptwin_ticks_total"] - v0["shiptwin_ticks_total"]) / wall),
                "tick_overruns": v1["shiptwin_tick_overruns_total"] - v0["shiptwin_tick_overruns_total"],
                "tick_lateness_p50_ms": round(1e3 * histogram_quantile(b0, b1, 0.50), 3),
                "tick_lateness_p99_ms": round(1e3 * histogram_quantile(b0, b1, 0.99), 3),
                "real_time_factor_min": round(v1["shiptwin_real_time_factor_min"], 4),
                "sanitized": SANITIZED,
            }
            print("FLEET-LOAD " + json.dumps(report), flush=True)
            self.assertEqual(gaps, 0)
            self.assertEqual(report["frames_dropped"], 0)
            if not SANITIZED:
                expected = (N + PER_TWIN_CLIENTS) * 10.0
                self.assertGreater(report["frames_per_s_delivered"], 0.9 * expected)
                self.assertGreaterEqual(report["real_time_factor_min"], 0.99)
                self.assertLess(report["tick_lateness_p99_ms"], 20.0)

    @staticmethod
    def measure(s):
        time.sleep(2.0)
        b0, v0 = scrape(s)
        w0 = time.monotonic()
        time.sleep(SECONDS)
        b1, v1 = scrape(s)
        return b0, v0, b1, v1, time.monotonic() - w0


if __name__ == "__main__":
    main()
