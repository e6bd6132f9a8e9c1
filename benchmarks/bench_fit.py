"""Time a 5-parameter fit of the hydromount preset to the 45-point rig example (issue 22's floor: under 2 s
warm, the multi-start included), against one scipy.optimize.least_squares run of the same problem with a
finite-difference Jacobian (what a user's script around derive's K* would do), measured in the same run.

Run: python benchmarks/bench_fit.py [repeats]
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

import derive
from derive.core.model import with_values
from derive.fit import fit, read_csv

FREE = ("k_r", "b_r", "k_1", "b_f", "m_f")
DATA = Path(__file__).resolve().parent.parent / "tests" / "data" / "fit" / "hydromount_rig.csv"


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    model = derive.preset("hydromount")
    data = read_csv(DATA)
    t0 = time.perf_counter()
    fit(model, data, FREE)
    cold = time.perf_counter() - t0
    warm = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = fit(model, data, FREE)
        warm.append(time.perf_counter() - t0)
    # the peer: one start, K* from derive.analyze per evaluation, Jacobian by finite differences
    w = np.asarray(data.omega, float)
    meas = np.asarray(data.k, complex)
    start = np.log([float(model.values()[n]) for n in FREE])

    def resid(x):
        cur = derive.analyze(with_values(model, dict(zip(FREE, map(float, np.exp(x)))))).reduction_curve(w)
        d = (cur.c + 1j * w * cur.b - meas) / np.abs(meas)
        return np.concatenate([d.real, d.imag])

    peer = []
    for _ in range(max(1, repeats // 3)):
        t0 = time.perf_counter()
        least_squares(resid, start)
        peer.append(time.perf_counter() - t0)
    print(f"5-parameter hydromount fit, {data.n_points} points, {r.starts} starts: cold {cold:.2f} s, "
          f"warm median {statistics.median(warm):.3f} s (floor 2 s)")
    print(f"peer (one start, derive.analyze per residual, finite-difference Jacobian): "
          f"{statistics.median(peer):.2f} s = {statistics.median(peer) / statistics.median(warm):.1f}x derive fit")


if __name__ == "__main__":
    main()
