#!/usr/bin/python3
"""ctest (built when the simulator and the hmm plugin are): a simulated assembly streamed through
a real pmon-monitor process by the Python example, verdicts against the ground truth.

`pmon simulate` makes a training set (4 examples per event, the paper's small case) and a held-out
test set (1 per event, another seed); the server loads the hmm plugin with the paper's spectral
features, trains through Train, and the example streams each test example as its own Monitor
stream. Each example's first verdict is compared with its label.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import unittest

from pmon_client import MonitorClient, read_dataset

sys.path.insert(0, os.path.dirname(__file__))
from test_client import ServerProcess  # noqa: E402

# The paper reports 81.5 % with 4 training examples per event; with 25 test windows one miss is
# 4 %, so the bar sits well below the paper's figure and well above chance (1/3 on average over
# the admissible sets).
MIN_MATCH_FRACTION = 0.6
# An example may lose its verdict only if its event triggers too late to fill the window.
MIN_VERDICT_FRACTION = 0.8
ARGS = None


class SimDemoTest(unittest.TestCase):
    def test_simulated_assembly_verdicts_match_ground_truth(self):
        with tempfile.TemporaryDirectory(prefix="pmon_sim_demo_") as d:
            train, test = os.path.join(d, "train.pmds"), os.path.join(d, "test.pmds")
            for out, n, seed in ((train, 4, 11), (test, 1, 12345)):
                subprocess.run([ARGS.pmon, "simulate", "--task", ARGS.task,
                                "--examples-per-event", str(n), "--seed", str(seed),
                                "--out", out], check=True, capture_output=True, timeout=300)
            server = ServerProcess([ARGS.server, "--config", "paper", "--listen", "127.0.0.1:0", "--plugin-dir",
                                    ARGS.plugin_dir, "--task", ARGS.task, "--plugin", "hmm",
                                    "--data-dir", d])
            try:
                c = MonitorClient(server.address)
                c.wait_ready()
                self.assertFalse(c.serving())
                progress = c.train_from_file("hmm", train)
                self.assertTrue(progress[-1].done)
                self.assertTrue(c.serving())
                out = subprocess.run(
                    [sys.executable, os.path.join(os.path.dirname(__file__), "..", "examples",
                                                  "stream_dataset.py"),
                     "--server", server.address, "--dataset", test, "--json"],
                    capture_output=True, text=True, timeout=120)
                self.assertEqual(out.returncode, 0, out.stderr)
                c.close()
            finally:
                self.assertEqual(server.stop(), 0)
            _, examples = read_dataset(test)
            first = {}
            for line in out.stdout.splitlines():
                v = json.loads(line)
                first.setdefault(v["example"], v)
            for v in first.values():
                self.assertEqual(v["monitors"][0]["plugin"], "hmm")
                self.assertEqual(v["monitors"][0]["code"], "ok")
            matched = sum(v["event"] == v["truth"] for v in first.values())
            print("%d examples, %d with a verdict, %d first verdicts match the label"
                  % (len(examples), len(first), matched), file=sys.stderr)
            self.assertGreaterEqual(len(first), MIN_VERDICT_FRACTION * len(examples))
            self.assertGreaterEqual(matched, MIN_MATCH_FRACTION * len(examples))


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--pmon", required=True)
    ap.add_argument("--server", required=True)
    ap.add_argument("--plugin-dir", required=True)
    ap.add_argument("--task", required=True)
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
