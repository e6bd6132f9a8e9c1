"""The load-case metrics of derive sweep (issue 21 item 5): printed figures, ratios measured in the same run.

Run: python benchmarks/bench_sweep_transient.py [--designs N]

* the paper's network with a half-sine base shock (the transient metrics) and a flat base PSD (the random
  one): designs/s of ``derive.sweep.load_cases.evaluate`` on one thread, against ``derive.analyze`` of each
  design's ``load_cases`` (what a user's loop would call), and with this thread's BLAS on one thread or not;
* a whole in-process run (threads, Parquet, the three-design check) of the same designs.

The figure behind ``derive.sweep.load_cases.RATE`` (the time the size refusal quotes) is the run's designs/s.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import derive
from derive.core.model import with_values
from derive.sweep import load_cases
from derive.sweep.run import run
from derive.sweep.spec import spec_from

MOUNT = Path(__file__).resolve().parents[1] / "derive" / "presets" / "paper.toml"
LOADS = """
[[variants]]
name = "pothole"
loads = [ { kind = "base_acceleration", shape = "half_sine", amplitude = 50.0, duration = 0.01 } ]
[[variants]]
name = "road"
loads = [ { kind = "base_acceleration", shape = "random", psd = [[1.0, 0.01], [100.0, 0.01]] } ]
"""


def model(folder: Path):
    text = MOUNT.read_text().split("# Variant I:")[0] + LOADS + "[impedance]\noutput = \"m2\"\nomega = 62.8\n"
    p = folder / "mount.toml"
    p.write_text(text)
    return derive.load(p)


def rates(m, n: int) -> None:
    rng = np.random.default_rng(0)
    params = {"b": rng.uniform(2e3, 5e4, n), "c0": rng.uniform(1e4, 4e4, n)}
    stable = np.ones(n, bool)
    for variant, names in (("pothole", ("peak_relative_displacement", "peak_acceleration")),
                           ("road", ("rms_acceleration",))):
        load_cases.evaluate(m, variant, {k: v[:2] for k, v in params.items()}, stable[:2], names)  # warm
        t = time.perf_counter()
        load_cases.evaluate(m, variant, params, stable, names)
        ours = n / (time.perf_counter() - t)
        alone = replace(m, variants=tuple(v for v in m.variants if v.name == variant))  # this load case only
        t = time.perf_counter()
        for k in range(n):
            a = derive.analyze(with_values(alone, {"b": float(params["b"][k]), "c0": float(params["c0"][k])}))
            a.load_cases[variant]
        theirs = n / (time.perf_counter() - t)
        saved = load_cases._LIBS
        load_cases._LIBS = []  # BLAS threads as they are
        try:
            t = time.perf_counter()
            load_cases.evaluate(m, variant, params, stable, names)
            threads = n / (time.perf_counter() - t)
        finally:
            load_cases._LIBS = saved
        print(f"  {variant:8s} ({', '.join(names)}): {ours:6.3g} designs/s on one thread; "
              f"derive.analyze(...).load_cases per design {theirs:6.3g}/s ({ours / theirs:.2f}x); BLAS threads left as they are {threads:6.3g}/s "
              f"({ours / threads:.2f}x)")


def whole(m, n: int, folder: Path) -> None:
    side = int(round(n ** 0.5))
    for variant in ("pothole", "road"):
        spec = spec_from(None, set(m.values()), source="bench", vary=[f"b=2e3:5e4:{side}:log", f"c0=1e4:4e4:{side}"],
                         variant=variant, model=m)
        t = time.perf_counter()
        res = run(m, spec, folder / f"run-{variant}")
        dt = time.perf_counter() - t
        print(f"  derive sweep's run, {variant}, {spec.size} designs ({res.chunks} chunks, threads, 3 checked): "
              f"{dt:.1f} s, {spec.size / dt:.3g} designs/s")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--designs", type=int, default=100)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        m = model(Path(d))
        print(f"paper network, a half-sine base shock and a flat base PSD, {args.designs} designs:")
        rates(m, args.designs)
        whole(m, max(4, args.designs), Path(d))


if __name__ == "__main__":
    main()
