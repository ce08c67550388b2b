#!/usr/bin/env python3
"""Robustness under shift (#16): train on nominal simulated data, test one factor at a time and
combined, several seeds each; a table (Markdown + CSV) and a picture (SVG) of accuracy against
each factor per monitor, fusion policy and baseline.

Every test set is simulated by `pmon simulate` (MuJoCo physics, sim/): the factors are the
simulator's scenario ranges (friction, speed, contact stiffness, approach angle), its sensor model
(noise scale, thermal bias drift) and its sensor rate. Models are trained once per evaluation on
the nominal training set and never see a shifted example; `pmon eval --train --test --robust-test`
scores two test sets per run (its JSON: monitors.<name>.accuracy, fusion.<policy>.accuracy,
baselines.<name>.accuracy, and the same under robustness.*).

  bench/shift_grid.py --pmon build/bin/pmon --plugin-dir build/plugins --out /tmp/shift \\
      --config eval/configs/sim_default.json --seeds 2001 2002 --per-event 8 \\
      --table docs/robustness.md.table --svg docs/img/robustness.svg

Datasets are cached in --out (a file that exists is not simulated again). The training and
calibration sets are --train-seed / --calibration-seed at 20 examples per event, nominal unless
--train-domain randomises them (domain randomisation: `randomised`, or a JSON object of ranges);
the test sets are the same either way.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
from collections import defaultdict

NOMINAL = {"friction": (0.25, 0.35), "speed": (0.85, 1.15), "stiffness": (0.7, 1.4),
           "angle": 0.08, "jitter": 0.02, "noise": 1.0, "drift": 0.0, "rate": 500}

# factor -> list of (x value for the picture, label, overrides of NOMINAL); the nominal level is
# added to every factor.
GRID = {
    "noise (x sensor noise)": [(2, "x2", {"noise": 2.0}), (3, "x3", {"noise": 3.0}),
                               (4, "x4", {"noise": 4.0})],
    "friction (Coulomb mu)": [(0.15, "0.12-0.18", {"friction": (0.12, 0.18)}),
                              (0.55, "0.5-0.6", {"friction": (0.5, 0.6)})],
    "speed (x primitive twist)": [(0.5, "0.4-0.6", {"speed": (0.4, 0.6)}),
                                  (1.9, "1.8-2.0", {"speed": (1.8, 2.0)})],
    "stiffness (x contact)": [(0.3, "0.25-0.35", {"stiffness": (0.25, 0.35)}),
                              (5.5, "5-6", {"stiffness": (5.0, 6.0)})],
    "approach angle (rad)": [(0.0, "0", {"angle": 0.0}), (0.2, "0.2", {"angle": 0.2})],
    "bias drift (N/s)": [(0.02, "0.02", {"drift": 0.02}), (0.1, "0.1", {"drift": 0.1})],
    "sensor rate (Hz)": [(1000, "1000", {"rate": 1000}), (2000, "2000", {"rate": 2000})],
    "combined": [(1, "wide + noise x3",
                  {"friction": (0.15, 0.6), "speed": (0.5, 1.5), "stiffness": (0.4, 2.5),
                   "jitter": 0.05, "noise": 3.0})],
}
NOMINAL_X = {"noise (x sensor noise)": 1, "friction (Coulomb mu)": 0.3,
             "speed (x primitive twist)": 1.0, "stiffness (x contact)": 1.05,
             "approach angle (rad)": 0.08, "bias drift (N/s)": 0.0, "sensor rate (Hz)": 500,
             "combined": 0}


# Domain randomisation (#16): the training and calibration sets' ranges, as overrides of NOMINAL.
# "nominal" trains on the nominal cell; "randomised" widens speed, approach angle (0.1 ± 0.1 rad:
# every approach from straight to 0.2 rad) and draws a bias drift (σ 0.08 N/s per reset) — the
# factors that cost the HMM most when it was trained on nominal data only. A JSON object gives any
# other ranges, e.g. '{"speed": [0.5, 2.0]}'.
DOMAINS = {"nominal": {},
           "randomised": {"speed": (0.5, 2.0), "angle": 0.1, "jitter": 0.1, "drift": 0.08}}


def train_domain(text):
    if text in DOMAINS:
        return DOMAINS[text]
    try:
        d = json.loads(text)
    except ValueError:
        sys.exit("--train-domain: %r is neither %s nor a JSON object" % (text, "/".join(DOMAINS)))
    bad = [k for k in d if k not in NOMINAL]
    if not isinstance(d, dict) or bad:
        sys.exit("--train-domain: unknown factor(s) %s (known: %s)" % (bad, " ".join(NOMINAL)))
    return {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}


def domain_name(domain):
    for name, d in DOMAINS.items():
        if d == domain:
            return name
    return "custom_" + "_".join("%s%s" % (k, "-".join("%g" % x for x in v) if isinstance(v, tuple)
                                          else "%g" % v) for k, v in sorted(domain.items()))


def simulate_args(p):
    return ["--vary-friction", "%g,%g" % p["friction"], "--vary-speed", "%g,%g" % p["speed"],
            "--vary-stiffness", "%g,%g" % p["stiffness"], "--approach-angle", "%g" % p["angle"],
            "--angle-jitter", "%g" % p["jitter"], "--noise-scale", "%g" % p["noise"],
            "--bias-drift", "%g" % p["drift"], "--sensor-rate", "%g" % p["rate"]]


def dataset(a, name, seed, per_event, overrides):
    path = os.path.join(a.out, "%s_s%d_n%d.pmds" % (name, seed, per_event))
    if os.path.exists(path):
        return path
    p = dict(NOMINAL)
    p.update(overrides)
    cmd = [a.pmon, "simulate", "--task", a.task, "--examples-per-event", str(per_event), "--seed",
           str(seed), "--quiet", "--out", path + ".tmp"] + simulate_args(p)
    print("simulating", name, seed, file=sys.stderr, flush=True)
    # Exit status 1 with a file: some examples found no good attempt (e.g. a jam at high
    # friction); the set is kept with the examples that were made.
    rc = subprocess.run(cmd, stdout=subprocess.DEVNULL).returncode
    if rc not in (0, 1) or not os.path.exists(path + ".tmp"):
        sys.exit("pmon simulate failed (%d): %s" % (rc, " ".join(cmd)))
    os.replace(path + ".tmp", path)
    return path


def evaluate(a, train, calib, test, robust):
    cmd = [a.pmon, "eval", "--task", a.task, "--train", train, "--calibration", calib, "--test",
           test, "--json", "--quiet", "--plugin-dir", a.plugin_dir]
    if robust:
        cmd += ["--robust-test", robust]
    if a.config:
        cmd += ["--config", a.config]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    j = json.loads(out)
    parts = [j] + ([j["robustness"]] if robust else [])
    res = []
    for part in parts:
        acc = {}
        for kind in ("monitors", "fusion", "baselines"):
            for name, v in part.get(kind, {}).items():
                if "accuracy" in v:
                    acc[(kind, name)] = v["accuracy"]
        res.append(acc)
    return res


def svg(rows, methods, path, domain="nominal"):
    """Small multiples: one panel per factor, accuracy (%) against the factor's level."""
    factors = list(GRID)
    cols, pw, ph, ml, mt = 4, 260, 190, 46, 30
    rows_n = (len(factors) + cols - 1) // cols
    legend_h = 18 * ((len(methods) + 2) // 3) + 10
    width, height = cols * pw + 20, rows_n * ph + legend_h + 30
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
               "#bcbd22", "#17becf", "#ff7f0e", "#000000", "#aec7e8", "#98df8a"]
    out = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" '
           'font-family="sans-serif" font-size="11">' % (width, height),
           '<rect width="100%" height="100%" fill="white"/>',
           '<text x="10" y="18" font-size="13">Accuracy (%%) under one shift at a time and '
           'combined; models trained on %s data; mean over the test seeds (y from 60 %%)'
           '</text>' % domain]
    lo = 60.0  # the majority baseline (~44 %) is in the table, not drawn
    methods = [m for m in methods if m != ("baselines", "majority")]
    # The HMM last, thick, on top of the fusion lines that share its 100 %.
    methods = [m for m in methods if m != ("monitors", "hmm")] + [("monitors", "hmm")]
    for fi, f in enumerate(factors):
        ox, oy = 10 + (fi % cols) * pw, 30 + (fi // cols) * ph
        x0, y0, w, h = ox + ml, oy + 20, pw - ml - 14, ph - 60
        pts = sorted({r["x"] for r in rows if r["factor"] == f})
        if not pts:
            continue
        # Levels equally spaced in their order (the factors' scales differ; labels give values).
        def X(v):
            return x0 + (pts.index(v) + 0.5) / len(pts) * w

        def Y(v):
            return y0 + h - (max(v, lo) - lo) / (100 - lo) * h

        out.append('<text x="%d" y="%d" font-size="12">%s</text>' % (x0, oy + 12, f))
        out.append('<rect x="%d" y="%d" width="%d" height="%d" fill="none" stroke="#999"/>'
                   % (x0, y0, w, h))
        for g in (60, 70, 80, 90, 100):
            out.append('<line x1="%d" x2="%d" y1="%.1f" y2="%.1f" stroke="#eee"/>'
                       % (x0, x0 + w, Y(g), Y(g)))
            out.append('<text x="%d" y="%.1f" text-anchor="end">%d</text>' % (x0 - 4, Y(g) + 4, g))
        for v in pts:
            lab = next(r["label"] for r in rows if r["factor"] == f and r["x"] == v)
            out.append('<text x="%.1f" y="%d" text-anchor="middle" font-size="9">%s</text>'
                       % (X(v), y0 + h + 12, lab))
        for mi, m in enumerate(methods):
            series = []
            for v in pts:
                vals = [r["acc"][m] for r in rows if r["factor"] == f and r["x"] == v
                        and m in r["acc"]]
                if vals:
                    series.append((v, 100 * sum(vals) / len(vals)))
            if not series:
                continue
            c = colours[mi % len(colours)]
            dash = ' stroke-dasharray="4,3"' if m[0] == "baselines" else ""
            sw = 3.0 if m == ("monitors", "hmm") else 1.6
            out.append('<polyline fill="none" stroke="%s" stroke-width="%.1f"%s points="%s"/>'
                       % (c, sw, dash, " ".join("%.1f,%.1f" % (X(v), Y(y)) for v, y in series)))
            for v, y in series:
                out.append('<circle cx="%.1f" cy="%.1f" r="2.2" fill="%s"/>' % (X(v), Y(y), c))
    ly = 30 + rows_n * ph + 10
    for mi, m in enumerate(methods):
        lx = 20 + (mi % 3) * 340
        yy = ly + 18 * (mi // 3)
        c = colours[mi % len(colours)]
        dash = ' stroke-dasharray="4,3"' if m[0] == "baselines" else ""
        sw = 3.0 if m == ("monitors", "hmm") else 2.0
        out.append('<line x1="%d" x2="%d" y1="%d" y2="%d" stroke="%s" stroke-width="%.1f"%s/>'
                   % (lx, lx + 24, yy, yy, c, sw, dash))
        out.append('<text x="%d" y="%d">%s: %s</text>' % (lx + 30, yy + 4, m[0][:-1] if m[0] !=
                                                             "fusion" else "fusion", m[1]))
    out.append("</svg>")
    with open(path, "w") as fh:
        fh.write("\n".join(out) + "\n")


def run_grid(a):
    os.makedirs(a.out, exist_ok=True)
    domain = train_domain(a.train_domain)
    name = "train_" + domain_name(domain)
    train = dataset(a, name, a.train_seed, 20, domain)
    calib = dataset(a, name, a.calibration_seed, 20, domain)
    factors = a.factors or list(GRID)
    tests = []  # (factor, x, label, path, seed)
    for seed in a.seeds:
        tests.append(("nominal", 0, "nominal", dataset(a, "nominal", seed, a.per_event, {}), seed))
        for f in factors:
            for x, label, ov in GRID[f]:
                name = (f.split(" ")[0] + "_" + label).replace(" ", "").replace("+", "")
                tests.append((f, x, label, dataset(a, name, seed, a.per_event, ov), seed))
    if a.generate_only:
        sys.exit(0)
    rows = []
    for i in range(0, len(tests), 2):
        pair = tests[i:i + 2]
        res = evaluate(a, train, calib, pair[0][3], pair[1][3] if len(pair) > 1 else "")
        for t, acc in zip(pair, res):
            rows.append({"factor": t[0], "x": t[1], "label": t[2], "seed": t[4], "acc": acc})
            print("evaluated", t[0], t[2], t[4], file=sys.stderr, flush=True)
    # The nominal rows also stand at each factor's nominal level.
    for r in [r for r in rows if r["factor"] == "nominal"]:
        for f in factors:
            if f != "combined":
                rows.append(dict(r, factor=f, x=NOMINAL_X[f], label="nominal"))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pmon", required=True)
    ap.add_argument("--plugin-dir", required=True)
    ap.add_argument("--task", default="tasks/l_shape_planar.textproto")
    ap.add_argument("--config", default="", help="pmon eval --config (default: its default)")
    ap.add_argument("--out", required=True, help="folder for the datasets")
    ap.add_argument("--train-seed", type=int, default=101)
    ap.add_argument("--calibration-seed", type=int, default=202)
    ap.add_argument("--train-domain", default="nominal",
                    help="training/calibration ranges: nominal, randomised, or a JSON object of "
                         "overrides of the nominal ranges (domain randomisation)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[2001, 2002])
    ap.add_argument("--per-event", type=int, default=8)
    ap.add_argument("--factors", nargs="*", default=None, help="subset of the grid's factors")
    ap.add_argument("--csv", default="")
    ap.add_argument("--table", default="", help="Markdown table file (default: stdout)")
    ap.add_argument("--svg", default="")
    ap.add_argument("--json", default="", help="all rows as JSON")
    ap.add_argument("--generate-only", action="store_true", help="simulate the datasets, stop")
    ap.add_argument("--from-json", default="", help="redraw table and picture from --json rows")
    a = ap.parse_args()
    if a.from_json:
        with open(a.from_json) as fh:
            rows = [dict(r, acc={tuple(k.split(".", 1)): v for k, v in r["acc"].items()})
                    for r in json.load(fh)]
    else:
        rows = run_grid(a)
    methods = sorted({m for r in rows for m in r["acc"]},
                     key=lambda m: (["monitors", "fusion", "baselines"].index(m[0]), m[1]))
    # Table: one row per (factor, level), mean over seeds.
    groups = defaultdict(list)
    order = []
    for r in rows:
        k = (r["factor"], r["x"], r["label"])
        if k not in groups:
            order.append(k)
        groups[k].append(r)
    order.sort(key=lambda k: (["nominal"] + list(GRID)).index(k[0]) * 1e6 + k[1])
    head = "| factor | level | seeds | " + " | ".join(
        m[1] if m[0] == "monitors" else "%s (%s)" % (m[1], m[0][:-1] if m[0] == "baselines"
                                                      else "fusion") for m in methods) + " |"
    lines = [head, "|" + "---|" * (3 + len(methods))]
    for k in order:
        rs = groups[k]
        cells = []
        for m in methods:
            vals = [r["acc"][m] for r in rs if m in r["acc"]]
            cells.append("%.1f" % (100 * sum(vals) / len(vals)) if vals else "-")
        lines.append("| %s | %s | %s | %s |" % (k[0], k[2], ",".join(str(r["seed"]) for r in rs),
                                               " | ".join(cells)))
    table = "\n".join(lines) + "\n"
    if a.table:
        with open(a.table, "w") as fh:
            fh.write(table)
    else:
        print(table)
    if a.csv:
        with open(a.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["factor", "level", "x", "seed", "kind", "method", "accuracy"])
            for r in rows:
                for m, v in r["acc"].items():
                    w.writerow([r["factor"], r["label"], r["x"], r["seed"], m[0], m[1], v])
    if a.json:
        with open(a.json, "w") as fh:
            json.dump([dict(r, acc={"%s.%s" % m: v for m, v in r["acc"].items()}) for r in rows],
                      fh)
    if a.svg:
        svg(rows, methods, a.svg, domain_name(train_domain(a.train_domain)))


if __name__ == "__main__":
    main()
