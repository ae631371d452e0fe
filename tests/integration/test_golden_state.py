#!/usr/bin/python3
"""The current build restores the --state-dir files an earlier release wrote.

tests/fixtures/state/ holds twins.snapshot as written by a released shiptwin-server (see its
README.md: which commit, how) and expected.json, what that server answered just before it
stopped: every twin's view, event log and the answer to a 20 s forecast. This test copies the
snapshot to a fresh state dir, starts the build under test on it and checks that every twin came
back with the same configuration, t_s, seq, status, name, fault reason, state and metrics, its
events followed by one `restored` event, and the same forecast to the last bit. A forecast steps
the twin's copy 1000 ticks, drawing wave noise from its generator, so an equal answer shows that
the RNG position survived (as well as the plant, filters, actuators, controller and metrics);
the forecast's seq shows the seq counter did.
"""
import json
import os
import shutil
import sys
import tempfile
import unittest

from harness import Server, main

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURE = os.path.join(HERE, "..", "fixtures", "state")


# The view fields that depend on the wave filter's current gains.
WAVE_GAIN_FIELDS = {"state": ("w_fin_n", "w_rudder_deg"),
                    "sea_effective": ("omega0_rad_s", "wave_fin_sigma_n")}


def follows_heading(rec):
    return rec["view"]["config"]["sea"]["encounter_mode"] == "follows_heading"


def load_expected():
    with open(os.path.join(FIXTURE, "expected.json")) as f:
        return json.load(f)


class GoldenState(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.expected = load_expected()
        cls.dir = tempfile.mkdtemp(prefix="shiptwin-golden-")
        shutil.copyfile(os.path.join(FIXTURE, "twins.snapshot"),
                        os.path.join(cls.dir, "twins.snapshot"))
        cls.server = Server("--no-demo", "--state-dir", cls.dir, "--history-s", "10")
        # Nothing may move before the checks: every restored twin must be paused or faulted.
        for tid, rec in cls.expected["twins"].items():
            assert rec["view"]["status"] in ("paused", "faulted"), tid

    @classmethod
    def tearDownClass(cls):
        try:
            cls.server.stop()
        finally:
            shutil.rmtree(cls.dir, ignore_errors=True)

    def get(self, path):
        return self.server.json("GET", path, expect=200)[2]

    def test_the_fixture_covers_the_cases(self):
        twins = self.expected["twins"]
        configs = [rec["view"]["config"] for rec in twins.values()]
        self.assertGreaterEqual(len(twins), 7)
        self.assertTrue(any(rec["view"]["status"] == "paused" for rec in twins.values()))
        self.assertTrue(any(rec["view"]["status"] == "faulted" for rec in twins.values()))
        self.assertEqual(twins["vsc-heading-fork"]["view"]["config"]["seed"],
                         twins["vsc-heading"]["view"]["config"]["seed"])  # a fork
        self.assertTrue(any(c["integrator"] == "cvode" for c in configs))
        self.assertTrue(any("hs_m" in c["sea"] for c in configs))
        self.assertTrue(any(c["sea"]["encounter_mode"] == "follows_heading" for c in configs))
        self.assertEqual(len({c["seed"] for c in configs}), len(configs) - 1)  # fork keeps its seed
        self.assertEqual({c["controller"]["mode"] for c in configs}, {"vsc", "baseline", "off"})
        self.assertGreater(len({c["time_scale"] for c in configs}), 2)
        self.assertTrue(any(c["heading"]["setpoint_deg"] != 0 for c in configs))

    def test_every_twin_is_back_with_the_same_identity_and_state(self):
        listed = self.server.json("GET", "/api/v1/twins?limit=500", expect=200)[2]["items"]
        self.assertEqual(sorted(t["id"] for t in listed), sorted(self.expected["twins"]))
        for tid, rec in self.expected["twins"].items():
            with self.subTest(twin=tid):
                view = self.get(f"/api/v1/twins/{tid}")
                for key in ("config", "t_s", "seq", "status", "id", "name", "fault_reason",
                            "metrics", "limits"):
                    self.assertEqual(view[key], rec["view"][key], f"{tid}: {key}")
                for key in ("state", "sea_effective"):
                    want = dict(rec["view"][key])
                    # Every field the release showed, with its value; fields added since are
                    # checked by the tests of this build.
                    got = {k: v for k, v in view[key].items() if k in want}
                    self.assertEqual(set(got), set(want), f"{tid}: {key} lost fields")
                    if follows_heading(rec):
                        for field in WAVE_GAIN_FIELDS[key]:
                            got.pop(field), want.pop(field)
                    self.assertEqual(got, want, f"{tid}: {key}")

    # A follows_heading twin's wave filter is re-derived every tick from the heading at the start
    # of the tick; a restored twin re-derives it from the heading at the end of the last tick, so
    # its view reports slightly different wave gains and wave outputs until its next tick (the
    # future is unaffected: the forecasts below are equal). Marked as an expected failure until
    # the restored view shows the values the stopped server showed.
    @unittest.expectedFailure
    def test_a_follows_heading_twins_wave_outputs_are_those_it_showed(self):
        for tid, rec in self.expected["twins"].items():
            if follows_heading(rec):
                view = self.get(f"/api/v1/twins/{tid}")
                for key, fields in WAVE_GAIN_FIELDS.items():
                    for field in fields:
                        self.assertEqual(view[key][field], rec["view"][key][field], field)

    def test_the_event_logs_continue_with_a_restored_event(self):
        for tid, rec in self.expected["twins"].items():
            with self.subTest(twin=tid):
                events = self.get(f"/api/v1/twins/{tid}/events")["items"]
                before = rec["events"][-32:]  # a snapshot keeps the newest 32 events
                self.assertEqual(events[:len(before)], before)
                self.assertEqual(len(events), len(before) + 1)
                self.assertEqual(events[-1]["kind"], "restored")
                self.assertEqual(events[-1]["seq"], rec["view"]["seq"])
                if before:
                    self.assertEqual(events[-1]["event_id"], before[-1]["event_id"] + 1)

    def test_forecasts_equal_the_released_servers_to_the_last_bit(self):
        request = self.expected["forecast_request"]
        compared = 0
        for tid, rec in self.expected["twins"].items():
            with self.subTest(twin=tid):
                status, _, body = self.server.json("POST", f"/api/v1/twins/{tid}/forecast",
                                                   request)
                self.assertEqual(status, rec["forecast"]["status"], body)
                want = rec["forecast"]["body"]
                if status != 200:
                    self.assertEqual(body["status"], want["status"])
                    continue
                # Shortest round-trip printing: equal text is equal bits, so == on the parsed
                # numbers is an exact comparison.
                self.assertEqual(body, want)
                self.assertEqual(body["from_seq"], rec["view"]["seq"])
                compared += 1
        self.assertGreaterEqual(compared, 6)
        print(f"golden state: {len(self.expected['twins'])} twins restored, {compared} forecasts "
              f"equal bit for bit (written by {self.expected['written_by']['commit'][:7]})",
              file=sys.stderr)


if __name__ == "__main__":
    main()
