"""Round-2 configs (impact/direction features, KRR, SVM, ensembles): nested per family, and a
global nested selection over round 1 + round 2 together."""
import sys, pickle, numpy as np
from report import per_rep, nested, load, family, fmt, EASY
for f in sys.argv[1:]:
    e = pickle.load(open(f"res2_{f}.pkl", "rb")); n = e["n"]; cfg = e["cfg"]
    res = {}
    for fs in sorted({a for a, _ in cfg}):
        for mt in sorted({b.split("(")[0] for _, b in cfg}):
            idx = family(cfg, fs, mt)
            if idx: res[f"{mt} on {fs}"] = per_rep(nested(e, idx)[0], n)
    print(f"\n== {f} round 2, nested per family (top 10) ==")
    for k, v in sorted(res.items(), key=lambda kv: -kv[1][0])[:10]:
        print(f"  {k:45s} {fmt(v)}")
    d = load(f)
    allc = d["cfg"] + cfg; inner = np.vstack([d["inner"], e["inner"]]); outer = np.vstack([d["outer"], e["outer"]])
    dd = dict(inner=inner, outer=outer)
    easy = [i for i, (a, b) in enumerate(allc) if b.split("(")[0] in EASY + ("KRR",)]
    print(f"  GLOBAL nested over all {len(allc)} configs: {fmt(per_rep(nested(dd, list(range(len(allc))))[0], n))}")
    print(f"  GLOBAL nested over {len(easy)} easy (+KRR) configs: {fmt(per_rep(nested(dd, easy)[0], n))}")
    best = sorted([(per_rep(outer[i], n), allc[i]) for i in range(len(allc))], key=lambda t: -t[0][0])[:3]
    print("  optimistic best single configs:", [(c[1] + " on " + c[0], round(a[0], 1)) for a, c in best])
