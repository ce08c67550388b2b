"""Second round: extra (impact/direction) feature sets and soft-vote ensembles, same protocol and
folds as run.py; saved to res2_<file>.pkl (same layout, no baselines).
usage: nice -n 19 env OMP_NUM_THREADS=1 INNER_REP=2 /usr/bin/python3 run2.py lp2 ..."""
import sys, time, pickle, os
from common import *
from run import configs, acc_fit

INNER_REP = int(os.environ.get("INNER_REP", "2"))


def ens_configs(X):
    raw = X.reshape(len(X), -1); s7 = summaries(slog(X), S7); lev = slog(summaries(X, SLEV))
    F = np.hstack([raw, s7, lev])
    a, b, c = slice(0, 90), slice(90, 132), slice(132, 168)
    cf = []
    for lam, gam in ((0.5, 0.5), (0.5, 0.8), (1.0, 0.5)):
        cf.append(("raw+slogS7+lev", f"ENS(GNBraw+RDA{lam},{gam}slogS7)",
                   lambda lam=lam, gam=gam: SoftVote([(GNB, a), (lambda: RDA(lam, gam), b)])))
        cf.append(("raw+slogS7+lev", f"ENS(GNBraw+RDA{lam},{gam}slogS7+RDAlev)",
                   lambda lam=lam, gam=gam: SoftVote([(GNB, a), (lambda: RDA(lam, gam), b),
                                                      (lambda: RDA(lam, gam), c)])))
        cf.append(("raw+slogS7+lev", f"ENS(RDA{lam},{gam}slogS7+LR0.3slogS7)",
                   lambda lam=lam, gam=gam: SoftVote([(lambda: RDA(lam, gam), b), (lambda: Softmax(0.3), b)])))
    return F, cf


def main(f):
    t0 = time.time()
    X, y, names, _ = load(f); C = len(names)
    fs = feature_sets2(X)
    cf = [c for c in configs(list(fs)) if not c[1].startswith("SVM") and c[1] not in ("LR(C=0.03)", "LR(C=3.0)")]
    from run import SVMrbf
    for fsn in list(fs):
        for c in (1.0, 10.0, 100.0):
            cf.append((fsn, f"SVM-RBF(C={c})", lambda c=c: SVMrbf(c)))
        for lam in (0.1, 1.0):
            for g in (0.5, 1.0, 2.0):
                cf.append((fsn, f"KRR(l={lam},g={g})", lambda lam=lam, g=g: KRR(lam, g)))
    fo = feature_sets(X)
    for fsn in ("slogS11", "S11->slog", "slogS7", "slog90"):
        fs[fsn] = fo[fsn]
        for lam in (0.1, 1.0):
            for g in (0.5, 1.0, 2.0):
                cf.append((fsn, f"KRR(l={lam},g={g})", lambda lam=lam, g=g: KRR(lam, g)))
    Fe, ce = ens_configs(X); fs["raw+slogS7+lev"] = Fe; cf += ce
    splits = outer_splits(y)
    inner = np.zeros((len(cf), 50)); outer = np.zeros((len(cf), 50), int); j = 0
    for rep in splits:
        for tr, te in rep:
            isp = inner_splits(y[tr], repeats=INNER_REP)
            for ci, (fsn, mn, fac) in enumerate(cf):
                F = fs[fsn]
                inner[ci, j] = sum(acc_fit(fac, F[tr], y[tr], C, a, b) for a, b in isp) / (len(tr) * INNER_REP)
                outer[ci, j] = acc_fit(fac, F, y, C, tr, te)
            j += 1
        print(f, "repeat", round(time.time() - t0), flush=True)
    pickle.dump(dict(cfg=[(a, b) for a, b, _ in cf], inner=inner, outer=outer, n=len(y)),
                open(f"res2_{f}.pkl", "wb"))


if __name__ == "__main__":
    for f in sys.argv[1:]:
        main(f)
