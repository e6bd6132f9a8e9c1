"""The symbolic determinant and adjugate of K(lambda) = lambda^2 M + lambda B + C by the matrix-tree theorem.

K is the Laplacian of the network's graph with the base and the inertial frame merged into one ground node 0:
an element joins its two nodes with weight ``k``, ``lambda b``; a mass joins its node to the ground with
``lambda^2 m``. So (Kirchhoff, and the all-minors form)

* ``det K`` is the sum over spanning trees of the product of their weights,
* ``adj(K)_ii`` the sum over spanning forests of two trees, one holding the ground and one holding i,
* ``adj(K)_ij`` the same over the forests whose second tree holds both i and j.

Every monomial of the result is produced exactly once, with coefficient 1 (a monomial names the elements
chosen, and so the tree): no cancellation, nothing to simplify, and a row of the adjugate costs one
enumeration. The polynomials are FLINT's (``fmpz_mpoly``); :func:`to_expr` turns one into SymPy on demand.

>>> ctx, det, adj = tree_sums(2, [(0, 1, "k1", 0), (1, 2, "k2", 0)], ["m1", "m2"])
>>> det                                    # (l^2 m1 + k1 + k2)(l^2 m2 + k2) - k2^2, with no k2^2 to cancel
lambda^4*m1*m2 + lambda^2*m1*k2 + lambda^2*m2*k1 + lambda^2*m2*k2 + k1*k2
>>> adj[0][1]                              # one forest: ground alone, m1 -k2- m2
k2
"""
from __future__ import annotations

from functools import cmp_to_key
from typing import Sequence

import flint
import sympy as sp
from sympy.core.basic import _cmp_name

__all__ = ["tree_sums", "to_expr", "term_count"]


def tree_sums(n: int, elements: Sequence[tuple[int, int, str, int]], masses: Sequence[str]):
    """det K and adj K of a network with nodes 1..n (0 is the ground) as FLINT polynomials.

    ``elements`` are ``(a, b, name, power)``: an edge between nodes a and b of weight name * lambda^power.
    Returns ``(ctx, det, adj)`` with ``adj[i][j]`` for 0-based mass indices; the generators of ``ctx`` are
    ``lambda``, the masses, then the element names.
    """
    names = ["lambda", *masses, *(e[2] for e in elements)]
    # FLINT takes ASCII generator names only; they are labels (SymPy gets the real symbols in to_expr)
    labels = names if all(n.isascii() and n.isidentifier() for n in names) else \
        ["lambda"] + [f"v{k}" for k in range(1, len(names))]
    ctx = flint.fmpz_mpoly_ctx.get(tuple(labels), "lex")
    gens = dict(zip(names, ctx.gens()))
    lam = gens["lambda"]
    pairs: dict[tuple[int, int], object] = {}
    for i, m in enumerate(masses, 1):
        pairs[(0, i)] = pairs.get((0, i), ctx.from_dict({})) + lam**2 * gens[m]
    for a, b, name, power in elements:
        key = (min(a, b), max(a, b))
        pairs[key] = pairs.get(key, ctx.from_dict({})) + gens[name] * lam**power
    edges = [(a, b, y) for (a, b), y in sorted(pairs.items())]
    zero = ctx.from_dict({})
    det = _forests(n, edges, frozenset({0}), None, ctx)[0]
    adj = [[zero] * n for _ in range(n)]
    for i in range(1, n + 1):
        total, near = _forests(n, edges, frozenset({0, i}), i, ctx)
        adj[i - 1][i - 1] = total
        for j, p in near.items():
            adj[i - 1][j - 1] = p
    return ctx, det, adj


def _forests(n: int, edges, merged: frozenset, anchor: int | None, ctx):
    """Sum of weights of the spanning forests that become spanning trees once ``merged`` is one node.

    With ``anchor`` also, per node j, the sum over those forests in which j is joined to ``anchor``.
    """
    cls = list(range(n + 1))
    rep = min(merged)
    for v in merged:
        cls[v] = rep
    nodes = sorted(set(cls))
    need = len(nodes) - 1  # edges of a spanning tree of the merged graph
    es = [(cls[a], cls[b], a, b, y) for a, b, y in edges if cls[a] != cls[b]]
    total = [ctx.from_dict({})]
    near: dict[int, object] = {}
    parent = {v: v for v in nodes}

    def find(x):
        while parent[x] != x:
            x = parent[x]
        return x

    def connected_with(start: int) -> bool:
        """Can the chosen edges plus edges[start:] still connect every class?"""
        p = {v: v for v in nodes}

        def f(x):
            while p[x] != x:
                p[x] = p[p[x]]
                x = p[x]
            return x

        comps = len(nodes)
        for k in chosen:
            ca, cb, *_ = es[k]
            ra, rb = f(ca), f(cb)
            if ra != rb:
                p[ra] = rb
                comps -= 1
        for k in range(start, len(es)):
            ca, cb, *_ = es[k]
            ra, rb = f(ca), f(cb)
            if ra != rb:
                p[ra] = rb
                comps -= 1
                if comps == 1:
                    return True
        return comps == 1

    chosen: list[int] = []

    def leaf(prod) -> None:
        total[0] += prod
        if anchor is None:
            return
        up = list(range(n + 1))  # components of the forest itself (merged nodes not joined)

        def f(x):
            while up[x] != x:
                x = up[x]
            return x

        for k in chosen:
            _, _, a, b, _ = es[k]
            ra, rb = f(a), f(b)
            if ra != rb:
                up[ra] = rb
        home = f(anchor)
        for j in range(1, n + 1):
            if j != anchor and f(j) == home:
                near[j] = near[j] + prod if j in near else prod

    def walk(k: int, prod) -> None:
        if len(chosen) == need:
            leaf(prod)
            return
        if len(es) - k < need - len(chosen):
            return
        ca, cb, _, _, y = es[k]
        ra, rb = find(ca), find(cb)
        if ra != rb:  # take the edge
            parent[ra] = rb
            chosen.append(k)
            walk(k + 1, prod * y)
            chosen.pop()
            parent[ra] = ra
        if connected_with(k + 1):  # leave it out, if a spanning tree is still possible
            walk(k + 1, prod)

    walk(0, ctx.from_dict({(0,) * ctx.nvars(): 1}))
    return total[0], near


def to_expr(poly, symbols: Sequence[sp.Symbol], lam_power: int, shift: Sequence[int] = ()) -> sp.Expr:
    """The coefficient of lambda**lam_power of a FLINT polynomial as a SymPy expression.

    ``symbols`` are the SymPy symbols of the generators after lambda; ``shift`` is added to their exponents
    (``-1`` for each mass divides by the product of the masses). Each monomial is assembled directly in
    SymPy's canonical order (``Mul.flatten`` would sort it again: 90% of the time at N = 6).
    """
    shift = tuple(shift) + (0,) * (len(symbols) - len(shift))
    rows = []
    needed: set[tuple[int, int]] = set()
    for exps, c in by_power(poly).get(lam_power, ()):
        fs = [(k, e + shift[k]) for k, e in enumerate(exps) if e + shift[k]]
        needed.update(fs)
        rows.append((int(c), fs))
    # one global order of the factors that occur (Basic.compare is a total order): a term's factors are sorted
    # by integer rank, and the product is built as Mul.flatten would build it, without its comparisons
    pows = {key: symbols[key[0]] ** key[1] for key in needed}
    coeffs = {c: sp.Integer(c) for c, _ in rows if c != 1}
    atoms = list(pows.values()) + list(coeffs.values())
    rank = {id(a): r for r, a in enumerate(sorted(atoms, key=_SORT))}
    if any(not fs for _, fs in rows) or len(rows) < 2:  # a bare number (or nothing to order): SymPy's own way
        return sp.Add(*[sp.Mul(*([coeffs.get(c, sp.S.One)] + [pows[k] for k in fs])) for c, fs in rows])
    terms = []
    for c, fs in rows:
        factors = sorted((pows[key] for key in fs), key=lambda f: rank[id(f)])
        if c != 1:
            factors.insert(0, coeffs[c])
        if len(factors) == 1:
            f = factors[0]
            terms.append(((_class_rank(f), 0, (rank[id(f)],)), f))
        else:
            t = sp.Mul._from_args(factors, is_commutative=True)
            terms.append(((_class_rank(t), len(factors), tuple(rank[id(f)] for f in factors)), t))
    # the order Add.flatten would give (Basic.compare: class, then length of the arguments, then each argument
    # in turn), computed from integer ranks of the few distinct factors instead of comparing expressions
    terms.sort(key=lambda kt: kt[0])
    return sp.Add._from_args([t for _, t in terms], is_commutative=True)


def _class_rank(expr) -> int:
    cls = type(expr)
    r = _CLASS_RANK.get(cls)
    if r is None:
        known = sorted(set(_CLASS_RANK) | {cls}, key=cmp_to_key(_cmp_name))
        _CLASS_RANK.clear()
        _CLASS_RANK.update({c: k for k, c in enumerate(known)})
        r = _CLASS_RANK[cls]
    return r


_CLASS_RANK: dict[type, int] = {}


def by_power(poly) -> dict[int, list[tuple[tuple[int, ...], int]]]:
    """The terms of a FLINT polynomial grouped by the power of lambda (its first generator), read once."""
    key = id(poly)
    hit = _BY_POWER.get(key)
    if hit is not None and hit[0] is poly:
        return hit[1]
    out: dict[int, list] = {}
    for exps, c in poly.terms():
        out.setdefault(exps[0], []).append((exps[1:], c))
    if len(_BY_POWER) > 256:
        _BY_POWER.clear()
    _BY_POWER[key] = (poly, out)
    return out


_BY_POWER: dict[int, tuple] = {}


def _sort_key():
    return cmp_to_key(sp.Basic.compare)


_SORT = _sort_key()


def term_count(poly, lam_power: int | None = None) -> int:
    """How many monomials (of the given power of lambda) a FLINT polynomial has."""
    if lam_power is None:
        return len(poly)
    return sum(1 for exps in poly.monoms() if exps[0] == lam_power)


# --------------------------------------------------------------------------- any K: fraction-free elimination

def bareiss_det(rows: list[list]):
    """det of a square matrix over a FLINT polynomial ring by Bareiss' fraction-free elimination (every
    division exact), with a row swap where a pivot vanishes.

    For the networks the matrix-tree theorem does not cover (a ratio makes the incidence vectors non-unit,
    inerters to the base): the entries are FLINT polynomials in lambda and the symbols.
    """
    A = [list(r) for r in rows]
    n = len(A)
    if n == 0:
        return None
    one = A[0][0] * 0 + 1
    sign, prev = 1, one
    for k in range(n - 1):
        if A[k][k] == 0:
            swap = next((i for i in range(k + 1, n) if A[i][k] != 0), None)
            if swap is None:
                return A[0][0] * 0
            A[k], A[swap] = A[swap], A[k]
            sign = -sign
        p = A[k][k]
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                A[i][j] = (A[i][j] * p - A[i][k] * A[k][j]) / prev
        prev = p
    return A[n - 1][n - 1] * sign


def bareiss_adjugate(rows: list[list], symmetric: bool = False) -> list[list]:
    """adj of a square matrix over a FLINT polynomial ring, by cofactors (each a Bareiss determinant)."""
    n = len(rows)
    zero = rows[0][0] * 0
    if n == 1:
        return [[zero + 1]]
    adj = [[zero] * n for _ in range(n)]
    for i in range(n):
        for j in range(i if symmetric else 0, n):
            minor = [[rows[r][c] for c in range(n) if c != i] for r in range(n) if r != j]
            adj[i][j] = bareiss_det(minor) * (-1 if (i + j) % 2 else 1)
            if symmetric:
                adj[j][i] = adj[i][j]
    return adj


def mpoly_to_expr(poly, symbols: Sequence[sp.Symbol]) -> sp.Expr:
    """A FLINT fmpq_mpoly (or fmpz_mpoly) as a SymPy expression in ``symbols`` (its generators, in order)."""
    terms = []
    for exps, c in poly.terms():
        c = sp.Rational(int(c.p), int(c.q)) if hasattr(c, "q") else sp.Integer(int(c))
        factors = [s**e for s, e in zip(symbols, exps) if e]
        terms.append(sp.Mul(c, *factors))
    return sp.Add(*terms)
