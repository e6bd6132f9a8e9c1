"""Frequency responses (the paper's amplitude-frequency characteristics), vectorised over frequency.

Load channels: a unit force on each mass (receptance in m/N) and a unit base acceleration (m per m/s^2).
Transmitted force is the force the mount puts on the base; transmissibility is |F_T / F| for a force channel
and the motion transmissibility |X_i / X_0| for the base channel.

Two routes, chosen by size, the same results:

* **polynomials** (N <= ``POLY_MAX_N``): every response is a ratio of exact polynomials whose common factor
  is cancelled exactly (FLINT gcd) before anything is rounded: a resonance of a part of the network that an
  output does not see is not in that output's denominator, so it costs no accuracy, and an output that truly
  goes to infinity is ``inf``, never ``nan``. Per block of frequencies one real matrix product gives the real
  and imaginary parts of every numerator and distinct denominator; the block is small enough that BLAS runs
  it on one thread (two threads collapse when the other core is busy).
* **solves** (larger N): one batched complex LU solve ``K(i w) X = F`` per frequency (numpy), no setup
  beyond the float matrices. A frequency where K(i w) is singular in doubles falls back to the exact
  polynomials for that frequency.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import flint
import numpy as np
import sympy as sp

from .curves import Channel, FrequencyResponse
from .derivation import Characteristic, Network

__all__ = ["Channel", "FrequencyResponse", "frequency_response", "polynomial_table", "POLY_MAX_N"]

POLY_MAX_N = 4
_GEMM_SINGLE_THREAD = 262144  # OpenBLAS runs a GEMM with m n k at most this on the calling thread


@dataclass(frozen=True)
class _Table:
    """Float coefficients (lowest first) of every response's reduced numerator, and its denominator's index."""

    chans: tuple[Channel, ...]
    num: np.ndarray  # (rows, deg): rows are channel-major, N coordinates then the base force
    den: np.ndarray  # (distinct denominators, deg)
    den_of: np.ndarray  # (rows,) index into den


def _fq(x) -> "object":
    return flint.fmpq(int(x.p), int(x.q))


def _exact_rows(char: Characteristic, net: Network) -> list[tuple]:
    """Every response as an exact rational polynomial over Q: (numerator, denominator = Q), as fmpq_poly."""
    n = net.n
    P = lambda cs: flint.fmpq_poly([_fq(sp.Rational(c)) for c in cs])  # noqa: E731
    Q = P(char.delta)
    adj = [[P(char.adj[i][j]) for j in range(n)] for i in range(n)]
    m0 = net.base_inertance
    z0 = [flint.fmpq_poly([_fq(net.c0[i]), _fq(net.b0[i]), _fq(m0[i])]) for i in range(n)]
    c00, b00, m00 = net.base_stiffness
    z00 = flint.fmpq_poly([_fq(c00), _fq(b00), _fq(m00)])
    minv = [1 / _fq(net.load_scale(j)) for j in range(n)]
    rows = []
    for j in range(n):  # unit force on mass j: X_i = adj_ij / m_j / Q
        x = [adj[i][j] * minv[j] for i in range(n)]
        rows += x + [sum((z0[i] * x[i] for i in range(n)), flint.fmpq_poly([]))]
    # unit base displacement: X_i = sum_j adj_ij z0_j / m_j / Q, transmitted = sum z0_i X_i - sum z0_i
    x = [sum((adj[i][j] * z0[j] * minv[j] for j in range(n)), flint.fmpq_poly([])) for i in range(n)]
    rows += x + [sum((z0[i] * x[i] for i in range(n)), flint.fmpq_poly([])) - z00 * Q]
    return [_cancel(r, Q) for r in rows]


def _cancel(num, den) -> tuple:
    """num/den in lowest terms, the denominator monic."""
    if num.is_zero():
        return num, den.__class__([1])
    g = num.gcd(den)
    num, den = num / g if g.degree() > 0 else num, den / g if g.degree() > 0 else den
    lead = den.coeffs()[-1]
    return num / lead, den / lead


def _channels(names: tuple[str, ...]) -> tuple[Channel, ...]:
    """A unit force on each mass, then a unit base acceleration."""
    return tuple([Channel("force", nm) for nm in names] + [Channel("base_acceleration", None)])


def polynomial_table(char: Characteristic, net: Network, names: tuple[str, ...]) -> _Table:
    """The exact, cancelled response polynomials of a network, rounded to floats once."""
    chans = _channels(names)
    rows = _exact_rows(char, net)
    dens: dict[tuple, int] = {}
    den_of = []
    for _, d in rows:
        den_of.append(dens.setdefault(tuple(d.coeffs()), len(dens)))
    deg = max(max(len(r.coeffs()) for r, _ in rows), max(len(d) for d in dens))
    num = np.zeros((len(rows), deg))
    for a, (r, _) in enumerate(rows):
        cs = r.coeffs()
        num[a, : len(cs)] = [float(c) for c in cs]
    den = np.zeros((len(dens), deg))
    for d, k in dens.items():
        den[k, : len(d)] = [float(c) for c in d]
    return _Table(chans, num, den, np.array(den_of))


def _parts_matrix(coeffs: np.ndarray) -> np.ndarray:
    """Real matrix R with [Re p(i w); Im p(i w)] = R @ [1, w, w^2, ...] for every polynomial row of ``coeffs``.

    i^k cycles 1, i, -1, -i: even powers go to the real part with sign (-1)^(k/2), odd ones to the imaginary.
    """
    k = np.arange(coeffs.shape[1])
    sign = np.where((k // 2) % 2 == 0, 1.0, -1.0)
    re = np.where(k % 2 == 0, coeffs * sign, 0.0)
    im = np.where(k % 2 == 1, coeffs * sign, 0.0)
    return np.vstack([re, im])


def _finish(blk: np.ndarray, w: np.ndarray, n: int, motion: np.ndarray) -> None:
    """The base channel of a block: keep X_i / X_0 (per unit displacement), then rescale to unit acceleration."""
    base = slice(n * (n + 1), (n + 1) * (n + 1))
    motion[:] = blk[base.start: base.start + n]
    scale = -1.0 / (w * w)  # x0 = -a / w^2; real and imaginary parts apart, so that inf * 0 makes no nan
    part = blk[base]
    np.multiply(part.real, scale, out=part.real)
    np.multiply(part.imag, scale, out=part.imag)


def _by_polynomials(tab: _Table, w_all: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows, frequencies) complex responses from the table, and the motion transmissibility (n, frequencies)."""
    rows, deg = tab.num.shape
    # reciprocity: receptance (i, j) and (j, i) are one polynomial; evaluate each distinct row once
    keyed = np.hstack([tab.num, tab.den_of[:, None].astype(float)])  # same numerator over another denominator
    _, first, where = np.unique(keyed, axis=0, return_index=True, return_inverse=True)
    where = where.reshape(-1)
    uniq, den_of = tab.num[first], tab.den_of[first]
    nu, nd = uniq.shape[0], tab.den.shape[0]
    R = _parts_matrix(np.vstack([uniq, tab.den]))
    tot = nu + nd
    chunk = max(1 << 12, min(1 << 13, _GEMM_SINGLE_THREAD // (R.shape[0] * deg)))
    out = np.empty((rows, w_all.size), dtype=complex)
    motion = np.empty((n, w_all.size), dtype=complex)
    V = np.empty((deg, min(chunk, w_all.size)))
    U = np.empty((nu, min(chunk, w_all.size)), dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        for lo in range(0, w_all.size, chunk):
            w = w_all[lo: lo + chunk]
            m = w.size
            Vb = V[:, :m]
            Vb[0] = 1.0
            for k in range(1, deg):
                np.multiply(Vb[k - 1], w, out=Vb[k])
            P = R @ Vb  # real parts of all polynomials, then imaginary parts
            u = U[:, :m]
            u.real = P[:nu]
            u.imag = P[tot: tot + nu]
            d = P[nu:tot] + 1j * P[tot + nu:]
            if nd == 1:
                u *= 1.0 / d[0]
            else:
                u *= (1.0 / d)[den_of]
            zero = d == 0
            if zero.any():  # a true pole on the grid: infinite where the numerator is not zero, never nan
                u[zero[den_of]] = np.inf
            blk = out[:, lo: lo + m]
            for r, k in enumerate(where):  # row by row: a gather into a strided block is slow
                blk[r] = u[k]
            _finish(blk, w, n, motion[:, lo: lo + m])
    return out, motion


def _by_solves(net: Network, w_all: np.ndarray, exact) -> tuple[np.ndarray, np.ndarray]:
    """(rows, frequencies) complex responses by batched LU solves, and the motion transmissibility.

    The base channel is solved twice with one factorisation: for the absolute motion, K X = z0 (accurate where
    the masses stand still, X -> 0), and for the motion relative to the base, K U = w^2 M 1 (the rows of C and
    B sum to c0 and b0), whose transmitted force z0 . U is no difference of near-equal terms at low frequency.
    """
    n = net.n
    M, B, C = (np.array(x.tolist(), dtype=float) for x in (net.M, net.B, net.C))
    c0 = np.array([float(x) for x in net.c0])
    b0 = np.array([float(x) for x in net.b0])
    m0 = np.array([float(x) for x in net.base_inertance])
    c00, b00, m00 = (float(x) for x in net.base_stiffness)
    m_diag = np.diag(M)
    out = np.empty((n + 1, n + 1, w_all.size), dtype=complex)
    motion = np.empty((n, w_all.size), dtype=complex)
    step = 4096
    eye = np.eye(n)
    for lo in range(0, w_all.size, step):
        w = w_all[lo: lo + step]
        K = C[None] - (w**2)[:, None, None] * M[None] + 1j * w[:, None, None] * B[None]
        z0 = c0[None] + 1j * w[:, None] * b0[None] - (w**2)[:, None] * m0[None]  # (m, n)
        F = np.empty((w.size, n, n + 2), dtype=complex)
        F[:, :, :n] = eye
        F[:, :, n] = z0
        if net.plain:  # K 1 = z0: the motion relative to the base U = X - 1 solves K U = w^2 M 1
            F[:, :, n + 1] = (w**2)[:, None] * m_diag[None]
        else:  # no such identity with ratios or inerters to the base: U from X
            F[:, :, n + 1] = z0
        try:
            X = np.linalg.solve(K, F)
        except np.linalg.LinAlgError:
            X = np.empty_like(F)
            for k in range(w.size):
                try:
                    X[k] = np.linalg.solve(K[k], F[k])
                except np.linalg.LinAlgError:  # singular in doubles: the exact polynomials at this frequency
                    X[k] = np.nan
        ft = np.einsum("mi,mij->mj", z0, X[:, :, : n + 1])
        if net.plain:
            ft[:, n] = np.einsum("mi,mi->m", z0, X[:, :, n + 1])
        else:
            ft[:, n] = ft[:, n] - (c00 + 1j * w * b00 - w**2 * m00)
        motion[:, lo: lo + w.size] = X[:, :, n].T
        scale = (-1.0 / (w * w))[:, None]  # per unit base acceleration
        out[:, :n, lo: lo + w.size] = np.transpose(X[:, :, : n + 1], (2, 1, 0))
        out[n, :n, lo: lo + w.size] *= scale.T
        out[:, n, lo: lo + w.size] = ft.T
        out[n, n, lo: lo + w.size] *= scale[:, 0]
    bad = np.isnan(out).any(axis=(0, 1))
    if bad.any():
        o, mo = exact(w_all[bad])
        out[:, :, bad] = o.reshape(n + 1, n + 1, -1)
        motion[:, bad] = mo
    return out.reshape((n + 1) * (n + 1), w_all.size), motion


@lru_cache(maxsize=16)
def _cached_table(char: Characteristic, net: Network, names: tuple[str, ...]) -> _Table:
    return polynomial_table(char, net, names)


def frequency_response(char: Characteristic, net: Network, names: tuple[str, ...], omega: np.ndarray
                       ) -> FrequencyResponse:
    """Receptances, transmitted base force and motion transmissibility on the grid ``omega`` (rad/s)."""
    w_all = np.ascontiguousarray(omega, dtype=float)
    n = net.n
    chans = _channels(tuple(names))
    table = lambda: _cached_table(char, net, tuple(names))  # noqa: E731
    if n <= POLY_MAX_N:
        out, motion = _by_polynomials(table(), w_all, n)
    else:
        out, motion = _by_solves(net, w_all, lambda w: _by_polynomials(table(), w, n))
    out = out.reshape(n + 1, n + 1, w_all.size)
    return FrequencyResponse(w_all, tuple(names), chans, out[:, :n], out[:, n], motion)
