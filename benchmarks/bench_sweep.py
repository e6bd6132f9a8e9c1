"""derive sweep's speed (issue 12): printed figures with ratios measured in the same run, not asserted.

Run: python benchmarks/bench_sweep.py [--designs N] [--dask N]

* the paper's topology, one core (Compiled.evaluate, no threads): designs/s of the coefficient tests alone
  (Routh-Hurwitz, W, Omega, the criterion ratio), with the steady-state amplitudes (everything that needs no
  roots), and with the roots and the transmissibility peak (all metrics);
* the whole `derive sweep` command on a 1000 x 1000 grid (process start, report and figures included)
  against calling `derive.analyze` once per design (timed on 50 designs), and what of it is paid once per run
  (interpreter, SymPy, numba) against what each further design costs (a 2000 x 1000 grid in the same run);
* two local dask workers against one on the same designs;
* peak RSS of an in-process run (chunks stream to Parquet: memory stays bounded).
"""
from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import derive
from derive.core.model import with_values
from derive.sweep.compiled import compile_model
from derive.sweep.run import grid_omega, run
from derive.sweep.spec import SweepSpec, spec_from


def rates(n: int) -> None:
    m = derive.preset()
    cp = compile_model(m, grid_omega(m, SweepSpec(()).n_omega))
    rng = np.random.default_rng(0)
    params = {"b": rng.uniform(1e3, 1e5, n), "c1": rng.uniform(500, 5000, n)}
    cp.evaluate({k: v[:100] for k, v in params.items()})
    for label, kw in (("coefficient tests only", dict(roots=False, amplitudes=False)),
                      ("+ steady-state amplitudes (all without roots)", dict(roots=False)),
                      ("+ roots, peak transmissibility (all metrics)", dict())):
        dt = 1e9
        for _ in range(3):  # the best of three: a shared machine's other work only ever slows a run
            t = time.perf_counter()
            cp.evaluate(params, **kw)
            dt = min(dt, time.perf_counter() - t)
        print(f"  {label:46s} {n / dt:10.3g} designs/s")


def _command(n1: int, n2: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "derive.cli", "sweep", "--vary", f"b=1e3:1e5:{n1}:log", "--vary",
                        f"c1=500:5000:{n2}", "--out", str(Path(d) / "s"), "--format", "md"], check=True,
                       capture_output=True)
        return time.perf_counter() - t


def _cold(code: str) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    return time.perf_counter() - t


def command_ratio() -> None:
    m = derive.preset()
    t = time.perf_counter()
    for k in range(50):
        derive.analyze(with_values(m, {"b": 1000.0 + 37 * k}))
    per = (time.perf_counter() - t) / 50
    whole = min(_command(1000, 1000) for _ in range(2))
    rate = 1e6 / whole
    print(f"  derive sweep 1000 x 1000 (process start included): {whole:.2f} s, {rate:.3g} designs/s; "
          f"derive.analyze per design {per * 1e3:.2f} ms = {1 / per:.3g} designs/s; ratio {rate * per:.0f}x")
    # where the time goes: what every run pays once, and what each further design costs
    twice = min(_command(2000, 1000) for _ in range(2))
    marginal = (twice - whole) / 1e6
    bare = _cold("pass")
    sym = _cold("import derive.core.model") - bare
    nb = _cold("import numpy as np\nfrom derive.sweep import kernels\n"
               "kernels.roots(np.ones((1, 5)), np.empty((1, 4), complex), np.empty(1, bool))") - bare
    print(f"  of which once per run: python {bare:.2f} s, SymPy (the model) {sym:.2f} s, numba's first call of a "
          f"cached loop {nb:.2f} s; each further design {marginal * 1e6:.2f} us "
          f"({1 / marginal:.3g} designs/s, {per / marginal:.0f}x derive.analyze)")


def dask_ratio(n: int) -> None:
    m = derive.preset()
    side = int(round(n ** 0.5))
    spec = spec_from({"vary": [f"b=1e3:1e5:{side}:log", f"c1=500:5000:{side}"], "chunk": 250_000},
                     set(m.values()), source="bench")
    times = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            run(m, spec, Path(d) / "s", workers=workers, checks=0)
            times[workers] = time.perf_counter() - t
    print(f"  dask, {spec.size:.3g} designs: 1 worker {times[1]:.1f} s, 2 workers {times[2]:.1f} s, "
          f"speed-up {times[1] / times[2]:.2f}x (cluster start included)")


def memory(n: int) -> None:
    m = derive.preset()
    side = int(round(n ** 0.5))
    spec = spec_from({"vary": [f"b=1e3:1e5:{side}:log", f"c1=500:5000:{side}"]}, set(m.values()), source="bench")
    with tempfile.TemporaryDirectory() as d:
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        t = time.perf_counter()
        run(m, spec, Path(d) / "s", checks=0)
        after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"  in-process run of {spec.size:.3g} designs: {time.perf_counter() - t:.1f} s, peak RSS {after:.0f} MB "
          f"(before the run {before:.0f} MB)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--designs", type=float, default=1e6)
    ap.add_argument("--dask", type=float, default=2e6)
    ap.add_argument("--memory", type=float, default=4e6)
    args = ap.parse_args()
    print("paper topology, one core:")
    rates(int(args.designs))
    command_ratio()
    dask_ratio(int(args.dask))
    memory(int(args.memory))


if __name__ == "__main__":
    main()
