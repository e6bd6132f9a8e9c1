"""Speed and accuracy of derive's exact first-order-hold response to a measured record (issue 21).

Run: python benchmarks/bench_transient.py [--samples 1000000] [--check 3000] [--only record|file]

An 8-mass chain driven by a 1e6-sample base-acceleration record: derive's response at every sample (the Schur
recurrence, one lfilter per state) against ``scipy.signal.lsim`` (interp=True, the same first-order hold) on
the same state-space system; medians of 3 runs, the ratio printed (printed, not asserted: shared machines).
Accuracy: both against the exact piecewise-linear response at 30 digits (mpmath: the matrix exponential of the
augmented matrix, stepped sample by sample) on the first ``--check`` samples.

Then the whole ``derive.analyze`` and its JSON of a parameter file with a pulse, a 20,000-sample record and a
PSD variant on the same chain, against lsim on the record alone; and the SRS of 100 natural frequencies over a
1e5-sample record.
"""
from __future__ import annotations

import argparse
import statistics
import time

import mpmath as mp
import numpy as np
from scipy.signal import lsim

from derive import loads
from derive.core import derivation as dv
from derive.core.transient.shocks import Excitation, histories, simulate
from derive.core.transient.signals import Record

from bench_core import chain  # the damped chain every benchmark uses


#: CPU seconds (this process, all threads) of the last median_time call's median run: on a shared machine
#: the wall time counts the other processes too
CPU = [0.0]


def median_time(fn, repeat=3):
    times, cpus, out = [], [], None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        times.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    CPU[0] = statistics.median(cpus)
    return statistics.median(times), out


def state_space(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The chain written by hand: states [x, v, x0, v0], input the base acceleration."""
    m = np.array([1.0 + i for i in range(1, n + 1)])
    k = np.array([1e4 * i for i in range(1, n + 1)])
    c = np.array([10.0 * i for i in range(1, n + 1)])
    K, C = np.zeros((n, n)), np.zeros((n, n))
    for i in range(n):
        for mat, val in ((K, k[i]), (C, c[i])):
            mat[i, i] += val
            if i:
                mat[i - 1, i - 1] += val
                mat[i, i - 1] -= val
                mat[i - 1, i] -= val
    A = np.zeros((2 * n + 2, 2 * n + 2))
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = -K / m[:, None]
    A[n:2 * n, n:2 * n] = -C / m[:, None]
    A[n, 2 * n] = k[0] / m[0]
    A[n, 2 * n + 1] = c[0] / m[0]
    A[2 * n, 2 * n + 1] = 1.0
    B = np.zeros((2 * n + 2, 1))
    B[2 * n + 1, 0] = 1.0
    return A, B


def exact(A: np.ndarray, B: np.ndarray, t: np.ndarray, u: np.ndarray, steps: int) -> np.ndarray:
    """x at the first ``steps`` samples, at 30 digits: Z = [state, u, slope] with Z' = [[A, B, 0], [0, 0, 1],
    [0, 0, 0]] Z is exact for a piecewise-linear input; one exponential per step (the step is uniform)."""
    mp.mp.dps = 30
    D = A.shape[0]
    h = mp.mpf(t[1]) - mp.mpf(t[0])
    Aug = mp.zeros(D + 2, D + 2)
    for i in range(D):
        for j in range(D):
            Aug[i, j] = mp.mpf(A[i, j])
        Aug[i, D] = mp.mpf(B[i, 0])
    Aug[D, D + 1] = 1
    E = mp.expm(Aug * h)
    z = mp.zeros(D, 1)
    out = np.zeros((steps, D))
    for k in range(steps - 1):
        slope = (mp.mpf(u[k + 1]) - mp.mpf(u[k])) / h
        full = mp.matrix([*z, mp.mpf(u[k]), slope])
        step = E * full
        z = mp.matrix([step[i] for i in range(D)])
        out[k + 1] = [float(z[i]) for i in range(D)]
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--check", type=int, default=3000)
    ap.add_argument("--masses", type=int, default=8)
    ap.add_argument("--only", choices=("record", "file"), help="the 1e6-sample record alone, or the file alone")
    args = ap.parse_args()
    if args.only == "file":
        return whole_file(n=args.masses)
    n, N = args.masses, args.samples
    model = loads(chain(n))
    num = dv.numeric(model)
    dt = 1e-4
    t = dt * np.arange(N)
    rng = np.random.default_rng(1)
    u = np.convolve(rng.standard_normal(N), np.ones(8) / 8, mode="same")
    u[0] = 0.0
    rec = Record("synthetic", t, u)
    ex = [Excitation("base_acceleration", None, "signal", 1.0, record=rec)]

    def run_derive():
        solver, runs, _ = simulate(model, num.network, num.char.degree, ex, t_end=float(t[-1]))
        return histories(solver, runs, solver.aug.X[:n])

    A, B = state_space(n)
    Cout = np.hstack([np.eye(n), np.zeros((n, n + 2))])

    def run_lsim():
        return lsim((A, B, Cout, np.zeros((n, 1))), u, t, interp=True)[1]

    td, (tt, xd) = median_time(run_derive)
    cd = CPU[0]
    tl, xl = median_time(run_lsim)
    cl = CPU[0]
    print(f"{n}-mass chain, {N} samples: derive {td:.3f} s, lsim {tl:.3f} s, lsim / derive = {tl / td:.1f}x "
          f"(medians of 3; CPU {cd:.3f} s against {cl:.3f} s: {cl / cd:.1f}x)")
    # derive's grid is the record's samples (a breakpoint at the end appears twice: drop repeats)
    keep = np.concatenate([[True], np.diff(tt) > 0])
    xd = xd[:, keep].T
    assert xd.shape == xl.shape
    ref = exact(A, B, t, u, args.check)[:, :n]
    for lo, what in ((0, "all"), (args.check // 3, "after the first third")):
        scale = np.max(np.abs(ref[lo:]))
        ed = np.max(np.abs(xd[lo: args.check] - ref[lo:])) / scale
        el = np.max(np.abs(xl[lo: args.check] - ref[lo:])) / scale
        print(f"error against mpmath (30 digits), first {args.check} samples ({what}), relative to max |x|: "
              f"derive {ed:.2e}, lsim {el:.2e}")
    print(f"derive vs lsim over all {N} samples: {np.max(np.abs(xd - xl)) / np.max(np.abs(xl)):.2e}")
    if args.only is None:
        whole_file(n)


def whole_file(n: int) -> None:
    """derive analyze (numbers and JSON) of a file with a pulse, a record and a PSD variant, against lsim on the
    record alone."""
    import tempfile
    from pathlib import Path

    import derive
    from derive.core.transient.shocks import srs

    N, dt = 20_000, 1e-4
    t = dt * np.arange(N)
    u = np.convolve(np.random.default_rng(2).standard_normal(N), np.ones(8) / 8, mode="same")
    u[0] = 0.0
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "road.csv").write_text("t,a\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(t, u)))
        text = chain(n) + """
[[variants]]
name = "pothole"
loads = [ { kind = "base_acceleration", shape = "half_sine", amplitude = 50.0, duration = 0.01 } ]
[[variants]]
name = "road"
loads = [ { kind = "base_acceleration", shape = "signal", file = "road.csv" } ]
[[variants]]
name = "class_c"
loads = [ { kind = "base_acceleration", shape = "random", psd = [[1.0, 0.01], [10.0, 0.05], [200.0, 0.001]] } ]
[analysis]
t_end = 2.0
"""
        (Path(d) / "f.toml").write_text(text)

        stages: dict[str, list[float]] = {"load": [], "analyze": [], "to_json": []}

        def run_derive():
            t0 = time.perf_counter()
            m = derive.load(Path(d) / "f.toml")
            t1 = time.perf_counter()
            a = derive.analyze(m)
            t2 = time.perf_counter()
            out = derive.to_json(a)  # the variants' responses are computed here, on first use
            t3 = time.perf_counter()
            for k, v in zip(stages, (t1 - t0, t2 - t1, t3 - t2)):
                stages[k].append(v)
            return out

        run_derive()  # warm: imports, SymPy caches
        for v in stages.values():
            v.clear()
        td, _ = median_time(run_derive)
        cd = CPU[0]
    A, B = state_space(n)
    Cout = np.hstack([np.eye(n), np.zeros((n, n + 2))])
    tl, _ = median_time(lambda: lsim((A, B, Cout, np.zeros((n, 1))), u, t, interp=True))
    cl = CPU[0]
    print(f"derive analyze + JSON of a pulse, a {N}-sample record and a PSD variant: {td:.3f} s; lsim on the "
          f"record alone {tl:.3f} s; ratio lsim / derive = {tl / td:.2f} (medians of 3; CPU {cd:.3f} s against "
          f"{cl:.3f} s: {cl / cd:.2f}; stages: "
          + ", ".join(f"{k} {statistics.median(v):.3f} s" for k, v in stages.items()) + ")")
    t5 = dt * np.arange(100_000)
    a5 = np.random.default_rng(3).standard_normal(t5.size)
    ts, _ = median_time(lambda: srs(t5, a5, np.geomspace(5.0, 2000.0, 100), residual=False))
    print(f"SRS of 100 natural frequencies over a 1e5-sample record: {ts:.3f} s (median of 3; CPU {CPU[0]:.3f} s)")


if __name__ == "__main__":
    main()
