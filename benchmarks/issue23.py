"""Every row of issue 23's table in one command: printed figures, each with its baseline measured in the same run.

Run: python benchmarks/issue23.py [--quick] [--tests]

Runs, one after the other (each a benchmark of its own, which interleaves derive with its baseline and prints
medians of at least 3 rounds and the ratio against the floor):

- ``bench_report.py``: cold ``derive report paper --format md,tex``, with the PDF, ``derive notebook --execute``,
  against ``python -c 'import sympy, numpy, matplotlib, jinja2'``;
- ``bench_response.py``: the frequency response, all channels, 2e5 frequencies, N = 2 ... 40, against numpy's
  batched ``inv`` of K(i w);
- ``bench_sweep.py``: each further design of a sweep and the whole 1e6-design ``derive sweep``, against a numpy
  user's batched ``eigvals`` and verdicts;
- with ``--tests``: the wall time of ``python -m pytest -q`` and of its fast tier ``-m "not slow"`` (no baseline:
  the floors are absolute, 3 min and 60 s on a 2-core machine).

``--quick`` runs each benchmark with fewer repeats and designs (a smoke run; its figures are noisier). The figures
depend on the machine being quiet: on a shared machine run it twice and compare.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def run(title: str, argv: list[str], cwd: Path = HERE) -> None:
    print(f"\n== {title}: {' '.join(argv)}", flush=True)
    t = time.perf_counter()
    subprocess.run(argv, cwd=cwd, check=True)
    print(f"   ({time.perf_counter() - t:.0f} s)", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and designs: a smoke run")
    ap.add_argument("--tests", action="store_true", help="also time the test suite and its fast tier")
    args = ap.parse_args()
    py = sys.executable
    print(f"issue 23 benchmarks; {os.cpu_count()} cores; load {os.getloadavg()[0]:.2f} at the start")
    run("cold report and notebook", [py, "bench_report.py", "1" if args.quick else "3"])
    run("frequency response", [py, "bench_response.py", *(["--frequencies", "20000", "--repeat", "3"] if args.quick else [])])
    run("sweep", [py, "bench_sweep.py", *(["--designs", "2e5", "--dask", "0", "--memory", "0"] if args.quick else [])])
    if args.tests:
        root = HERE.parent
        for label, extra in (("fast tier", ["-m", "not slow"]), ("whole suite", [])):
            t = time.perf_counter()
            rc = subprocess.run([py, "-m", "pytest", "-q", "-p", "no:cacheprovider", *extra], cwd=root,
                                stdout=subprocess.DEVNULL).returncode
            print(f"\n== tests, {label}: {time.perf_counter() - t:.0f} s (exit {rc})", flush=True)
    print(f"\nload {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
