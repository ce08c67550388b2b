"""k-NN with multivariate DTW (Sakoe-Chiba band w) on the 15x6 windows, nested CV.
Representations: 'z' (raw counts, each channel divided by its outer-training-fold sd, mean
removed) and 'slog' (sign*log1p of raw counts, then the same per-channel z-scoring).
(k, w, representation) chosen per outer training fold by inner stratified 5-fold CV.
usage: nice -n 19 env OMP_NUM_THREADS=1 /usr/bin/python3 dtw.py lp2 ...
"""
import sys, pickle
import numpy as np
from common import *

BANDS = (0, 1, 2, 4, 14)
KS = (1, 3, 5)


def dtw_all(A, B, w):
    """A: na x T x d, B: nb x T x d -> na x nb DTW distances (squared-Euclidean local cost)."""
    T = A.shape[1]
    cost = ((A[:, None, :, None, :] - B[None, :, None, :, :]) ** 2).sum(-1)  # na nb T T
    D = np.full((A.shape[0], B.shape[0], T + 1, T + 1), np.inf)
    D[:, :, 0, 0] = 0
    for i in range(1, T + 1):
        for j in range(max(1, i - w), min(T, i + w) + 1):
            D[:, :, i, j] = cost[:, :, i - 1, j - 1] + np.minimum(
                np.minimum(D[:, :, i - 1, j], D[:, :, i, j - 1]), D[:, :, i - 1, j - 1])
    return D[:, :, T, T]


def main(f):
    X, y, names, _ = load(f); C = len(names); n = len(y)
    splits = outer_splits(y)
    cfg = [(r, w, k) for r in ("z", "slog") for w in BANDS for k in KS]
    inner = np.zeros((len(cfg), 50)); outer = np.zeros((len(cfg), 50), int)
    j = 0
    for rep in splits:
        for tr, te in rep:
            Ds = {}
            for r in ("z", "slog"):
                Xr = slog(X) if r == "slog" else X
                m = Xr[tr].mean((0, 1)); s = Xr[tr].std((0, 1)); s[s < 1e-9] = 1
                Z = (Xr - m) / s
                for w in BANDS:
                    Ds[r, w] = dtw_all(Z, Z[tr], w)  # n x ntr
            isp = inner_splits(y[tr], repeats=2)
            for ci, (r, w, k) in enumerate(cfg):
                D = Ds[r, w]; ok = 0
                for a, b in isp:
                    ok += (knn_vote(D[tr][b][:, a], y[tr][a], k, C) == y[tr][b]).sum()
                inner[ci, j] = ok / (2 * len(tr))
                outer[ci, j] = (knn_vote(D[te], y[tr], k, C) == y[te]).sum()
            j += 1
    pickle.dump(dict(cfg=[("dtw-" + r, f"kNN-DTW(w={w},k={k})") for r, w, k in cfg],
                     inner=inner, outer=outer, n=n), open(f"dtw_{f}.pkl", "wb"))
    print(f, "done", flush=True)


if __name__ == "__main__":
    for f in sys.argv[1:]:
        main(f)
