"""Particular (steady-state) and general solutions of each load case.

Every harmonic load is written ``g(t) = Re(G e^{i w t})`` (``sin`` -> ``G = -i A e^{i phase}``). For each
distinct frequency the per-mass right-hand sides G_j give, exactly,

* the decoupled right-hand side ``r_i = sum_j adj(Z(i w))_ij G_j``  (the paper's (7), (9)),
* the steady state ``X_i = r_i / Q(i w)``,

and ``x_i(t) = Re(X_i) cos(w t) - Im(X_i) sin(w t)``. Real and imaginary parts are taken by splitting
polynomials into even and odd powers, so the same code gives exact numbers and closed forms in the symbols
without any call to ``simplify``. The general solution adds the homogeneous part fitted to x(0), x'(0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import sympy as sp

from .curves import GeneralSolution
from .derivation import Characteristic, Network
from ..errors import ModelError, ResonanceError
from .exact import complex_solve, frac, poly_eval_i, rational, stiffness_parts
from .model import BASE_KINDS, Load, Model, Variant

__all__ = [
    "Term",
    "SteadyState",
    "GeneralSolution",
    "per_mass_amplitudes",
    "forced_response",
    "steady_state",
    "state_matrix",
    "general_solution",
    "evaluate_terms",
    "default_time_grid",
]


@dataclass(frozen=True)
class Term:
    """``sin * sin(omega t) + cos * cos(omega t)`` contributed to ``coordinate`` (exact or symbolic)."""

    coordinate: str
    omega: sp.Expr
    symbol: str
    sin: sp.Expr
    cos: sp.Expr

    @property
    def amplitude(self) -> float:
        """A of ``A sin(omega t + phase)``, the same motion (in the coordinate's unit)."""
        return math.hypot(float(self.sin), float(self.cos))

    @property
    def phase_deg(self) -> float:
        """The phase of ``amplitude * sin(omega t + phase)`` in degrees, in (-180, 180]."""
        return math.degrees(math.atan2(float(self.cos), float(self.sin)))

    def as_dict(self) -> dict:
        return {"coordinate": self.coordinate, "omega": float(self.omega), "hz": float(self.omega) / (2 * math.pi),
                "symbol": self.symbol, "sin": float(self.sin), "cos": float(self.cos), "amplitude": self.amplitude,
                "phase_deg": self.phase_deg}


@dataclass(frozen=True)
class SteadyState:
    """Particular solution of one variant and its decoupled right-hand sides, term by term."""

    variant: str
    terms: tuple[Term, ...]
    rhs: tuple[Term, ...]

    def for_coordinate(self, name: str) -> list[Term]:
        return [t for t in self.terms if t.coordinate == name]


def _groups(variant: Variant) -> list[tuple[sp.Rational, str, list[Load]]]:
    out: dict[sp.Rational, tuple[str, list[Load]]] = {}
    for ld in variant.loads:
        out.setdefault(ld.omega, (ld.symbol, []))[1].append(ld)
    return [(w, s, lds) for w, (s, lds) in out.items()]


def per_mass_amplitudes(model: Model, net: Network, loads: Sequence[Load], w: sp.Expr
                        ) -> list[tuple[sp.Expr, sp.Expr]]:
    """(Re G_j, Im G_j) of the per-mass right-hand sides g_j = Re(G_j e^{i w t}) of loads at frequency ``w``.

    ``w`` may be the load's number or a symbol; base couplings and masses come from ``net``.
    """
    n = net.n
    idx = {nm: i for i, nm in enumerate(model.dofs)}
    m0 = net.base_inertance
    Gr, Gi = [sp.S.Zero] * n, [sp.S.Zero] * n
    for ld in loads:
        c, s = (sp.cos(ld.phase), sp.sin(ld.phase)) if ld.phase else (sp.S.One, sp.S.Zero)
        # A e^{i phase} for cos, -i A e^{i phase} for sin
        ar, ai = (ld.amplitude * c, ld.amplitude * s) if ld.shape == "cos" else (ld.amplitude * s, -ld.amplitude * c)
        # a base displacement or velocity enters as the base acceleration it is: x0'' = (i w)^2 X0 = i w V0
        if ld.kind == "base_displacement":
            ar, ai = -w**2 * ar, -w**2 * ai
        elif ld.kind == "base_velocity":
            ar, ai = -w * ai, w * ar
        if ld.kind in BASE_KINDS:
            # x0 = -A/w^2 e^{iwt}, x0' = -i A/w e^{iwt}
            for j in range(n):
                s = net.load_scale(j)
                b, k, m = net.b0[j] / s, net.c0[j] / s, m0[j] / s
                Gr[j] += b * ai / w - k * ar / w**2 + m * ar
                Gi[j] += -b * ar / w - k * ai / w**2 + m * ai
        else:
            j = idx[ld.on]
            s = net.load_scale(j)
            # a force over the scale; a specific force (N/kg) is per-mass already, times the mass in force form
            scale = 1 / s if ld.kind == "force" else net.mass(j) / s
            Gr[j] += ar * scale
            Gi[j] += ai * scale
    return Gr, Gi


def _split(coeffs: Sequence[sp.Expr], w: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """(Re p(i w), Im p(i w)) for a polynomial with real coefficients (lowest power first)."""
    re = sum((c * (-1) ** (k // 2) * w**k for k, c in enumerate(coeffs) if k % 2 == 0), sp.S.Zero)
    im = sum((c * (-1) ** (k // 2) * w**k for k, c in enumerate(coeffs) if k % 2 == 1), sp.S.Zero)
    return re, im


def forced_response(char: Characteristic, Gr: Sequence[sp.Expr], Gi: Sequence[sp.Expr], w: sp.Expr,
                    *, expand: bool = False) -> tuple[list, list]:
    """Decoupled right-hand sides r_i and steady-state amplitudes X_i as (re, im) pairs.

    Returns ``([(Re r_i, Im r_i)], [(Re X_i, Im X_i)])``; raises :class:`ResonanceError` when ``Q(i w)`` is
    exactly zero for numeric ``w``.
    """
    n = len(Gr)
    E, O = _split(char.delta, w)
    den = E**2 + O**2
    if den.is_number and den == 0:
        raise ResonanceError(f"Q(i*{w}) = 0: the load frequency {float(w):g} rad/s is an undamped natural "
                             "frequency; the response grows without bound (no steady state)")
    rhs, X = [], []
    for i in range(n):
        nr, ni = sp.S.Zero, sp.S.Zero
        for j in range(n):
            if Gr[j] == 0 and Gi[j] == 0:
                continue
            ar, ai = _split(char.adj[i][j], w)
            nr += ar * Gr[j] - ai * Gi[j]
            ni += ar * Gi[j] + ai * Gr[j]
        if expand:
            nr, ni = sp.expand(nr), sp.expand(ni)
        rhs.append((nr, ni))
        xr, xi = (nr * E + ni * O) / den, (ni * E - nr * O) / den
        X.append((xr, xi))
    return rhs, X


def _solved_response(net: Network, char: Characteristic, Gr, Gi, w: sp.Rational) -> tuple[list, list]:
    """:func:`forced_response` for exact numbers: X solves K(i w) X = M G over QQ(i), and r_i = Q(i w) X_i."""
    n = net.n
    W = frac(w)
    qr, qi = poly_eval_i([frac(c) for c in char.delta], W)
    if qr == 0 and qi == 0:
        raise ResonanceError(f"Q(i*{w}) = 0: the load frequency {float(w):g} rad/s is an undamped natural "
                             "frequency; the response grows without bound (no steady state)")
    Kr, Ki = stiffness_parts(net, W)
    m = [frac(net.load_scale(i)) for i in range(n)]
    X = complex_solve(Kr, Ki, [m[i] * frac(Gr[i]) for i in range(n)], [m[i] * frac(Gi[i]) for i in range(n)])
    rhs = [(rational(xr * qr - xi * qi), rational(xr * qi + xi * qr)) for xr, xi in X]
    return rhs, [(rational(xr), rational(xi)) for xr, xi in X]


def steady_state(model: Model, net: Network, char: Characteristic, variant: Variant, *,
                 symbolic_frequency: bool = False) -> SteadyState:
    """Steady state of ``variant``: one term per coordinate and frequency.

    With the numeric ``net``/``char`` of :func:`derive.core.derivation.numeric` the terms are exact numbers; with a
    :class:`~derive.core.derivation.Derivation`'s symbolic ones they are closed forms in the physical symbols.
    ``symbolic_frequency=True`` keeps each frequency as its symbol (the paper's eta, mu, omega), as in the
    paper's decoupled equations (7) and (9).
    """
    terms, rhs = [], []
    numeric = not symbolic_frequency and net.is_numeric
    for w, sym, lds in _groups(variant):
        W = sp.Symbol(sym, positive=True) if symbolic_frequency else w
        Gr, Gi = per_mass_amplitudes(model, net, lds, W)
        try:
            if numeric and all(isinstance(g, sp.Rational) for g in (*Gr, *Gi)):
                r, X = _solved_response(net, char, Gr, Gi, w)  # exact, without the adjugate
            else:
                r, X = forced_response(char, Gr, Gi, W, expand=symbolic_frequency or bool(net.M.free_symbols))
        except ResonanceError as exc:
            raise ResonanceError(f"variant {variant.name}: {exc}") from None
        for i, name in enumerate(model.coordinates):
            # Re(V e^{iwt}) = Re V cos - Im V sin
            rhs.append(Term(name, w, sym, -r[i][1], r[i][0]))
            terms.append(Term(name, w, sym, -X[i][1], X[i][0]))
    return SteadyState(variant.name, tuple(terms), tuple(rhs))


# --------------------------------------------------------------------------- numeric time domain

def state_matrix(net: Network) -> np.ndarray:
    """2N x 2N first-order matrix A of y = [x, v]: y' = A y + forcing (floats); M must be invertible."""
    n = net.n
    if net.plain:
        minv = np.diag([1.0 / float(net.M[i, i]) for i in range(n)])
    else:
        minv = np.linalg.inv(np.array(net.M.tolist(), dtype=float))
    B = np.array(net.B.tolist(), dtype=float)
    C = np.array(net.C.tolist(), dtype=float)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ C, -minv @ B]])


@dataclass(frozen=True)
class Realisation:
    """A minimal first-order form of the free motion, ``s' = A s``, and its maps to and from x and v.

    With M, B, C symmetric positive semi-definite (every network's: masses and element values are >= 0),
    coordinates z = T^T x split into inertial ones (M's range), first-order ones (M's null space where B
    acts: a massless node with a damper) and algebraic ones (springs only: statically condensed). The state
    is s = [z1, z1', za]; its size is the degree of Q (checked).
    """

    A: np.ndarray
    to_x: np.ndarray  # x = to_x @ s
    to_v: np.ndarray  # v = to_v @ s
    from_x: np.ndarray  # the state components of an (x, v) pair: s = from_x @ x + from_v @ v
    from_v: np.ndarray
    # the input maps of a generalised force f (one per coordinate): s' = A s + Bs f, x = to_x s + Dx f,
    # v = to_v s + Dv f + Dx f'; Dx is nonzero on springs-only nodes, Dv on nodes with dampers
    Bs: np.ndarray
    Dx: np.ndarray
    Dv: np.ndarray


def _psd_split(S: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal bases of the range and the null space of a symmetric PSD matrix."""
    w, V = np.linalg.eigh(S)
    big = w > tol * max(1.0, float(np.max(np.abs(w))) if w.size else 1.0)
    return V[:, big], V[:, ~big]


def realisation(net: Network, degree: int) -> Realisation:
    """The minimal realisation of a network's free motion (any M, singular ones included)."""
    M, B, C = (np.array(x.tolist(), dtype=float) for x in (net.M, net.B, net.C))
    n = M.shape[0]
    tol = 1e-12
    V1, V0 = _psd_split(M, tol)
    Bn = V0.T @ B @ V0
    Wa, Wb = _psd_split(Bn, tol) if V0.shape[1] else (np.zeros((0, 0)), np.zeros((0, 0)))
    T = np.hstack([V1, V0 @ Wa, V0 @ Wb]) if V0.shape[1] else V1
    r, na = V1.shape[1], Wa.shape[1]
    Mz, Bz, Cz = T.T @ M @ T, T.T @ B @ T, T.T @ C @ T
    k = r + na  # z = [zr; zb], zr = [z1; za]
    Crr, Crb, Cbb = Cz[:k, :k], Cz[:k, k:], Cz[k:, k:]
    if n - k:
        if np.linalg.matrix_rank(Cbb) < n - k:
            raise ModelError("a massless node held by neither a damper nor enough springs: its motion is not "
                             "determined")
        G = -np.linalg.solve(Cbb, Crb.T)  # zb = G zr (the springs-only nodes follow statically)
    else:
        G = np.zeros((0, k))
    Cc = Crr + Crb @ G  # the condensed stiffness
    Brr = Bz[:k, :k]
    if r + na == 0:
        raise ModelError("the network has no dynamics")
    # za' = -Baa^-1 (Ba1 z1' + Cc_a zr)
    Baa = Brr[r:, r:]
    Ba1 = Brr[r:, :r]
    d = 2 * r + na
    A = np.zeros((d, d))
    # rows: z1' = z1'
    A[:r, r:2 * r] = np.eye(r)
    if na:
        Binv = np.linalg.inv(Baa)
        za_dot_from_z1d = -Binv @ Ba1  # (na, r)
        za_dot_from_zr = -Binv @ Cc[r:, :]  # (na, k)
    else:
        za_dot_from_z1d = np.zeros((0, r))
        za_dot_from_zr = np.zeros((0, k))
    # s = [z1, z1d, za]; zr = [z1, za]
    zr_of_s = np.zeros((k, d))
    zr_of_s[:r, :r] = np.eye(r)
    zr_of_s[r:, 2 * r:] = np.eye(na)
    z1d_of_s = np.zeros((r, d))
    z1d_of_s[:, r:2 * r] = np.eye(r)
    za_dot_of_s = za_dot_from_z1d @ z1d_of_s + za_dot_from_zr @ zr_of_s  # (na, d)
    if r:
        M11inv = np.linalg.inv(Mz[:r, :r])
        zr_dot_of_s = np.vstack([z1d_of_s, za_dot_of_s])
        A[r:2 * r] = -M11inv @ (Brr[:r, :] @ zr_dot_of_s + Cc[:r, :] @ zr_of_s)
    A[2 * r:] = za_dot_of_s
    if d != degree:
        raise ModelError(f"the minimal realisation has {d} states but Q has degree {degree}")
    z_of_s = np.vstack([zr_of_s, G @ zr_of_s])
    zd_of_s = np.vstack([z1d_of_s, za_dot_of_s, G @ np.vstack([z1d_of_s, za_dot_of_s])])
    from_x = np.zeros((d, n))
    from_v = np.zeros((d, n))
    from_x[:r] = T[:, :r].T
    from_x[2 * r:] = T[:, r:k].T
    from_v[r:2 * r] = T[:, :r].T
    # a force f acts on zr through P after the static condensation (zb = G zr + Cbb^-1 Tb^T f)
    P = T[:, :k].T + G.T @ T[:, k:].T
    za_in = np.linalg.inv(Baa) @ P[r:] if na else np.zeros((0, n))
    Bs = np.zeros((d, n))
    Bs[2 * r:] = za_in
    if r:
        Bs[r:2 * r] = M11inv @ (P[:r] - Brr[:r, r:] @ za_in)
    Dv = T @ np.vstack([np.zeros((r, n)), za_in, G[:, r:] @ za_in])
    Dx = T @ np.vstack([np.zeros((k, n)), np.linalg.solve(Cbb, T[:, k:].T) if n - k else np.zeros((0, n))])
    return Realisation(A, T @ z_of_s, T @ zd_of_s, from_x, from_v, Bs, Dx, Dv)


def evaluate_terms(terms: Sequence[Term], names: Sequence[str], t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x(t) and v(t) (shape N x len(t)) of a sum of sin/cos terms."""
    t = np.asarray(t, dtype=float)
    idx = {n: i for i, n in enumerate(names)}
    x = np.zeros((len(names), t.size))
    v = np.zeros_like(x)
    for term in terms:
        w, s, c = float(term.omega), float(term.sin), float(term.cos)
        sn, cs = np.sin(w * t), np.cos(w * t)
        i = idx[term.coordinate]
        x[i] += s * sn + c * cs
        v[i] += w * (s * cs - c * sn)
    return x, v


def _balance(A: np.ndarray) -> np.ndarray:
    """Powers of two D with D^-1 A D balanced (Osborne's iteration, as LAPACK's gebal without permutations)."""
    d = np.ones(A.shape[0])
    for _ in range(100):
        done = True
        for i in range(A.shape[0]):
            B = A * d[None, :] / d[:, None]
            c = np.abs(B[:, i]).sum() - abs(B[i, i])
            r = np.abs(B[i, :]).sum() - abs(B[i, i])
            if c == 0 or r == 0:
                continue
            f = 2.0 ** round(0.5 * math.log2(r / c))
            if f != 1.0:
                d[i] *= f
                done = False
        if done:
            break
    return d


def _expm(A: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a degree-20 Taylor polynomial (no scipy at run time)."""
    norm = np.linalg.norm(A, 1)
    s = max(0, int(math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0)
    As = A / 2.0**s
    E = np.eye(A.shape[0])
    term = np.eye(A.shape[0])
    for k in range(1, 21):
        term = term @ As / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def general_solution(model: Model, net: Network, steady: SteadyState, variant: Variant, t: np.ndarray,
                     degree: int | None = None) -> GeneralSolution:
    """The full response from the variant's initial state: steady state plus the fitted homogeneous part.

    Uses the modal form ``sum_k V_k (W y_h0)_k e^{lambda_k t}`` when the eigenvectors are well conditioned,
    otherwise (repeated or nearly repeated roots) the matrix exponential applied point by point.
    """
    t = np.asarray(t, dtype=float)
    n = net.n
    degree = 2 * n if degree is None else degree
    xs, vs = evaluate_terms(steady.terms, model.coordinates, t)
    xp0, vp0 = evaluate_terms(steady.terms, model.coordinates, np.zeros(1))
    pad = [0.0] * (n - len(variant.x_init))  # nodes not given start at 0
    y0 = np.array([float(x) for x in variant.x_init] + pad + [float(v) for v in variant.v_init]
                  + [0.0] * (n - len(variant.v_init)))
    yh0 = y0 - np.concatenate([xp0[:, 0], vp0[:, 0]])
    if net.plain:
        A = state_matrix(net)
        out = np.vstack([np.eye(2 * n)])
    else:  # any M: the minimal realisation (a massless node is one state with a damper, none with springs)
        R = realisation(net, degree)
        _check_initial(model, net, R, variant, yh0)
        A, out = R.A, np.vstack([R.to_x, R.to_v])
        yh0 = R.from_x @ yh0[:n] + R.from_v @ yh0[n:]
    lam, V = np.linalg.eig(A)
    modal = None
    d = A.shape[0]
    # the eigenvectors' conditioning in equilibrated rows: positions and velocities of a stiff mode differ by
    # its frequency (a ratio of 1e15 gives 1e15 rad/s), a scaling that costs the modal sum nothing
    if np.linalg.cond(V / np.maximum(np.abs(V).max(axis=1, keepdims=True), np.finfo(float).tiny)) < 1e8:
        c = np.linalg.solve(V, yh0.astype(complex))
        yh = out @ ((V * c) @ np.exp(np.outer(lam, t))).real
        method = "modal"
        W = out[:n] @ V
        modal = tuple((complex(lam[k]), tuple(complex(W[i, k] * c[k]) for i in range(n))) for k in range(d))
    else:
        D = _balance(A)  # D^-1 A D balanced: squaring a badly scaled exponential overflows
        Ab, yb = A * D[None, :] / D[:, None], yh0 / D
        ys = np.empty((d, t.size))
        for k, tk in enumerate(t):
            ys[:, k] = D * (_expm(Ab * tk) @ yb)
        yh = out @ ys
        method = "expm"
    return GeneralSolution(variant.name, t, xs + yh[:n], vs + yh[n:], xs, vs, method, modal)


def _check_initial(model: Model, net: Network, R: Realisation, variant: Variant, yh0: np.ndarray) -> None:
    """A value given for a coordinate that is not a state (a springs-only node's position, a massless node's
    velocity) must be the one the network imposes: otherwise a clear error, not a silent change."""
    n = net.n
    s0 = R.from_x @ yh0[:n] + R.from_v @ yh0[n:]
    back = np.concatenate([R.to_x @ s0, R.to_v @ s0])
    for k, (vals, what) in enumerate(((variant.x_init, "x"), (variant.v_init, "v"))):
        for i in range(model.n, len(vals)):  # only the nodes' values can be over-determined
            j = k * n + i
            if abs(back[j] - yh0[j]) > 1e-9 * (1.0 + float(np.max(np.abs(yh0)))):
                raise ModelError(f"variant {variant.name}: initial.{what}[{i}] ({model.dofs[i]}): the "
                                 f"{'position' if what == 'x' else 'velocity'} of a massless node is not a state "
                                 f"of the network (it follows from the others); give {model.n} values, one per "
                                 "mass, or the value the network imposes")


def default_time_grid(model: Model, roots: Sequence[complex], steady: SteadyState | None = None) -> np.ndarray:
    """A grid long enough for the slowest decay and fine enough for the fastest forcing (20 points per period, at most 6001 unless asked)."""
    st = model.settings
    freqs = [float(t.omega) for t in steady.terms] if steady is not None else []
    decay = [-1.0 / r.real for r in roots if r.real < 0]
    osc = [abs(r.imag) for r in roots if r.imag != 0]
    if st.t_end is not None:
        t_end = float(st.t_end)
    else:
        cand = [5.0 * max(decay)] if decay else []
        periods = [2 * math.pi / w for w in freqs + osc if w > 0]
        if periods:
            cand.append(3.0 * max(periods))
        t_end = max(cand) if cand else 1.0
        if not decay and periods:  # undamped: ten slowest periods
            t_end = 10.0 * max(periods)
    fastest = max(freqs + [0.0])
    samples = st.samples
    if fastest > 0:
        samples = max(samples, int(math.ceil(t_end * fastest / (2 * math.pi) * 20)) + 1)
    samples = min(samples, max(st.samples, 6001))
    return np.linspace(0.0, t_end, samples)

