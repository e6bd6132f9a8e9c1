"""Symbolic derivation: network matrices, the paper's per-mass coefficients, Q(lambda) and adj(Z).

Force form, for N masses on a moving base x0::

    M x'' + B x' + C x = b0 x0' + c0 x0 + F

Divided by the masses this is the paper's form (1)-(2): ``x_i'' = b_i0 x0' - b_ii x_i' + sum b_ij x_j' + ...``
with ``B~ = M^-1 B`` (so ``b_ii = B~_ii`` and ``b_ij = -B~_ij``). ``Z(lambda) = lambda^2 I + lambda B~ + C~``,
``Q = det Z`` and every coordinate obeys ``Q(D) x_i = sum_j adj(Z(D))_ij g_j``.

Determinants and adjugates are fraction-free over a polynomial ring (``DomainMatrix``) of
``K(lambda) = lambda^2 M + lambda B + C``; then ``Q = det K / prod(m)`` and ``adj Z = adj(K) M / prod(m)``
(because ``adj(M^-1 K) = adj(K) adj(M^-1)``). The same code runs on symbols and on exact numbers.

>>> from derive.core.model import preset
>>> d = derive(preset())
>>> b, b1, m1, m2 = (d.symbols[k] for k in ("b", "b1", "m1", "m2"))
>>> d.char.delta[3] == b/m1 + b1/m1 + b1/m2
True
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Mapping

import flint
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from ..errors import ModelError
from .exact import charpoly_coeffs, poly_det, rational
from .model import Element, Impedance, Model
from .trees import bareiss_adjugate, bareiss_det, mpoly_to_expr, to_expr, tree_sums

__all__ = [
    "LAMBDA",
    "OMEGA",
    "T",
    "Network",
    "Characteristic",
    "Derivation",
    "assemble",
    "characteristic",
    "coefficients",
    "coefficient_names",
    "derive",
    "numeric",
    "symbols_of",
    "generic_characteristic",
    "paper_determinant_forms",
    "coefficient_key",
    "term_counts",
]

LAMBDA = sp.Symbol("lambda")
OMEGA = sp.Symbol("omega", positive=True)
T = sp.Symbol("t", real=True)


@dataclass(frozen=True)
class Network:
    """Force-form matrices of a network: M, B, C (N x N) and base couplings b0, c0 (N x 1)::

        M x'' + B x' + C x = m0 x0'' + b0 x0' + c0 x0 + F

    For a network with inerters, massless nodes or ratios (``plain`` False) the coordinates are the masses'
    and then the nodes', M holds the masses and the inerters (singular for a massless node), ``m0`` couples
    the base acceleration, and ``z00 = c00 + l b00 + l^2 m00`` is the base's own stiffness: the force the
    network puts on the base is ``z0 . X - z00 X0``. For a plain network m0 = 0 and z00 = sum(z0).
    ``masses`` is each coordinate's own mass (0 for a node).
    """

    M: sp.ImmutableMatrix
    B: sp.ImmutableMatrix
    C: sp.ImmutableMatrix
    b0: sp.ImmutableMatrix
    c0: sp.ImmutableMatrix
    m0: sp.ImmutableMatrix | None = None
    base: tuple = (None, None, None)  # (c00, b00, m00); None: the plain network's sums of c0, b0 and 0
    masses: tuple | None = None
    plain: bool = True

    @property
    def n(self) -> int:
        return self.M.shape[0]

    @property
    def base_inertance(self) -> sp.ImmutableMatrix:
        return self.m0 if self.m0 is not None else sp.ImmutableMatrix(sp.zeros(self.n, 1))

    @property
    def base_stiffness(self) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
        """(c00, b00, m00): the base's own terms (see the class)."""
        c, b, m = self.base
        return (sum(self.c0, sp.S.Zero) if c is None else c, sum(self.b0, sp.S.Zero) if b is None else b,
                sp.S.Zero if m is None else m)

    def mass(self, i: int) -> sp.Expr:
        """Coordinate ``i``'s own mass (0 for a massless node)."""
        return self.M[i, i] if self.masses is None else self.masses[i]

    def load_scale(self, i: int) -> sp.Expr:
        """What a force on coordinate ``i`` is divided by in the per-mass right-hand sides g: its mass for a
        plain network (the paper's specific forces), 1 in the force form of the others."""
        return self.M[i, i] if self.plain else sp.S.One

    @property
    def is_numeric(self) -> bool:
        """Exact numbers throughout (no symbols): the FLINT routes of :mod:`derive.core.exact` apply."""
        return not (self.M.free_symbols or self.B.free_symbols or self.C.free_symbols)


class Characteristic:
    """Q(lambda) = det Z(lambda) and adj Z(lambda), as coefficient lists (lowest power first).

    ``delta[k]`` is the coefficient of lambda**k (the paper's Delta_k; ``delta[2N] == 1``).
    ``adj[i][j][k]`` is the coefficient of lambda**k in adj(Z)_ij.
    Either may be given as a function that computes it: it is then computed once, on first use (the
    numeric stages need only ``delta``; the adjugate is for the decoupled equations in reports).
    """

    __slots__ = ("_delta", "_adj")

    def __init__(self, delta, adj):
        self._delta, self._adj = delta, adj

    @property
    def delta(self) -> tuple[sp.Expr, ...]:
        if callable(self._delta):
            self._delta = tuple(self._delta())
        return self._delta

    @property
    def adj(self) -> tuple[tuple[tuple[sp.Expr, ...], ...], ...]:
        if callable(self._adj):
            self._adj = self._adj()
        return self._adj

    @property
    def degree(self) -> int:
        return len(self.delta) - 1

    def Q(self, x: sp.Expr = LAMBDA) -> sp.Expr:
        """Q as an expression in ``x``."""
        return sum((c * x**k for k, c in enumerate(self.delta)), sp.S.Zero)

    def adj_entry(self, i: int, j: int, x: sp.Expr = LAMBDA) -> sp.Expr:
        return sum((c * x**k for k, c in enumerate(self.adj[i][j])), sp.S.Zero)

    def adj_matrix(self, x: sp.Expr = LAMBDA) -> sp.Matrix:
        n = len(self.adj)
        return sp.Matrix(n, n, lambda i, j: self.adj_entry(i, j, x))


@dataclass(frozen=True)
class Derivation:
    """Everything symbolic about a topology (independent of the parameter values)."""

    symbols: Mapping[str, sp.Symbol]
    mass_symbols: tuple[sp.Symbol, ...]
    network: Network
    coefficients: Mapping[str, sp.Expr]
    char: Characteristic

    def Z(self, x: sp.Expr = LAMBDA) -> sp.Matrix:
        """Z(x) = x^2 I + x B~ + C~ (per-mass form)."""
        net = self.network
        minv = sp.diag(*[1 / m for m in self.mass_symbols])
        return sp.eye(net.n) * x**2 + minv * net.B * x + minv * net.C


def symbols_of(model: Model) -> dict[str, sp.Symbol]:
    """One positive real symbol per mass and element name."""
    return {name: sp.Symbol(name, positive=True) for name in model.values()}


def assemble(model: Model, values: Mapping[str, sp.Expr] | None = None) -> Network:
    """Build M, B, C, b0, c0 from the elements; ``values`` maps names to numbers or symbols."""
    vals = symbols_of(model) if values is None else values
    if not model.is_plain:
        return _assemble_general(model, vals)
    idx = {name: i for i, name in enumerate(model.mass_names)}
    n = model.n
    M = sp.diag(*[vals[nm] for nm in model.mass_names]) if n > 1 else sp.Matrix([[vals[model.mass_names[0]]]])
    B, C = sp.zeros(n, n), sp.zeros(n, n)
    b0, c0 = sp.zeros(n, 1), sp.zeros(n, 1)
    for e in model.elements:
        v = vals[e.name]
        mat, base = (C, c0) if e.kind == "spring" else (B, b0)
        a, b = e.nodes
        ia, ib = idx.get(a), idx.get(b)
        for i in (ia, ib):
            if i is not None:
                mat[i, i] += v
        if ia is not None and ib is not None:
            mat[ia, ib] -= v
            mat[ib, ia] -= v
        else:
            base[ia if ia is not None else ib] += v
    return Network(*(sp.ImmutableMatrix(x) for x in (M, B, C, b0, c0)))


def _assemble_general(model: Model, vals: Mapping[str, sp.Expr]) -> Network:
    """Masses, then massless nodes; each element acts on ``d = x_b - r x_a`` through its incidence vector.

    With ``d = g . x + h x0`` an element of value v adds ``v g g^T`` to its matrix, ``-v h g`` to the base
    coupling and ``v h^2`` to the base's own term (the energy ``v/2 d^2`` differentiated).
    """
    idx = {name: i for i, name in enumerate(model.dofs)}
    n = len(idx)
    mats = {k: sp.zeros(n, n) for k in ("inerter", "damper", "spring")}
    base = {k: sp.zeros(n, 1) for k in mats}
    own = {k: sp.S.Zero for k in mats}
    for i, nm in enumerate(model.mass_names):
        mats["inerter"][i, i] += vals[nm]
    for e in model.elements:
        v, r = vals[e.name], e.ratio
        g = [sp.S.Zero] * n
        h = sp.S.Zero
        a, b = e.nodes
        for node, w in ((b, sp.S.One), (a, -r)):
            if node == "base":
                h += w
            else:
                g[idx[node]] += w
        mat, vec = mats[e.kind], base[e.kind]
        nz = [i for i in range(n) if g[i] != 0]
        for i in nz:
            for j in nz:
                mat[i, j] += v * g[i] * g[j]
            vec[i] -= v * h * g[i]
        own[e.kind] += v * h * h
    masses = tuple(vals[nm] for nm in model.mass_names) + (sp.S.Zero,) * len(model.nodes)
    M, B, C = (sp.ImmutableMatrix(mats[k]) for k in ("inerter", "damper", "spring"))
    b0, c0, m0 = (sp.ImmutableMatrix(base[k]) for k in ("damper", "spring", "inerter"))
    return Network(M, B, C, b0, c0, m0, (own["spring"], own["damper"], own["inerter"]), masses, plain=False)


def coefficient_names(n: int) -> list[str]:
    """The paper's coefficient names b_ij, c_ij for i = 1..n, j = 0..n (``b10``, ``b11``, ...)."""
    return [f"{p}{i}{j}" for p in "bc" for i in range(1, n + 1) for j in range(0, n + 1)]


def coefficient_key(p: str, i: int, j: int, n: int) -> str:
    """The name of a per-mass coefficient (``p`` is ``b`` or ``c``, ``i`` from 1, ``j`` from 0): ``b12`` as the
    paper writes it, ``b1_10`` from ten masses on (``b110`` would be both b_1,10 and b_11,0).

    >>> coefficient_key("b", 1, 2, 2), coefficient_key("c", 11, 0, 12), coefficient_key("b", 1, 10, 12)
    ('b12', 'c11_0', 'b1_10')
    """
    return f"{p}{i}_{j}" if n >= 10 else f"{p}{i}{j}"


def coefficients(net: Network) -> dict[str, sp.Expr]:
    """Per-mass coefficients with the paper's signs: x_i'' = b_i0 x0' - b_ii x_i' + b_ij x_j' + ...
    (keys by :func:`coefficient_key`)."""
    out: dict[str, sp.Expr] = {}
    n = net.n
    for p, mat, base in (("b", net.B, net.b0), ("c", net.C, net.c0)):
        for i in range(n):
            m = net.M[i, i]
            out[coefficient_key(p, i + 1, 0, n)] = base[i] / m
            for j in range(n):
                out[coefficient_key(p, i + 1, j + 1, n)] = (mat[i, j] if i == j else -mat[i, j]) / m
    return out


def characteristic(net: Network) -> Characteristic:
    """Q and adj Z of a network by fraction-free determinants of K(lambda) over a polynomial ring.

    With exact numbers, Q comes from FLINT at once (:func:`derive.core.exact.charpoly_coeffs`) and the adjugate,
    over QQ[lambda], only when first used.
    """
    n = net.n
    if not net.plain:
        return _general_characteristic(net)
    if net.is_numeric:
        mats = [[[net.M[i, j] if i == j else 0 for j in range(n)] for i in range(n)]]
        mats += [[[mat[i, j] for j in range(n)] for i in range(n)] for mat in (net.B, net.C)]
        delta = tuple(sp.Rational(c.numerator, c.denominator) for c in charpoly_coeffs(*mats))
        return Characteristic(delta, lambda: _numeric_adjugate(net))
    K = (net.M * LAMBDA**2 + net.B * LAMBDA + net.C).as_mutable()
    dK = DomainMatrix.from_Matrix(K)
    dom = dK.domain
    prod_m = sp.Mul(*[net.M[i, i] for i in range(n)])
    detK = dK.det()
    adjK = dK.adjugate() if n > 1 else None

    def coeffs(el, scale: sp.Expr) -> tuple[sp.Expr, ...]:
        poly = sp.Poly(dom.to_sympy(el), LAMBDA)
        return tuple(sp.expand(c / scale) for c in reversed(poly.all_coeffs()))

    delta = coeffs(detK, prod_m)

    def adj_entry(i: int, j: int) -> tuple[sp.Expr, ...]:
        if adjK is None:
            return (sp.S.One / prod_m * net.M[0, 0],)
        el = adjK.rep.to_ddm()[i][j] * dom.convert(net.M[j, j])
        return coeffs(el, prod_m) if el else (sp.S.Zero,)

    adj = tuple(tuple(_pad(adj_entry(i, j), 2 * n - 1) for j in range(n)) for i in range(n))
    return Characteristic(delta, adj)


def _numeric_adjugate(net: Network) -> tuple:
    """adj Z of an exact numeric network over QQ[lambda] (K built directly in the ring: no expression work)."""
    n = net.n
    dom = _QQ_LAMBDA
    ring = dom.ring
    rows = [[ring({(k,): sp.QQ.convert(v) for k, v in ((2, net.M[i, j]), (1, net.B[i, j]), (0, net.C[i, j]))
                   if v != 0}) for j in range(n)] for i in range(n)]
    prod_m = sp.Mul(*[net.M[i, i] for i in range(n)])
    if n == 1:
        return (((sp.S.One,),),)
    adjK = DomainMatrix(rows, (n, n), dom).adjugate().rep.to_ddm()

    def coeffs(el) -> tuple[sp.Expr, ...]:
        terms = {m[0]: c for m, c in el.terms()}
        deg = max(terms, default=0)
        return tuple(sp.Rational(int(terms[k].numerator), int(terms[k].denominator)) / prod_m
                     if k in terms else sp.S.Zero for k in range(deg + 1))

    return tuple(tuple(_pad(coeffs(adjK[i][j] * dom.convert(net.M[j, j])) if adjK[i][j] else (sp.S.Zero,),
                            2 * n - 1) for j in range(n)) for i in range(n))


_QQ_LAMBDA = sp.QQ[LAMBDA]


def _K_lists(net: Network) -> list[list[list]]:
    return [[[net.C[i, j], net.B[i, j], net.M[i, j]] for j in range(net.n)] for i in range(net.n)]


def _general_characteristic(net: Network) -> Characteristic:
    """Q = det K / (its leading coefficient) of the true degree, and adj K / (the same): the force form.

    With inerters, massless nodes or ratios there is no per-mass form (a node has no mass to divide by):
    every coordinate obeys ``Q(D) x_i = sum_j adj_ij(D) F_j`` with the forces F_j themselves.
    """
    if net.is_numeric:
        det = poly_det(_K_lists(net))
        if len(det) == 1:
            raise _static(det[0])
        lc = det[-1]
        delta = tuple(rational(c / lc) for c in det)
        return Characteristic(delta, lambda: _general_adjugate(net, sp.Rational(lc.numerator, lc.denominator)))
    K = (net.M * LAMBDA**2 + net.B * LAMBDA + net.C).as_mutable()
    dK = DomainMatrix.from_Matrix(K)
    poly = sp.Poly(dK.domain.to_sympy(dK.det()), LAMBDA)
    if poly.degree() < 1:
        raise _static(poly.as_expr())
    lc = poly.LC()
    delta = tuple(sp.cancel(c / lc) for c in reversed(poly.all_coeffs()))
    return Characteristic(delta, lambda: _general_adjugate(net, lc))


def _static(det) -> Exception:
    if det == 0:
        return ModelError("det K(lambda) is identically zero: some coordinate's motion is not determined by the "
                          "network (a node held by inerters alone, or elements that cancel)")
    return ModelError("det K(lambda) does not depend on lambda: the network has no dynamics (every coordinate "
                      "follows the loads at once)")


def _general_adjugate(net: Network, lc: sp.Expr) -> tuple:
    """adj K / lc (force form), as coefficient lists padded to one length."""
    n = net.n
    if n == 1:
        return (((1 / lc,),),)
    K = (net.M * LAMBDA**2 + net.B * LAMBDA + net.C).as_mutable()
    dom = _QQ_LAMBDA if net.is_numeric else None
    dK = DomainMatrix.from_Matrix(K) if dom is None else DomainMatrix(
        [[dom.convert(K[i, j]) for j in range(n)] for i in range(n)], (n, n), dom)
    adj = dK.adjugate().rep.to_ddm()
    to = dK.domain.to_sympy
    rows = [[sp.Poly(to(adj[i][j]), LAMBDA) if adj[i][j] else None for j in range(n)] for i in range(n)]
    length = max([p.degree() + 1 for row in rows for p in row if p is not None] or [1])

    def coeffs(p) -> tuple:
        if p is None:
            return (sp.S.Zero,) * length
        cs = [sp.cancel(c / lc) if not net.is_numeric else c / lc for c in reversed(p.all_coeffs())]
        return tuple(cs) + (sp.S.Zero,) * (length - len(cs))

    return tuple(tuple(coeffs(rows[i][j]) for j in range(n)) for i in range(n))


def _pad(cs: tuple[sp.Expr, ...], length: int) -> tuple[sp.Expr, ...]:
    return tuple(cs) + (sp.S.Zero,) * max(0, length - len(cs))


@lru_cache(maxsize=64)
def _derive_topology(topology: tuple) -> Derivation:
    if len(topology) == 3:  # inerters, nodes or ratios: fraction-free determinants in the symbols
        return _derive_general(topology)
    mass_names, elements = topology
    # A values-free stand-in model with the same topology.
    stub = Model("", "", "", tuple((m, sp.S.One) for m in mass_names),
                 tuple(Element(nm, k, nodes, sp.S.One) for nm, k, nodes in elements), (),
                 Impedance(mass_names[-1], sp.S.One))
    syms = symbols_of(stub)
    net = assemble(stub, syms)
    return Derivation(syms, tuple(syms[m] for m in mass_names), net, coefficients(net),
                      _tree_characteristic(mass_names, elements, syms))


def _derive_general(topology: tuple) -> Derivation:
    """The symbolic derivation of a network with inerters, massless nodes or ratios (ratios stay numbers:
    they are geometry, not parameters to vary)."""
    mass_names, elements, nodes = topology
    stub = Model("", "", "", tuple((m, sp.S.One) for m in mass_names),
                 tuple(Element(nm, k, nd, sp.S.One, r) for nm, k, nd, r in elements), (),
                 Impedance(mass_names[-1], sp.S.One), nodes=nodes)
    syms = symbols_of(stub)
    net = assemble(stub, syms)
    return Derivation(syms, tuple(syms[m] for m in mass_names), net, {}, _mpoly_characteristic(net, syms))


def _mpoly_characteristic(net: Network, syms: Mapping[str, sp.Symbol]) -> Characteristic:
    """Q = det K / lc and adj K / lc in the symbols, by fraction-free elimination over FLINT polynomials
    (:func:`derive.core.trees.bareiss_det`); every quotient is reduced by an exact gcd. Converted on first use."""

    n = net.n
    names = list(syms)
    symbols = [LAMBDA] + [syms[k] for k in names]
    ctx = flint.fmpq_mpoly_ctx.get(("lambda",) + tuple(f"v{k}" for k in range(len(names))), "lex")
    gens = ctx.gens()
    lam = gens[0]
    at = {syms[k]: gens[i + 1] for i, k in enumerate(names)}

    def conv(e: sp.Expr):
        out = ctx.from_dict({})
        for term in sp.Add.make_args(sp.expand(e)):
            c, rest = term.as_coeff_Mul()
            if c == 0:
                continue
            m = ctx.from_dict({}) + flint.fmpq(int(sp.Rational(c).p), int(sp.Rational(c).q))
            for f in sp.Mul.make_args(rest):
                if f == 1:
                    continue
                base, ex = f.as_base_exp()
                m = m * at[base] ** int(ex)
            out = out + m
        return out

    K = [[conv(net.M[i, j]) * lam**2 + conv(net.B[i, j]) * lam + conv(net.C[i, j]) for j in range(n)]
         for i in range(n)]
    det = bareiss_det(K)
    if det == 0:
        raise _static(0)
    by = _by_lambda(det, ctx)
    if len(_MPOLY_DET) > 64:  # as many as the topology cache holds
        _MPOLY_DET.clear()
    _MPOLY_DET[id(net)] = (net, by)
    deg = max(by)
    if deg < 1:
        raise _static(1)
    lc = by[deg]

    def quotient(p) -> sp.Expr:
        if p == 0:
            return sp.S.Zero
        g = p.gcd(lc)
        num, den = p / g, lc / g
        e_num = mpoly_to_expr(num, symbols)
        return e_num if den == 1 else e_num / mpoly_to_expr(den, symbols)

    def delta() -> tuple:
        return tuple(quotient(by.get(k, ctx.from_dict({}))) for k in range(deg + 1))

    def adj() -> tuple:
        A = bareiss_adjugate(K, symmetric=True)
        parts = [[_by_lambda(A[i][j], ctx) for j in range(n)] for i in range(n)]
        length = max([max(p) + 1 for row in parts for p in row if p] or [1])
        return tuple(tuple(tuple(quotient(parts[i][j].get(k, ctx.from_dict({}))) for k in range(length))
                           for j in range(n)) for i in range(n))

    return Characteristic(delta, adj)


_MPOLY_DET: dict[int, tuple] = {}  # det K of each symbolic network derived, by power of lambda (term_counts)


def _mpoly_term_counts(model: Model) -> tuple[int, ...]:
    """Terms of each Delta_k's numerator (det K by Bareiss, reduced by the leading coefficient's gcd)."""
    d = derive(model)
    net, by = _MPOLY_DET.get(id(d.network), (None, None))
    if net is not d.network:  # evicted: derive the determinant again
        _mpoly_characteristic(d.network, d.symbols)
        net, by = _MPOLY_DET[id(d.network)]
    deg = max(by)
    lc = by[deg]
    return tuple(len(by[k] / by[k].gcd(lc)) if k in by else 0 for k in range(deg + 1))


def _by_lambda(p, ctx) -> dict[int, object]:
    """A FLINT polynomial in (lambda, symbols...) as {power of lambda: coefficient polynomial}."""
    out: dict[int, object] = {}
    for exps, c in p.terms():
        mono = ctx.from_dict({(0,) + tuple(exps[1:]): c})
        out[exps[0]] = out.get(exps[0], ctx.from_dict({})) + mono
    return out


def _tree_characteristic(mass_names: tuple, elements: tuple, syms: Mapping[str, sp.Symbol]) -> Characteristic:
    """Q and adj Z of a topology by the matrix-tree theorem (:mod:`derive.core.trees`), each converted on first use."""
    n = len(mass_names)
    node = {m: i + 1 for i, m in enumerate(mass_names)} | {"base": 0}
    edges = [(node[a], node[b], name, {"spring": 0, "damper": 1}[kind]) for name, kind, (a, b) in elements]
    gens = [syms[m] for m in mass_names] + [syms[e[2]] for e in edges]
    sums: list = []

    def tree() -> tuple:
        if not sums:
            sums.append(tree_sums(n, edges, list(mass_names)))
        return sums[0]

    def delta() -> tuple[sp.Expr, ...]:
        _, det, _ = tree()
        return tuple(to_expr(det, gens, k, [-1] * n) for k in range(2 * n + 1))

    def adj() -> tuple:
        _, _, A = tree()
        # adj Z = adj(K) M / prod(m): entry (i, j) gains m_j and loses every mass once
        return tuple(tuple(tuple(to_expr(A[i][j], gens, k, [0 if q == j else -1 for q in range(n)])
                                 for k in range(2 * n - 1)) for j in range(n)) for i in range(n))

    return Characteristic(delta, adj)


def term_counts(model: Model) -> tuple[int, ...]:
    """How many terms each Delta_k has in the physical symbols, without deriving them.

    Every monomial of det K is one spanning tree with one element chosen per edge (:mod:`derive.core.trees`), so
    the same determinant with every element and mass weighing 1 counts them: the charpoly of the state matrix
    with M = I and B, C the Laplacians of the damper and spring counts.

    >>> from derive.core.model import preset
    >>> term_counts(preset())          # the paper: Delta_0 .. Delta_4
    (1, 3, 4, 3, 1)
    """
    if not model.is_plain:  # no tree structure to count by: the numerators of the fraction-free det
        return _mpoly_term_counts(model)
    n = model.n
    idx = {name: i for i, name in enumerate(model.mass_names)}
    B = [[0] * n for _ in range(n)]
    C = [[0] * n for _ in range(n)]
    for e in model.elements:
        mat = C if e.kind == "spring" else B
        ia, ib = idx.get(e.nodes[0]), idx.get(e.nodes[1])
        for i in (ia, ib):
            if i is not None:
                mat[i][i] += 1
        if ia is not None and ib is not None:
            mat[ia][ib] -= 1
            mat[ib][ia] -= 1
    eye = [[int(i == j) for j in range(n)] for i in range(n)]
    return tuple(int(c) for c in charpoly_coeffs(eye, B, C))


def derive(model: Model) -> Derivation:
    """The symbolic derivation of a model's topology (cached per topology within the process)."""
    return _derive_topology(model.topology())


@dataclass(frozen=True)
class Numeric:
    """The same objects as :class:`Derivation` with the model's exact numbers in place of symbols."""

    network: Network
    coefficients: Mapping[str, sp.Rational]
    char: Characteristic


def numeric(model: Model) -> Numeric:
    """Exact rational network, coefficients and characteristic data of a model."""
    net = assemble(model, model.values())
    return Numeric(net, coefficients(net) if net.plain else {}, characteristic(net))


# --------------------------------------------------------------------------- the paper's N = 2 forms

def generic_characteristic(n: int) -> tuple[dict[str, sp.Symbol], Characteristic]:
    """Q and adj Z in *independent* coefficient symbols b_ij, c_ij (for identities such as the paper's)."""
    s = {nm: sp.Symbol(nm) for nm in coefficient_names(n)}
    Bt = sp.Matrix(n, n, lambda i, j: s[f"b{i + 1}{j + 1}"] * (1 if i == j else -1))
    Ct = sp.Matrix(n, n, lambda i, j: s[f"c{i + 1}{j + 1}"] * (1 if i == j else -1))
    net = Network(sp.ImmutableMatrix(sp.eye(n)), sp.ImmutableMatrix(Bt), sp.ImmutableMatrix(Ct),
                  sp.ImmutableMatrix(sp.zeros(n, 1)), sp.ImmutableMatrix(sp.zeros(n, 1)))
    return s, characteristic(net)


def paper_determinant_forms() -> dict[int, list[sp.Matrix]]:
    """The paper's Delta_k (N = 2) as sums of 2x2 determinants in the coefficient symbols.

    >>> forms = paper_determinant_forms()
    >>> sum(M.det() for M in forms[3])
    b11 + b22
    """
    b11, b12, b21, b22, c11, c12, c21, c22 = sp.symbols("b11 b12 b21 b22 c11 c12 c21 c22")
    return {
        3: [sp.Matrix([[b11, -1], [b22, 1]])],
        2: [sp.Matrix([[b11, b12], [b21, b22]]), sp.Matrix([[c11, -1], [c22, 1]])],
        1: [sp.Matrix([[c11, c12], [b21, b22]]), sp.Matrix([[b11, b12], [c21, c22]])],
        0: [sp.Matrix([[c11, c12], [c21, c22]])],
    }
