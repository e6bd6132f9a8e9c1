"""Speed figures for the derivation core (printed, not asserted: these machines are shared and noisy).

Run: python benchmarks/bench_core.py
Each figure is the best of several repeats; ratios are against a baseline measured in the same run.
"""
from __future__ import annotations

import statistics
import time

import numpy as np
import sympy as sp


def best(fn, repeat=5):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times), statistics.median(times)


def chain(n: int) -> str:
    lines = ["[masses]"] + [f"m{i} = {1.0 + i}" for i in range(1, n + 1)]
    prev = "base"
    for i in range(1, n + 1):
        for kind, v in (("spring", 1e4 * i), ("damper", 10.0 * i)):
            lines += ["[[elements]]", f'name = "{kind[0]}{i}"', f'kind = "{kind}"', f'between = ["{prev}", "m{i}"]',
                      f"value = {v}"]
        prev = f"m{i}"
    return "\n".join(lines)


def main() -> None:
    import derive
    from derive.core import derivation as dv
    from derive.core.solution import steady_state

    paper = derive.preset("paper")
    derive.analyze(paper)  # warm: imports, SymPy caches, the topology cache

    t_warm, med = best(lambda: derive.analyze(derive.preset("paper")))
    print(f"warm analysis of the paper preset (load + numeric; symbols on demand): best {t_warm*1e3:.1f} ms, median {med*1e3:.1f} ms"
          f"  [goal < 500 ms]")

    four = derive.loads(chain(4))

    def sym4():
        dv._derive_topology.cache_clear()
        sp.core.cache.clear_cache()
        d = dv.derive(four)
        d.char.delta, d.char.adj  # computed on first use: ask for both

    t4, med4 = best(sym4, repeat=3)
    print(f"fully symbolic Q and adjugate of a 4-mass chain (cold SymPy cache): best {t4*1e3:.0f} ms, "
          f"median {med4*1e3:.0f} ms  [goal < 2000 ms]")

    d = dv.derive(paper)

    def sym_ss():
        sp.core.cache.clear_cache()
        steady_state(paper, d.network, d.char, paper.variants[1], symbolic_frequency=True)

    tss, medss = best(sym_ss)
    print(f"symbolic steady state, N = 2, all symbols and frequencies, cold SymPy cache: best {tss*1e3:.1f} ms, "
          f"median {medss*1e3:.1f} ms  [goal < 100 ms]")

    a = derive.analyze(paper)
    w = np.logspace(-1, 4, 1_000_000)
    a.frequency_response(w[:1000])
    tfr, medfr = best(lambda: a.frequency_response(w))
    n_out = 2 * 3 + 3  # receptances (2 coordinates x 3 channels) + transmitted force per channel
    base, _ = best(lambda: np.sin(w) * np.cos(w))  # one baseline: two transcendental ufuncs on the same grid
    print(f"frequency response, 1e6 frequencies: best {tfr*1e3:.1f} ms = {w.size/tfr/1e6:.1f} M frequencies/s, "
          f"{w.size*n_out/tfr/1e6:.0f} M complex response values/s  [goal 20 M points/s]; "
          f"{tfr/base:.1f}x the time of np.sin(w)*np.cos(w)")


if __name__ == "__main__":
    main()
