"""Nested-CV exploration on the UCI Robot Execution Failures files.
Outer: stratified 5-fold x 10 repeats (seeds 20261214+r). For every outer training fold, every
candidate config is scored by an inner stratified 5-fold CV (x INNER_REP) on that training fold
only, and fitted on the whole training fold to predict the test fold. Saved per file to
res_<file>.npz: inner accuracies [cfg, outer fold] and test-fold correct counts [cfg, outer fold].
Nested selection (within a family, or over everything) is done afterwards in report.py from the
inner accuracies alone.
usage: nice -n 19 env OMP_NUM_THREADS=1 /usr/bin/python3 run.py lp2 [lp3 ...]
"""
import sys, time, warnings, pickle
import numpy as np
from common import *

warnings.filterwarnings("ignore")
import os
INNER_REP = int(os.environ.get("INNER_REP", "2"))


def configs(fs_names):
    cf = []
    for fs in fs_names:
        for lam in (0.0, 0.5, 1.0):
            for gam in (0.05, 0.2, 0.5, 0.8):
                cf.append((fs, f"RDA(l={lam},g={gam})", lambda lam=lam, gam=gam: RDA(lam, gam)))
        cf.append((fs, "GNB", lambda: GNB()))
        cf.append((fs, "NC", lambda: NearestCentroid()))
        for k in (1, 3, 5):
            cf.append((fs, f"kNN(k={k})", lambda k=k: KNN(k)))
        for c in (0.03, 0.3, 3.0):
            cf.append((fs, f"LR(C={c})", lambda c=c: Softmax(c)))
        for c in (1.0, 10.0, 100.0):
            cf.append((fs, f"SVM-RBF(C={c})", lambda c=c: SVMrbf(c)))
    return cf


class SVMrbf:
    def __init__(self, c): self.c = c
    def fit(self, X, y, C):
        from sklearn.svm import SVC
        self.sc = Scaler().fit(X); self.m = SVC(C=self.c, gamma="scale").fit(self.sc(X), y); return self
    def predict(self, X): return self.m.predict(self.sc(X))


def acc_fit(factory, F, y, C, tr, te):
    m = factory().fit(F[tr], y[tr], C)
    return int((m.predict(F[te]) == y[te]).sum())


def baselines(X, y, C, splits):
    from sklearn.ensemble import RandomForestClassifier, GradientBoostingClassifier
    raw = X.reshape(len(X), -1); mean6 = X.mean(1)
    names = ["majority", "NC(mean6)", "kNN(raw90,LOO k)", "GNB(raw90)", "RF(raw90,300)",
             "RF(S11,300)", "GB(raw90)"]
    S11f = summaries(X, S11)
    out = np.zeros((len(names), len(splits) * len(splits[0])), int)
    j = 0
    for rep in splits:
        for tr, te in rep:
            out[0, j] = (Majority().fit(raw[tr], y[tr], C).predict(raw[te]) == y[te]).sum()
            out[1, j] = (NearestCentroid().fit(mean6[tr], y[tr], C).predict(mean6[te]) == y[te]).sum()
            sc = Scaler().fit(raw[tr]); k = knn_loo_k(sc(raw[tr]), y[tr], C)
            out[2, j] = (KNN(k).fit(raw[tr], y[tr], C).predict(raw[te]) == y[te]).sum()
            out[3, j] = (GNB().fit(raw[tr], y[tr], C).predict(raw[te]) == y[te]).sum()
            rf = RandomForestClassifier(300, random_state=j, n_jobs=1).fit(raw[tr], y[tr])
            out[4, j] = (rf.predict(raw[te]) == y[te]).sum()
            rf = RandomForestClassifier(300, random_state=j, n_jobs=1).fit(S11f[tr], y[tr])
            out[5, j] = (rf.predict(S11f[te]) == y[te]).sum()
            gb = GradientBoostingClassifier(random_state=j).fit(raw[tr], y[tr])
            out[6, j] = (gb.predict(raw[te]) == y[te]).sum()
            j += 1
    return names, out


def main(f):
    t0 = time.time()
    X, y, names, nraw = load(f); C = len(names); n = len(y)
    fs = feature_sets(X)
    cf = configs(list(fs))
    splits = outer_splits(y)
    nfold = sum(len(r) for r in splits)
    inner = np.zeros((len(cf), nfold)); outer = np.zeros((len(cf), nfold), int)
    j = 0
    for rep in splits:
        for tr, te in rep:
            isp = inner_splits(y[tr], repeats=INNER_REP)
            for ci, (fsn, mn, fac) in enumerate(cf):
                F = fs[fsn]
                ok = sum(acc_fit(fac, F[tr], y[tr], C, a, b) for a, b in isp)
                inner[ci, j] = ok / (len(tr) * INNER_REP)
                outer[ci, j] = acc_fit(fac, F, y, C, tr, te)
            j += 1
        print(f, "repeat done", round(time.time() - t0), "s", flush=True)
    bn, bout = baselines(X, y, C, splits)
    pickle.dump(dict(cfg=[(a, b) for a, b, _ in cf], inner=inner, outer=outer, n=n,
                     base_names=bn, base=bout, nfold_per_rep=len(splits[0])),
                open(f"res_{f}.pkl", "wb"))
    print(f, "done", round(time.time() - t0), "s", flush=True)


if __name__ == "__main__":
    for f in sys.argv[1:]:
        main(f)
