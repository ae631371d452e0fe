#!/usr/bin/python3
"""--state-dir against the real binary (docs/api.md "Snapshots"):

- bit for bit: a paused twin is forecast 3 s ahead (with its trajectory) by the uninterrupted
  server; the server is stopped (SIGTERM: final snapshot) and started again on the same folder;
  the restored twin has the same state to the last bit, answers the same forecast, and once
  resumed its live telemetry equals the forecast's trajectory frame for frame;
- a running twin continues from the simulated time it had, with its seq, name, configuration and
  event log, plus a `restored` event; /readyz only turns 200 after the restore;
- kill -9 loses at most one --snapshot-interval-s;
- a damaged record is reported and skipped, the damaged file is kept aside, the other twins come
  back and the server starts; a file of garbage does not stop it either;
- nothing planted in the folder is written through or read: symbolic links (to a file, to a
  folder, dangling) in place of the temporary file, the lock file, the snapshot and the names of
  the kept-aside copies; a stale temporary file does not block snapshots; a kept-aside copy has
  the original's mode, never more;
- snapshots that fail (the snapshot's name taken by a folder, the folder replaced by a file):
  /readyz answers 503 with the reason after 3 failures in a row and 200 again after a good one;
  a failed final snapshot is an error line and exit status 3.
"""
import json
import os
import re
import shutil
import signal
import stat
import sys
import tempfile
import time
import unittest

from harness import SANITIZED, Server, connect, main, recv_json, run, wait_for

SNAPSHOT = "twins.snapshot"


def read(path):
    with open(path, "rb") as f:
        return f.read()


def write(path, data):
    with open(path, "wb") as f:
        f.write(data)


def twin(s, tid):
    return s.json("GET", f"/api/v1/twins/{tid}", expect=200)[2]


class Restore(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="shiptwin-restore-")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def server(self, *args):
        return Server("--no-demo", "--state-dir", self.dir, "--history-s", "60", *args)

    def test_a_restored_twin_continues_bit_for_bit(self):
        horizon = 3.0
        with self.server() as s:
            tid = s.create({"name": "exact", "seed": 77, "telemetry_hz": 50,
                            "sea": {"sea_state": 5, "encounter_angle_deg": 90}})["id"]
            time.sleep(1.0)
            s.json("PUT", f"/api/v1/twins/{tid}/heading", {"setpoint_deg": 15}, expect=200)
            time.sleep(0.5)
            s.json("POST", f"/api/v1/twins/{tid}/pause", expect=200)
            before = twin(s, tid)
            events_before = s.json("GET", f"/api/v1/twins/{tid}/events")[2]["items"]
            forecast = s.json("POST", f"/api/v1/twins/{tid}/forecast",
                              {"horizon_s": horizon, "include_trajectory": True}, expect=200)[2]
            self.assertEqual(s.stop(), 0)
        with self.server() as s:
            after = twin(s, tid)
            # Same state to the last printed digit (shortest round-trip: equal text = equal bits).
            for key in ("t_s", "seq", "status", "config", "state", "name", "metrics"):
                self.assertEqual(after[key], before[key], key)
            events = s.json("GET", f"/api/v1/twins/{tid}/events")[2]["items"]
            self.assertEqual(events[:len(events_before)], events_before)
            self.assertEqual(events[-1]["kind"], "restored")
            self.assertEqual(events[-1]["event_id"], events_before[-1]["event_id"] + 1)
            again = s.json("POST", f"/api/v1/twins/{tid}/forecast",
                           {"horizon_s": horizon, "include_trajectory": True}, expect=200)[2]
            for key in ("t_s", "seq", "state", "metrics", "trajectory"):
                self.assertEqual(again[key], forecast[key], key)
            # Resumed, the live twin produces exactly the predicted trajectory.
            s.json("POST", f"/api/v1/twins/{tid}/resume", expect=200)
            end_seq = forecast["seq"]
            wait_for(lambda: twin(s, tid)["seq"] >= end_seq, horizon * (10 if SANITIZED else 3) + 10,
                     "the live twin to pass the horizon", interval=0.05)
            items = s.json("GET", f"/api/v1/twins/{tid}/telemetry?last_s=60")[2]["items"]
            live = {f["t_s"]: f for f in items if before["seq"] < f["seq"] <= end_seq}
            compared = 0
            points = [p for p in forecast["trajectory"] if p["t_s"] > before["t_s"]]
            for point in points:
                f = live.get(point["t_s"])
                self.assertIsNotNone(f, f"no live frame at t {point['t_s']}")
                for key, value in point.items():
                    if key in f:
                        self.assertEqual(f[key], value, f"{key} at t {point['t_s']}")
                        compared += 1
            self.assertGreaterEqual(len(points), int(horizon * 50) - 1)
            print(f"bit-exact: {len(points)} frames, {compared} values equal "
                  f"after the restart", file=sys.stderr)

    def test_running_twins_come_back_where_they_were_and_readiness_waits(self):
        with self.server() as s:
            a = s.create({"name": "running one", "seed": 1, "time_scale": 2})["id"]
            b = s.create({"name": "faulty?", "seed": 2})["id"]
            time.sleep(1.0)
            va = twin(s, a)
            self.assertEqual(s.stop(), 0)
            t_stop = va["t_s"]
        with self.server() as s:
            ra = twin(s, a)
            self.assertGreaterEqual(ra["t_s"], t_stop)
            self.assertEqual(ra["name"], "running one")
            self.assertEqual(ra["config"], va["config"])
            self.assertEqual(ra["status"], "running")
            self.assertEqual(twin(s, b)["name"], "faulty?")
            kinds = [e["kind"] for e in s.json("GET", f"/api/v1/twins/{a}/events")[2]["items"]]
            self.assertEqual(kinds[-1], "restored")
            # The stream carries on from the restored seq (no gap, no repeat).
            async def frames():
                async with connect(f"{s.ws_base}/api/v1/twins/{a}/stream") as ws:
                    hello = await recv_json(ws)
                    first = await recv_json(ws)
                    return hello, first
            hello, first = run(frames())
            self.assertEqual(first["type"], "telemetry")
            self.assertGreater(first["seq"], va["seq"])
            self.assertEqual(hello["twin"]["t_s"] >= t_stop, True)
            metrics = s.request("GET", "/metrics")[2].decode()
            self.assertIn("shiptwin_twins_restored_total 2", metrics)
            self.assertTrue(any("restored twins from snapshot" in l and "twins=2" in l
                                for l in s.stderr_lines))

    def test_kill_9_loses_at_most_one_interval(self):
        interval = 1.0
        with self.server("--snapshot-interval-s", str(interval)) as s:
            tid = s.create({"name": "crash", "seed": 9, "time_scale": 4})["id"]
            time.sleep(3.3)
            t_kill = twin(s, tid)["t_s"]
            s.proc.send_signal(signal.SIGKILL)
            s.proc.wait(5)
            s._close_pipes()
        with self.server() as s:
            t_back = twin(s, tid)["t_s"]
            lost_sim_s = t_kill - t_back
            # At most one interval of wall time, at time_scale 4, plus what one snapshot takes.
            bound = 4 * (interval + (0.5 if SANITIZED else 0.15))
            print(f"kill -9: restored at t {t_back} s, killed at {t_kill} s: lost "
                  f"{lost_sim_s:.2f} simulated s = {lost_sim_s / 4:.2f} wall s "
                  f"(interval {interval} s)", file=sys.stderr)
            self.assertGreater(t_back, 0)
            self.assertLessEqual(lost_sim_s, bound)
            self.assertGreaterEqual(lost_sim_s, 0)

    def test_damaged_snapshots_are_reported_skipped_and_kept_aside(self):
        with self.server() as s:
            ids = [s.create({"name": f"t{i}", "seed": i})["id"] for i in range(3)]
            self.assertEqual(s.stop(), 0)
        path = os.path.join(self.dir, SNAPSHOT)
        data = bytearray(read(path))
        record = (len(data) - 28) // 3
        data[28 + record + record // 2] ^= 0xFF  # the middle record's payload
        write(path, bytes(data))
        with self.server() as s:
            back = [tid for tid in ids if s.request("GET", f"/api/v1/twins/{tid}")[0] == 200]
            self.assertEqual(len(back), 2)
            self.assertTrue(any("snapshot record skipped" in l for l in s.stderr_lines))
            aside = [f for f in os.listdir(self.dir) if f.startswith(SNAPSHOT + ".bad-")]
            self.assertEqual(len(aside), 1)
            self.assertEqual(read(os.path.join(self.dir, aside[0])), bytes(data))
            self.assertEqual(s.request("GET", "/readyz")[0], 200)
            self.assertEqual(s.stop(), 0)
        # The next good snapshot replaced the damaged one: a clean start now.
        with self.server() as s:
            self.assertEqual(sum(s.request("GET", f"/api/v1/twins/{t}")[0] == 200 for t in ids), 2)
            self.assertFalse(any("skipped" in l for l in s.stderr_lines))
            self.assertEqual(s.stop(), 0)
        # Truncated in the middle of the last record, then garbage: the start never fails.
        write(path, read(path)[:-50])
        with self.server() as s:
            self.assertEqual(s.request("GET", "/readyz")[0], 200)
            self.assertEqual(s.stop(), 0)
        write(path, os.urandom(5000))
        with self.server() as s:
            self.assertEqual(s.request("GET", "/readyz")[0], 200)
            self.assertEqual(s.json("GET", "/api/v1/twins")[2]["items"], [])
        self.assertGreaterEqual(len([f for f in os.listdir(self.dir) if ".bad-" in f]), 2)

    def test_a_second_server_cannot_share_the_folder(self):
        with self.server() as s:
            with self.assertRaises(RuntimeError) as ctx:
                self.server()
            self.assertIn("another shiptwin-server", str(ctx.exception))
            self.assertEqual(s.request("GET", "/readyz")[0], 200)


def mode(path):
    return stat.S_IMODE(os.lstat(path).st_mode)


def metric(s, name):
    for line in s.request("GET", "/metrics")[2].decode().splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    return None


class PlantedFiles(unittest.TestCase):
    """Whoever can write in the state folder must not get the server to write or read elsewhere."""

    def setUp(self):
        self.root = tempfile.mkdtemp(prefix="shiptwin-planted-")
        self.dir = os.path.join(self.root, "state")
        os.mkdir(self.dir, 0o700)
        self.outside = os.path.join(self.root, "outside")
        os.mkdir(self.outside, 0o700)

    def tearDown(self):
        shutil.rmtree(self.root, ignore_errors=True)

    def server(self, *args):
        return Server("--no-demo", "--state-dir", self.dir, *args)

    def secret(self, name, data=b"top secret\n", perm=0o600):
        path = os.path.join(self.outside, name)
        write(path, data)
        os.chmod(path, perm)
        return path

    def assert_untouched(self, path, data, perm):
        self.assertEqual(read(path), data, path)
        self.assertEqual(mode(path), perm, path)

    def test_links_in_place_of_the_temporary_and_the_lock_file_are_not_followed(self):
        for kind in ("file", "folder", "dangling"):
            with self.subTest(kind=kind):
                shutil.rmtree(self.dir)
                os.mkdir(self.dir, 0o700)
                targets = {}
                for name in ("twins.snapshot.tmp", "lock"):
                    if kind == "file":
                        target = self.secret(name + ".target")
                    elif kind == "folder":
                        target = os.path.join(self.outside, name + ".dir")
                        os.makedirs(target, exist_ok=True)
                    else:
                        target = os.path.join(self.outside, name + ".missing")
                        if os.path.exists(target):
                            os.unlink(target)
                    os.symlink(target, os.path.join(self.dir, name))
                    targets[name] = target
                with self.server("--snapshot-interval-s", "0.2") as s:
                    tid = s.create({"name": "planted", "seed": 3})["id"]
                    wait_for(lambda: (metric(s, "shiptwin_snapshots_total") or 0) >= 2, 20,
                             "two periodic snapshots", interval=0.05)
                    self.assertEqual(metric(s, "shiptwin_snapshot_failures_total"), 0)
                    self.assertEqual(s.stop(), 0)
                for name, target in targets.items():
                    if kind == "file":
                        self.assert_untouched(target, b"top secret\n", 0o600)
                    elif kind == "folder":
                        self.assertEqual(os.listdir(target), [], target)
                    else:
                        self.assertFalse(os.path.lexists(target), f"{target} was created")
                self.assertFalse(os.path.islink(os.path.join(self.dir, "lock")))
                snap = os.path.join(self.dir, SNAPSHOT)
                self.assertTrue(stat.S_ISREG(os.lstat(snap).st_mode))
                self.assertEqual(mode(snap) & 0o077, 0, "the snapshot is private")
                # The next start removes what a crash (or anyone) left under the temporary name,
                # never what a link points at, and restores the twin.
                with self.server() as s:
                    self.assertEqual(twin(s, tid)["name"], "planted")
                    self.assertEqual([f for f in os.listdir(self.dir) if ".tmp" in f], [])
                    self.assertEqual(s.stop(), 0)
                if kind == "file":
                    for target in targets.values():
                        self.assert_untouched(target, b"top secret\n", 0o600)

    def test_a_stale_temporary_file_does_not_block_snapshots(self):
        # What a kill -9 during a write leaves (under the old fixed name and under the unique
        # names); a folder under such a name cannot be removed and must not matter either.
        write(os.path.join(self.dir, "twins.snapshot.tmp"), b"half a snapshot")
        write(os.path.join(self.dir, "twins.snapshot.tmp-0123456789abcdef"), b"another")
        os.mkdir(os.path.join(self.dir, "twins.snapshot.tmp-dir"))
        with self.server("--snapshot-interval-s", "0.2") as s:
            tid = s.create({"name": "after a crash", "seed": 4})["id"]
            wait_for(lambda: (metric(s, "shiptwin_snapshots_total") or 0) >= 2, 20,
                     "two periodic snapshots", interval=0.05)
            self.assertEqual(metric(s, "shiptwin_snapshot_failures_total"), 0)
            self.assertEqual(sorted(f for f in os.listdir(self.dir) if ".tmp" in f),
                             ["twins.snapshot.tmp-dir"])
            self.assertEqual(s.stop(), 0)
        with self.server() as s:
            self.assertEqual(twin(s, tid)["name"], "after a crash")

    def make_snapshot(self, twins=2):
        with self.server() as s:
            ids = [s.create({"name": f"t{i}", "seed": i})["id"] for i in range(twins)]
            self.assertEqual(s.stop(), 0)
        return ids

    def test_a_linked_snapshot_is_neither_read_nor_copied(self):
        ids = self.make_snapshot()
        good = read(os.path.join(self.dir, SNAPSHOT))
        path = os.path.join(self.dir, SNAPSHOT)
        for kind in ("good snapshot", "damaged file", "folder", "dangling"):
            with self.subTest(kind=kind):
                for f in os.listdir(self.dir):
                    if f.startswith(SNAPSHOT):
                        p = os.path.join(self.dir, f)
                        shutil.rmtree(p) if os.path.isdir(p) and not os.path.islink(p) \
                            else os.unlink(p)
                data = good if kind == "good snapshot" else good[:-40]
                if kind in ("good snapshot", "damaged file"):
                    target = self.secret(kind.replace(" ", "-"), data, 0o600)
                elif kind == "folder":
                    target = os.path.join(self.outside, "a-folder")
                    os.makedirs(target, exist_ok=True)
                else:
                    target = os.path.join(self.outside, "nothing-here")
                os.symlink(target, path)
                with self.server() as s:
                    # Not followed: nothing restored, reported, and the server is ready.
                    self.assertEqual(s.json("GET", "/api/v1/twins")[2]["items"], [])
                    for tid in ids:
                        self.assertEqual(s.request("GET", f"/api/v1/twins/{tid}")[0], 404)
                    self.assertTrue(any("not a regular file" in l and "ERROR" in l
                                        for l in s.stderr_lines), s.output())
                    self.assertEqual(s.request("GET", "/readyz")[0], 200)
                    self.assertEqual([f for f in os.listdir(self.dir) if ".bad-" in f], [])
                    self.assertEqual(s.stop(), 0)
                # The final snapshot replaced the link itself.
                self.assertTrue(stat.S_ISREG(os.lstat(path).st_mode))
                if kind in ("good snapshot", "damaged file"):
                    self.assert_untouched(target, data, 0o600)
                elif kind == "folder":
                    self.assertEqual(os.listdir(target), [])
                else:
                    self.assertFalse(os.path.lexists(target))

    def test_a_kept_aside_copy_is_never_wider_and_never_written_through_a_link(self):
        self.make_snapshot(3)
        path = os.path.join(self.dir, SNAPSHOT)
        good = read(path)
        damaged = bytearray(good)
        damaged[len(damaged) // 2] ^= 0xFF
        damaged = bytes(damaged)
        victim = self.secret("victim")
        for perm in (0o600, 0o640, 0o400, 0o644):
            with self.subTest(mode=oct(perm)):
                for f in os.listdir(self.dir):
                    if ".bad-" in f:
                        os.unlink(os.path.join(self.dir, f))
                write(path, damaged)
                os.chmod(path, perm)
                # Links under every name the copy could take in the next minute: to a file,
                # dangling; the copy must go to a free name, and neither target be touched.
                now = int(time.time())
                for t in range(now - 1, now + 60):
                    os.symlink(victim, f"{path}.bad-{t}")
                    os.symlink(os.path.join(self.outside, f"gone-{t}"), f"{path}.bad-{t}-1")
                old_umask = os.umask(0)
                try:
                    with self.server() as s:
                        self.assertTrue(any("snapshot record skipped" in l
                                            for l in s.stderr_lines))
                        self.assertEqual(s.stop(), 0)
                finally:
                    os.umask(old_umask)
                copies = [f for f in os.listdir(self.dir)
                          if ".bad-" in f and not os.path.islink(os.path.join(self.dir, f))]
                self.assertEqual(len(copies), 1, copies)
                self.assertTrue(re.fullmatch(r"twins\.snapshot\.bad-\d+-2", copies[0]), copies)
                copy = os.path.join(self.dir, copies[0])
                self.assertEqual(read(copy), damaged)
                self.assertEqual(mode(copy), perm & 0o666)
                self.assert_untouched(victim, b"top secret\n", 0o600)
                self.assertEqual([f for f in os.listdir(self.outside) if f.startswith("gone-")],
                                 [])
                for f in os.listdir(self.dir):
                    if os.path.islink(os.path.join(self.dir, f)):
                        os.unlink(os.path.join(self.dir, f))


class FailingSnapshots(unittest.TestCase):
    """Snapshots that cannot be written are visible: /readyz, /metrics, the log, the exit status.
    The tests run as root, so permissions stop nothing: the snapshot's name is taken by a
    folder (rename fails with EISDIR), or the state folder is replaced by a file (ENOTDIR)."""

    INTERVAL = 0.2

    def setUp(self):
        self.root = tempfile.mkdtemp(prefix="shiptwin-failing-")
        self.dir = os.path.join(self.root, "state")

    def tearDown(self):
        shutil.rmtree(self.root, ignore_errors=True)

    def break_snapshots(self, how):
        if how == "folder in the way":
            path = os.path.join(self.dir, SNAPSHOT)
            os.unlink(path)
            os.mkdir(path)
            write(os.path.join(path, "keep"), b"x")
        else:  # the folder replaced by a file
            os.rename(self.dir, self.dir + ".moved")
            write(self.dir, b"not a folder")

    def repair(self, how):
        if how == "folder in the way":
            shutil.rmtree(os.path.join(self.dir, SNAPSHOT))
        else:
            os.unlink(self.dir)
            os.rename(self.dir + ".moved", self.dir)

    def test_readyz_is_503_while_snapshots_fail_and_200_after_a_good_one(self):
        for how in ("folder in the way", "folder replaced by a file"):
            with self.subTest(how=how):
                shutil.rmtree(self.root)
                os.mkdir(self.root)
                with Server("--no-demo", "--state-dir", self.dir,
                            "--snapshot-interval-s", str(self.INTERVAL)) as s:
                    s.create({"name": "kept", "seed": 5})
                    wait_for(lambda: (metric(s, "shiptwin_snapshots_total") or 0) >= 1, 20,
                             "a good snapshot", interval=0.05)
                    self.assertEqual(metric(s, "shiptwin_snapshot_consecutive_failures"), 0)
                    self.assertEqual(s.request("GET", "/readyz")[0], 200)
                    self.break_snapshots(how)
                    status, hdrs, body = wait_for(
                        lambda: (lambda r: r if r[0] == 503 else None)(s.request("GET", "/readyz")),
                        30, "/readyz to answer 503", interval=0.05)
                    problem = json.loads(body)
                    self.assertIn("application/problem+json", hdrs.get("content-type", ""))
                    self.assertIn("snapshots failing", problem["detail"])
                    self.assertIn("in a row", problem["detail"])
                    self.assertGreaterEqual(metric(s, "shiptwin_snapshot_consecutive_failures"), 3)
                    self.assertGreaterEqual(metric(s, "shiptwin_snapshot_failures_total"), 3)
                    self.assertEqual(s.request("GET", "/livez")[0], 200)
                    self.assertTrue(any("snapshots failing" in l and "ERROR" in l
                                        for l in s.stderr_lines), s.output())
                    self.repair(how)
                    wait_for(lambda: s.request("GET", "/readyz")[0] == 200, 30,
                             "/readyz to turn 200 again", interval=0.05)
                    self.assertEqual(metric(s, "shiptwin_snapshot_consecutive_failures"), 0)
                    self.assertEqual(s.stop(), 0)

    def test_a_failed_final_snapshot_is_an_error_and_a_non_zero_exit(self):
        for how in ("folder in the way", "folder replaced by a file"):
            with self.subTest(how=how):
                shutil.rmtree(self.root)
                os.mkdir(self.root)
                # A long interval: only the final snapshot is attempted after the break.
                with Server("--no-demo", "--state-dir", self.dir,
                            "--snapshot-interval-s", "3600") as s:
                    self.assertEqual(s.stop(), 0)  # writes the first file
                with Server("--no-demo", "--state-dir", self.dir,
                            "--snapshot-interval-s", "3600") as s:
                    s.create({"name": "the last one", "seed": 6})
                    self.break_snapshots(how)
                    code = s.stop()
                    self.assertEqual(code, 3, s.output())
                    lines = [l for l in s.stderr_lines if "final snapshot" in l]
                    self.assertTrue(lines and all("ERROR" in l for l in lines), s.output())
                    self.assertTrue(any("failed" in l for l in lines), lines)
                    self.assertFalse(any("INFO final snapshot" in l for l in s.stderr_lines))


if __name__ == "__main__":
    main()
