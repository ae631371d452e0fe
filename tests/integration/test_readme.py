#!/usr/bin/python3
"""The README's API examples, executed as pasted: every ```sh block between `<!-- api:begin` and
`<!-- api:end -->`, in order, in one bash (as a user pasting them into one terminal), with
SHIPTWIN pointing at a server on a free port. Fails when any command fails (set -e, pipefail)
or when the answers lack what the README says they show."""
import os
import re
import subprocess
import tempfile
import unittest

from harness import Server, main

README = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "README.md")


def api_blocks():
    with open(README, encoding="utf-8") as f:
        text = f.read()
    start = text.index("<!-- api:begin")
    end = text.index("<!-- api:end -->")
    return re.findall(r"```sh\n(.*?)```", text[start:end], re.S)


class Readme(unittest.TestCase):
    def test_blocks_exist(self):
        blocks = api_blocks()
        self.assertGreaterEqual(len(blocks), 8)
        joined = "\n".join(blocks)
        for needle in ("PUT", "/heading", "/sea-state", "format=csv", "-X DELETE", "websockets",
                       "/nmea", "/polar"):
            self.assertIn(needle, joined)
        self.assertNotIn("localhost:8080/api", joined)  # every URL goes through $SHIPTWIN

    def test_examples_run_as_pasted(self):
        script = "set -euo pipefail\n" + "\n".join(api_blocks())
        with Server() as s, tempfile.TemporaryDirectory() as cwd:
            env = dict(os.environ, SHIPTWIN=s.base)
            r = subprocess.run(["bash", "-c", script], cwd=cwd, env=env, capture_output=True,
                               text=True, timeout=120)
            self.assertEqual(r.returncode, 0, f"stdout:\n{r.stdout[-3000:]}\nstderr:\n{r.stderr[-3000:]}")
            out = r.stdout
            self.assertIn('"id":"my-ship"', out)
            self.assertIn('"setpoint_deg":10', out)
            self.assertIn("setpoint_changed", out)
            csv_header = [l for l in out.splitlines() if l.startswith("twin,seq,t_s,")]
            self.assertEqual(len(csv_header), 1)
            rows = [l for l in out.splitlines() if l.startswith("my-ship,")]
            self.assertGreaterEqual(len(rows), 10)
            self.assertIn('"horizon_s":600', out)
            self.assertRegex(out, r"polar done: \d+ of 36 cells within the limits; recommended")
            self.assertIn("hello my-ship running", out)
            frames = [l for l in out.splitlines() if " roll " in l and " heading " in l]
            self.assertEqual(len(frames), 4)
            nmea = [l for l in out.splitlines() if l.startswith("$")]
            for talker in ("$GPRMC,", "$GPGGA,", "$GPVTG,", "$HEHDT,", "$HETHS,", "$TIROT,",
                           "$IIRSA,", "$IIXDR,", "$IIVHW,"):
                self.assertEqual(sum(l.startswith(talker) for l in nmea), 1, talker)
            # The measured twin's batches: 2 JSON items, then 1 NMEA sample, all applied.
            self.assertIn('"accepted":2,"rejected":[]', out)
            self.assertIn('"accepted":1,"rejected":[]', out)
            # Its estimated sea: Hs, T1 and the number of branches (the default sea is head seas:
            # one branch).
            sea = [l.split() for l in out.splitlines() if re.fullmatch(r"[\d.]+ [\d.]+ \d", l)]
            self.assertEqual(len(sea), 1, out[-2000:])
            self.assertGreater(float(sea[0][0]), 0)
            self.assertEqual(sea[0][2], "1")
            # The examples clean up after themselves.
            self.assertEqual(s.request("GET", "/api/v1/twins/my-ship")[0], 404)
            self.assertEqual(s.request("GET", "/api/v1/twins/my-ship-fork")[0], 404)
            self.assertEqual(s.request("GET", "/api/v1/twins/my-vessel")[0], 404)


if __name__ == "__main__":
    main()
