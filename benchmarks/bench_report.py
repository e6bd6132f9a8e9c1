"""Cold-process timing of `derive report --format md,tex` for the paper preset against the import baseline.

Run: python benchmarks/bench_report.py [repeats]
Both are measured in this run, as the best of N cold processes; the goal is a ratio within 3x.
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
import time


def cold(cmd: list[str], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    base = cold([sys.executable, "-c", "import sympy, numpy, matplotlib, jinja2"], n)
    with tempfile.TemporaryDirectory() as d:
        rep = cold([sys.executable, "-m", "derive.cli", "report", "--format", "md,tex", "--out", f"{d}/r", "--force"], n)
        ana = cold([sys.executable, "-m", "derive.cli", "analyze", "--json"], n)
        chk = cold([sys.executable, "-m", "derive.cli", "check-paper", "--json"], n)
    print(f"import sympy, numpy, matplotlib, jinja2 (cold process): {base:.2f} s")
    print(f"derive analyze --json (cold process): {ana:.2f} s = {ana / base:.1f}x the import baseline")
    print(f"derive check-paper --json (cold process, the full typo search): {chk:.2f} s = {chk / base:.1f}x")
    print(f"derive report --format md,tex (cold process, with figures and the paper's errata): {rep:.2f} s "
          f"= {rep / base:.1f}x the import baseline  [goal <= 3x]")


if __name__ == "__main__":
    main()
