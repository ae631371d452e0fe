#!/usr/bin/python3
"""The current build restores the --state-dir files earlier builds wrote, of every schema.

tests/fixtures/state/ holds twins.snapshot of schema 1 as written by a released shiptwin-server
(see its README.md: which commit, how), tests/fixtures/state/schema-2/ the same twins written by
the first build of schema 2, each with expected.json, what that server answered just before it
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
FIXTURES = os.path.join(HERE, "..", "fixtures", "state")


# The view fields that depend on the wave filter's current gains.
WAVE_GAIN_FIELDS = {"state": ("w_fin_n", "w_rudder_deg"),
                    "sea_effective": ("omega0_rad_s", "wave_fin_sigma_n", "encounter_angle_deg")}


# Members later builds added to the configuration (with the value every older twin takes: its
# default) and to the telemetry state. A restored twin of a file without a position starts at
# its configured position, so its state's position is that one until it moves.
LATER_CONFIG = {"position": {"lat_deg": 40.5, "lon_deg": 12.5},
                # the twin's source, and a simulated twin's plant without mismatch
                "source": "simulated",
                "vessel": {"scale": {"roll_damping": 1, "roll_restoring": 1, "roll_inertia": 1,
                                     "fin_effectiveness": 1, "rudder_lift": 1, "yaw_damping": 1}}}
LATER_STATE = ("rot_deg_s", "u_mps", "lat_deg", "lon_deg", "cog_deg", "sog_mps",
               # measured twins' estimator (a simulated twin: none, zeros, null, its command)
               "nis", "sd_v_mps", "sd_p_deg_s", "sd_r_deg_s", "sd_phi_deg", "sd_psi_deg",
               "phi_meas_deg", "psi_meas_deg", "advised_delta_deg", "advised_fin_force_n",
               "nis_dof", "tracking")


def without_later_members(test, got, want, where):
    """`got` without the members added after `want` was written, checking what they hold."""
    got = dict(got)
    for key in [k for k in got if k not in want]:
        if where == "config" and key in LATER_CONFIG:
            test.assertEqual(got.pop(key), LATER_CONFIG[key], f"{where}/{key}")
        elif where == "state" and key in LATER_STATE:
            got.pop(key)
        else:
            test.fail(f"{where}/{key}: a member no build documents as added later")
    return got


def follows_heading(rec):
    return rec["view"]["config"]["sea"]["encounter_mode"] == "follows_heading"


class GoldenState:
    """The checks, for the fixture folder FIXTURE of schema SCHEMA (mixed into each case below)."""
    FIXTURE = None
    SCHEMA = None

    @classmethod
    def setUpClass(cls):
        with open(os.path.join(cls.FIXTURE, "expected.json")) as f:
            cls.expected = json.load(f)
        cls.dir = tempfile.mkdtemp(prefix="shiptwin-golden-")
        shutil.copyfile(os.path.join(cls.FIXTURE, "twins.snapshot"),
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
                for key in ("t_s", "seq", "status", "id", "name", "fault_reason", "metrics",
                            "limits"):
                    self.assertEqual(view[key], rec["view"][key], f"{tid}: {key}")
                want_config = rec["view"]["config"]
                self.assertEqual(without_later_members(self, view["config"], want_config,
                                                       "config"), want_config, f"{tid}: config")
                if "state" in view:
                    start = view["config"]["position"]
                    self.assertEqual((view["state"]["lat_deg"], view["state"]["lon_deg"]),
                                     (start["lat_deg"], start["lon_deg"]), tid)
                for key in ("state", "sea_effective"):
                    # Members a later build added to the view are not in an older answer.
                    want = dict(rec["view"][key])
                    got = {k: v for k, v in view[key].items() if k in want}
                    self.assertEqual(sorted(got), sorted(want), f"{tid}: {key}")
                    if follows_heading(rec):  # compared by the next test
                        for field in WAVE_GAIN_FIELDS[key]:
                            got.pop(field, None), want.pop(field, None)
                    self.assertEqual(got, want, f"{tid}: {key}")

    # A follows_heading twin's wave filter is derived at the start of every tick from the heading
    # then, so between ticks it belongs to the heading one tick ago. Schema 2 stores that heading
    # (wave_filter_psi_rad) and the restored twin shows exactly the wave gains and outputs the
    # stopped server showed. Schema 1 did not store it: its reader takes the heading at the end
    # of the last tick, so until the next tick those few view fields differ by one tick's turn
    # (the future is unaffected: the forecasts below are equal to the last bit).
    def test_a_follows_heading_twins_wave_outputs_are_those_it_showed(self):
        checked = 0
        for tid, rec in self.expected["twins"].items():
            if follows_heading(rec):
                view = self.get(f"/api/v1/twins/{tid}")
                for key, fields in WAVE_GAIN_FIELDS.items():
                    for field in (f for f in fields if f in rec["view"][key]):
                        got, want = view[key][field], rec["view"][key][field]
                        if self.SCHEMA >= 2:
                            self.assertEqual(got, want, field)
                        else:
                            self.assertAlmostEqual(got, want, delta=2e-3 * abs(want), msg=field)
                checked += 1
        self.assertGreaterEqual(checked, 1)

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
                body["config"] = without_later_members(self, body["config"], want["config"],
                                                       "config")
                body["state"] = without_later_members(self, body["state"], want["state"], "state")
                self.assertEqual(body, want)
                self.assertEqual(body["from_seq"], rec["view"]["seq"])
                compared += 1
        self.assertGreaterEqual(compared, 6)
        print(f"golden state, schema {self.SCHEMA}: {len(self.expected['twins'])} twins restored, {compared} forecasts "
              f"equal bit for bit (written by {self.expected['written_by']['commit'][:7]})",
              file=sys.stderr)


class GoldenStateSchema1(GoldenState, unittest.TestCase):
    FIXTURE = FIXTURES
    SCHEMA = 1


class GoldenStateSchema2(GoldenState, unittest.TestCase):
    FIXTURE = os.path.join(FIXTURES, "schema-2")
    SCHEMA = 2


if __name__ == "__main__":
    main()
