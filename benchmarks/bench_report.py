"""Cold-process timing of the paper's report and notebook against the import baseline (issue 23 item 1).

Run: python benchmarks/bench_report.py [repeats] [--against DIR]

Rows, each a new process, against ``python -c 'import sympy, numpy, matplotlib, jinja2'`` measured in the same
rounds (goals: md,tex <= 2x, with the PDF <= 3.5x, notebook --execute <= 5x):

- ``derive report paper --format md,tex``, first run: an empty result cache (:mod:`derive.core.cache`: the paper
  check's errata and the design map computed);
- the same with the cache of an earlier run (every later run of the same code and parameter file);
- ``derive report paper`` with the PDF, first run and cache warm (then LaTeX starts from the cross-references
  of the earlier run: one engine run);
- ``derive notebook paper --execute``, first run (the paper check computed beside the kernel) and cache warm.

``--against DIR`` also times the same commands of another checkout (``git archive REV | tar -x -C DIR``), run by
``PYTHONPATH=DIR`` in the same interleaved rounds: the ratio of this tree's time to that one's is what a change
gains. Every command is run once per round, rounds interleaved, so that a machine that slows down or speeds up
during the run affects the baseline and the rows alike; each figure is the median of the rounds, and each ratio
the median of the per-round ratios. The report's figures are drawn by a second process, so the ratios also
depend on a second core being free: on a busy shared machine they rise.
"""
from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time


CPU: dict[str, list[float]] = {}  # the CPU seconds of each run (its process tree), beside the wall times


def once(cmd: list[str], env: dict | None = None, key: str = "", cwd: str | None = None) -> float:
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    # in a folder of its own: `python -m derive.cli` puts the working folder first on sys.path, and a checkout
    # there would be imported instead of the one PYTHONPATH names (--against)
    subprocess.run(cmd, check=True, capture_output=True, env=env, cwd=cwd)
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU.setdefault(key, []).append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return wall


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
        warm = {**os.environ, "DERIVE_CACHE": f"{d}/cache"}
        trees = {"": (None, warm)}
        if against is not None:
            trees[" [other]"] = (against, {**warm, "PYTHONPATH": against, "DERIVE_CACHE": f"{d}/cache-other"})
        rows = {"import sympy, numpy, matplotlib, jinja2": ([py, "-c", "import sympy, numpy, matplotlib, jinja2"], None)}
        for tag, (_, env) in trees.items():
            k = len(rows)
            rows[f"report md,tex, first run{tag}"] = (
                [py, "-m", "derive.cli", "report", "paper", "--format", "md,tex", "--out", f"{d}/r{k}", "--force"],
                "cold" + tag)
            rows[f"report md,tex{tag}"] = (
                [py, "-m", "derive.cli", "report", "paper", "--format", "md,tex", "--out", f"{d}/w{k}", "--force"], env)
            rows[f"report with the PDF, first run{tag}"] = (
                [py, "-m", "derive.cli", "report", "paper", "--out", f"{d}/pc{k}", "--force"], "cold" + tag)
            rows[f"report with the PDF{tag}"] = (
                [py, "-m", "derive.cli", "report", "paper", "--out", f"{d}/p{k}", "--force"], env)
            rows[f"notebook --execute, first run{tag}"] = (
                [py, "-m", "derive.cli", "notebook", "paper", "--out", f"{d}/nc{k}.ipynb", "--execute"], "cold" + tag)
            rows[f"notebook --execute{tag}"] = (
                [py, "-m", "derive.cli", "notebook", "paper", "--out", f"{d}/n{k}.ipynb", "--execute"], env)
        for _, env in trees.values():  # fill each tree's cache once, untimed
            subprocess.run([py, "-m", "derive.cli", "report", "paper", "--format", "md", "--out", f"{d}/prime",
                            "--force"], check=True, capture_output=True, env=env, cwd=d)
        times: dict[str, list[float]] = {k: [] for k in rows}
        for r in range(n):
            for k, (cmd, env) in rows.items():
                if isinstance(env, str):  # a first run: a new, empty cache folder
                    base_env = trees[env[4:]][1]
                    env = {**base_env, "DERIVE_CACHE": f"{d}/empty-{r}-{len(times[k])}-{env}"}
                times[k].append(once(cmd, env, k, cwd=d))
        res = subprocess.run([py, "-m", "derive.cli", "report", "paper", "--format", "md,tex", "--out", f"{d}/v", "-v",
                              "--force"], check=True, capture_output=True, text=True, env=warm, cwd=d)  # where the time goes
    base = times["import sympy, numpy, matplotlib, jinja2"]
    goals = {"report md,tex": 2.0, "report with the PDF": 3.5, "notebook --execute": 5.0}
    cbase = CPU["import sympy, numpy, matplotlib, jinja2"]
    print(f"{os.cpu_count()} cores, medians of {n} interleaved rounds; ratio = median of the per-round ratios "
          "against the import baseline; CPU = user + system seconds of the process tree (less sensitive to a "
          "loaded machine than the wall time, but blind to what runs in parallel)")
    print(f"  {'':44s} {'wall':>8s} {'ratio':>6s}  {'CPU':>7s} {'ratio':>6s}")
    for k, v in times.items():
        ratio = statistics.median(t / b for t, b in zip(v, base))
        cratio = statistics.median(t / b for t, b in zip(CPU[k], cbase))
        goal = next((f"  [goal <= {g:g}x wall]" for name, g in goals.items() if k.startswith(name)), "")
        print(f"  {k:44s} {statistics.median(v):6.2f} s {ratio:5.2f}x  {statistics.median(CPU[k]):5.2f} s "
              f"{cratio:5.2f}x{goal}")
    if against is not None:
        print(f"this tree against {against} (median of the per-round ratios, wall and CPU):")
        for k in [k for k in times if k.startswith(("report", "notebook")) and not k.endswith("[other]")]:
            ratio = statistics.median(a / b for a, b in zip(times[k], times[k + " [other]"]))
            cratio = statistics.median(a / b for a, b in zip(CPU[k], CPU[k + " [other]"]))
            print(f"  {k:44s} {ratio:5.2f} {cratio:5.2f}")
    print("stages of one run (cache warm; the figures are drawn by a separate process meanwhile):")
    print("\n".join("  " + ln.strip() for ln in res.stderr.splitlines() if ln.startswith("  ")))


if __name__ == "__main__":
    main()
