"""How the core scales with the number of masses (printed figures, not asserted: these machines are shared).

Run: python benchmarks/bench_scale.py [--quick]

* cold ``derive analyze --json`` (a new process each time) for chains base-m1-...-mN (a spring and a damper per
  link) and fully connected networks, next to a baseline measured in the same run: a process that only imports
  sympy, numpy and flint;
* the fully symbolic Q and adjugate (every entry a SymPy expression, cold caches), with the term count of Q;
* ``derive report`` of an 8-mass chain including the PDF (when latexmk is installed);
* the frequency response: setup (first call, 8 frequencies) and rate on 1e6 frequencies, against two numpy
  ufuncs on the same grid.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy as sp


def chain(n: int) -> str:
    lines = [f'title = "chain of {n}"', "[masses]"] + [f"m{i} = {1.0 + (7 * i) % 11}" for i in range(1, n + 1)]
    prev = "base"
    for i in range(1, n + 1):
        for kind, v in (("spring", 1e4 * (1 + i % 3)), ("damper", 10.0 + 3 * i)):
            lines += ["[[elements]]", f'name = "{kind[0]}{i}"', f'kind = "{kind}"', f'between = ["{prev}", "m{i}"]',
                      f"value = {v}"]
        prev = f"m{i}"
    lines += ["[[variants]]", 'name = "I"',
              f'loads = [{{ kind = "force", on = "m{n}", amplitude = 1.0, omega = 15.7 }}, '
              '{ kind = "base_acceleration", amplitude = 1.0, omega = 34.2 }]']
    return "\n".join(lines) + "\n"


def full(n: int) -> str:
    nodes = ["base"] + [f"m{i}" for i in range(1, n + 1)]
    lines = [f'title = "fully connected {n}"', "[masses]"] + [f"m{i} = {1.0 + 2 * i}" for i in range(1, n + 1)]
    k = 0
    for a in range(len(nodes)):
        for b in range(a + 1, len(nodes)):
            k += 1
            for kind, v in (("spring", 1e4 * (1 + k % 4)), ("damper", 10.0 + k)):
                lines += ["[[elements]]", f'name = "{kind[0]}{k}"', f'kind = "{kind}"',
                          f'between = ["{nodes[a]}", "{nodes[b]}"]', f"value = {v}"]
    lines += ["[[variants]]", 'name = "I"', f'loads = [{{ kind = "force", on = "m{n}", amplitude = 1.0, omega = 15.7 }}]']
    return "\n".join(lines) + "\n"


def cold(args: list[str], repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t)
    return best


def symbolic(text: str) -> tuple[float, int]:
    import derive
    from derive.core import derivation as dv

    model = derive.loads(text)
    dv._derive_topology.cache_clear()
    sp.core.cache.clear_cache()
    t = time.perf_counter()
    d = dv.derive(model)
    delta, _ = d.char.delta, d.char.adj
    return time.perf_counter() - t, sum(len(sp.Add.make_args(x)) for x in delta)


def main() -> None:
    quick = "--quick" in sys.argv
    tmp = Path(tempfile.mkdtemp())
    exe = [sys.executable, "-m", "derive.cli"]
    base = cold([sys.executable, "-c", "import sympy, numpy, flint"])
    print(f"baseline: a process that imports sympy, numpy, flint: {base:.2f} s")
    print("\n| network | N | cold `derive analyze --json` | x baseline | symbolic Q + adj | terms of Q |")
    print("| --- | --- | --- | --- | --- | --- |")
    rows = [("chain", n, chain(n)) for n in range(1, 13)] + [("fully connected", n, full(n)) for n in range(2, 6)]
    for kind, n, text in rows:
        f = tmp / f"{kind[0]}{n}.toml"
        f.write_text(text)
        t = cold(exe + ["analyze", str(f), "--json"], repeat=1 if quick else 3)
        limit = 8 if kind == "chain" else 4
        if n <= (6 if quick else limit):
            ts, terms = symbolic(text)
            sym = f"{ts:.2f} s"
        else:
            import derive
            from derive.core.derivation import term_counts

            sym, terms = "-", sum(term_counts(derive.loads(text)))
        print(f"| {kind} | {n} | {t:.2f} s | {t / base:.1f} | {sym} | {terms} |", flush=True)
    print("\nfloors: analyze chain 8 < 2 s, chain 12 < 3 s, fully connected 5 < 3 s; symbolic chain 6 < 2 s, "
          "chain 8 < 30 s, fully connected 4 < 5 s")

    if shutil.which("latexmk"):
        f = tmp / "c8.toml"
        f.write_text(chain(8))
        t = cold(exe + ["report", str(f), "--out", str(tmp / "r8"), "--force"], repeat=1)
        print(f"\n`derive report` of an 8-mass chain with the PDF: {t:.2f} s  [floor < 15 s]")

    import derive

    w = np.logspace(-1, 4, 1_000_000)
    ref = min(_timed(lambda: np.sin(w) * np.cos(w)) for _ in range(3))
    for n in (2, 4, 6):
        a = derive.analyze(derive.loads(chain(n)))
        setup = _timed(lambda: a.frequency_response(w[:8]))
        rate = min(_timed(lambda: a.frequency_response(w)) for _ in range(3))
        print(f"frequency response N = {n}: setup {setup * 1e3:.1f} ms, {w.size / rate / 1e6:.2f} M frequencies/s "
              f"({rate / ref:.1f}x np.sin(w)*np.cos(w) on the same grid)")
    print("floors: setup < 5 ms at N = 6; >= 2 M frequencies/s at N = 4; N = 2 as fast as before (>= 1e7 on an "
          "idle machine)")
    shutil.rmtree(tmp, ignore_errors=True)


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    main()
