"""Frequency response speed (issue 23, item 2): printed figures, not asserted (shared, noisy machines).

Run: python benchmarks/bench_response.py [--frequencies 200000] [--sizes 2,4,8,16,40]

For each network, derive's ``frequency_response`` (all channels: every receptance, the base channel, the
transmitted forces) against the baseline a numpy user writes, measured in the same run: K(i w) built and
inverted by numpy's batched ``np.linalg.inv`` on the same grid. Medians of at least 3 repeats; the ratio is
derive's rate over numpy's. Floors: >= 3x at N = 2, >= 5x at N = 4, >= 3x at N = 8, >= 1x up to N = 40.
derive is warmed by one call on the full grid (2e5 frequencies take its compiled loops: numba's import and
the cached loops' load, ~0.8 s once per process, are not in the rate).
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import derive
from bench_core import chain  # the damped chain every benchmark uses


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def numpy_inv(M: np.ndarray, B: np.ndarray, C: np.ndarray, w: np.ndarray, step: int = 4096) -> None:
    """The baseline: K(i w) = C - w^2 M + i w B for every frequency, inverted by numpy (in blocks of 4096,
    which is numpy's best; one block of 2e5 40x40 matrices would need 5 GB)."""
    for lo in range(0, w.size, step):
        x = w[lo: lo + step, None, None]
        np.linalg.inv(C - x * x * M + 1j * x * B)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frequencies", type=int, default=200_000)
    ap.add_argument("--sizes", default="2,4,8,16,40")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    floors = {2: 3.0, 4: 5.0, 8: 3.0}
    print(f"frequency response, all channels, {args.frequencies} frequencies (log 0.1 .. 1e4 rad/s); "
          f"medians of {args.repeat}")
    for n in (int(s) for s in args.sizes.split(",")):
        model = derive.preset("paper") if n == 2 else derive.loads(chain(n))
        a = derive.analyze(model)
        net = a.numeric.network
        M, B, C = (np.array(x.tolist(), dtype=float) for x in (net.M, net.B, net.C))
        w = np.logspace(-1, 4, args.frequencies)
        a.frequency_response(w)  # warm: the polynomial table, caches, the compiled loops' load (numba)
        numpy_inv(M, B, C, w[:1000])
        td = median_time(lambda: a.frequency_response(w), args.repeat)
        tn = median_time(lambda: numpy_inv(M, B, C, w), args.repeat)
        name = "paper" if n == 2 else "damped chain"
        floor = floors.get(n, 1.0)
        ratio = tn / td
        print(f"  N = {n:2d} ({name}): derive {w.size / td:.3g}/s, numpy batched inv {w.size / tn:.3g}/s: "
              f"{ratio:.2f}x  [floor {floor:g}x: {'met' if ratio >= floor else 'NOT met'}]")


if __name__ == "__main__":
    main()
