"""Cold-process timing of `derive report --format md,tex` for the paper preset against the import baseline.

Run: python benchmarks/bench_report.py [repeats] [--against DIR]
``--against DIR`` also times the report of another checkout (``git worktree add DIR REV``), run by
``PYTHONPATH=DIR`` in the same interleaved rounds, with and without the PDF: the ratio of this tree's report to
that one's is what a change costs.
Every command is run once per round, rounds interleaved, so that a machine that slows down or speeds up
during the run affects the baseline and the report alike; each figure is the best of the rounds. The goal
is a ratio within 3x. The report's figures are drawn by a second process, so the ratio also depends on a
second core being free: on a busy shared machine it rises.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time


def once(cmd: list[str], env: dict | None = None) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    return time.perf_counter() - t


def main() -> None:
    args = sys.argv[1:]
    against = None
    if "--against" in args:
        i = args.index("--against")
        against = args[i + 1]
        del args[i:i + 2]
    n = int(args[0]) if args else 3
    py = sys.executable
    with tempfile.TemporaryDirectory() as d:
        cmds = {
            "base": [py, "-c", "import sympy, numpy, matplotlib, jinja2"],
            "report": [py, "-m", "derive.cli", "report", "--format", "md,tex", "--out", f"{d}/r", "--force"],
            "analyze": [py, "-m", "derive.cli", "analyze", "--json"],
            "check": [py, "-m", "derive.cli", "check-paper", "--json"],
        }
        envs: dict[str, dict | None] = {k: None for k in cmds}
        if against is not None:
            cmds["report_pdf"] = [py, "-m", "derive.cli", "report", "--out", f"{d}/p", "--force"]
            cmds["other_report"] = [py, "-m", "derive.cli", "report", "--format", "md,tex", "--out", f"{d}/o", "--force"]
            cmds["other_report_pdf"] = [py, "-m", "derive.cli", "report", "--out", f"{d}/op", "--force"]
            other = {**os.environ, "PYTHONPATH": against}
            envs.update(report_pdf=None, other_report=other, other_report_pdf=other)
        times: dict[str, list[float]] = {k: [] for k in cmds}
        for _ in range(n):
            for k, cmd in cmds.items():
                times[k].append(once(cmd, envs[k]))
        res = subprocess.run([py, "-m", "derive.cli", "report", "--format", "md,tex", "--out", f"{d}/v", "-v"],
                             check=True, capture_output=True, text=True)  # where the time goes
    best = {k: min(v) for k, v in times.items()}
    base, rep = best["base"], best["report"]
    print(f"{os.cpu_count()} cores, best of {n} interleaved rounds")
    print(f"import sympy, numpy, matplotlib, jinja2 (cold process): {base:.2f} s")
    print(f"derive analyze --json (cold process): {best['analyze']:.2f} s = {best['analyze'] / base:.1f}x the import baseline")
    print(f"derive check-paper --json (cold process, the full typo search): {best['check']:.2f} s "
          f"= {best['check'] / base:.1f}x")
    print(f"derive report --format md,tex (cold process, with figures and the paper's errata): {rep:.2f} s "
          f"= {rep / base:.1f}x the import baseline  [goal <= 3x]")
    ratios = sorted(r / b for r, b in zip(times["report"], times["base"]))
    print(f"  per round, report / baseline: median {ratios[len(ratios) // 2]:.1f}x, range {ratios[0]:.1f}-{ratios[-1]:.1f}x")
    if against is not None:
        for fmt, mine, theirs in (("md,tex", "report", "other_report"), ("with the PDF", "report_pdf", "other_report_pdf")):
            print(f"derive report ({fmt}): this tree {best[mine]:.2f} s = {best[mine] / base:.2f}x the import baseline, "
                  f"{against} {best[theirs]:.2f} s = {best[theirs] / base:.2f}x; ratio {best[mine] / best[theirs]:.2f}")
    print("stages of one run (the figures are drawn by a separate process meanwhile):")
    print("\n".join("  " + ln.strip() for ln in res.stderr.splitlines() if ln.startswith("  ")))


if __name__ == "__main__":
    main()
