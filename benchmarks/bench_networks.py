"""Networks with inerters, massless nodes and levers (issue 11): printed figures, not asserted.

Run: python benchmarks/bench_networks.py

The issue's floors, for 4 masses + 2 massless nodes + 2 inerters (and levers): the symbolic derivation
(Q and the adjugate in the symbols, cold caches) under 2 s, a warm ``derive.analyze`` under 0.2 s. Beside
them, in the same run, the same measurements for a plain 4-mass chain (the matrix-tree route) as the baseline.
"""
from __future__ import annotations

import statistics
import time

import derive
from derive.core import derivation as dv
from derive.core.model import loads

NETWORK = """
nodes = ["p", "q"]
[masses]
m1 = 2.0
m2 = 1.5
m3 = 1.0
m4 = 0.5
""" + "".join(f"""
[[elements]]
name = "{n}"
kind = "{k}"
between = ["{a}", "{b}"]
value = {v}
ratio = {r}
""" for n, k, a, b, v, r in [
    ("k1", "spring", "base", "m1", 1e4, 1.0), ("b1", "damper", "base", "m1", 20.0, 1.0),
    ("k2", "spring", "m1", "m2", 8e3, 1.0), ("k3", "spring", "m2", "m3", 6e3, 1.0),
    ("k4", "spring", "m3", "m4", 4e3, 1.0), ("ka", "spring", "m2", "p", 3e3, 2.0),
    ("ba", "damper", "p", "base", 15.0, 1.0), ("kb", "spring", "m4", "q", 2e3, 1.0),
    ("bb", "damper", "q", "m1", 5.0, 1.0), ("i1", "inerter", "m1", "m3", 0.3, 1.0),
    ("i2", "inerter", "base", "q", 0.05, 3.0)]) + """
[[variants]]
name = "I"
loads = [ { kind = "force", on = "m4", amplitude = 1.0, omega = 15.7 },
          { kind = "base_acceleration", amplitude = 1.0, omega = 34.2 } ]
[impedance]
output = "m4"
omega = 20.0
"""

CHAIN = """
[masses]
m1 = 2.0
m2 = 1.5
m3 = 1.0
m4 = 0.5
""" + "".join(f"""
[[elements]]
name = "{k[0]}{i}"
kind = "{k}"
between = ["{a}", "m{i}"]
value = {v}
""" for i, a in ((1, "base"), (2, "m1"), (3, "m2"), (4, "m3")) for k, v in (("spring", 1e4), ("damper", 20.0))) + """
[[variants]]
name = "I"
loads = [ { kind = "force", on = "m4", amplitude = 1.0, omega = 15.7 } ]
"""


def symbolic(model, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        dv._derive_topology.cache_clear()
        t = time.perf_counter()
        d = dv.derive(model)
        d.char.delta, d.char.adj
        best = min(best, time.perf_counter() - t)
    return best


def warm(model, repeat: int = 15) -> tuple[float, float]:
    derive.analyze(model)  # imports, caches of the topology
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        derive.analyze(model)
        times.append(time.perf_counter() - t)
    return min(times), statistics.median(times)


def main() -> None:
    net, chain = loads(NETWORK, source="network.toml"), loads(CHAIN, source="chain.toml")
    a = derive.analyze(net)
    print(f"network: {net.n} masses + {len(net.nodes)} nodes, degree of Q {a.numeric.char.degree}")
    sn, sc = symbolic(net), symbolic(chain)
    print(f"symbolic Q + adjugate: network {sn:.3f} s (floor 2 s), plain 4-mass chain {sc:.3f} s "
          f"(ratio {sn / sc:.1f}x)")
    (wn, mn), (wc, mc) = warm(net), warm(chain)
    print(f"warm analyze: network best {wn * 1e3:.1f} ms, median {mn * 1e3:.1f} ms (floor 200 ms); "
          f"chain best {wc * 1e3:.1f} ms, median {mc * 1e3:.1f} ms (ratio {mn / mc:.1f}x)")


if __name__ == "__main__":
    main()
