#!/usr/bin/python3
"""Calibrated fusion end to end through a real pmon-monitor process (docs/eval.md, "Through the
monitor server"): trains hmm and qualitative on TRAIN through the Train RPC, calibrates all three
monitors on CAL (the Calibrate RPC) with the chosen policy, then sends every TEST
window to Recognize (150 pre-trigger samples + the 256 of the feature stage, at the labelled
onset, in the labelled source state) and prints accuracy, monitors run per verdict and the
server's recognize time. The server gets the same features and HMM configuration as
eval/configs/sim_default.json.

  PYTHONPATH=build/clients/python/gen:clients/python /usr/bin/python3 \\
      eval/scripts/server_fusion_e2e.py --server build/bin/pmon-monitor \\
      --plugin-dir build/plugins --train train.pmds --calibration cal.pmds --test test.pmds \\
      --policy controller
"""
import argparse
import collections
import json
import os
import subprocess
import sys
import time

from pmon_client.client import MonitorClient
from pmon_client.config import fusion_options
from pmon_client.dataset import read_dataset
from pmon.v1 import signal_pb2

PRETRIGGER = 150  # eval/configs/sim_default.json "pretrigger"
WINDOW = 256      # spectral stage: 4 windows of 64 samples


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", required=True)
    ap.add_argument("--plugin-dir", required=True)
    ap.add_argument("--train", required=True)
    ap.add_argument("--calibration", required=True)
    ap.add_argument("--test", required=True)
    ap.add_argument("--policy", default="controller")
    ap.add_argument("--config", default="eval/configs/sim_default.json")
    ap.add_argument("--task", default="tasks/l_shape_planar.textproto")
    a = ap.parse_args()
    cfg = json.load(open(a.config))
    srv = subprocess.Popen(
        [a.server, "--config", "paper", "--listen", "127.0.0.1:0", "--plugin-dir", a.plugin_dir,
         "--task", a.task,
         "--features", json.dumps(cfg["features"]),
         "--detector", json.dumps({"pretrigger_samples": cfg["pretrigger"]}),
         "--plugin", "hmm", "--plugin-config", json.dumps(cfg["monitors"]["hmm"]),
         "--plugin", "qualitative", "--plugin-config", json.dumps(cfg["monitors"]["qualitative"]),
         "--plugin", "energy",
         "--data-dir", os.path.dirname(os.path.abspath(a.train)),
         "--data-dir", os.path.dirname(os.path.abspath(a.calibration))],
        stdout=subprocess.PIPE, text=True)
    try:
        addr = srv.stdout.readline().split()[-1]
        c = MonitorClient(addr)
        for p in ("hmm", "qualitative"):
            c.train_from_file(p, os.path.abspath(a.train))
        t0 = time.time()
        done = c.calibrate(a.policy, dataset_path=os.path.abspath(a.calibration),
                           options=fusion_options(cfg))
        print("calibration %.1f s: %s" % (time.time() - t0, done.fusion))
        _, test = read_dataset(a.test)
        right = used = rec_ns = 0
        runs = collections.Counter()
        rule = ""
        for ex in test:
            s = ex.samples
            lo, hi = max(0, ex.onset_index - PRETRIGGER), ex.onset_index + WINDOW
            w = signal_pb2.SensorBatch()
            w.stamp_ns.extend(s.stamp_ns[lo:hi])
            for f in ("fx", "fy", "fz", "tx", "ty", "tz", "x", "y", "theta", "vx", "vy", "wz"):
                if len(getattr(s, f)):
                    getattr(w, f).extend(getattr(s, f)[lo:hi])
            v = c.recognize(ex.from_state, w, onset_index=ex.onset_index - lo)
            rule = v.fused.rule
            right += v.event == ex.event
            used += len(v.monitors)
            rec_ns += v.timings.recognize_ns
            for m in v.monitors:
                runs[m.plugin] += 1
        n = len(test)
        print("policy %s (verdict rule %s): %d/%d = %.1f %%, monitors run per verdict %.2f %s, "
              "recognize %.1f us per verdict (server wall time)" % (
                  a.policy, rule, right, n, 100.0 * right / n, used / n, dict(runs),
                  rec_ns / n / 1e3))
        c.close()
    finally:
        srv.terminate()
        srv.wait()


if __name__ == "__main__":
    main()
