#!/usr/bin/python3
"""Turns logs written by `pmon log export` into logs as another lab's logger writes them.

For docs/recorded-logs.md: the simulated cell's trials, re-written with what real recordings
bring — a lower rate (every --every-th sample kept: 500 Hz → 250 Hz with 2), more sensor noise
(Gaussian, --noise-n N on forces and --noise-nm N·m on torques, seeded), whitespace columns
without a header, time in milliseconds, and label quirks: phase labels stamped by a 1 ms clock
that is not the sensor's (so a label falls between samples), and in every --repeat-every-th
trial the logger writing the current phase again a little later (a repeated label of the same
state). The input folder must have header lines (`pmon log export` without --no-header) and its
time in seconds; its manifest.csv names the trials.

  /usr/bin/python3 logs/examples/make_lab_logs.py --src exported --out lab --every 2

Only the standard library: the point is a folder of text a user would have, not a pmon feature.
"""
import argparse
import csv
import os
import random


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", required=True, help="folder from pmon log export (header, seconds)")
    ap.add_argument("--out", required=True, help="folder to write")
    ap.add_argument("--every", type=int, default=2, help="keep every n-th sample (default 2)")
    ap.add_argument("--noise-n", type=float, default=0.3, help="force noise σ, N (default 0.3)")
    ap.add_argument("--noise-nm", type=float, default=0.003,
                    help="torque noise σ, N·m (default 0.003)")
    ap.add_argument("--repeat-every", type=int, default=10,
                    help="every n-th trial repeats its phase labels (default 10; 0: never)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    if args.every < 1:
        ap.error("--every = %d. Violated constraint: >= 1" % args.every)
    rng = random.Random(args.seed)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.src, "manifest.csv"), newline="") as f:
        trials = list(csv.DictReader(f))
    with open(os.path.join(args.out, "manifest.csv"), "w", newline="") as man:
        man.write("trial,log,labels\n")
        for n, t in enumerate(trials):
            base = t["trial"]
            with open(os.path.join(args.src, t["log"])) as f:
                header = f.readline().split(",")
                rows = [line.rstrip("\n").split(",") for line in f]
            header = [h.strip() for h in header]
            noisy = [i for i, h in enumerate(header) if h in ("fx", "fy", "fz", "tx", "ty", "tz")]
            with open(os.path.join(args.out, base + ".txt"), "w") as out:
                for row in rows[::args.every]:
                    vals = [float(v) for v in row]
                    vals[0] *= 1000.0  # s → ms
                    for i in noisy:
                        vals[i] += rng.gauss(0.0, args.noise_n if header[i][0] == "f"
                                             else args.noise_nm)
                    out.write(" ".join("%.3f" % vals[0] if i == 0 else repr(v)
                                       for i, v in enumerate(vals)) + "\n")
            with open(os.path.join(args.src, t["labels"]), newline="") as f:
                labels = list(csv.DictReader(f))
            with open(os.path.join(args.out, base + ".labels.csv"), "w") as out:
                out.write("time,state\n")
                ms = [round(float(l["time"]) * 1000.0) for l in labels]  # a 1 ms clock
                for k, l in enumerate(labels):
                    out.write("%d,%s\n" % (ms[k], l["state"]))
                    if args.repeat_every and n % args.repeat_every == 0 and k + 1 < len(ms):
                        # The phase written again, halfway to the next label.
                        out.write("%d,%s\n" % ((ms[k] + ms[k + 1]) // 2, l["state"]))
            man.write("%s,%s.txt,%s.labels.csv\n" % (base, base, base))
    print("%d trials: every %d-th sample, noise %g N / %g N·m, ms, no header → %s"
          % (len(trials), args.every, args.noise_n, args.noise_nm, args.out))


if __name__ == "__main__":
    main()
