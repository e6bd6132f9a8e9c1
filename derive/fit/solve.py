"""The least-squares fit of a network's K*(omega) to measured points, with standard errors and warnings.

K* is derive's impedance reduction with the base fixed: the Schur complement of ``K(w) = C - w^2 M + i w B``
onto the ``[impedance] output`` coordinate, plus that mass's own inertia ``w^2 m`` (so the mass itself is not
in K*; inerters touching it are). Its numerator and denominator are polynomials in omega whose coefficients
are polynomials in the parameters, so they and their exact derivatives are compiled once per topology
(``sympy.lambdify``) and evaluated on every frequency at once.

The residual is relative and complex, ``sqrt(weight) (K_fit - K_meas) / |K_meas|``, real and imaginary parts
stacked; the unknowns are the logarithms of the free values (they stay positive, and a factor is a step of the
same size at any magnitude). ``scipy.optimize.least_squares`` (trust region, bounds 4 decades either way of
the start) runs from the file's values and from a small Latin hypercube one decade wide around them; the best
end wins. Standard errors come from the Jacobian there, scaled by the residual variance; a 95 % interval is
``exp(ln p +- t sigma_ln)`` (Student's t), so it never reaches zero.

>>> from derive.core.model import preset
>>> sm = compiled(preset("hydromount"), ("k_r", "b_r"))
>>> k, dk = sm.evaluate(np.array([2 * np.pi]), sm.values(preset("hydromount")))
>>> dk.shape, bool(abs(dk[0, 0] - 2e5) < 1e-6 * 2e5)    # d K* / d ln k_r = k_r
((1, 2), True)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np
import scipy.optimize
import scipy.stats
import sympy as sp

from ..core.derivation import OMEGA, _derive_topology, assemble
from ..core.impedance import _schur_parts, dynamic_stiffness
from ..core.model import Model
from .data import Measurement

__all__ = ["StiffnessModel", "CondensedStiffness", "SYMBOLIC_COORDINATES", "compiled", "solve", "Solution", "data_scatter", "lhs", "BOUND_DECADES",
           "REL_STDERR_LIMIT", "CORRELATION_LIMIT", "INADEQUATE_RATIO", "RESIDUAL_FLOOR"]

#: the fit keeps each value within this many decades of its start (ending there is warned about)
BOUND_DECADES = 4.0
#: a parameter is poorly identified above this relative standard error ...
REL_STDERR_LIMIT = 0.5
#: ... or with a correlation beyond this with another
CORRELATION_LIMIT = 0.99
#: the model is inadequate when its residual is this many times the data's own scatter ...
INADEQUATE_RATIO = 3.0
#: ... and above this (relative, per component): a rig measures K* to 0.1 % at best, closer is not a misfit
RESIDUAL_FLOOR = 1e-3


@dataclass(frozen=True)
class StiffnessModel:
    """K*(omega) of one topology at one output, and d K* / d ln p for the ``free`` names, compiled."""

    names: tuple[str, ...]  # every parameter, in the order the compiled functions take them
    free: tuple[str, ...]
    _num: Callable
    _den: Callable
    _dnum: tuple[Callable, ...]
    _dden: tuple[Callable, ...]

    def values(self, model: Model) -> np.ndarray:
        """The model's values in :attr:`names` order, as floats."""
        vals = model.values()
        return np.array([float(vals[n]) for n in self.names])

    def __call__(self, omega: np.ndarray, values: np.ndarray) -> np.ndarray:
        w = np.asarray(omega, dtype=float)
        return _full(self._num(w, *values), w) / _full(self._den(w, *values), w)

    def evaluate(self, omega: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K*, d K*/d ln p for each free p as columns) at every ``omega``."""
        w = np.asarray(omega, dtype=float)
        num, den = _full(self._num(w, *values), w), _full(self._den(w, *values), w)
        k = num / den
        cols = []
        for name, dn, dd in zip(self.free, self._dnum, self._dden):
            p = values[self.names.index(name)]
            cols.append(p * (_full(dn(w, *values), w) - k * _full(dd(w, *values), w)) / den)
        return k, np.stack(cols, axis=1) if cols else np.zeros((w.size, 0), dtype=complex)


def _full(x, w: np.ndarray) -> np.ndarray:
    """A lambdified polynomial's value on the grid (a constant one returns a scalar)."""
    return np.broadcast_to(np.asarray(x, dtype=complex), w.shape)


@lru_cache(maxsize=32)
def _compile(topology: tuple, output_index: int, free: tuple[str, ...], names: tuple[str, ...]) -> StiffnessModel:
    d = _derive_topology(topology)  # derive's symbolic network of the topology (cached per topology there)
    K = dynamic_stiffness(d.network, OMEGA)
    o = output_index
    coupling, den = _schur_parts(K, o)
    # K* = (K_oo + w^2 m_o) - K_or K_rr^-1 K_ro: the output's own mass added back (inerters on it stay in K*)
    num = sp.expand((K[o, o] + OMEGA**2 * d.network.mass(o)) * den - coupling)
    den = sp.expand(den)
    syms = [d.symbols[n] for n in names]
    args = [OMEGA, *syms]

    def fn(e):
        return sp.lambdify(args, e, modules="numpy", cse=True)

    return StiffnessModel(names, free, fn(num), fn(den), tuple(fn(sp.diff(num, d.symbols[p])) for p in free),
                          tuple(fn(sp.diff(den, d.symbols[p])) for p in free))


#: up to this many coordinates K* is compiled from its symbolic form; beyond, its expansion grows too fast
#: (measured: 0.7 s at 3 coordinates, 2.3 s at 4, 12 s at 5, 82 s at 6) and the condensation runs numerically
SYMBOLIC_COORDINATES = 3


@dataclass(frozen=True)
class CondensedStiffness:
    """K* and d K* / d ln p of a larger network by batched solves: K(w) is linear in every value,
    ``K = sum_p v_p (C_p - w^2 M_p + i w B_p)`` (each value's matrices assembled by derive with that value 1 and
    the others 0), and with ``u = (1, -K_rr^-1 K_ro)`` (the output first) ``K* = u^T K u`` and, K being symmetric
    and u stationary, ``d K*/d p = u^T (d K / d p) u``: exact, no difference quotient."""

    names: tuple[str, ...]
    free: tuple[str, ...]
    output: int
    parts: np.ndarray  # (parameter, 3, n, n): M_p, B_p, C_p, the output's own mass left out

    def values(self, model: Model) -> np.ndarray:
        vals = model.values()
        return np.array([float(vals[n]) for n in self.names])

    def _u(self, w: np.ndarray, values: np.ndarray):
        G = self.parts[:, 2][None] - (w**2)[:, None, None, None] * self.parts[:, 0][None] \
            + 1j * w[:, None, None, None] * self.parts[:, 1][None]  # (w, p, n, n)
        K = np.einsum("p,wpij->wij", values, G)
        o = self.output
        rest = [i for i in range(K.shape[1]) if i != o]
        u = np.zeros(K.shape[:2], dtype=complex)
        u[:, o] = 1.0
        if rest:
            u[:, rest] = -np.linalg.solve(K[:, rest][:, :, rest], K[:, rest, o][:, :, None])[:, :, 0]
        return G, K, u

    def __call__(self, omega: np.ndarray, values: np.ndarray) -> np.ndarray:
        _, K, u = self._u(np.asarray(omega, dtype=float), values)
        return np.einsum("wi,wij,wj->w", u, K, u)

    def evaluate(self, omega: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        G, K, u = self._u(np.asarray(omega, dtype=float), values)
        idx = [self.names.index(n) for n in self.free]
        dk = np.einsum("wi,wpij,wj->wp", u, G[:, idx], u) * values[idx][None]
        return np.einsum("wi,wij,wj->w", u, K, u), dk


def _parts(model: Model) -> np.ndarray:
    names = tuple(model.values())
    o = model.dofs.index(model.impedance.output)
    out = []
    for name in names:
        net = assemble(model, {n: (sp.S.One if n == name else sp.S.Zero) for n in names})
        M = np.array(net.M.tolist(), dtype=float)
        if name == model.impedance.output:
            M[o, o] = 0.0  # the output's own inertia is not in K*
        out.append([M, np.array(net.B.tolist(), dtype=float), np.array(net.C.tolist(), dtype=float)])
    return np.array(out)


def compiled(model: Model, free: tuple[str, ...]) -> StiffnessModel | CondensedStiffness:
    """K* of ``model``'s topology at its ``[impedance] output`` with the ``free`` derivatives: compiled from
    the symbolic form up to :data:`SYMBOLIC_COORDINATES` coordinates, else by batched condensation."""
    o = model.dofs.index(model.impedance.output)
    if len(model.dofs) > SYMBOLIC_COORDINATES:
        return CondensedStiffness(tuple(model.values()), tuple(free), o, _parts(model))
    return _compile(model.topology(), o, tuple(free), tuple(model.values()))


def lhs(n: int, dim: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points of a Latin hypercube in [0, 1)^dim: each axis cut in ``n`` equal bins, one point per bin.

    >>> x = lhs(5, 2, np.random.default_rng(0))
    >>> sorted((x[:, 0] * 5).astype(int).tolist()), sorted((x[:, 1] * 5).astype(int).tolist())
    ([0, 1, 2, 3, 4], [0, 1, 2, 3, 4])
    """
    u = rng.random((n, dim))
    return (np.stack([rng.permutation(n) for _ in range(dim)], axis=1) + u) / n


def data_scatter(omega: np.ndarray, k: np.ndarray) -> float | None:
    """The measurement's own scatter, relative and per component (as the fit's residual), from the data alone.

    Each point is compared with the cubic through its two neighbours on either side in ln(omega) (a
    difference-based variance estimate, after Gasser, Sroka and Jennen-Steinmetz, of higher order so that a notch
    or a peak does not pass for noise), for ln|K*| and for the loss angle in radians; repeated frequencies are
    compared directly. The median of the squared differences over their chi-square median makes it robust: a
    sharp notch spoils a few points, not the estimate. None when there is nothing to compare (fewer than 5
    distinct frequencies, no repeats).

    >>> w = np.geomspace(1, 100, 200); k = 1e5 * (1 + 0.1j) * w ** 0.3
    >>> e = np.random.default_rng(1).standard_normal((2, 200))
    >>> noisy = k * (1 + 0.01 * (e[0] + 1j * e[1]))
    >>> round(data_scatter(w, noisy) / 0.01, 1), data_scatter(w, k) < 1e-9
    (1.0, True)
    """
    order = np.argsort(omega, kind="stable")
    x = np.log(omega[order])
    ys = (np.log(np.abs(k[order])), np.unwrap(np.angle(k[order])))
    ux, first, inverse = np.unique(x, return_index=True, return_inverse=True)
    rep = np.ones(x.size, bool)
    rep[first] = False
    # repeats: each value against the first at its frequency (the difference has variance 2 sigma^2)
    pool = [((y - y[first][inverse])[rep] ** 2 / 2) for y in ys]
    if ux.size >= 5:  # distinct frequencies: the first value at each, against the cubic through its neighbours
        u = [y[first] for y in ys]
        nodes = np.stack([ux[:-4], ux[1:-3], ux[3:-1], ux[4:]], axis=1)
        at = ux[2:-2]
        c = np.ones_like(nodes)
        for i in range(4):
            for j in range(4):
                if i != j:
                    c[:, i] *= (at - nodes[:, j]) / (nodes[:, i] - nodes[:, j])
        norm = 1 + np.sum(c**2, axis=1)
        for y in u:
            nb = np.stack([y[:-4], y[1:-3], y[3:-1], y[4:]], axis=1)
            pool.append((y[2:-2] - np.sum(c * nb, axis=1)) ** 2 / norm)
    e2 = np.concatenate(pool)
    if e2.size == 0:
        return None
    # the median, not the mean: a sharp notch spoils the few points around it, not the estimate
    return float(math.sqrt(np.median(e2) / _CHI2_1_MEDIAN))


_CHI2_1_MEDIAN = 0.454936423119572  # the median of a chi-square variable of one degree of freedom


@dataclass(frozen=True)
class Solution:
    """The best fit in log-parameters: values, covariance of ln p, the residual, how the starts ended."""

    values: np.ndarray  # every parameter (free ones fitted), in StiffnessModel.names order
    log_cov: np.ndarray  # covariance of ln p of the free ones (p x p)
    k_fit: np.ndarray
    residual: np.ndarray  # (K_fit - K_meas) / |K_meas|, unweighted
    cost: float
    dof: int
    at_bound: tuple[bool, ...]
    starts: int
    agreeing: int  # starts that ended at the best cost (within 1e-6 of it)
    t95: float


def solve(sm: StiffnessModel, data: Measurement, start: np.ndarray, *, n_starts: int = 8,
          seed: int = 0) -> Solution:
    """Least squares of the relative complex residual in ln p from ``start`` and ``n_starts`` hypercube points."""
    idx = [sm.names.index(n) for n in sm.free]
    x_start = np.log(start[idx])
    span = BOUND_DECADES * math.log(10)
    lo, hi = x_start - span, x_start + span
    scale = np.sqrt(data.weight) / np.abs(data.k)
    w = data.omega

    def full(x):
        v = np.array(start, dtype=float)
        v[idx] = np.exp(x)
        return v

    def fun(x):
        r = (sm(w, full(x)) - data.k) * scale
        return np.concatenate([r.real, r.imag])

    def jac(x):
        _, dk = sm.evaluate(w, full(x))
        dk = dk * scale[:, None]
        return np.concatenate([dk.real, dk.imag])

    # the file's values, then a Latin hypercube one decade wide (+-0.5 decade) around them
    pts = [x_start] + list(x_start + (lhs(n_starts, len(idx), np.random.default_rng(seed)) - 0.5) * math.log(10))
    ends = []
    with np.errstate(all="ignore"):
        for x0 in pts:
            try:
                r = scipy.optimize.least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", xtol=1e-12,
                                                 ftol=1e-12, gtol=1e-12, max_nfev=400)
            except ValueError:  # a start where K* is not finite (a resonance of K_rr on a data point)
                continue
            if np.isfinite(r.cost):
                ends.append(r)
    if not ends:
        raise ArithmeticError("no start gave a finite K* at the data's frequencies")
    best = min(ends, key=lambda r: r.cost)
    agreeing = sum(1 for r in ends if r.cost <= best.cost * (1 + 1e-6) + 1e-300)
    m, p = 2 * data.n_points, len(idx)
    dof = m - p
    J = best.jac
    s2 = 2 * best.cost / dof if dof > 0 else float("nan")
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    S = np.maximum(S, (S.max() if S.size else 1.0) * 1e-9)  # an unidentified direction: huge, not infinite
    cov = (Vt.T / S**2) @ Vt * s2
    values = full(best.x)
    k_fit = sm(w, values)
    tol = 1e-3 * math.log(10)  # within a thousandth of a decade of the bound
    at_bound = tuple(bool(best.x[i] - lo[i] < tol or hi[i] - best.x[i] < tol) for i in range(p))
    t95 = float(scipy.stats.t.ppf(0.975, dof)) if dof > 0 else float("nan")
    return Solution(values, cov, k_fit, (k_fit - data.k) / np.abs(data.k), float(best.cost), dof, at_bound,
                    len(pts), agreeing, t95)
