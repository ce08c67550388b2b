#!/usr/bin/python3
"""Same-start comparison of `pmon hmm fit` with pomegranate's Baum-Welch (Debian's
python3-pomegranate 0.14.8, a published HMM toolkit).

Both run K iterations of plain maximum-likelihood EM (`--covariance full --tolerance 0` on our
side; no pseudocounts, no inertia, no stopping threshold on pomegranate's) from the same initial
model on the same sequences. The script prints both log-likelihood sequences (the score of the
model entering each iteration, which is what both report) and the largest relative difference of
every parameter group of the two trained models.

    /usr/bin/python3 scripts/compare_pomegranate.py --pmon build/bin/pmon [--iterations 10]
    /usr/bin/python3 scripts/compare_pomegranate.py --pmon build/bin/pmon \
        --model INIT.json --data SEQS.csv --iterations 10

Without --model/--data it makes a problem: a known 3-state, 4-dimensional ergodic model
(seeded numpy), 40 sequences x T = 50 drawn from it with `pmon hmm sample`, and a different
initial model. pomegranate's HMMs have no terminal weights of the kind of MODEL.json's "final"
(its end state takes part in each row's normalisation), so a model with "final" is refused.

Needs: /usr/bin/python3 with python3-numpy and python3-pomegranate (apt-get install
python3-pomegranate). Exit status 0 when the two agree within --rtol (default 1e-9: the same EM in two
implementations differs only by rounding, measured ~2e-13), 1 if not.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np


def write_model(path, start, trans, means, covs):
    with open(path, "w") as f:
        json.dump({"format": "pmon.hmm.v1", "states": len(start), "dim": len(means[0]),
                   "start": list(map(float, start)),
                   "transitions": [list(map(float, r)) for r in trans],
                   "means": [list(map(float, m)) for m in means],
                   "covariances": [[list(map(float, r)) for r in c] for c in covs]}, f)


def random_model(rng, n, d, self_weight):
    a = rng.uniform(0.0, 1.0, (n, n)) + self_weight * np.eye(n)
    a /= a.sum(axis=1, keepdims=True)
    start = rng.uniform(0.5, 1.0, n)
    start /= start.sum()
    means = [rng.normal(0.0, 1.5, d) for _ in range(n)]
    covs = []
    for _ in range(n):
        b = rng.normal(0.0, 1.0, (d, d))
        covs.append(b @ b.T / d + 0.5 * np.eye(d))
    return start, a, means, covs


def read_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
        d = len(header) - 1
        seqs, cur, label = [], [], None
        for line in f:
            line = line.strip()
            if not line:
                continue
            cells = line.split(",")
            if label is not None and cells[0] != label:
                seqs.append(np.array(cur))
                cur = []
            label = cells[0]
            cur.append([float(v) for v in cells[1:d + 1]])
        if cur:
            seqs.append(np.array(cur))
    return seqs


def run_pmon(pmon, model, data, iterations, out, threads):
    r = subprocess.run([pmon, "hmm", "fit", "--model", model, "--data", data,
                        "--iterations", str(iterations), "--tolerance", "0",
                        "--covariance", "full", "--threads", str(threads), "--out", out],
                       capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("pmon hmm fit failed: " + r.stderr)
    ll, ms = [], []
    for line in r.stdout.splitlines():
        f = line.split()
        assert f[0] == "iteration" and f[2] == "loglik" and f[4] == "ms", line
        ll.append(float(f[3]))
        ms.append(float(f[5]))
    return ll, ms


def run_pomegranate(init, seqs, iterations, threads):
    from pomegranate import HiddenMarkovModel, MultivariateGaussianDistribution, State
    from pomegranate.callbacks import Callback

    n = init["states"]
    model = HiddenMarkovModel()
    # bake() orders states by name: zero-padded names keep MODEL.json's order.
    states = [State(MultivariateGaussianDistribution(np.array(init["means"][i], dtype=float),
                                                     np.array(init["covariances"][i], dtype=float)),
                    name="s%03d" % i) for i in range(n)]
    model.add_states(states)
    for i in range(n):
        if init["start"][i] > 0:
            model.add_transition(model.start, states[i], init["start"][i])
        for j in range(n):
            if init["transitions"][i][j] > 0:
                model.add_transition(states[i], states[j], init["transitions"][i][j])
    model.bake(merge="None")
    names = [s.name for s in model.states]
    order = [names.index("s%03d" % i) for i in range(n)]

    class Record(Callback):
        def __init__(self):
            self.ll, self.ms = [], []

        def on_epoch_end(self, logs):
            if not self.ll:
                self.ll.append(logs["initial_log_probability"])
            self.ll.append(logs["log_probability"])
            self.ms.append(1e3 * logs["duration"])

    rec = Record()
    # pomegranate's fit() (hmm.pyx) does max_iterations + 1 M-steps and scores the models entering
    # the first max_iterations + 1 of them: max_iterations = K - 1 is K EM iterations, like
    # `pmon hmm fit --iterations K`.
    model.fit(seqs, algorithm="baum-welch", max_iterations=iterations - 1,
              min_iterations=iterations - 1,
              stop_threshold=-math.inf, pseudocount=0, transition_pseudocount=0,
              use_pseudocount=False, edge_inertia=0.0, distribution_inertia=0.0, verbose=False,
              n_jobs=threads, callbacks=[rec], multiple_check_input=False)
    dense = model.dense_transition_matrix()
    start = np.array([dense[model.start_index, k] for k in order])
    trans = np.array([[dense[a, b] for b in order] for a in order])
    means = [np.array(model.states[k].distribution.parameters[0]) for k in order]
    covs = [np.array(model.states[k].distribution.parameters[1]) for k in order]
    return rec.ll[:iterations], rec.ms, start, trans, means, covs


def max_rel(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(np.abs(a).max(), np.abs(b).max(), 1e-300)
    return float(np.abs(a - b).max() / scale)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pmon", default="build/bin/pmon")
    ap.add_argument("--model", help="initial MODEL.json (default: make one)")
    ap.add_argument("--data", help="SEQS.csv (default: sample one)")
    ap.add_argument("--iterations", type=int, default=10)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--rtol", type=float, default=1e-9)
    ap.add_argument("--threads", type=int, default=1,
                    help="E-step threads of both (pmon --threads, pomegranate n_jobs)")
    args = ap.parse_args()
    if args.iterations < 2:
        sys.exit("--iterations must be >= 2 (pomegranate reports no epoch for a single one)")

    tmp = tempfile.mkdtemp(prefix="pmon_cmp_")
    model_path, data_path = args.model, args.data
    if (model_path is None) != (data_path is None):
        sys.exit("give both --model and --data, or neither")
    if model_path is None:
        rng = np.random.default_rng(args.seed)
        truth = random_model(rng, 3, 4, 6.0)
        write_model(os.path.join(tmp, "truth.json"), *truth)
        data_path = os.path.join(tmp, "seqs.csv")
        subprocess.run([args.pmon, "hmm", "sample", "--model", os.path.join(tmp, "truth.json"),
                        "--sequences", "40", "--length", "50", "--seed", str(args.seed),
                        "--out", data_path], check=True)
        model_path = os.path.join(tmp, "init.json")
        write_model(model_path, *random_model(rng, 3, 4, 2.0))
    with open(model_path) as f:
        init = json.load(f)
    if "final" in init:
        sys.exit("the model has terminal weights (\"final\"); pomegranate has no equivalent")
    seqs = read_csv(data_path)

    ours_path = os.path.join(tmp, "ours.json")
    ours_ll, ours_ms = run_pmon(args.pmon, model_path, data_path, args.iterations, ours_path,
                                args.threads)
    with open(ours_path) as f:
        ours = json.load(f)
    pg_ll, pg_ms, start, trans, means, covs = run_pomegranate(init, seqs, args.iterations,
                                                              args.threads)

    print("model %s, data %s: %d sequences, %d frames, N=%d, D=%d, %d iterations" %
          (model_path, data_path, len(seqs), sum(len(s) for s in seqs), init["states"],
           init["dim"], args.iterations))
    print("%4s  %24s  %24s  %9s" % ("k", "pmon loglik", "pomegranate loglik", "rel diff"))
    worst_ll = 0.0
    for k, (a, b) in enumerate(zip(ours_ll, pg_ll), 1):
        rel = abs(a - b) / abs(b)
        worst_ll = max(worst_ll, rel)
        print("%4d  %24.15f  %24.15f  %9.2e" % (k, a, b, rel))
    diffs = {
        "start": max_rel(ours["start"], start),
        "transitions": max_rel(ours["transitions"], trans),
        "means": max_rel(ours["means"], means),
        "covariances": max_rel(ours["covariances"], covs),
    }
    for name, v in diffs.items():
        print("max relative difference of %-12s %.2e" % (name, v))
    # Wall time per iteration as each reports it (pmon: E- and M-step; pomegranate: its epoch,
    # one E-step and one M-step), median over the iterations after the first of each.
    print("ms per iteration (median, %d thread(s)): pmon %.1f, pomegranate %.1f" %
          (args.threads, float(np.median(ours_ms[1:] or ours_ms)),
           float(np.median(pg_ms or [math.nan]))))
    worst = max(max(diffs.values()), worst_ll)
    print("largest relative difference %.2e (%s --rtol %.0e)" %
          (worst, "within" if worst <= args.rtol else "OUTSIDE", args.rtol))
    return 0 if worst <= args.rtol else 1


if __name__ == "__main__":
    sys.exit(main())
