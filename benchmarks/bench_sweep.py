"""derive sweep's speed (issue 12): printed figures with ratios measured in the same run, not asserted.

Run: python benchmarks/bench_sweep.py [--designs N] [--dask N] [--memory N] [--repeats R]

Floors (issue 23 item 3), against the numpy peer measured in the same run (medians of R >= 3, interleaved):
each further design >= 5x faster than the peer's, and the whole `derive sweep` of 1e6 designs (start-up,
numba's first call, Parquet and the report included) at most half the peer's compute time for 1e6 designs.
The peer is what a numpy user writes for the same metrics, compute only: the same closed forms for Delta_k
(lambdified), LAPACK's batched ``eigvals`` of the companion matrices and the verdicts on them (stable,
aperiodic, decay, damping), the paper's W and Omega with their verdicts, the criterion ratio, and the peak of
|X/X0| on the same 64-point grid (no refinement between the points, no exact checks, no amplitudes).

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
import json
import resource
import statistics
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


def peer(cp, params: dict[str, np.ndarray], block: int = 16384) -> None:
    """The numpy user's sweep of the same metrics (see the module's docstring), in blocks like derive's."""
    base = cp.model.values()
    size = len(next(iter(params.values())))
    z = 1j * cp.omega
    for lo in range(0, size, block):
        p = {k: v[lo: lo + block] for k, v in params.items()}
        s = len(next(iter(p.values())))
        args = [p[k] if k in p else float(base[k]) for k in cp.names]
        a = np.stack([np.broadcast_to(np.asarray(f(*args), float), (s,)) for f in cp.delta])
        n = a.shape[0] - 1
        comp = np.zeros((s, n, n))
        comp[:, 0, :] = -(a[:n][::-1] / a[n]).T
        comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
        lam = np.linalg.eigvals(comp)
        wn = np.abs(lam)
        real = np.abs(lam.imag) <= 1e-7 * wn
        stable = np.all(lam.real < 0, axis=1)
        _ = stable & np.all(real, axis=1), -lam.real.max(axis=1), np.where(real, np.inf, -lam.real / wn).min(axis=1)
        r = [a[i - 1] / a[i + 1] for i in range(1, n)]
        W = np.stack([r[i] / r[i - 1] for i in range(1, len(r))]).min(axis=0)
        Om = np.stack([a[i] ** 2 / (a[i - 1] * a[i + 1]) for i in range(1, n)]).min(axis=0)
        pos = np.all(a > 0, axis=0)
        _ = pos & (W > 1), pos & (W > 3), pos & (Om > 4)
        num = np.stack([np.broadcast_to(np.asarray(f(*args), float), (s,)) for f in cp.tr_num])
        poly = np.polynomial.polynomial.polyval
        _ = np.abs(poly(z, num, tensor=True) / poly(z, a, tensor=True)).max(axis=1)
        c, b = np.asarray(cp.red_c(*args)), np.asarray(cp.red_b(*args))
        _ = b / (2 * np.sqrt(c * args[cp.names.index(cp.mass_out)]))


def peer_ratio(n: int, repeats: int) -> float:
    """Designs/s of the peer and of Compiled.evaluate (all metrics) on the same designs, interleaved; returns
    the peer's seconds per design."""
    m = derive.preset()
    cp = compile_model(m, grid_omega(m, SweepSpec(()).n_omega))
    rng = np.random.default_rng(1)
    params = {"b": rng.uniform(1e3, 1e5, n), "c1": rng.uniform(500, 5000, n)}
    cp.evaluate({k: v[:1000] for k, v in params.items()}, loops=True)
    ours, theirs = [], []
    for _ in range(repeats):
        for f, box in ((lambda: peer(cp, params), theirs), (lambda: cp.evaluate(params, loops=True), ours)):
            t = time.perf_counter()
            f()
            box.append(time.perf_counter() - t)
    p, d = statistics.median(theirs) / n, statistics.median(ours) / n
    print(f"  peer (numpy: batched eigvals + verdicts + grid peak) {1 / p:10.3g} designs/s")
    print(f"  derive, all metrics (Compiled.evaluate, one core)    {1 / d:10.3g} designs/s = {p / d:.2f}x the peer "
          f"per design (floor 5x; medians of {repeats})")
    return p


#: the parts of a `derive sweep` run, timed in a process of its own (functions wrapped; the chunk threads'
#: times are summed over the threads)
_PARTS = """
import functools, json, sys, time
t0 = time.perf_counter()
import derive.cli as cli
import derive.sweep.compiled as C, derive.sweep.pipeline as P, derive.sweep.run as R
import derive.outputs.sweep_report as SR
t1 = time.perf_counter()
from derive.sweep import kernels
t2 = time.perf_counter()
took = {"python + import derive (SymPy, numpy)": t1 - t0 + START, "import numba and the kernels": t2 - t1}
def wrap(mod, name, label):
    f = getattr(mod, name)
    @functools.wraps(f)
    def g(*a, **k):
        t = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            took[label] = took.get(label, 0.0) + time.perf_counter() - t
    setattr(mod, name, g)
wrap(R, "compile_model", "compile of the model (SymPy to numpy)")
wrap(R, "check", "exact checks of 3 designs (derive.analyze)")
wrap(C.Compiled, "evaluate", "evaluate (thread-seconds; numba's first calls included)")
wrap(R, "_write", "Parquet write (thread-seconds)")
wrap(P, "digest", "digest of the dataset (one streamed pass)")
wrap(SR, "write_sweep_report", "report (md, region map)")
t = time.perf_counter()
cli.main(sys.argv[1:])
took["whole command"] = time.perf_counter() - t + t2 - t0 + START
print(json.dumps(took))
"""


def _parts(n1: int, n2: int) -> dict:
    with tempfile.TemporaryDirectory() as d:
        bare = _cold("pass")
        args = ["sweep", "--vary", f"b=1e3:1e5:{n1}:log", "--vary", f"c1=500:5000:{n2}", "--out", str(Path(d) / "s"),
                "--format", "md"]
        t = time.perf_counter()
        res = subprocess.run([sys.executable, "-c", _PARTS.replace("START", repr(bare)), *args], check=True,
                             capture_output=True, text=True)
        wall = time.perf_counter() - t
    took = json.loads(res.stdout.strip().splitlines()[-1])
    took["whole command"] = wall
    return took


def command_parts(peer_per: float, repeats: int) -> None:
    """The whole command of 1e6 designs against the peer's compute time for 1e6, and what each part costs."""
    runs = [_parts(1000, 1000) for _ in range(repeats)]
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    whole, base = med.pop("whole command"), peer_per * 1e6
    print(f"  derive sweep of 1e6 designs (process start to exit): {whole:.2f} s = {whole / base:.2f} of the "
          f"peer's compute time for 1e6 designs ({base:.2f} s; floor <= 0.5; medians of {repeats})")
    print("    " + "; ".join(f"{k} {v:.2f} s" for k, v in med.items()))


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


#: numba's first calls of the loops a large sweep uses (from numba's cache), in a new process
_NUMBA = """import numpy as np
from derive.sweep import kernels
a, v, b = np.ones((1, 5)), np.empty(1), np.empty(1, bool)
kernels.coefficient_tests(a, 1e-9, b, b, v, v, b, b, b)
kernels.metrics(a, np.ones((1, 3)), np.geomspace(1, 10, 8), 1.0, 3.0, 1e-9, b, b, v, v, v, v, b)
"""


def command_ratio(peer_per: float | None = None, repeats: int = 3) -> None:
    m = derive.preset()
    t = time.perf_counter()
    for k in range(50):
        derive.analyze(with_values(m, {"b": 1000.0 + 37 * k}))
    per = (time.perf_counter() - t) / 50
    ones, twos = [], []
    for _ in range(repeats):  # interleaved: the machine's other work weighs on both alike
        ones.append(_command(1000, 1000))
        twos.append(_command(2000, 1000))
    whole, twice = statistics.median(ones), statistics.median(twos)
    rate = 1e6 / whole
    print(f"  derive sweep 1000 x 1000 (process start included): {whole:.2f} s, {rate:.3g} designs/s; "
          f"derive.analyze per design {per * 1e3:.2f} ms = {1 / per:.3g} designs/s; ratio {rate * per:.0f}x")
    # where the time goes: what every run pays once, and what each further design costs
    marginal = (twice - whole) / 1e6
    bare = _cold("pass")
    sym = _cold("import derive.core.model") - bare
    nb = _cold(_NUMBA) - bare
    further = (f"each further design {marginal * 1e6:.2f} us ({1 / marginal:.3g} designs/s, "
               f"{per / marginal:.0f}x derive.analyze"
               + (f", {peer_per / marginal:.2f}x the peer per design: floor 5x" if peer_per else "") + ")"
               if marginal > 0 else "each further design: not measurable in this run (2e6 designs took no longer "
                                    "than 1e6: the machine's load)")
    print(f"  of which once per run: python {bare:.2f} s, SymPy (the model) {sym:.2f} s, numba's first calls of "
          f"the cached loops {nb:.2f} s; {further}; medians of {repeats}")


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
    ap.add_argument("--dask", type=float, default=2e6, help="designs of the dask row (0: skip it)")
    ap.add_argument("--memory", type=float, default=4e6, help="designs of the memory row (0: skip it)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each timing against the peer (median)")
    args = ap.parse_args()
    print("paper topology, one core:")
    rates(int(args.designs))
    per = peer_ratio(400_000, max(3, args.repeats))
    command_ratio(per, max(3, args.repeats))
    command_parts(per, max(3, args.repeats))
    if args.dask:  # 0: skipped
        dask_ratio(int(args.dask))
    if args.memory:
        memory(int(args.memory))


if __name__ == "__main__":
    main()
