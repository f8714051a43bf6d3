#!/usr/bin/env python3
"""scikit-learn's GaussianMixture on the same 7,000 points as `em/gmm_k5_7000_points_100_iterations`
(built as in em_points.rs), K = 5, full covariance, one k-means init, exactly 100 iterations
(tol = 0), one thread. Prints the median wall time of --repeats fits in milliseconds.

    OMP_NUM_THREADS=1 python lfd/benches/sklearn_em.py [--components 5] [--repeats 20]
"""
import os

for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402
from sklearn.mixture import GaussianMixture  # noqa: E402

warnings.filterwarnings("ignore")


def points():
    raw = []
    for demo in range(7):
        for j in range(1000):
            t = j / 999.0
            noise = math.sin((demo * 1000 + j) * 12.9898) * 43758.5453
            noise = noise - math.floor(noise) - 0.5
            x = (math.sin(2 * math.pi * t) + 0.3 * math.sin(3 * 2 * math.pi * t)
                 + 0.05 * (demo - 3.0) + 0.06 * noise)
            raw.append((t, x))
    a = np.array(raw)
    return (a - a.mean(axis=0)) / a.std(axis=0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--components", type=int, default=5)
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--stretch", type=float, default=1.0, help="time stretch (3 = em_points::stretched)")
    ap.add_argument("--tol", type=float, default=0.0, help="sklearn tol (0: run --iterations exactly)")
    a = ap.parse_args()
    X = points()
    X[:, 0] *= a.stretch
    times = []
    for r in range(a.repeats):
        t0 = time.perf_counter()
        g = GaussianMixture(n_components=a.components, covariance_type="full", max_iter=a.iterations,
                            tol=a.tol, n_init=1, random_state=r, reg_covar=1e-6).fit(X)
        times.append(time.perf_counter() - t0)
    print(json.dumps({"median_ms": 1e3 * statistics.median(times), "n_iter": int(g.n_iter_),
                      "mean_log_likelihood": float(g.score(X))}))


if __name__ == "__main__":
    main()
