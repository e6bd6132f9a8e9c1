"""A topology's closed forms, compiled once to vectorised numpy, and the metrics of a chunk of designs.

Every metric is the single-design analysis's, evaluated on arrays: the coefficients Delta_k of Q and the
reduced c(w0), b(w0) are SymPy closed forms in the physical symbols (the topology's derivation) turned into
numpy functions; the verdicts are the same tests (Routh-Hurwitz, the paper's W and Omega) on those numbers.
The roots of Q and the peak of the motion transmissibility (the ratio of two polynomials in lambda whose
coefficients are such functions) come from the per-design loops of :mod:`.kernels`. :func:`check` compares
random designs with ``derive.analyze`` and raises on any disagreement.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import sympy as sp

from ..core.analysis import analyze
from ..core.derivation import LAMBDA, OMEGA
from ..core.exact import parts_at_i_omega
from ..core.impedance import reduction_symbolic
from ..core.model import Model, with_values
from ..core.solution import per_mass_amplitudes
from ..core.sweep_schema import METRICS
from ..errors import DeriveError

__all__ = ["Compiled", "compile_model", "METRICS", "check", "SweepMismatch"]


class SweepMismatch(DeriveError):
    """A sampled design's metrics disagree with its exact single-design analysis: a bug, never a result."""

    exit_code = 70


@dataclass
class Compiled:
    """The numpy functions of one model's topology; ``evaluate(params)`` gives the metric arrays."""

    model: Model
    names: tuple[str, ...]  # the physical parameters, in the functions' argument order
    delta: list[Callable]  # Delta_0 .. Delta_n
    red_c: Callable
    red_b: Callable
    mass_out: str
    tr_num: list[Callable]  # coefficients of the base-motion response of the output, lowest power first
    omega: np.ndarray  # the transmissibility grid (rad/s)
    w0: float
    amplitudes: list[tuple[str, float, list[Callable], list[Callable]]]  # column, w, Re/Im of X_i(i w) parts

    def _args(self, params: dict[str, np.ndarray], size: int) -> list:
        # a value not varied stays a scalar: what depends on it alone is computed once, not per design
        base = self.model.values()
        return [np.asarray(params[k], dtype=float) if k in params else float(base[k]) for k in self.names]

    def evaluate(self, params: dict[str, np.ndarray], *, roots: bool = True, amplitudes: bool = True,
                 block: int = 16384, loops: bool | None = None) -> dict[str, np.ndarray]:
        """The metric arrays of the designs ``params`` (name -> values; the rest at the file's values).
        ``roots=False`` leaves out what needs the roots (aperiodicity, decay, damping and the transmissibility
        peak, whose sharp maxima the roots locate), ``amplitudes=False`` the steady-state amplitudes (for the
        benchmark's groups). Evaluated ``block`` designs at a time, so that the arrays of every step stay in
        the processor's cache. ``loops``: the coefficient tests, roots and peaks by the compiled loops,
        one pass per design (default: from ``LOOPS_FROM`` designs on; a run decides by its total)."""
        size = len(next(iter(params.values()))) if params else 1
        loops = size >= LOOPS_FROM if loops is None else loops
        if size <= block:
            return self._evaluate(params, roots=roots, amplitudes=amplitudes, loops=loops)
        out: dict[str, np.ndarray] = {}
        for lo in range(0, size, block):  # each block into its place (no list of blocks to concatenate)
            into = {k: v[lo: lo + block] for k, v in out.items()}  # the compiled loops write there themselves
            part = self._evaluate({k: v[lo: lo + block] for k, v in params.items()}, roots=roots,
                                  amplitudes=amplitudes, loops=loops, into=into)
            if not out:
                out = {k: np.empty(size, dtype=v.dtype) for k, v in part.items()}
            for k, v in part.items():
                if v is not into.get(k):
                    out[k][lo: lo + v.size] = v
        return out

    def _delta(self, args: list, size: int) -> np.ndarray:
        """The coefficients Delta_k of Q, one row per power, one column per design."""
        return np.stack([np.broadcast_to(np.asarray(f(*args), dtype=float), (size,)) for f in self.delta])

    def roots(self, params: dict[str, np.ndarray]) -> np.ndarray:
        """Every root of Q for the designs ``params``: shape (designs, degree)."""
        size = len(next(iter(params.values()))) if params else 1
        args = self._args(params, size)
        with np.errstate(all="ignore"):
            a = self._delta(args, size)
            return all_roots(a, size >= LOOPS_FROM)

    def _exact_stable(self, params: dict[str, np.ndarray], stable: np.ndarray, unsure: np.ndarray
                      ) -> tuple[np.ndarray, dict[int, float]]:
        """``stable`` with the designs ``unsure`` decided by ``derive.analyze`` (exact arithmetic): a Hurwitz
        minor that is exactly 0 (hydromount with k_1 = b_f = 0: an undamped fluid mode) rounds to either sign.
        Also the designs among them with a root exactly on the imaginary axis in the band, and its frequency."""
        stable = stable.copy()
        poles = {}
        for k in np.nonzero(unsure)[0]:
            spc = analyze(with_values(self.model, _design(params, k), source="sweep")).spectrum
            stable[k] = spc.stable
            w = undamped_in_band(spc, self.omega)
            if w is not None:
                poles[int(k)] = w
        return stable, poles

    def _staged(self, a: np.ndarray, num: np.ndarray, out: dict, which: np.ndarray, loops: bool) -> np.ndarray:
        """The root metrics and the peak of the designs ``which`` into ``out``, stage by stage: LAPACK's roots,
        the peak search of numpy or (``loops``) the compiled one; returns their ``near``."""
        whole = bool(np.all(which))
        sub = a if whole else a[:, which]
        lam = all_roots(sub, False)
        for key, v in _root_metrics(lam, out["stable"][which]).items():
            if whole:
                out[key] = v
            else:
                out[key][which] = v
        pk = _peak(num if whole else num[:, which], sub, self.omega, lam, loops)
        for key, v in zip(("peak_transmissibility", "peak_omega"), pk):
            if whole:
                out[key] = v
            else:
                out[key][which] = v
        rel = np.abs(lam.real) <= UNSURE * np.abs(lam)
        return np.any(rel & (np.abs(lam.imag) >= self.omega[0]) & (np.abs(lam.imag) <= self.omega[-1]), axis=1)

    def _fused(self, a: np.ndarray, aT: np.ndarray, num: np.ndarray, out: dict, into: dict | None = None
               ) -> np.ndarray:
        """The root metrics and the peak into ``out`` by one compiled pass per design
        (:func:`.kernels.metrics`; its outputs written into the arrays ``into`` has for them); the designs it
        leaves (LAPACK's) by :meth:`_staged`. Returns ``near``."""
        from . import kernels

        size = a.shape[1]
        ok, real, near = (np.empty(size, dtype=bool) for _ in range(3))
        decay, zmin, value, where, aperiodic = _outputs(into, size, "decay_rate", "damping_ratio_min",
                                                        "peak_transmissibility", "peak_omega", "aperiodic")
        kernels.metrics(aT, np.ascontiguousarray(num.T), self.omega ** 2, self.omega[0], self.omega[-1], UNSURE,
                        ok, real, decay, zmin, value, where, near)
        out.update({"aperiodic": np.logical_and(out["stable"], real, out=aperiodic), "decay_rate": decay,
                    "damping_ratio_min": zmin, "peak_transmissibility": value, "peak_omega": where})
        if not np.all(ok):
            left = ~ok
            near[left] = self._staged(a, num, out, left, True)
        return near

    def _evaluate(self, params: dict[str, np.ndarray], *, roots: bool, amplitudes: bool, loops: bool,
                  into: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        size = len(next(iter(params.values()))) if params else 1
        args = self._args(params, size)
        with np.errstate(all="ignore"):
            a = self._delta(args, size)
            aT = np.ascontiguousarray(a.T) if loops else None  # one row per design, for the compiled loops
            out = _coefficient_tests(a) if not loops else _coefficient_loops(aT, into)
            unsure = out.pop("unsure")
            poles: dict[int, float] = {}
            if np.any(unsure):
                out["stable"], poles = self._exact_stable(params, out["stable"], unsure)
            c = np.broadcast_to(np.asarray(self.red_c(*args), dtype=float), (size,))
            b = np.broadcast_to(np.asarray(self.red_b(*args), dtype=float), (size,))
            m = args[self.names.index(self.mass_out)]
            bound = np.where(c > 0, 2.0 * np.sqrt(np.abs(c) * m), np.nan)
            ratio = into.get("criterion_ratio") if into else None
            out["criterion_ratio"] = b / bound if ratio is None else np.divide(b, bound, out=ratio)
            out["criterion_11"] = np.nan_to_num(b - bound, nan=-1.0) > 0
            if roots:
                num = np.stack([np.broadcast_to(np.asarray(f(*args), dtype=float), (size,)) for f in self.tr_num])
                # near: a computed root on the imaginary axis in the band: is it exactly there (an undamped mode)?
                if loops:
                    near = self._fused(a, aT, num, out, into)
                else:
                    near = self._staged(a, num, out, np.ones(size, dtype=bool), False)
                for k in np.nonzero(near & ~unsure)[0]:
                    poles.update(self._exact_stable(params, out["stable"], np.arange(size) == k)[1])
                parts = (*_even_odd(num), *_even_odd(a)) if poles else ()
                for k, w in poles.items():  # an undamped mode in the band that the output sees: unbounded
                    near, nearer = (_ratio_numpy([c[:, k] for c in parts], np.array([w * w * (1 + d)]))[0]
                                    for d in (2e-6, 2e-9))
                    if not nearer < 100.0 * near:  # |H| ~ 1/distance at a pole; flat where it cancels
                        out["peak_transmissibility"][k], out["peak_omega"][k] = np.inf, w
            if amplitudes:
                qabs: dict[float, np.ndarray] = {}  # 1/|Q(i w)|
                for col, w, parts_re, parts_im in self.amplitudes:
                    if w not in qabs:  # 1/|Q(i w)| from the real and imaginary parts of Q(i w), once per frequency
                        qr, qi = _at_i_omega(a, w)
                        q = qr * qr  # (np.hypot: 8x slower, its range not needed); in place: no temporaries
                        q += qi * qi
                        qabs[w] = np.divide(1.0, np.sqrt(q, out=q), out=q)
                    # the numerator's parts are often scalars (they depend on values not varied)
                    xr = sum(np.asarray(f(*args), dtype=float) for f in parts_re)
                    xi = sum(np.asarray(f(*args), dtype=float) for f in parts_im)
                    t = xr * xr
                    if np.ndim(t):  # the same operations in place, the last into the block's place of the column
                        t = np.multiply(np.sqrt(np.add(t, xi * xi, out=t), out=t), qabs[w],
                                        out=into[col] if into and col in into else t)
                    else:
                        t = np.sqrt(t + xi * xi) * qabs[w]
                    out[col] = t if np.shape(t) == (size,) else np.broadcast_to(t, (size,))
        # a design whose Q loses its top power (an inerter or a mass's share 0) or has a non-finite coefficient
        # is another polynomial: its metrics are derive.analyze's, exactly
        odd = (a[-1] == 0) | ~np.all(np.isfinite(a), axis=0)
        for k in np.nonzero(odd)[0]:
            exact = exact_metrics(self.model, _design(params, k), self.omega)
            for key in out:
                if key in exact:
                    if not out[key].flags.writeable:
                        out[key] = out[key].copy()
                    out[key][k] = exact[key]
        return out


def _abs2(c: np.ndarray) -> np.ndarray:
    """Coefficients (in w^2, lowest first) of |p(i w)|^2 for real polynomials p given by rows c[k] (designs)."""
    deg = c.shape[0] - 1
    out = np.zeros((deg + 1, c.shape[1]))
    # p(i w) = sum_k c_k i^k w^k; |p|^2 = sum_{k,l} c_k c_l Re(i^k (-i)^l) w^(k+l), only k + l even survive
    for k in range(deg + 1):
        for l in range(deg + 1):
            if (k + l) % 2:
                continue
            sign = 1.0 if ((k - l) // 2) % 2 == 0 else -1.0  # Re(i^(k-l)) for k - l even
            out[(k + l) // 2] += sign * c[k] * c[l]
    return out


#: designs in a run from which the compiled loops (numba) are used: their one-time start (about 0.7 s)
#: costs what LAPACK's and numpy's slower per-design work costs on ~500,000 designs. Below it (the report's
#: design map, small sweeps) the same algorithms run in numpy; the tests hold the two to each other.
LOOPS_FROM = 200_000


def _even_odd(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of E and O in u = w^2 with p(i w) = E(u) + i w O(u), for polynomials in lambda with rows c[k]."""
    sign = np.array([1.0, -1.0])
    ev, od = c[0::2], c[1::2]
    E = ev * np.resize(sign, ev.shape[0])[:, None]
    O = od * np.resize(sign, od.shape[0])[:, None] if od.shape[0] else np.zeros((1, c.shape[1]))
    return E, O


def _ratio_numpy(parts, x: np.ndarray) -> np.ndarray:
    """|p(i w)|^2 / |q(i w)|^2 at u = x from the even and odd parts (:func:`.kernels._ratio`)."""
    EP, OP, ER, OR = parts
    e, o, f, g = (_poly_rows(c, x) for c in (EP, OP, ER, OR))
    return (e * e + x * o * o) / (f * f + x * g * g)


def _peak(num: np.ndarray, a: np.ndarray, omega: np.ndarray, lam: np.ndarray, loops: bool
          ) -> tuple[np.ndarray, np.ndarray]:
    """The largest |num(i w) / a(i w)| on [omega[0], omega[-1]] per design, and its w (see
    :func:`.kernels.peak`: the grid for the broad maxima, the roots ``lam`` for the sharp ones; the expanded
    |.|^2 locate the maximum, the even and odd parts give every value)."""
    P, R = _abs2(num), _abs2(a)
    parts = (*_even_odd(num), *_even_odd(a))
    if not loops:
        value, where = _peak_numpy(P, R, omega**2, lam, parts)
        return np.sqrt(value), np.sqrt(where)
    from . import kernels

    value, where = np.empty(P.shape[1]), np.empty(P.shape[1])
    kernels.peak(np.ascontiguousarray(P.T), np.ascontiguousarray(R.T),
                 *(np.ascontiguousarray(c.T) for c in parts), omega**2, lam, value, where)
    return np.sqrt(value), np.sqrt(where)


def _poly_rows(c: np.ndarray, x: np.ndarray) -> np.ndarray:
    acc = np.zeros(np.broadcast_shapes(c.shape[1:], x.shape))
    for row in c[::-1]:
        acc = acc * x + row
    return acc


def _deriv_rows(c: np.ndarray) -> np.ndarray:
    return c[1:] * np.arange(1, c.shape[0])[:, None] if c.shape[0] > 1 else np.zeros_like(c)


def _refine_numpy(P, R, x, lo, hi, parts):
    """Newton's method of :func:`.kernels._refine` for every design at once, from the grid point itself (the
    compiled loop starts at the vertex of the grid's parabola and stops in rounding's noise: the same maximum
    to rounding; a design stops here where a step settles, else after 12), and the value there
    (:func:`_ratio_numpy`)."""
    d1P, d1R = _deriv_rows(P), _deriv_rows(R)
    d2P, d2R = _deriv_rows(d1P), _deriv_rows(d1R)
    x = x.copy()
    live = np.ones(x.shape, bool)
    for _ in range(12):
        pv, rv = _poly_rows(P, x), _poly_rows(R, x)
        h = _poly_rows(d1P, x) * rv - pv * _poly_rows(d1R, x)
        dh = _poly_rows(d2P, x) * rv - pv * _poly_rows(d2R, x)
        step = h / np.where(dh == 0.0, 1.0, dh)
        move = live & (dh != 0.0) & np.isfinite(step)  # else the loop breaks, x as it is
        nx = np.minimum(np.maximum(x - step, lo), hi)
        settled = np.abs(nx - x) <= 1e-15 * x  # the last step: taken, then the loop breaks
        x = np.where(move, nx, x)
        live = move & ~settled
        if not np.any(live):
            break
    return x, _ratio_numpy(parts, x)


def _peak_numpy(P: np.ndarray, R: np.ndarray, u: np.ndarray, lam: np.ndarray, parts
                ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`.kernels.peak` in numpy (designs in columns of P and R)."""
    F = u.size
    T = _ratio_numpy([c[:, :, None] for c in parts], u[None, :])  # (designs, F)
    T = np.where(np.isfinite(T) & (T > -1.0), T, -1.0)
    k = np.argmax(T, axis=1)
    best = T[np.arange(T.shape[0]), k]
    none = best <= -1.0
    top, at = best.copy(), u[k]
    x, t = _refine_numpy(P, R, u[k], u[np.maximum(k - 1, 0)], u[np.minimum(k + 1, F - 1)], parts)
    up = np.isfinite(t) & (t > top)
    top, at = np.where(up, t, top), np.where(up, x, at)
    for j in range(lam.shape[1]):
        z = lam[:, j]
        wd = z.imag
        us = wd * wd
        seed = (wd > 0.0) & (u[0] < us) & (us < u[-1])
        if not np.any(seed):
            continue
        half = np.maximum(np.abs(z.real), 1e-9 * wd)
        lo, hi = np.maximum(wd - 2.0 * half, 0.5 * wd), wd + 2.0 * half
        x, t = _refine_numpy(P, R, np.where(seed, us, u[0]), np.maximum(lo * lo, u[0]), np.minimum(hi * hi, u[-1]),
                             parts)
        up = seed & np.isfinite(t) & (t > top)
        top, at = np.where(up, t, top), np.where(up, x, at)
    return np.where(none, np.nan, top), np.where(none, np.nan, at)


def all_roots(a: np.ndarray, loops: bool = False) -> np.ndarray:
    """The roots of every design's polynomial (coefficients ``a[k]`` of lambda^k, one column per design),
    shape (designs, degree): Aberth's iteration (``loops``), LAPACK's eigenvalues of the companion matrix
    without, and for a design the iteration does not settle (none in the paper's plane); NaN rows for designs
    with non-finite coefficients."""
    n = a.shape[0] - 1
    size = a.shape[1]
    lam = np.empty((size, n), dtype=complex)
    ok = np.zeros(size, dtype=bool)
    if loops:
        from . import kernels

        kernels.roots(np.ascontiguousarray(a.T), lam, ok)
    finite = np.all(np.isfinite(a), axis=0) & (a[n] != 0)
    # a zero constant term (no spring to the base): the iteration leaves a tiny complex root for the exact zero
    redo = (~ok | (a[0] == 0)) & finite
    if np.any(redo):
        sub = a[:, redo]
        comp = np.zeros((sub.shape[1], n, n))
        comp[:, 0, :] = -(sub[:n][::-1] / sub[n]).T
        if n > 1:
            comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
        lam[redo] = np.linalg.eigvals(comp)
    lam[~finite] = np.nan
    return lam


def _at_i_omega(coeffs: np.ndarray, w: float) -> tuple[np.ndarray, np.ndarray]:
    """Re and Im of p(i w) for every design (column of ``coeffs``, lowest power first)."""
    return parts_at_i_omega(coeffs, float(w), np.zeros(coeffs.shape[1]), 1.0)


#: a Routh entry below this share of the terms it is the difference of is zero to rounding (the closed forms'
#: own rounding and n eliminations stay far below it)
UNSURE = 1e-9


def _coefficient_tests(a: np.ndarray) -> dict[str, np.ndarray]:
    """The tests on the coefficients alone (no roots): Routh-Hurwitz, the paper's indices and verdicts;
    ``unsure``: designs whose Routh-Hurwitz sign rounding cannot decide."""
    n = a.shape[0] - 1
    positive = np.all(a > 0, axis=0)
    # Routh array, first column: a_n, H_1, H_2/H_1, ...: all > 0 iff Hurwitz (with a_n > 0)
    top = [a[n - k] for k in range(0, n + 1, 2)]
    bot = [a[n - k] for k in range(1, n + 1, 2)]
    width = max(len(top), len(bot))
    zero = np.zeros_like(a[0])
    rows = [top + [zero] * (width - len(top)), bot + [zero] * (width - len(bot))]
    ok = positive.copy()
    # a first-column entry that cancels to rounding (a Hurwitz minor exactly 0, roots on the imaginary axis:
    # an undamped subsystem) has no float sign: such designs are decided exactly by the caller
    unsure = np.zeros_like(positive)
    for _ in range(n):
        t, c = rows
        ok &= c[0] > 0
        safe = np.where(c[0] != 0, c[0], 1.0)
        nxt = [(c[0] * t[j + 1] - t[0] * c[j + 1]) / safe for j in range(width - 1)] + [zero]
        scale = (np.abs(c[0] * t[1]) + np.abs(t[0] * c[1])) / np.abs(safe) if width > 1 else zero
        unsure |= positive & (nxt[0] != 0) & (np.abs(nxt[0]) <= UNSURE * scale)
        rows = [c, nxt]
    # undefined (NaN) where a denominator is zero, and then left out, as derive.core.stability.indices does
    s = [np.where(a[i + 1] != 0, a[i - 1] / np.where(a[i + 1] != 0, a[i + 1], 1.0), np.nan) for i in range(1, n)]
    W = [np.where(s[i - 1] != 0, s[i] / np.where(s[i - 1] != 0, s[i - 1], 1.0), np.nan) for i in range(1, len(s))]
    Om = [np.where(a[i - 1] * a[i + 1] != 0, a[i] ** 2 / np.where(a[i - 1] * a[i + 1] != 0, a[i - 1] * a[i + 1], 1.0),
                   np.nan) for i in range(1, n)]
    nan = np.full_like(a[0], np.nan)

    def low(xs):
        if not xs:
            return nan
        x = np.stack(xs)
        return np.where(np.all(np.isnan(x), axis=0), np.nan, np.min(np.where(np.isnan(x), np.inf, x), axis=0))

    def every(xs, bound):  # an undefined index fails the test (as a None in the exact one)
        return np.all(np.stack(xs) > bound, axis=0) if xs else np.ones_like(positive)

    return {"stable": ok, "unsure": unsure, "W_min": low(W), "Omega_min": low(Om),
            "paper_W_necessary": positive & every(W, 1.0), "paper_W_margin": positive & every(W, 3.0),
            "hutchinson_kurtz": positive & every(Om, 4.0)}


def _outputs(into: dict[str, np.ndarray] | None, size: int, *keys: str) -> list[np.ndarray]:
    """The arrays of ``into`` for ``keys`` (a block's place in the whole run's columns), new ones where it has
    none (the first block): a compiled loop writes its outputs there, and nothing is copied afterwards."""
    into = into or {}
    return [into[k] if k in into else np.empty(size, dtype=bool if k in _VERDICTS else float) for k in keys]


def _coefficient_loops(aT: np.ndarray, into: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """:func:`_coefficient_tests` by the compiled loop (:func:`.kernels.coefficient_tests`, one row of ``aT``
    per design): the same numbers, no arrays between the steps (the outputs into ``into``'s arrays)."""
    from . import kernels

    size = aT.shape[0]
    unsure = np.empty(size, dtype=bool)
    stable, nec, mar, hk, W, Om = _outputs(into, size, "stable", "paper_W_necessary", "paper_W_margin",
                                           "hutchinson_kurtz", "W_min", "Omega_min")
    kernels.coefficient_tests(aT, UNSURE, stable, unsure, W, Om, nec, mar, hk)
    return {"stable": stable, "unsure": unsure, "W_min": W, "Omega_min": Om, "paper_W_necessary": nec,
            "paper_W_margin": mar, "hutchinson_kurtz": hk}


def _root_metrics(lam: np.ndarray, stable: np.ndarray) -> dict[str, np.ndarray]:
    """Aperiodicity, slowest decay and smallest damping ratio from every design's roots."""
    bad = ~np.all(np.isfinite(lam), axis=1)
    scale = np.maximum(np.abs(lam), 1e-300)
    real = np.abs(lam.imag) <= 1e-7 * scale
    wn = np.abs(lam)
    zeta = np.where(real, np.inf, -lam.real / np.where(wn > 0, wn, 1.0))
    zmin = np.min(zeta, axis=1)
    decay = -np.max(lam.real, axis=1)
    decay[bad] = np.nan
    return {"aperiodic": stable & np.all(real, axis=1) & ~bad, "decay_rate": decay,
            "damping_ratio_min": np.where(np.isinf(zmin), np.nan, zmin)}


_COMPILED: dict = {}


def compile_model(model: Model, omega: np.ndarray) -> Compiled:
    """Compile ``model``'s topology (its derivation) for the sweep; values not varied come from the model.
    The last one compiled is kept: a sweep's run, its report and its optimizer share it."""
    key = (model, np.asarray(omega, float).tobytes())
    if key not in _COMPILED:
        _COMPILED.clear()
        _COMPILED[key] = _compile(model, omega)
    return _COMPILED[key]


def _compile(model: Model, omega: np.ndarray) -> Compiled:
    a = analyze(model)
    d = a.derivation
    names = tuple(model.values())
    syms = [d.symbols[k] for k in names]

    def fn(expr) -> Callable:
        return sp.lambdify(syms, sp.sympify(expr), modules="numpy", cse=True)

    delta = [fn(x) for x in d.char.delta]
    w0 = model.impedance.omega
    c_sym, b_sym = reduction_symbolic(model)
    red_c, red_b = fn(c_sym.subs(OMEGA, w0)), fn(b_sym.subs(OMEGA, w0))
    net = d.network
    o = model.dofs.index(model.impedance.output)
    n = net.n
    # the base-motion response of the output: sum_j adj_oj(lambda) z0_j(lambda) / scale_j, over Q
    m0 = net.base_inertance
    num = sp.S.Zero
    for j in range(n):
        z0 = net.c0[j] + LAMBDA * net.b0[j] + LAMBDA**2 * m0[j]
        num += d.char.adj_entry(o, j, LAMBDA) * z0 / net.load_scale(j)
    poly = sp.Poly(sp.expand(num), LAMBDA)
    tr_num = [fn(c) for c in reversed(poly.all_coeffs())]
    amplitudes = []
    columns = amplitude_columns(model)
    for v in (v for v in model.variants if v.case == "harmonic"):  # transient, random: no amplitudes
        groups: dict = {}
        for ld in v.loads:
            groups.setdefault(ld.omega, []).append(ld)
        for w, lds in groups.items():
            Gr, Gi = per_mass_amplitudes(model, net, lds, w)
            lam = sp.I * w
            for i, coord in enumerate(model.coordinates):
                xr, xi = [], []
                for j in range(n):
                    if Gr[j] == 0 and Gi[j] == 0:
                        continue
                    adj = sp.expand(d.char.adj_entry(i, j, lam) * (Gr[j] + sp.I * Gi[j]))
                    re, im = adj.as_real_imag()
                    xr.append(fn(re))
                    xi.append(fn(im))
                if xr:
                    amplitudes.append((columns[(v.name, coord, lds[0].symbol)], float(w), xr, xi))
    return Compiled(model, names, delta, red_c, red_b, model.impedance.output, tr_num, np.asarray(omega, float),
                    float(w0), amplitudes)


def _design(params: dict[str, np.ndarray], k: int) -> dict[str, float]:
    """The varied values of design ``k``."""
    return {name: float(np.asarray(v, dtype=float).reshape(-1)[k if np.size(v) > 1 else 0])
            for name, v in params.items()}


def exact_metrics(model: Model, vals: dict[str, float], omega: np.ndarray) -> dict[str, float]:
    """Every metric of one design by ``derive.analyze`` (exact arithmetic; the peak by brute force)."""
    try:
        a = analyze(with_values(model, vals, source="sweep"))
    except DeriveError:  # cannot be analysed (a rigid-body mode): no verdict holds, no number exists
        return {k: (False if k in _VERDICTS else np.nan) for k in METRICS}
    st, spc = a.stability, a.spectrum
    W = [float(x) for x in st.W if x is not None]
    Om = [float(x) for x in st.Omega if x is not None]
    osc = [m.damping_ratio for m in spc.modes if m.kind in ("complex", "imaginary") and m.damping_ratio is not None]
    out = {"stable": spc.stable, "aperiodic": spc.stable and spc.all_real, "W_min": min(W) if W else np.nan,
           "Omega_min": min(Om) if Om else np.nan,
           "criterion_ratio": np.nan if a.reduction.damping_ratio is None else a.reduction.damping_ratio,
           "criterion_11": a.reduction.holds, "decay_rate": -max(complex(r).real for r in spc.roots),
           "damping_ratio_min": min(osc) if osc else np.nan, "peak_transmissibility": analysis_peak(a, omega)}
    for c in st.criteria:
        if c.key in ("paper_W_necessary", "paper_W_margin", "hutchinson_kurtz"):
            out[c.key] = c.holds
    columns = amplitude_columns(model)
    for v in (v for v in model.variants if v.case == "harmonic"):
        for t in a.steady[v.name].terms:
            out[columns[(v.name, t.coordinate, t.symbol)]] = math.hypot(float(t.sin), float(t.cos))
    return out


def _slug(text: str) -> str:
    """A name part of a column: letters, digits (any script) and ``_`` kept, anything else written ``-``."""
    return "".join(c if c.isalnum() or c == "_" else "-" for c in text) or "-"


def amplitude_columns(model: Model) -> dict[tuple[str, str, str], str]:
    """(variant, coordinate, symbol of the load frequency) -> the amplitude's column,
    ``amp_<variant>_<coordinate>_<symbol>`` (characters other than letters, digits and ``_`` written ``-``);
    a name that two series would share (the variant ``I_x1`` with the symbol ``eta`` and the variant ``I``
    with ``x1_eta``: one series was lost) is numbered ``_2``, ``_3``, ... in the model's order, past every
    name already taken.

    >>> import derive
    >>> list(amplitude_columns(derive.preset()).values())[:3]
    ['amp_I_x1_eta', 'amp_I_x2_eta', 'amp_I_x1_mu']
    """
    keys = [(v.name, coord, sym) for v in model.variants if v.case == "harmonic"
            for sym in dict.fromkeys(ld.symbol for ld in v.loads) for coord in model.coordinates]
    natural = [f"amp_{_slug(v)}_{_slug(c)}_{_slug(sym)}" for v, c, sym in keys]
    taken = set(natural)
    out: dict[tuple[str, str, str], str] = {}
    used: set[str] = set()
    for key, name in zip(keys, natural):
        if name in used:
            n = 2
            while f"{name}_{n}" in taken:
                n += 1
            name = f"{name}_{n}"
            taken.add(name)
        used.add(name)
        out[key] = name
    return out


_VERDICTS = ("stable", "aperiodic", "paper_W_margin", "hutchinson_kurtz", "paper_W_necessary", "criterion_11")


def undamped_in_band(spectrum, omega: np.ndarray) -> float | None:
    """The frequency of a root exactly on the imaginary axis inside [omega[0], omega[-1]] (decided exactly by
    the spectrum), or None: there the motion transmissibility has a pole."""
    for r in spectrum.roots:
        w = abs(complex(r).imag)
        if complex(r).real == 0 and omega[0] <= w <= omega[-1]:
            return w
    return None


def analysis_peak(a, omega: np.ndarray) -> float:
    """The single-design peak of |X/X0| of the impedance output on [omega[0], omega[-1]], by brute force on
    the analysis's own frequency response (independent of the sweep's root-guided search): 20001 log points,
    then twice 2001 between the best point's neighbours (a peak of damping ratio 1e-5 to 1e-9 relative)."""
    o = a.model.dofs.index(a.model.impedance.output)
    w = undamped_in_band(a.spectrum, omega)
    if w is not None:  # a pole that the output sees (|H| ~ 1/distance), not one its numerator cancels
        near, nearer = np.abs(a.frequency_response(np.array([w * (1 + 1e-6), w * (1 + 1e-9)])).base_motion[o])
        if not nearer < 100.0 * near:
            return float("inf")
    grid = np.geomspace(omega[0], omega[-1], 20001)
    best = 0.0
    for _ in range(3):
        y = np.abs(a.frequency_response(grid).base_motion[o])
        j = int(np.argmax(y))
        best = max(best, float(y[j]))
        grid = np.geomspace(grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)], 2001)
    return best


def check(cp: Compiled, params: dict[str, np.ndarray], metrics: dict[str, np.ndarray], picks) -> int:
    """Compare the designs at indices ``picks`` with ``derive.analyze`` of the same values; raise on any
    disagreement. Returns how many were checked."""
    for k in picks:
        vals = {name: float(arr[k]) for name, arr in params.items()}
        a = analyze(with_values(cp.model, vals, source="sweep"))
        st, spc = a.stability, a.spectrum
        W = [float(x) for x in st.W if x is not None]
        peak = analysis_peak(a, cp.omega)
        want = {"stable": spc.stable, "aperiodic": spc.stable and spc.all_real,
                "paper_W_margin": (st.verdict("paper_W_margin")
                                   if any(c.key == "paper_W_margin" for c in st.criteria) else None),
                "W_min": min(W) if W else float("nan"),
                "criterion_ratio": a.reduction.damping_ratio if a.reduction.damping_ratio is not None else float("nan"),
                "peak_transmissibility": peak}
        for key, ref in want.items():
            if ref is None:
                continue
            got = metrics[key][k]
            same = (bool(got) == bool(ref)) if isinstance(ref, bool) else (
                (np.isnan(got) and np.isnan(ref)) or got == ref or abs(got - ref) <= 1e-6 * max(1.0, abs(ref)))
            if not same:
                raise SweepMismatch(f"sweep: design {vals} disagrees with its single-design analysis on {key}: "
                                    f"{got!r} against {ref!r} (a bug: please report it)")
    return len(picks)
