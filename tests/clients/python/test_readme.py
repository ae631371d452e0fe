#!/usr/bin/python3
"""clients/python/README.md, as written: between `<!-- examples:begin` and `<!-- examples:end -->`
the first ```sh block is the Debian packages (checked: each installed here and listed in
scripts/install-deps.sh's test set — the test does not run apt-get), the second the install,
run as written with bash in a temporary folder holding a copy of clients/python (so the build
leaves nothing in the source tree), offline; then every ```python block, in order, each as its
own script run by that folder's .venv/bin/python with SHIPTWIN pointing at a server on a free
loopback port. Fails when a command fails or the output lacks what the README says it shows."""
import os
import re
import shutil
import subprocess
import tempfile
import unittest

from clienttest import CLIENT_DIR, ROOT, Server, main

README = os.path.join(CLIENT_DIR, "README.md")


def blocks():
    with open(README, encoding="utf-8") as f:
        text = f.read()
    section = text[text.index("<!-- examples:begin"):text.index("<!-- examples:end -->")]
    return re.findall(r"```(sh|python)\n(.*?)```", section, re.S)


class ClientReadme(unittest.TestCase):
    def test_blocks(self):
        kinds = [k for k, _ in blocks()]
        self.assertEqual(kinds[:2], ["sh", "sh"])
        self.assertGreaterEqual(kinds.count("python"), 5)
        code = "\n".join(b for k, b in blocks() if k == "python")
        for needle in ("Client(", "create_twin", ".stream(", ".forecast(", "ApiError", ".delete()"):
            self.assertIn(needle, code)
        self.assertNotIn("localhost:8080\")\n", code.replace('os.environ.get("SHIPTWIN", "http://localhost:8080")', ""))
        five = [b for k, b in blocks() if k == "python"][0]
        self.assertLessEqual(len(five.strip().splitlines()), 5)

    def test_debian_packages(self):
        apt = blocks()[0][1]
        pkgs = re.search(r"apt-get install -y ([^#\n]+)", apt).group(1).split()
        self.assertIn("python3-venv", pkgs)
        with open(os.path.join(ROOT, "scripts", "install-deps.sh")) as f:
            deps = f.read()
        for p in pkgs:
            self.assertRegex(deps, rf"\b{re.escape(p)}\b", f"{p} is not in scripts/install-deps.sh")
            r = subprocess.run(["dpkg-query", "-W", "-f=${Status}", p], capture_output=True, text=True)
            self.assertIn("install ok installed", r.stdout, f"{p} is not installed")

    def test_install_and_examples_as_written(self):
        install = blocks()[1][1]
        examples = [b for k, b in blocks() if k == "python"]
        with tempfile.TemporaryDirectory() as tmp:
            shutil.copytree(CLIENT_DIR, os.path.join(tmp, "clients", "python"),
                            ignore=shutil.ignore_patterns("__pycache__", "build", "*.egg-info"))
            # Offline: no proxy, and PyPI is not reachable here anyway; a pip that tried would fail.
            env = {k: v for k, v in os.environ.items() if not k.lower().endswith("_proxy")
                   and not k.startswith("PIP_") and k not in ("PYTHONPATH", "VIRTUAL_ENV")}
            env["PATH"] = "/usr/bin:/bin"
            r = subprocess.run(["bash", "-euo", "pipefail", "-c", install], cwd=tmp, env=env,
                               capture_output=True, text=True, timeout=180)
            self.assertEqual(r.returncode, 0, f"install failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
            py = os.path.join(tmp, ".venv", "bin", "python")
            # The package imported is the installed one, not the source tree.
            r = subprocess.run([py, "-c", "import shiptwin, websockets; print(shiptwin.__file__)"],
                               cwd=tmp, env=env, capture_output=True, text=True, timeout=30)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn(os.path.join(tmp, ".venv"), r.stdout)
            outs = []
            with Server("--no-demo") as s:
                env["SHIPTWIN"] = s.base
                for i, code in enumerate(examples):
                    r = subprocess.run([py, "-"], input=code, cwd=tmp, env=env,
                                       capture_output=True, text=True, timeout=120)
                    self.assertEqual(r.returncode, 0, f"example {i + 1} failed:\n{code}\n"
                                                      f"stdout:\n{r.stdout[-2000:]}\nstderr:\n{r.stderr[-3000:]}")
                    outs.append(r.stdout)
                # The examples clean up after themselves.
                self.assertEqual(s.request("GET", "/api/v1/twins")[2].count(b'"id"'), 0)
            five, errors, stream, batch, polar = outs[:5]
            m = re.match(r"^running \{'setpoint_deg': 10\} (\S+)\n$", five)
            self.assertTrue(m, five)
            self.assertGreater(float(m.group(1)), 60)  # the forecast's roll reduction, VSC on
            self.assertRegex(errors, r"^422 Unprocessable Content \[\('/sea_state', .*"
                                     r"\('/encounter_angle_deg', ")
            frames = [l for l in stream.splitlines() if " roll " in l and " heading " in l]
            self.assertEqual(len(frames), 4)
            seqs = [int(l.split()[0]) for l in frames]
            self.assertEqual(seqs, sorted(set(seqs)))
            self.assertRegex(stream, r"\n\d+ frames, last seq \d+\n$")
            rows = [l for l in batch.splitlines() if l.startswith("SS")]
            self.assertEqual(len(rows), 12)
            vsc = [float(l.split()[-1]) for l in rows if " vsc " in l]
            self.assertTrue(all(60 < x < 100 for x in vsc), vsc)  # the VSC removes most roll
            # The polar: progress lines from queued/running to done (24 cells), then the answer.
            lines = polar.splitlines()
            self.assertRegex(lines[-2], r"^done 24 of 24$")
            self.assertTrue(all(re.match(r"^(queued|running|done) \d+ of 24$", l) for l in lines[:-1]),
                            lines)
            self.assertRegex(lines[-1], r"^within 4 deg RMS roll nearest to now: "
                                        r"(None|\(\d+(\.\d+)?, \d+(\.\d+)?\))$")


if __name__ == "__main__":
    main()
