"""Summaries of res_<file>.pkl (+ dtw_<file>.pkl): baselines, nested selections, optimistic cells.
usage: /usr/bin/python3 report.py lp2 lp3 ...
"""
import sys, pickle, re
import numpy as np

EASY = ("RDA", "GNB", "NC", "kNN", "LR")  # straightforward in C++/Eigen


def per_rep(correct, n, k=5):
    acc = correct.reshape(-1, k).sum(1) / n * 100
    return acc.mean(), acc.std(ddof=1)


def nested(d, idx):
    """per outer fold: the config of idx with the best inner accuracy (ties: first listed)."""
    inner = d["inner"][idx]; outer = d["outer"][idx]
    pick = inner.argmax(0)
    return outer[pick, np.arange(outer.shape[1])], pick


def load(f):
    d = pickle.load(open(f"res_{f}.pkl", "rb"))
    try:
        e = pickle.load(open(f"dtw_{f}.pkl", "rb"))
        d["cfg"] = d["cfg"] + e["cfg"]
        d["inner"] = np.vstack([d["inner"], e["inner"]]); d["outer"] = np.vstack([d["outer"], e["outer"]])
    except FileNotFoundError:
        pass
    return d


def fmt(m):
    return f"{m[0]:5.1f} ± {m[1]:3.1f}"


def family(cfg, fs=None, model=None, easy=False):
    out = []
    for i, (a, b) in enumerate(cfg):
        mt = b.split("(")[0]
        if fs is not None and a != fs: continue
        if model is not None and mt != model: continue
        if easy and mt not in EASY: continue
        out.append(i)
    return out


def main(f, verbose=True):
    d = load(f); n = d["n"]; cfg = d["cfg"]
    print(f"\n===== {f}  (n={n}) =====")
    for name, row in zip(d["base_names"], d["base"]):
        print(f"  baseline {name:22s} {fmt(per_rep(row, n))}")
    res = {}
    fss = sorted({a for a, _ in cfg}); mts = sorted({b.split('(')[0] for _, b in cfg})
    # nested: hyper-parameters chosen inside for each (feature set, model type)
    for fs in fss:
        for mt in mts:
            idx = family(cfg, fs, mt)
            if idx:
                res[f"{mt} on {fs}"] = per_rep(nested(d, idx)[0], n)
    # nested: feature set + hyper-parameters chosen inside, per model type
    for mt in mts:
        res[f"{mt} on [fs chosen inside]"] = per_rep(nested(d, family(cfg, model=mt))[0], n)
    res["ALL easy configs, chosen inside"] = per_rep(nested(d, family(cfg, easy=True))[0], n)
    res["ALL configs (incl. SVM, DTW), chosen inside"] = per_rep(nested(d, list(range(len(cfg))))[0], n)
    items = sorted(res.items(), key=lambda kv: -kv[1][0])
    print("  -- nested (selection by inner CV only), top 15 + global --")
    for k, v in items[:15]:
        print(f"  {k:45s} {fmt(v)}")
    for k in ("ALL easy configs, chosen inside", "ALL configs (incl. SVM, DTW), chosen inside"):
        print(f"  {k:45s} {fmt(res[k])}")
    # what the global nested selection picked
    c, pick = nested(d, family(cfg, easy=True))
    idx = family(cfg, easy=True)
    from collections import Counter
    cnt = Counter(cfg[idx[p]] for p in pick)
    print("  global-easy picks:", cnt.most_common(4))
    # optimistic: best single config on outer CV
    accs = [(per_rep(d["outer"][i], n), cfg[i]) for i in range(len(cfg))]
    accs.sort(key=lambda t: -t[0][0])
    print("  -- optimistic (best single config on the outer CV, of", len(cfg), ") --")
    for a, c in accs[:6]:
        print(f"  {c[1]+' on '+c[0]:45s} {fmt(a)}")
    return d, res


if __name__ == "__main__":
    for f in sys.argv[1:]:
        main(f)
