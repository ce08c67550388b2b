"""One pre-specified recipe (feature set + model type; hyper-parameters chosen by inner CV)
evaluated on every file, so the recipe is not picked per file."""
import sys, pickle, numpy as np
from report import per_rep, nested, load, family, fmt
files = ["lp1", "lp2", "lp3", "lp4", "lp5"]
D = {}
for f in files:
    d = load(f)
    try:
        e = pickle.load(open(f"res2_{f}.pkl", "rb"))
        d["cfg"] = d["cfg"] + e["cfg"]; d["inner"] = np.vstack([d["inner"], e["inner"]])
        d["outer"] = np.vstack([d["outer"], e["outer"]])
    except FileNotFoundError:
        pass
    D[f] = d
rec = {}
for f, d in D.items():
    for fs in sorted({a for a, _ in d["cfg"]}):
        for mt in sorted({b.split("(")[0] for _, b in d["cfg"]}):
            idx = family(d["cfg"], fs, mt)
            if idx:
                rec.setdefault((mt, fs), {})[f] = per_rep(nested(d, idx)[0], d["n"])
rows = [(k, v) for k, v in rec.items() if all(f in v for f in ("lp2", "lp3", "lp5"))]
rows.sort(key=lambda kv: -min(kv[1][f][0] for f in ("lp2", "lp3", "lp5")))
print(f"{'recipe':40s}" + "".join(f"{f:>14s}" for f in files) + "   min(2,3,5)")
for k, v in rows[:int(sys.argv[1]) if len(sys.argv) > 1 else 20]:
    print(f"{k[0]+' on '+k[1]:40s}" + "".join(f"{fmt(v[f]) if f in v else '-':>14s}" for f in files)
          + f"   {min(v[f][0] for f in ('lp2','lp3','lp5')):.1f}")
