"""Shocks and measured signals: the exact response to pulses, steps and piecewise-linear records.

No ODE integrator. On every interval of time each load is ``u = a + b tau + c sin(W tau) + e cos(W tau)``
(a pulse's piece, or a record between two samples), which an exosystem ``w' = E w`` generates exactly. The
network's minimal state ``s``, two base states (``q0, q1``: the base motion integrated from rest, so a pulse's
velocity change is kept) and every load's exosystem form one autonomous system ``Z' = A_aug Z``; across an
interval ``Z(t + h) = expm(A_aug h) Z(t)`` (exact up to rounding, stable for any stiffness: the paper's 4 us
time constant next to its 0.35 s modes), and at an interval's end the loads' exosystems restart with the next
interval's coefficients. A uniform run of intervals (a record's samples, a pulse's dense grid) is one linear
recurrence ``Y_{k+1} = Phi Y_k + Gamma w_k`` (first-order hold for a record), solved in blocks of about
sqrt(N) steps by matrix products over all blocks at once, in the original coordinates, then refined once
(the residual to far below double rounding, ``[Phi, Gamma]`` exact to ~1e-19 from long double or arb): a
million-sample record's states carry the exact step's solution to about one rounding, where a
sample-by-sample loop in double (``scipy.signal.lsim``) accumulates a rounding per step
(``benchmarks/bench_transient.py``, ``tests/transient_accuracy_test.py``).

Every output (positions, velocities, accelerations, the base motion, the transmitted force) is a fixed row
vector times ``Z``, so the peaks are found on a dense grid and refined on the exact solution between samples.

>>> from derive import preset
>>> from derive.core import derivation as dv
>>> m = preset()
>>> num = dv.numeric(m)
>>> r = respond(m, num.network, num.char.degree, [Excitation("base_acceleration", None, "half_sine", 10.0, 0.01)])
>>> p = r.peaks[1]
>>> p.coordinate, round(p.relative_displacement * 1e3, 3)
('x2', 0.923)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import scipy.linalg as sla
from flint import arb, arb_mat, ctx
from scipy.signal import lfilter

from ..derivation import Network
from ..exact import FLINT_CONTEXT
from ...errors import ModelError
from ..model import Model, Variant
from ..solution import realisation
from .signals import PULSES, TRANSIENT_SHAPES, Record

__all__ = ["PULSES", "TRANSIENT_SHAPES", "Excitation", "System", "system", "Peak", "TransientResponse",
           "respond", "simulate", "histories", "transient_response", "srs", "excitations", "default_t_end"]

_BASE = ("base_acceleration", "base_velocity", "base_displacement")
#: most points of the dense grid the peaks are searched on (then refined on the exact solution)
MAX_DENSE = 4_000_000


@dataclass(frozen=True)
class Excitation:
    """One transient load: ``amplitude`` times a unit pulse of ``duration`` s (or a step, or ``record``)."""

    kind: str
    on: str | None
    shape: str
    amplitude: float = 1.0
    duration: float | None = None
    record: Record | None = None

    def breakpoints(self) -> list[float]:
        """Times where the load's formula changes (from t = 0 on)."""
        if self.shape == "signal":
            return [float(self.record.t[0]), float(self.record.t[-1])]
        if self.shape == "step":
            return [0.0]
        T = float(self.duration)
        return [0.0, T / 2, T] if self.shape == "triangular" else [0.0, T]

    @property
    def omega(self) -> float:
        """The exosystem's angular frequency (0: polynomial pieces only)."""
        if self.shape == "half_sine":
            return math.pi / float(self.duration)
        if self.shape == "haversine":
            return 2 * math.pi / float(self.duration)
        return 0.0

    def coefficients(self, t0: np.ndarray, t1: np.ndarray, h: float | None = None) -> np.ndarray:
        """Exosystem states ``[a, b, e, c]`` at the start of each interval ``[t0, t1)`` (u = a + b tau +
        c sin(W tau) + e cos(W tau)); the intervals lie inside one of the load's pieces. ``h``: the length
        every interval is stepped over (a uniform run's step, which the samples' times match to rounding):
        a record's slope is then its change across the interval over ``h``, so the input reaches the
        sample's value where the step ends (continuous, as the mpmath check and lsim take it)."""
        A = self.amplitude
        t0 = np.asarray(t0, dtype=float)
        t1 = np.asarray(t1, dtype=float)
        out = np.zeros((t0.size, 4))
        mid = 0.5 * (t0 + t1)  # which piece: by the interval's midpoint
        if self.shape == "signal":
            r = self.record
            k0 = int(np.searchsorted(r.t, t0[0])) if t0.size else 0
            if k0 + t0.size < r.t.size and np.array_equal(r.t[k0:k0 + t0.size], t0) and np.array_equal(
                    r.t[k0 + 1:k0 + t0.size + 1], t1):  # the intervals are the record's own (a uniform run)
                y0, y1 = r.y[k0:k0 + t0.size], r.y[k0 + 1:k0 + t0.size + 1]
                out[:, 0] = A * y0
                out[:, 1] = A * ((y1 - y0) / (t1 - t0 if h is None else h))
                return out
            inside = (mid > r.t[0]) & (mid < r.t[-1])
            k = np.clip(np.searchsorted(r.t, mid) - 1, 0, r.t.size - 2)
            slope = (r.y[k + 1] - r.y[k]) / (r.t[k + 1] - r.t[k])
            u0 = r.y[k] + slope * (t0 - r.t[k])  # the sample's own value where t0 is one
            if h is not None:
                u1 = np.where(t1 == r.t[k + 1], r.y[k + 1], r.y[k] + slope * (t1 - r.t[k]))
                slope = (u1 - u0) / h
            out[:, 0] = np.where(inside, A * u0, 0.0)
            out[:, 1] = np.where(inside, A * slope, 0.0)
            return out
        if self.shape == "step":
            out[:, 0] = A
            return out
        T = float(self.duration)
        on = mid < T
        if self.shape == "rectangular":
            out[:, 0] = np.where(on, A, 0.0)
        elif self.shape == "triangular":
            rise = mid < T / 2
            out[:, 0] = np.where(on, np.where(rise, 2 * A * t0 / T, 2 * A * (1 - t0 / T)), 0.0)
            out[:, 1] = np.where(on, np.where(rise, 2 * A / T, -2 * A / T), 0.0)
        else:
            W = self.omega
            sn, cs = np.sin(W * t0), np.cos(W * t0)
            if self.shape == "half_sine":  # A sin(W (t0 + tau))
                c, e = A * cs, A * sn
            else:  # haversine: A/2 - A/2 cos(W (t0 + tau))
                out[:, 0] = np.where(on, A / 2, 0.0)
                c, e = A / 2 * sn, -A / 2 * cs
            out[:, 2] = np.where(on, e, 0.0)
            out[:, 3] = np.where(on, c, 0.0)
        return out

    def value(self, t: np.ndarray) -> np.ndarray:
        """The load at times ``t`` (right limits at breakpoints), for plots and checks."""
        t = np.asarray(t, dtype=float)
        w = self.coefficients(t, t + 1e-300)  # tau = 0: u = a + e
        return w[:, 0] + w[:, 2]


# --------------------------------------------------------------------------- the network with inputs

@dataclass(frozen=True)
class System:
    """The minimal realisation with its input maps, for a generalised force ``f`` (N, one per coordinate):

    ``s' = A s + Bs f``, ``x = to_x s + Dx f``, ``v = to_v s + Dv f + Dx f'``, ``s(0) = from_x x + from_v v``.
    ``Dx`` is nonzero on massless nodes held by springs only (they follow the force statically), ``Dv`` on
    massless nodes with dampers (first-order states); both are zero on every mass.
    """

    A: np.ndarray
    Bs: np.ndarray
    to_x: np.ndarray
    to_v: np.ndarray
    Dx: np.ndarray
    Dv: np.ndarray
    from_x: np.ndarray
    from_v: np.ndarray
    masses: np.ndarray | None = None  # M's diagonal where M is diagonal: Bs f is then [0; f / masses]

    def input(self, f: np.ndarray) -> np.ndarray:
        """``Bs @ f``, divided by the masses where M is diagonal (one rounding per entry, as k / m)."""
        if self.masses is None:
            return self.Bs @ f
        n = self.masses.size
        return np.vstack([np.zeros((self.Bs.shape[0] - n, f.shape[1])), f / self.masses[:, None]])


def system(net: Network, degree: int) -> System:
    """The state-space form of ``M x'' + B x' + C x = f`` (M may be singular: massless nodes).

    The same decomposition as :func:`derive.core.solution.realisation` (inertial, first-order and statically
    condensed coordinates), with the input maps added.
    """
    M, B, C = (np.array(x.tolist(), dtype=float) for x in (net.M, net.B, net.C))
    n = M.shape[0]
    w = np.linalg.eigvalsh(M)
    if np.all(w > 1e-12 * max(1.0, float(np.max(np.abs(w))))):  # M invertible: s = [x, v]
        diagonal = not np.any(M - np.diag(np.diagonal(M)))
        m = np.diagonal(M).copy() if diagonal else None
        Minv = np.diag(1.0 / m) if diagonal else np.linalg.inv(M)
        # M^-1 C and M^-1 B: divided by the masses where M is diagonal (k / m rounds once; (1 / m) k twice,
        # and a frequency off by one rounding shifts a long record's phase by that times omega t)
        inv = (lambda X: X / m[:, None]) if diagonal else (lambda X: Minv @ X)  # noqa: E731
        Z, I = np.zeros((n, n)), np.eye(n)
        A = np.block([[Z, I], [-inv(C), -inv(B)]])
        if 2 * n != degree:
            raise ModelError(f"the realisation has {2 * n} states but Q has degree {degree}")
        return System(A, np.vstack([Z, Minv]), np.hstack([I, Z]), np.hstack([Z, I]), Z, Z, np.vstack([I, Z]),
                      np.vstack([Z, I]), m)
    R = realisation(net, degree)  # massless nodes: the general solution's decomposition, its input maps too
    return System(R.A, R.Bs, R.to_x, R.to_v, R.Dx, R.Dv, R.from_x, R.from_v)


# --------------------------------------------------------------------------- results

@dataclass(frozen=True)
class Peak:
    """The largest |x_i - x0| and |x_i''| of one mass coordinate over [0, t_end], and when."""

    coordinate: str
    relative_displacement: float
    time_relative_displacement: float
    acceleration: float
    time_acceleration: float

    def as_dict(self) -> dict[str, Any]:
        return {"coordinate": self.coordinate, "relative_displacement": self.relative_displacement,
                "acceleration": self.acceleration, "time_relative_displacement": self.time_relative_displacement,
                "time_acceleration": self.time_acceleration}


@dataclass(frozen=True)
class TransientResponse:
    """The response on the output grid ``t`` and its peaks (found on a dense grid, refined exactly).

    ``x``, ``v``, ``a`` are (coordinate, time) over every coordinate (masses, then nodes); ``relative`` is
    ``x - x0`` of the same; ``force`` the force the network puts on the base, ``z0 . x - z00 x0`` in time.
    """

    variant: str
    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    relative: np.ndarray
    x0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    force: np.ndarray
    peaks: tuple[Peak, ...]
    force_peak: float
    force_time: float

    def as_dict(self) -> dict[str, Any]:
        """The JSON keys of ``variants.<name>`` (schema derive.results/1)."""
        return {"peaks": [p.as_dict() for p in self.peaks],
                "transmitted_force": {"peak": self.force_peak, "time": self.force_time}}


# --------------------------------------------------------------------------- the augmented system

@dataclass(frozen=True)
class _Aug:
    A: np.ndarray  # Z' = A Z
    ny: int  # Z = [Y (ny: s, q0, q1), w blocks]
    blocks: tuple[tuple[int, int], ...]  # (offset, size) of each load's exosystem
    X: np.ndarray  # rows: x of every coordinate
    V: np.ndarray
    Acc: np.ndarray
    base: np.ndarray  # rows: x0, v0, a0
    force: np.ndarray  # row: transmitted force


def _augment(model: Model, net: Network, S: System, loads: Sequence[Excitation]) -> _Aug:
    d = S.A.shape[0]
    ny = d + 2
    blocks, o = [], ny
    for ex in loads:
        size = 4 if ex.omega else 2
        blocks.append((o, size))
        o += size
    D = o
    U, U1, U2 = np.zeros((len(loads), D)), np.zeros((len(loads), D)), np.zeros((len(loads), D))
    for j, ((o, size), ex) in enumerate(zip(blocks, loads)):
        U[j, o] = 1.0
        U1[j, o + 1] = 1.0
        if size == 4:
            U[j, o + 2] = 1.0
            U1[j, o + 3] = ex.omega
            U2[j, o + 2] = -ex.omega**2
    kinds = [ex.kind for ex in loads]
    sel = lambda kind: np.array([k == kind for k in kinds], dtype=float)  # noqa: E731
    e0, e1 = np.zeros(D), np.zeros(D)
    e0[d], e1[d + 1] = 1.0, 1.0
    acc, vel, dis = sel("base_acceleration"), sel("base_velocity"), sel("base_displacement")
    x0 = e0 + dis @ U
    v0 = e1 + vel @ U + dis @ U1
    a0 = acc @ U + vel @ U1 + dis @ U2
    c0, b0, m0 = (np.array([float(v) for v in vec]) for vec in (net.c0, net.b0, net.base_inertance))
    f = np.outer(c0, x0) + np.outer(b0, v0) + np.outer(m0, a0)
    idx = {nm: i for i, nm in enumerate(model.dofs)}
    for j, ex in enumerate(loads):
        if ex.kind in ("force", "specific_force"):
            i = idx[ex.on]
            f[i] += U[j] * (1.0 if ex.kind == "force" else float(net.mass(i)))
    A = np.zeros((D, D))
    A[:d, :d] = S.A
    A[:d] += S.input(f)
    A[d] = e1 + vel @ U
    A[d + 1] = acc @ U
    for (o, size), ex in zip(blocks, loads):
        A[o, o + 1] = 1.0
        if size == 4:
            A[o + 2, o + 3] = ex.omega
            A[o + 3, o + 2] = -ex.omega
    fd = f @ A  # f holds no network state, so f' = f A_aug
    pad = lambda m: np.hstack([m, np.zeros((m.shape[0], D - d))])  # noqa: E731
    X = pad(S.to_x) + S.Dx @ f
    V = pad(S.to_v) + S.Dv @ f + S.Dx @ fd
    Acc = V @ A
    c00, b00, m00 = (float(v) for v in net.base_stiffness)
    F = c0 @ X + b0 @ V + m0 @ Acc - (c00 * x0 + b00 * v0 + m00 * a0)
    return _Aug(A, ny, tuple(blocks), X, V, Acc, np.vstack([x0, v0, a0]), F)


def _check_continuity(net: Network, loads: Sequence[Excitation]) -> None:
    """Base motion must not jump where it would make an impulse: a displacement never, a velocity only where
    no inerter couples the base (m0 = 0)."""
    inertance = any(float(v) != 0 for v in net.base_inertance) or float(net.base_stiffness[2]) != 0
    for ex in loads:
        if ex.kind == "base_displacement":
            if ex.shape in ("rectangular", "step") or (ex.shape == "signal" and (
                    ex.record.y[0] != 0 and ex.record.t[0] >= 0 or ex.record.y[-1] != 0)):
                raise ModelError(f"a base_displacement of shape {ex.shape} jumps: the base velocity would be an "
                                 "impulse (give a continuous displacement: half_sine, haversine, triangular, or a "
                                 "record that starts and ends at 0)")
            if inertance and ex.shape != "haversine":
                raise ModelError(f"a base_displacement of shape {ex.shape} has a velocity jump; with inerters to "
                                 "the base that is an impulsive force (use haversine, or base_acceleration)")
        if ex.kind == "base_velocity" and inertance and (ex.shape in ("rectangular", "step") or (
                ex.shape == "signal" and (ex.record.y[0] != 0 or ex.record.y[-1] != 0))):
            raise ModelError(f"a base_velocity of shape {ex.shape} jumps; with inerters to the base that is an "
                             "impulsive force (use a continuous velocity, or base_acceleration)")


# --------------------------------------------------------------------------- the matrix exponential

def expm(A: np.ndarray) -> np.ndarray:
    """exp(A) of a matrix or a stack of matrices: scaling to norm 1/2, an 18-term Taylor polynomial (Horner),
    squaring back. Plain numpy: scipy's small-matrix expm runs BLAS threads that stall on a busy machine,
    and its Pade quotient rounds the small entries of the input blocks (h^3/6 next to 1) to the matrix's norm,
    which a record's thousands of steps accumulate; the Taylor products keep them to their own precision."""
    A = np.asarray(A, dtype=float)
    norm = np.max(np.sum(np.abs(A), axis=-2), axis=-1)
    s = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300) / 0.5))).astype(int)
    As = A / (2.0 ** s)[..., None, None]
    I = np.broadcast_to(np.eye(A.shape[-1]), A.shape)
    E = I + As / 18.0
    for k in range(17, 0, -1):  # truncation below 0.5^19 / 19! ~ 1e-23
        E = I + (As @ E) / k
    if E.ndim == 2:
        for _ in range(int(s)):
            E = E @ E
        return E
    flat, sf = E.reshape(-1, *E.shape[-2:]), s.reshape(-1)
    for k in range(int(sf.max()) if sf.size else 0):  # square each matrix its own number of times
        more = sf > k
        flat[more] = flat[more] @ flat[more]
    return flat.reshape(E.shape)


# --------------------------------------------------------------------------- the accurate step

#: long double carries at least 63 mantissa bits here (x86's 80-bit format); else the step goes through arb
_LONG = np.finfo(np.longdouble).nmant >= 63


def _taylor_expm(M: np.ndarray) -> np.ndarray:
    """exp(M) in M's own precision (long double): scaling to norm 1/2, the 18-term Taylor polynomial
    (truncation below 0.5^19 / 19! ~ 2e-23) by Paterson and Stockmeyer (7 products, not 18), squaring back."""
    norm = float(np.max(np.sum(np.abs(M), axis=0)))
    s = max(0, math.ceil(math.log2(max(norm, 1e-300) / 0.5)))
    X = M / M.dtype.type(2.0**s)
    one = M.dtype.type(1)
    c = [one]
    for k in range(1, 19):
        c.append(c[-1] / k)
    P = [np.eye(M.shape[0], dtype=M.dtype), X, X @ X]
    P.append(P[2] @ X)
    X4 = P[3] @ X
    E = c[16] * P[0] + c[17] * P[1] + c[18] * P[2]
    for j in (3, 2, 1, 0):  # E = B_j + X^4 E, B_j = sum_i c_{4j+i} X^i
        E = X4 @ E + (c[4 * j] * P[0] + c[4 * j + 1] * P[1] + c[4 * j + 2] * P[2] + c[4 * j + 3] * P[3])
    for _ in range(s):
        E = E @ E
    return E


def _arb_expm(A: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """exp(A h) as hi + lo doubles through python-flint's arb at 128 bits (where long double is double)."""
    with FLINT_CONTEXT:  # flint's precision is global: a sweep's chunk threads must not lower it meanwhile
        return _arb_expm_locked(A, h)


def _arb_expm_locked(A: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    prec, ctx.prec = ctx.prec, 128
    try:
        E = (arb_mat(A.tolist()) * arb(h)).exp()
        mids = [[E[i, j].mid() for j in range(A.shape[1])] for i in range(A.shape[0])]
        hi = np.array([[float(m) for m in row] for row in mids])
        lo = np.array([[float(m - arb(x)) for m, x in zip(row, hrow)] for row, hrow in zip(mids, hi)])
    finally:
        ctx.prec = prec
    return hi, lo


def expm_pair(A: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """exp(A h) to about 1e-19 relative, as ``hi + lo`` (hi the double nearest, lo the rest): the product
    ``A h`` and the exponential in long double, so no entry is rounded to double on the way; through arb
    where ``A h`` is large (each squaring doubles the relative error: a stiff mode's 13 squarings would leave
    1e-15, which a long run's thousands of steps accumulate)."""
    # balanced by powers of two (exact): exp(A h) = D exp(B h) D^-1, B's norm that of the modes, not of a
    # displacement's column ten thousand times its velocity's (fewer squarings, less error)
    B, (d, _) = sla.matrix_balance(A, permute=False, separate=True)
    norm = float(np.max(np.sum(np.abs(B), axis=0))) * abs(h)
    if _LONG and norm <= 0.5 * 2**6:
        E = _taylor_expm(B.astype(np.longdouble) * np.longdouble(h))
        E *= (d[:, None] / d[None, :]).astype(np.longdouble)
        hi = E.astype(float)
        return hi, (E - hi.astype(np.longdouble)).astype(float)
    return _arb_expm(A, h)


def _split(X: np.ndarray, axis: int, bits: int) -> tuple[np.ndarray, np.ndarray]:
    """``X = X1 + X2`` exactly, X1 holding the leading ``bits`` bits of each row (axis 1) or column (axis 0)
    relative to its largest entry: every X1 entry is an integer of at most ``bits - 1`` bits times one power of
    two per row (column)."""
    top = np.max(np.abs(X), axis=axis, keepdims=True)
    _, e = np.frexp(top)  # top < 2^e
    sigma = np.where(top > 0, np.ldexp(1.0, e + 53 - bits), 0.0)
    X1 = (X + sigma) - sigma  # rounded to a multiple of 2^(e + 1 - bits)
    return X1, X - X1


# --------------------------------------------------------------------------- the recurrence

#: OpenBLAS runs a GEMM with m n k at most this on the calling thread (interface/gemm.c: 65536 times
#: GEMM_MULTITHREAD_THRESHOLD, 4); its threads stall on a busy machine
_GEMM_SINGLE_THREAD = 262144


def _mm(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``a @ b`` for a tall ``a``, in row blocks that OpenBLAS multiplies on the calling thread."""
    m, k = a.shape
    n = b.shape[1]
    dt = np.result_type(a, b)  # one type: a mixed real-complex product skips BLAS
    a, b = a.astype(dt, copy=False), np.ascontiguousarray(b, dtype=dt)
    rows = max(1, _GEMM_SINGLE_THREAD // max(1, k * n))
    if m <= rows and out is None:
        return a @ b
    out = np.empty((m, n), dtype=dt) if out is None else out
    for lo in range(0, m, rows):
        np.matmul(a[lo:lo + rows], b, out=out[lo:lo + rows])
    return out


def _workspace(N: int, D: int, dtype: Any = float) -> np.ndarray:
    """The zeroed (blocks L, D) store :func:`_recurrence` works in, for N steps: rows 1..N take the inputs."""
    L = max(1, int(math.ceil(math.sqrt(N + 1))))
    return np.zeros((-(-(N + 1) // L) * L, D), dtype=dtype)


def _recurrence(Phi: np.ndarray, y0: np.ndarray, g: np.ndarray | None, N: int, *,
                work: np.ndarray | None = None) -> np.ndarray:
    """``Y_{k+1} = Phi Y_k + g_k`` for k < N from ``Y_0 = y0``: the (N + 1, D) states, in blocks of L ~ sqrt(N).

    Within every block at once the recurrence runs from zero (L matrix products over all blocks); the block
    starts follow sequentially (N / L small products); each state is then ``Phi^j start + zero-state part``.
    All in the original coordinates, as a sample-by-sample loop would compute it: no eigenvector basis, so
    nothing is lost where a state is small next to the others (a displacement next to its velocity at rest).
    ``work``: a :func:`_workspace` already holding ``g`` in rows 1..N (then ``g`` is None), in the precision
    the recurrence is to run in (the refinement's correction runs in single).
    """
    D = y0.size
    L = max(1, int(math.ceil(math.sqrt(N + 1))))
    nb = -(-(N + 1) // L)
    if work is None:
        work = _workspace(N, D)
        if g is not None:
            work[1:N + 1] = g
    Z = work.reshape(nb, L, D)  # Z[b, j] collects g up to step b L + j - 1 within the block
    dt = work.dtype
    PT = np.ascontiguousarray(Phi.T, dtype=dt)
    for j in range(1, L):
        Z[:, j] += _mm(Z[:, j - 1], PT)
    PL = np.linalg.matrix_power(Phi, L).astype(dt)
    P = Phi.astype(dt)
    starts = np.empty((nb, D), dtype=dt)
    starts[0] = y0
    for b in range(nb - 1):
        # starts[b] is Y at the block's first step less that step's own input (which Z[b, 0] holds)
        starts[b + 1] = PL @ starts[b] + P @ Z[b, L - 1]
    cur = starts
    for j in range(L):
        Z[:, j] += cur
        if j + 1 < L:
            cur = _mm(cur, PT)
    return work[: N + 1]


#: the refinement's correction in single precision is scaled by this (a power of two, exact) into its range
_LIFT = 2.0**64


def _refined(E: np.ndarray, E_lo: np.ndarray, Y: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``Y`` of :func:`_recurrence` after one step of iterative refinement, in place: the residual
    ``r_k = E [Y_k, w_k] - Y_{k+1}`` (``E = [Phi, Gamma]`` as hi + lo) to far below double rounding, the
    correction ``e_{k+1} = Phi e_k + r_k`` by the same recurrence, then ``Y + e``. A million steps in double
    round each state a million times and the step's matrix once per step; the refined states carry the
    exact step's solution to about one rounding (``tests/transient_accuracy_test.py``). The correction is
    ~1e-14 of Y, so single precision (balanced, lifted by :data:`_LIFT`) computes it to ~1e-20 of Y.

    The residual by Ozaki's error-free splitting: the columns of ``Z = [Y, w]`` balanced by powers of two
    (exact, from a subsample of the rows), each block of rows split ``Z = Z1 + Z2`` with Z1 on ``bits`` bits of the block's largest entry
    and the matrix ``M = E^T = M1 + M2`` likewise by columns, so ``Z1 M1`` is exact whatever order BLAS sums
    in (each entry a sum of k products of (bits - 1)-bit integers on one power of two: at most 53 bits);
    ``Z (M2 + M_lo) + Z2 M1`` carries the rest, its rounding relative to the small parts only."""
    N, ny = Y.shape[0] - 1, Y.shape[1]
    k = ny + w.shape[1]
    # columns balanced by their size on a subsample (the split below adapts to each block's largest entry;
    # the balance only keeps a small column from riding on a large one's bits)
    every = max(1, N // 4096)
    top = np.concatenate([np.max(np.abs(Y[::every]), axis=0), np.max(np.abs(w[::every]), axis=0) if w.size
                          else np.zeros(w.shape[1])])
    scale = np.where(top > 0, np.ldexp(1.0, -np.frexp(top)[1]), 1.0)  # balanced columns: about |Z_j| < 1
    M = np.ascontiguousarray(E.T) / scale[:, None]
    bits = (55 - math.ceil(math.log2(max(k, 2)))) // 2
    M1, M2 = _split(M, 0, bits)
    M2 += np.ascontiguousarray(E_lo.T) / scale[:, None]
    lift = scale[:ny] * _LIFT  # r balanced as Y is, and lifted
    rows = max(1, _GEMM_SINGLE_THREAD // (k * ny))  # products on the calling thread (see _mm)
    buf = np.empty((min(rows, N), k))
    R = _workspace(N, ny, np.float32)
    for lo in range(0, N, rows):
        hi = min(N, lo + rows)
        Z = buf[:hi - lo]
        np.multiply(Y[lo:hi], scale[:ny], out=Z[:, :ny])
        np.multiply(w[lo:hi], scale[ny:], out=Z[:, ny:])
        big = max(float(Z.max()), -float(Z.min()))
        sigma = math.ldexp(1.0, math.frexp(big)[1] + 53 - bits) if big > 0 else 0.0
        Z1 = (Z + sigma) - sigma
        P = Z1 @ M1
        P -= Y[lo + 1:hi + 1]  # the exact leading product less the next state: no cancellation lost
        Q = Z @ M2
        Q += (Z - Z1) @ M1
        P += Q
        P *= lift
        R[lo + 1:hi + 1] = P
    # in the balanced, lifted variables e~ = e S lift the step is S Phi S^-1 (S = diag(scale))
    Phi_b = E[:, :ny] * scale[:ny, None] / scale[None, :ny]
    e = _recurrence(Phi_b, np.zeros(ny), None, N, work=R)
    for lo in range(0, N + 1, 65536):
        Y[lo:lo + 65536] += e[lo:lo + 65536] / lift
    return Y


# --------------------------------------------------------------------------- the solution on a grid

@dataclass
class _Run:
    """One interval run: grid times ``t`` (k = 0..N), the state Y at each, the exosystem states at the start
    of each interval (right limits) and at its end (left limits)."""

    t: np.ndarray
    Y: np.ndarray  # (N + 1, ny)
    w_start: np.ndarray  # (N, nw)
    w_end: np.ndarray  # (N, nw)


def _exo_coefficients(aug: _Aug, loads: Sequence[Excitation], t0: np.ndarray, t1: np.ndarray,
                      h: float | None = None) -> np.ndarray:
    nw = aug.A.shape[0] - aug.ny
    w = np.zeros((t0.size, nw))
    for (o, size), ex in zip(aug.blocks, loads):
        c = ex.coefficients(t0, t1, h)
        w[:, o - aug.ny:o - aug.ny + size] = c[:, :size]
    return w


class _Solver:
    """The exact solution over [0, t_end], run by run; caches expm(A_aug h) per step h."""

    def __init__(self, aug: _Aug, loads: Sequence[Excitation]):
        self.aug, self.loads = aug, loads
        self._cache: dict[Any, np.ndarray] = {}

    def expm(self, h: float) -> np.ndarray:
        E = self._cache.get(h)
        if E is None:
            if len(self._cache) > 4096:
                self._cache.clear()
            A, d = self.aug.A, self.aug.ny - 2
            E = expm(A * h)
            E[d:, :d] = 0.0  # as in stacked
            E[d:, d:] = expm(A[d:, d:] * h)
            self._cache[h] = E
        return E

    def balanced(self) -> tuple[np.ndarray, np.ndarray]:
        """``(D^-1 A_aug D, diag D)``: A_aug balanced by powers of two (LAPACK's gebal, no permutation)."""
        if "balanced" not in self._cache:
            B, (d, _) = sla.matrix_balance(self.aug.A, permute=False, separate=True)
            self._cache["balanced"] = (B, d)
        return self._cache["balanced"]

    def step(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """expm(A_aug h) for a uniform run's many steps, as hi + lo (:func:`expm_pair`: a run of a million
        steps would accumulate a double-rounded step's error), the base block alone as in stacked."""
        key = ("step", h)
        pair = self._cache.get(key)
        if pair is None:
            A, d = self.aug.A, self.aug.ny - 2
            hi, lo = expm_pair(A, h)
            hi[d:, :d] = lo[d:, :d] = 0.0
            hi[d:, d:], lo[d:, d:] = expm_pair(A[d:, d:], h)
            pair = self._cache[key] = (hi, lo)
        return pair

    def stacked(self, tau: np.ndarray) -> np.ndarray:
        """expm(A_aug tau) for each tau. A_aug is block triangular, [[network, input], [0, base and loads]]:
        the base and load block (slow, exactly integrable) is exponentiated alone, so the stiff network's
        scaling and squaring cannot round it (a base displacement would drift)."""
        A, d = self.aug.A, self.aug.ny - 2
        E = expm(A[None] * tau[:, None, None])
        E[:, d:, :d] = 0.0
        E[:, d:, d:] = expm(A[None, d:, d:] * tau[:, None, None])
        return E

    def run(self, t: np.ndarray, y0: np.ndarray, uniform: bool) -> _Run:
        aug, ny = self.aug, self.aug.ny
        N = t.size - 1
        h = (t[-1] - t[0]) / N if uniform else None
        w = _exo_coefficients(aug, self.loads, t[:-1], t[1:], h)
        if uniform:
            E, E_lo = self.step(h)
            Phi, Gam = E[:ny, :ny], E[:ny, ny:]
            work = _workspace(N, ny)
            if w.shape[1] and np.any(w):
                _mm(w, Gam.T, out=work[1:N + 1])
            Y = _refined(E[:ny], E_lo[:ny], _recurrence(Phi, y0, None, N, work=work), w)
            w_end = _mm(w, E[ny:, ny:].T)
        else:
            Y = np.empty((N + 1, ny))
            Y[0] = y0
            w_end = np.empty_like(w)
            for k in range(N):
                E = self.expm(float(f"{t[k + 1] - t[k]:.13g}"))  # steps equal to 13 digits share one
                z = E @ np.concatenate([Y[k], w[k]])
                Y[k + 1], w_end[k] = z[:ny], z[ny:]
        return _Run(t, Y, w, w_end)

    def at(self, run: _Run, k: int, tau: float) -> np.ndarray:
        """Z at ``t_k + tau`` inside interval k of ``run``."""
        return self.expm(float(tau)) @ np.concatenate([run.Y[k], run.w_start[k]])


def default_t_end(A: np.ndarray, loads: Sequence[Excitation]) -> float:
    """The last breakpoint of the loads plus five slowest decay times (ten slowest periods if undamped)."""
    lam = np.linalg.eigvals(A)
    end = max([max(ex.breakpoints()) for ex in loads] + [0.0])
    decay = [-1.0 / z.real for z in lam if z.real < -1e-12 * max(1.0, abs(z))]
    osc = [2 * math.pi / abs(z.imag) for z in lam if abs(z.imag) > 0]
    if len(decay) == lam.size:
        tail = 5.0 * max(decay)
    else:
        tail = 10.0 * max(osc) if osc else 1.0
    return end + tail


def _runs(solver: _Solver, loads: Sequence[Excitation], t_end: float, h_target: float, tau_fast: float,
          y0: np.ndarray) -> list[_Run]:
    """The dense grid, segment by segment between the loads' breakpoints: a record's samples where it acts,
    uniform steps elsewhere, and a geometric fan of points after each breakpoint for the fast modes."""
    marks = sorted({0.0, t_end, *[b for ex in loads for b in ex.breakpoints() if 0 < b < t_end]})
    runs: list[_Run] = []
    y = y0
    for a, b in zip(marks[:-1], marks[1:]):
        if b - a <= 1e-15 * max(1.0, b):
            continue
        pieces: list[tuple[np.ndarray, bool]] = []
        recs = [ex.record for ex in loads if ex.shape == "signal" and ex.record.t[0] <= a and b <= ex.record.t[-1]]
        if recs:
            inner = [r.t[(r.t > a) & (r.t < b)] for r in recs]  # each strictly increasing
            inner = inner[0] if len(inner) == 1 else np.unique(np.concatenate(inner))
            ts = np.concatenate([[a], inner, [b]])
            # the samples' uniform run, with the partial intervals at its ends (a breakpoint, t_end) apart
            lo = 0 if inner.size and np.isclose(inner[0] - a, inner[1] - inner[0] if inner.size > 1 else -1,
                                                rtol=1e-6, atol=0) else 1
            hi = ts.size - 1 if inner.size and np.isclose(b - inner[-1], inner[-1] - inner[-2] if inner.size > 1
                                                          else -1, rtol=1e-6, atol=0) else ts.size - 2
            core = ts[lo:hi + 1]
            h = (core[-1] - core[0]) / max(1, core.size - 1)
            uni = (len(recs) == 1 and core.size > 2
                   and np.max(np.abs(core - (core[0] + h * np.arange(core.size)))) <= 1e-6 * h)
            if uni:
                if lo:
                    pieces.append((ts[:2], False))
                pieces.append((core, True))
                if hi < ts.size - 1:
                    pieces.append((ts[-2:], False))
            else:
                pieces.append((ts, False))
        else:
            start = a
            if tau_fast < h_target:  # resolve the fast transients that start at a breakpoint
                fan = a + tau_fast * np.geomspace(1e-2, min(50.0, (b - a) / tau_fast), 30)
                fan = fan[fan < min(b, a + h_target)]
                if fan.size:
                    pieces.append((np.concatenate([[a], fan]), False))
                    start = fan[-1]
            active = [float(ex.duration) for ex in loads if ex.duration and a < float(ex.duration)]
            h = min([h_target, *[T / 128 for T in active]])  # a pulse is resolved where it acts
            N = max(1, int(math.ceil((b - start) / h)))
            pieces.append((np.linspace(start, b, N + 1), True))
        for ts, uni in pieces:
            run = solver.run(ts, y, uni)
            runs.append(run)
            y = run.Y[-1]
    return runs


def _outputs(aug: _Aug, rows: np.ndarray, run: _Run) -> np.ndarray:
    """(rows, points) values at the run's grid: right limits at t_0..t_{N-1}, the left limit at t_N."""
    ny = aug.ny
    Ry, Rw = rows[:, :ny], rows[:, ny:]
    out = _mm(run.Y, Ry.T)
    if np.any(Rw):  # a mass's position or velocity holds no load state: nothing to add
        out[:-1] += _mm(run.w_start, Rw.T)
        out[-1] += run.w_end[-1] @ Rw.T
    return out.T


#: a maximum between samples is located on the output's Taylor series in the offset where ||B h||_1 (B the
#: balanced A_aug) is at most this: its terms cancel by at most e^4, which moves the located time, not the
#: value at a maximum; the value is the series' where its terms do not cancel, else the exponential's from
#: the interval's start. Beyond this reach, Newton's steps each take an exponential
_SERIES_REACH = 4.0
_SERIES_TERMS = 40  # truncation below 4^41 / 41! ~ 1e-25 of the terms


def _peak(solver: _Solver, runs: list[_Run], row: np.ndarray, values: list[np.ndarray],
          series: Any = None) -> tuple[float, float]:
    """max |row . Z(t)| over [0, t_end] and its time: the best samples, each refined on the exact solution
    in the interval towards its larger neighbour (where a smooth maximum between samples lies). ``series``:
    ``h -> `` the row's :func:`_series` (shared by the rows of one response)."""
    if series is None:
        table = _SeriesTable(solver, row[None])
        series = lambda h: table(h, 0)  # noqa: E731
    cands = []
    for r, val in enumerate(values):
        av = np.abs(val)
        top = np.argpartition(-av, 3)[:3] if av.size > 3 else np.arange(av.size)
        cands += [(float(av[k]), r, int(k)) for k in top]
    cands.sort(reverse=True)
    best, best_t = cands[0][0], float(runs[cands[0][1]].t[cands[0][2]])
    seen: set[tuple[int, int]] = set()
    for v, r, k in cands[:6]:
        if v < 0.5 * best:
            break
        run, av = runs[r], np.abs(values[r])
        left = av[k - 1] if k > 0 else -1.0
        right = av[k + 1] if k + 1 < av.size else -1.0
        j = k - 1 if left > right else k
        if not 0 <= j < run.t.size - 1 or (r, j) in seen:
            continue
        seen.add((r, j))
        val, tau = _refine(solver, run, j, row, j == k - 1, series)
        if val > best:
            best, best_t = val, float(run.t[j] + tau)
    return best, best_t


def _series(solver: _Solver, rows: np.ndarray, h: float) -> np.ndarray | None:
    """``S_k = (rows D) (B h)^k / k!`` (k = 0.._SERIES_TERMS; shape (k, rows, states)), ``B = D^-1 A D`` the
    balanced A_aug (D diagonal, powers of two: a displacement's column is not ten thousand times its
    velocity's), so ``row . Z(t + x h) = sum_k (S_k . D^-1 Z(t)) x^k``; None where ||B h||_1 is beyond
    :data:`_SERIES_REACH`."""
    B, d = solver.balanced()
    Bh = B * h
    if not np.max(np.sum(np.abs(Bh), axis=0)) <= _SERIES_REACH:
        return None
    S = np.empty((_SERIES_TERMS + 1, *rows.shape))
    S[0] = rows * d
    for k in range(1, _SERIES_TERMS + 1):
        S[k] = (S[k - 1] @ Bh) / k
    return S


class _SeriesTable:
    """:func:`_series` of several output rows, by step, computed once for all of them."""

    def __init__(self, solver: _Solver, rows: np.ndarray):
        self.solver, self.rows, self.by_h = solver, rows, {}

    def __call__(self, h: float, i: int) -> np.ndarray | None:
        if h not in self.by_h:
            self.by_h[h] = _series(self.solver, self.rows, h)
        S = self.by_h[h]
        return None if S is None else S[:, i]


def _refine(solver: _Solver, run: _Run, j: int, row: np.ndarray, start_at_end: bool,
            series: Any = None) -> tuple[float, float]:
    """The largest |row . Z| inside interval j of ``run`` (value, offset): Newton's steps on the exact
    derivative ``row A Z`` from the best sample (the interval's start or end), on the output's Taylor series
    about that sample where it converges fast (``series``: ``h ->`` the row's :func:`_series`), and the value
    at the point found from the interval's start, so no exponential runs backwards through a stiff mode. The
    grid resolves every mode, so a smooth maximum is within the quadratic reach of its nearest sample."""
    h = float(run.t[j + 1] - run.t[j])
    z0 = np.concatenate([run.Y[j], run.w_start[j]])
    tau = h if start_at_end else 0.0
    if start_at_end:  # the interval's end: the run's own state there (its left limit)
        z = np.concatenate([run.Y[j + 1], run.w_end[j]]) if series is not None else solver.expm(h) @ z0
    else:
        z = z0
    best, at = abs(float(row @ z)), tau
    A = solver.aug.A
    if series is not None:
        S = series(h)
        if S is not None:
            c = S @ (z / solver.balanced()[1])  # row . Z(tau + x h) = sum c_k x^k
            k = np.arange(c.size, dtype=float)
            c1, c2 = (k * c)[1:], (k * (k - 1) * c)[2:]  # the derivatives' coefficients
            lo, hi = (-1.0, 0.0) if start_at_end else (0.0, 1.0)
            x = 0.0
            for _ in range(8):
                xk = x ** k[:-1]
                b = float(c2 @ xk[:-1])
                if b == 0.0:
                    break
                new = min(max(x - float(c1 @ xk) / b, lo), hi)
                done = abs(new - x) <= 1e-15
                x = new
                if done:
                    break
            terms = c * x**k
            v = abs(float(np.sum(terms)))
            if x != 0.0 and v > best:
                new = min(max(tau + x * h, 0.0), h)
                if float(np.sum(np.abs(terms))) > 2.0 * v:  # the terms cancel: the value from the start
                    v = abs(float(row @ (solver.expm(new) @ z0)))
                if v > best:
                    best, at = v, new
            return best, at
    r1 = row @ A
    r2 = r1 @ A
    for _ in range(6):
        d1, d2 = float(r1 @ z), float(r2 @ z)
        if d2 == 0.0:
            break
        new = min(max(tau - d1 / d2, 0.0), h)
        if abs(new - tau) <= 1e-14 * h:
            break
        zn = solver.expm(new) @ z0
        v = abs(float(row @ zn))
        if v < best:  # Newton heading away from the maximum: the sample stands
            break
        tau, z, best, at = new, zn, v, new
    return best, at


def simulate(model: Model, net: Network, degree: int, loads: Sequence[Excitation], *,
             x_init: Sequence[float] = (), v_init: Sequence[float] = (), t_end: float | None = None
             ) -> tuple[_Solver, list[_Run], float]:
    """The exact solution on the dense grid (every sample of a record, a fine grid elsewhere), run by run, and
    the time window; :func:`respond` takes the peaks and the output grid from it."""
    S = system(net, degree)
    _check_continuity(net, loads)
    aug = _augment(model, net, S, loads)
    n = net.n
    x = np.array([float(v) for v in x_init] + [0.0] * (n - len(x_init)))
    v = np.array([float(v) for v in v_init] + [0.0] * (n - len(v_init)))
    y0 = np.concatenate([S.from_x @ x + S.from_v @ v, [0.0, 0.0]])
    lam = np.linalg.eigvals(S.A)
    T_end = float(t_end) if t_end is not None else default_t_end(S.A, loads)
    osc = [abs(z.imag) for z in lam if abs(z.imag) > 0]
    h_target = min([T_end / 4000, *[2 * math.pi / w / 64 for w in osc]])
    h_target = max(h_target, T_end / MAX_DENSE)
    fast = float(np.max(np.abs(lam))) if lam.size else 0.0
    tau_fast = 1.0 / fast if fast > 0 else math.inf
    solver = _Solver(aug, loads)
    return solver, _runs(solver, loads, T_end, h_target, tau_fast, y0), T_end


def respond(model: Model, net: Network, degree: int, loads: Sequence[Excitation], *, name: str = "",
            x_init: Sequence[float] = (), v_init: Sequence[float] = (), t_end: float | None = None,
            samples: int | None = 2001) -> TransientResponse:
    """The exact response to transient ``loads`` from the state (x_init, v_init), the base at rest: the peaks
    over [0, t_end] and the histories on ``samples`` equal steps (``None``: the peaks alone, the histories
    empty)."""
    solver, runs, T_end = simulate(model, net, degree, loads, x_init=x_init, v_init=v_init, t_end=t_end)
    aug = solver.aug
    rows = np.vstack([aug.X[: model.n] - aug.base[0], aug.Acc[: model.n], aug.force[None]])
    vals = [_outputs(aug, rows, run) for run in runs]
    table = _SeriesTable(solver, rows)
    found = [_peak(solver, runs, rows[i], [vv[i] for vv in vals], lambda h, i=i: table(h, i))
             for i in range(rows.shape[0])]
    peaks = tuple(Peak(model.coordinates[i], *found[i], *found[model.n + i]) for i in range(model.n))
    fpk, ftime = found[-1]
    tg = np.linspace(0.0, T_end, samples) if samples else np.zeros(0)
    Zg = _at_times(solver, runs, tg) if samples else np.zeros((0, aug.A.shape[0]))
    X, V, Acc, base, F = (Zg @ m.T for m in (aug.X, aug.V, aug.Acc, aug.base, aug.force[None]))
    return TransientResponse(name, tg, X.T, V.T, Acc.T, (X - base[:, :1]).T, base[:, 0], base[:, 1], base[:, 2],
                             F[:, 0], peaks, fpk, ftime)


def histories(solver: _Solver, runs: list, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(t, values) of output ``rows`` (row vectors on the augmented state, e.g. ``solver.aug.X``) at every point
    of the dense grid: a record's every sample. A breakpoint appears twice (left, then right limit)."""
    return (np.concatenate([run.t for run in runs]),
            np.concatenate([_outputs(solver.aug, rows, run) for run in runs], axis=1))


def _at_times(solver: _Solver, runs: list[_Run], t: np.ndarray) -> np.ndarray:
    """Z at each time (right limits), from the nearest grid point before it."""
    starts = np.array([run.t[0] for run in runs])
    which = np.maximum(0, np.searchsorted(starts, t, side="right") - 1)
    out = np.empty((t.size, solver.aug.A.shape[0]))
    for r in np.unique(which):
        run, sel = runs[r], np.flatnonzero(which == r)
        k = np.clip(np.searchsorted(run.t, t[sel], side="right") - 1, 0, run.t.size - 2)
        tau = t[sel] - run.t[k]
        Z = np.concatenate([run.Y[k], run.w_start[k]], axis=1)
        for lo in range(0, sel.size, 512):  # one stacked exponential per block of times
            E = solver.stacked(tau[lo:lo + 512])
            out[sel[lo:lo + 512]] = np.einsum("kij,kj->ki", E, Z[lo:lo + 512])
    return out


# --------------------------------------------------------------------------- from the parameter file

def excitations(variant: Variant) -> list[Excitation]:
    """The variant's loads as :class:`Excitation` (its loads' ``shape``, ``duration`` and ``record``)."""
    out = []
    for ld in variant.loads:
        dur = getattr(ld, "duration", None)
        out.append(Excitation(ld.kind, ld.on, ld.shape, float(ld.amplitude),
                              None if dur is None else float(dur), getattr(ld, "record", None)))
    return out


def transient_response(model: Model, net: Network, degree: int, variant: Variant, *, histories: bool = True
                       ) -> TransientResponse:
    """:func:`respond` for a variant of the file: its initial state, ``[analysis] t_end`` and ``samples``
    (``histories=False``: the peaks alone)."""
    st = model.settings
    return respond(model, net, degree, excitations(variant), name=variant.name, x_init=variant.x_init,
                   v_init=variant.v_init, t_end=None if st.t_end is None else float(st.t_end),
                   samples=st.samples if histories else None)


# --------------------------------------------------------------------------- shock response spectrum

def srs(t: np.ndarray, a: np.ndarray, fn: np.ndarray, zeta: float = 0.05, *, residual: bool = True) -> np.ndarray:
    """Maximax absolute-acceleration shock response spectrum of a base acceleration record (uniform ``t``).

    For each natural frequency ``fn`` (Hz), the largest |x''| of a single-mass oscillator of damping ``zeta``
    whose base follows ``a`` (linear between samples), at the samples and, with ``residual``, over one more
    period of the lowest frequency after the record (the residual era). Each oscillator is the exact
    first-order-hold discretisation of ``z'' + 2 zeta wn z' + wn^2 z = -a``, ``x'' = -(2 zeta wn z' + wn^2 z)``,
    as one second-order recursive filter (Smallwood's ramp-invariant filter, ISO 18431-4, is this filter).
    """
    t = np.asarray(t, dtype=float)
    a = np.asarray(a, dtype=float)
    h = (t[-1] - t[0]) / (t.size - 1)
    if np.max(np.abs(np.diff(t) - h)) > 1e-6 * h:
        raise ValueError("srs: the record's samples must be equally spaced")
    fn = np.atleast_1d(np.asarray(fn, dtype=float))
    if residual:
        a = np.concatenate([a, np.zeros(int(math.ceil(1.0 / (fn.min() * h))) + 1)])
    w = 2 * math.pi * fn
    M = np.zeros((fn.size, 4, 4))
    M[:, 0, 1] = h
    M[:, 1, 0] = -w**2 * h
    M[:, 1, 1] = -2 * zeta * w * h
    M[:, 1, 2] = -h
    M[:, 2, 3] = 1.0  # u = u_k + du tau / h
    E = expm(M)
    Phi, F0, F1 = E[:, :2, :2], E[:, :2, 2], E[:, :2, 3]
    G1, G2 = F0 - F1, F1  # q_{k+1} = Phi q_k + G1 u_k + G2 u_{k+1}
    C = np.stack([-w**2, -2 * zeta * w], axis=1)
    out = np.empty(fn.size)
    for i in range(fn.size):
        P = Phi[i]
        # C adj(zI - P) (G1 + G2 z): adj(zI - P) = z I + [[-P22, P12], [P21, -P11]]
        J = np.array([[-P[1, 1], P[0, 1]], [P[1, 0], -P[0, 0]]])
        c = C[i]
        num = [c @ G2[i], c @ G1[i] + c @ J @ G2[i], c @ J @ G1[i]]
        den = [1.0, -(P[0, 0] + P[1, 1]), P[0, 0] * P[1, 1] - P[0, 1] * P[1, 0]]
        out[i] = np.max(np.abs(lfilter(num, den, a)))
    return out
