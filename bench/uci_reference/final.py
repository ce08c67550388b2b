"""Final table: baselines + chosen recipes (hyper-parameters by inner CV) on the same outer folds."""
import pickle, numpy as np
from report import per_rep, nested, load, family, fmt, EASY
R = [("RDA", "slogS7"), ("LR", "slogS11"), ("LR", "S11->slog"), ("SVM-RBF", "slogS11"), ("GNB", "S7->slog")]
for f in ["lp1", "lp2", "lp3", "lp4", "lp5"]:
    d = load(f); n = d["n"]; row = []
    for name, b in zip(d["base_names"], d["base"]):
        row.append((name, per_rep(b, n)))
    for mt, fs in R:
        row.append((f"{mt}[{fs}]", per_rep(nested(d, family(d["cfg"], fs, mt))[0], n)))
    row.append(("global-nested(easy)", per_rep(nested(d, family(d["cfg"], easy=True))[0], n)))
    row.append(("global-nested(all)", per_rep(nested(d, list(range(len(d["cfg"]))))[0], n)))
    print(f, n, " | ".join(f"{a} {fmt(v)}" for a, v in row))
