"""Shared loader, de-duplication, folds, feature maps and numpy models for the UCI exploration."""
import os
import warnings
warnings.filterwarnings("ignore")
import numpy as np
from sklearn.model_selection import StratifiedKFold

DATA = os.environ.get("PMON_UCI_DIR", os.path.join(os.path.dirname(os.path.abspath(__file__)),
                      "..", "..", "..", "shared", "data", "uci-robot-execution-failures"))


def load(name):
    lines = open(os.path.join(DATA, name + ".data")).read().split("\n")
    inst, i = [], 0
    while i < len(lines):
        s = lines[i].strip()
        if s and not s[0].lstrip("-").isdigit():
            rows = [list(map(int, lines[i + 1 + t].split())) for t in range(15)]
            inst.append((s, np.array(rows, float)))
            i += 16
        else:
            i += 1
    # de-duplicate: identical 90 values are one; conflicting labels -> drop whole group
    groups = {}
    for k, (lab, x) in enumerate(inst):
        groups.setdefault(x.tobytes(), []).append(k)
    keep = []
    for key, ks in groups.items():
        labs = {inst[k][0] for k in ks}
        if len(labs) == 1:
            keep.append(ks[0])
    keep.sort()
    X = np.stack([inst[k][1] for k in keep])  # n x 15 x 6
    names = []
    for lab, _ in inst:
        if lab not in names:
            names.append(lab)
    y = np.array([names.index(inst[k][0]) for k in keep])
    return X, y, names, len(inst)


def outer_splits(y, repeats=10, folds=5, seed=20261214):
    out = []
    for r in range(repeats):
        skf = StratifiedKFold(folds, shuffle=True, random_state=seed + r)
        out.append(list(skf.split(np.zeros(len(y)), y)))
    return out  # [repeat][fold] -> (train, test)


def inner_splits(y, folds=5, seed=7, repeats=1):
    out = []
    for r in range(repeats):
        skf = StratifiedKFold(folds, shuffle=True, random_state=seed + r)
        out += list(skf.split(np.zeros(len(y)), y))
    return out


# ---------------- per-instance feature maps (no fitting: allowed before the split) -----------
def slog(x):
    return np.sign(x) * np.log1p(np.abs(x))


def summaries(X, which):
    """X: n x 15 x 6 -> n x (6*len(which))"""
    t = np.arange(15) - 7.0
    f = []
    for w in which:
        if w == "mean": v = X.mean(1)
        elif w == "sd": v = X.std(1)
        elif w == "min": v = X.min(1)
        elif w == "max": v = X.max(1)
        elif w == "first": v = X[:, 0]
        elif w == "last": v = X[:, -1]
        elif w == "slope": v = (X * t[None, :, None]).sum(1) / (t ** 2).sum()
        elif w == "range": v = X.max(1) - X.min(1)
        elif w == "energy": v = np.sqrt((X ** 2).mean(1))
        elif w == "median": v = np.median(X, 1)
        elif w == "absdiff": v = np.abs(np.diff(X, axis=1)).mean(1)
        elif w == "argmax": v = np.abs(X - np.median(X, 1, keepdims=True)).argmax(1).astype(float)
        elif w == "peak":  # signed largest deviation from median
            d = X - np.median(X, 1, keepdims=True)
            idx = np.abs(d).argmax(1)
            v = np.take_along_axis(d, idx[:, None, :], 1)[:, 0]
        elif w == "dfirst":  # first sample minus median
            v = X[:, 0] - np.median(X, 1)
        else: raise ValueError(w)
        f.append(v)
    return np.concatenate(f, 1)


S7 = ["mean", "sd", "min", "max", "first", "last", "slope"]
S11 = S7 + ["median", "range", "energy", "absdiff"]
SLEV = ["median", "dfirst", "peak", "min", "max", "sd"]


def feature_sets(X):
    Xl = slog(X)
    fs = {
        "raw90": X.reshape(len(X), -1),
        "slog90": Xl.reshape(len(X), -1),
        "S7": summaries(X, S7),
        "S11": summaries(X, S11),
        "slogS7": summaries(Xl, S7),
        "slogS11": summaries(Xl, S11),
        "S7->slog": slog(summaries(X, S7)),
        "S11->slog": slog(summaries(X, S11)),
        "lev->slog": slog(summaries(X, SLEV)),
        "lev": summaries(X, SLEV),
    }
    return fs


# ---------------- models (numpy; all C++/Eigen-implementable) ---------------------------------
class Scaler:
    def fit(self, X):
        self.m = X.mean(0); s = X.std(0); s[s < 1e-9] = 1.0; self.s = s; return self
    def __call__(self, X):
        return (X - self.m) / self.s


class RDA:
    """Friedman's regularised discriminant analysis on z-scored features.
    Sigma_k(lam) = (1-lam) S_k + lam S_pooled;  Sigma_k(lam,gam) = (1-gam) Sigma_k + gam tr/p I.
    lam=1,gam>0: shrinkage LDA; lam=0: regularised QDA."""
    def __init__(self, lam, gam):
        self.lam, self.gam = lam, gam
    def fit(self, X, y, C):
        self.sc = Scaler().fit(X); Z = self.sc(X); p = Z.shape[1]
        self.C = C
        mus, covs, ns = [], [], []
        pooled = np.zeros((p, p))
        for c in range(C):
            Zc = Z[y == c]; ns.append(len(Zc))
            mu = Zc.mean(0); D = Zc - mu
            S = D.T @ D / max(len(Zc), 1)
            pooled += D.T @ D
            mus.append(mu); covs.append(S)
        pooled /= len(Z)
        self.params = []
        for c in range(C):
            S = (1 - self.lam) * covs[c] + self.lam * pooled
            S = (1 - self.gam) * S + self.gam * np.trace(S) / p * np.eye(p)
            S += 1e-6 * np.eye(p)
            L = np.linalg.cholesky(S)
            self.params.append((mus[c], L, 2 * np.log(np.diag(L)).sum()))
        ns = np.array(ns, float)
        self.logprior = np.log(np.maximum(ns, 1e-12) / ns.sum())
        return self
    def scores(self, X):
        Z = self.sc(X); out = np.empty((len(Z), self.C))
        for c, (mu, L, ld) in enumerate(self.params):
            d = np.linalg.solve(L, (Z - mu).T)
            out[:, c] = -0.5 * (d ** 2).sum(0) - 0.5 * ld + self.logprior[c]
        return out
    def predict(self, X):
        return self.scores(X).argmax(1)


class GNB:
    def __init__(self, vs=1e-9):
        self.vs = vs
    def fit(self, X, y, C):
        eps = self.vs * X.var(0).max()
        self.mu = np.stack([X[y == c].mean(0) for c in range(C)])
        self.var = np.stack([X[y == c].var(0) for c in range(C)]) + eps
        self.lp = np.log(np.bincount(y, minlength=C) / len(y))
        return self
    def scores(self, X):
        return (-0.5 * (((X[:, None, :] - self.mu) ** 2) / self.var + np.log(2 * np.pi * self.var)).sum(2)
                + self.lp)
    def predict(self, X):
        return self.scores(X).argmax(1)


class KNN:
    def __init__(self, k):
        self.k = k
    def fit(self, X, y, C):
        self.sc = Scaler().fit(X); self.Z = self.sc(X); self.y = y; self.C = C; return self
    def predict(self, X):
        Z = self.sc(X)
        D = ((Z[:, None, :] - self.Z[None]) ** 2).sum(2)
        return knn_vote(D, self.y, self.k, self.C)


def knn_vote(D, ytr, k, C):
    order = np.argsort(D, 1, kind="stable")[:, :k]
    out = []
    for row in order:
        cnt = np.bincount(ytr[row], minlength=C)
        best = np.flatnonzero(cnt == cnt.max())
        if len(best) == 1: out.append(best[0])
        else:  # tie -> class of nearest tied neighbour
            for j in row:
                if ytr[j] in best: out.append(ytr[j]); break
    return np.array(out)


def knn_loo_k(Ztr, ytr, C, cands=(1, 3, 5, 7, 9, 15)):
    D = ((Ztr[:, None, :] - Ztr[None]) ** 2).sum(2)
    np.fill_diagonal(D, np.inf)
    best, bk = -1, cands[0]
    for k in cands:
        if k >= len(ytr): continue
        a = (knn_vote(D, ytr, k, C) == ytr).mean()
        if a > best: best, bk = a, k
    return bk


class NearestCentroid:
    def fit(self, X, y, C):
        self.sc = Scaler().fit(X); Z = self.sc(X)
        self.cent = np.stack([Z[y == c].mean(0) for c in range(C)]); return self
    def predict(self, X):
        Z = self.sc(X)
        return ((Z[:, None] - self.cent[None]) ** 2).sum(2).argmin(1)


class Majority:
    def fit(self, X, y, C):
        self.c = np.bincount(y, minlength=C).argmax(); return self
    def predict(self, X):
        return np.full(len(X), self.c)


class Softmax:
    """Multinomial logistic regression, L2 penalty (not on bias), z-scored inputs, fitted with
    Newton-free L-BFGS from scipy (C++: a few hundred lines of gradient descent / L-BFGS)."""
    def __init__(self, C_reg):
        self.Creg = C_reg
    def fit(self, X, y, C):
        from sklearn.linear_model import LogisticRegression
        self.sc = Scaler().fit(X)
        self.m = LogisticRegression(C=self.Creg, max_iter=2000, tol=1e-5)
        self.m.fit(self.sc(X), y); self.C = C; return self
    def scores(self, X):
        s = np.full((len(X), self.C), -1e9)
        s[:, self.m.classes_] = self.m.predict_log_proba(self.sc(X))
        return s
    def predict(self, X):
        return self.scores(X).argmax(1)


# ---------------- extra features (run2) -------------------------------------------------------
def impact(X):
    """wrench deviation from the window median at the sample where its (per-axis-scaled by a
    fixed unit, raw counts) norm is largest: the impact wrench; plus its direction and log norm,
    separately for forces and torques."""
    d = X - np.median(X, 1, keepdims=True)                 # n 15 6
    t = np.linalg.norm(d, axis=2).argmax(1)                 # n
    v = d[np.arange(len(X)), t]                             # n 6
    out = [slog(v)]
    for sl in (slice(0, 3), slice(3, 6)):
        nrm = np.linalg.norm(v[:, sl], axis=1, keepdims=True)
        out += [v[:, sl] / np.maximum(nrm, 1e-9), np.log1p(nrm)]
    return np.concatenate(out + [t[:, None].astype(float)], 1)


def first_dev(X):
    d = X[:, 0] - np.median(X, 1)
    out = [slog(d)]
    for sl in (slice(0, 3), slice(3, 6)):
        nrm = np.linalg.norm(d[:, sl], axis=1, keepdims=True)
        out += [d[:, sl] / np.maximum(nrm, 1e-9), np.log1p(nrm)]
    return np.concatenate(out, 1)


def feature_sets2(X):
    Xl = slog(X)
    lev = slog(summaries(X, SLEV))
    s7 = summaries(Xl, S7)
    imp = impact(X); fd = first_dev(X)
    return {
        "impact": imp,
        "impact+firstdev": np.hstack([imp, fd]),
        "lev->slog+impact": np.hstack([lev, imp]),
        "slogS7+impact+firstdev": np.hstack([s7, imp, fd]),
        "slogS7+lev->slog": np.hstack([s7, lev]),
        "median+impact+firstdev": np.hstack([slog(np.median(X, 1)), imp, fd]),
    }


def softmax_rows(s):
    s = s - s.max(1, keepdims=True); p = np.exp(s); return p / p.sum(1, keepdims=True)


class SoftVote:
    """average of the members' class posteriors; members: (factory, column slice)."""
    def __init__(self, members):
        self.members = members
    def fit(self, X, y, C):
        self.ms = [(fac().fit(X[:, sl], y, C), sl) for fac, sl in self.members]; return self
    def predict(self, X):
        return sum(softmax_rows(m.scores(X[:, sl])) for m, sl in self.ms).argmax(1)


class KRR:
    """RBF kernel ridge classifier (LS-SVM style): z-score, K_ij = exp(-g |zi-zj|^2 / p),
    one-hot targets Y (centred), solve (K + lam I) A = Y by Cholesky; predict argmax K(x,.) A.
    C++: ~40 lines with Eigen::LLT."""
    def __init__(self, lam, g=1.0):
        self.lam, self.g = lam, g
    def fit(self, X, y, C):
        self.sc = Scaler().fit(X); self.Z = self.sc(X); self.p = X.shape[1]
        Y = np.eye(C)[y]; self.off = Y.mean(0)
        K = self._k(self.Z)
        self.A = np.linalg.solve(K + self.lam * np.eye(len(K)), Y - self.off); return self
    def _k(self, Z):
        D = ((Z[:, None, :] - self.Z[None]) ** 2).sum(2)
        return np.exp(-self.g * D / self.p)
    def scores(self, X):
        return self._k(self.sc(X)) @ self.A + self.off
    def predict(self, X):
        return self.scores(X).argmax(1)
