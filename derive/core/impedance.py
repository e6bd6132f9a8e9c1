"""Impedance-method reduction of the network to a single-mass system on the output mass.

The dynamic stiffness (force form) is ``K(w) = C - w^2 M + i w B``. Eliminating every coordinate but the
output one is exact dynamic condensation, the Schur complement ``K_oo - K_or K_rr^-1 K_ro``. Adding back
the output mass's own inertia ``w^2 m`` leaves the mount's complex stiffness ``K*(w) = c(w) + i w b(w)``:
reduced stiffness ``c = Re K*``, reduced damping ``b = Im K* / w``, loss angle ``atan2(Im, Re)``.
The paper's criterion (11) ``b > 2 sqrt(c m)`` is critical damping of that single-mass equivalent
(exact only for a true single-mass system; with frequency-dependent c and b it is a heuristic).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from .curves import ReductionCurve
from .derivation import OMEGA, Network, _derive_topology, assemble
from .exact import complex_solve, frac, rational, stiffness_parts
from .model import Model

__all__ = [
    "Reduction",
    "ReductionCurve",
    "dynamic_stiffness",
    "condense",
    "reduction",
    "reduction_curve",
    "reduction_symbolic",
    "paper_printed_reduction",
]


@dataclass(frozen=True)
class Reduction:
    """Exact single-mass equivalent at one frequency and the paper's criterion there."""

    output: str
    omega: sp.Rational
    m: sp.Rational
    c: sp.Expr
    b: sp.Expr

    @property
    def bound(self) -> float | None:
        """2 sqrt(c m); None when c <= 0 (no single-mass equivalent with a real critical damping)."""
        return 2.0 * math.sqrt(float(self.c) * float(self.m)) if self.c > 0 else None

    @property
    def holds(self) -> bool:
        return self.bound is not None and float(self.b) > self.bound

    @property
    def modulus(self) -> float:
        return math.hypot(float(self.c), float(self.omega * self.b))

    @property
    def loss_angle_deg(self) -> float:
        return math.degrees(math.atan2(float(self.omega * self.b), float(self.c)))

    @property
    def damping_ratio(self) -> float | None:
        """b / (2 sqrt(c m)): above 1 the criterion holds."""
        return None if self.bound is None else float(self.b) / self.bound

    def as_dict(self) -> dict:
        return {
            "output": self.output, "omega": float(self.omega), "c": float(self.c), "b": float(self.b),
            "m": float(self.m), "modulus": self.modulus, "loss_angle_deg": self.loss_angle_deg,
            "criterion": {"b": float(self.b), "bound": self.bound, "holds": self.holds,
                          "ratio": self.damping_ratio},
        }


def dynamic_stiffness(net: Network, w: sp.Expr) -> sp.Matrix:
    """K(w) = C - w^2 M + i w B."""
    return (net.C - w**2 * net.M + sp.I * w * net.B).as_mutable()


def _schur_parts(K: sp.Matrix, o: int) -> tuple[sp.Expr, sp.Expr]:
    """(K_or adj(K_rr) K_ro, det K_rr): the Schur complement onto ``o`` is K_oo - first/second (fraction-free)."""
    n = K.shape[0]
    if n == 1:
        return sp.S.Zero, sp.S.One
    rest = [i for i in range(n) if i != o]
    dK = DomainMatrix.from_Matrix(K.extract(rest, rest))
    det = dK.domain.to_sympy(dK.det())
    adj = dK.adjugate().to_Matrix() if len(rest) > 1 else sp.Matrix([[1]])
    return (K.extract([o], rest) * adj * K.extract(rest, [o]))[0, 0], det


def condense(K: sp.Matrix, o: int) -> sp.Expr:
    """Schur complement of ``K`` onto coordinate ``o``."""
    coupling, det = _schur_parts(K, o)
    return K[o, o] - coupling / det


def reduction(model: Model, net: Network | None = None) -> Reduction:
    """The exact single-mass equivalent of ``model`` at its impedance frequency."""
    net = net or assemble(model, model.values())
    imp = model.impedance
    o = model.mass_names.index(imp.output)
    w = imp.omega
    m = net.mass(o)  # the output's own mass: inerters touching it stay inside K*
    if not net.is_numeric:
        Kstar = sp.expand_complex(condense(dynamic_stiffness(net, w), o) + w**2 * m)
        re, im = Kstar.as_real_imag()
        return Reduction(imp.output, w, m, sp.sympify(re), sp.sympify(im / w))
    re, im = _condensed_exact(net, o, w)
    return Reduction(imp.output, w, m, re + w**2 * m, im / w)


def _condensed_exact(net: Network, o: int, w: sp.Rational) -> tuple[sp.Rational, sp.Rational]:
    """(Re, Im) of the Schur complement of K(w) onto ``o``, exactly over QQ(i) by one solve (FLINT)."""
    n = net.n
    Kr, Ki = stiffness_parts(net, frac(w))
    rest = [i for i in range(n) if i != o]
    re, im = Kr[o][o], Ki[o][o]
    if rest:
        Y = complex_solve([[Kr[i][j] for j in rest] for i in rest], [[Ki[i][j] for j in rest] for i in rest],
                          [Kr[i][o] for i in rest], [Ki[i][o] for i in rest])
        if Y is None:  # K_rr singular at w: fall back to the general (limit-free) formula
            Kstar = sp.expand_complex(condense(dynamic_stiffness(net, w), o))
            a, b = Kstar.as_real_imag()
            return sp.Rational(a), sp.Rational(b)
        for k, i in enumerate(rest):
            yr, yi = Y[k]
            re -= Kr[o][i] * yr - Ki[o][i] * yi
            im -= Kr[o][i] * yi + Ki[o][i] * yr
    return rational(re), rational(im)


@lru_cache(maxsize=32)
def _symbolic(topology: tuple, output: str) -> tuple[sp.Expr, sp.Expr]:
    d = _derive_topology(topology)
    names = topology[0]
    o = names.index(output)
    K = dynamic_stiffness(d.network, OMEGA)
    coupling, den = _schur_parts(K, o)
    num = (K[o, o] + OMEGA**2 * d.mass_symbols[o]) * den - coupling
    num_c = sp.expand(num * sp.conjugate(den).subs(sp.conjugate(OMEGA), OMEGA))
    mag = sp.expand(den * sp.conjugate(den))
    re, im = num_c.subs(sp.I, 0), num_c.coeff(sp.I)
    # Polynomials in omega with coefficients in the symbols; no factor() (it does not scale past N = 2).
    def tidy(e: sp.Expr) -> sp.Expr:
        return sp.collect(sp.expand(e), OMEGA)

    return tidy(re) / tidy(mag), tidy(sp.cancel(im / OMEGA)) / tidy(mag)


def reduction_symbolic(model: Model) -> tuple[sp.Expr, sp.Expr]:
    """(c(w), b(w)) of the reduction in the physical symbols and ``OMEGA`` (cached per topology)."""
    return _symbolic(model.topology(), model.impedance.output)


def reduction_curve(model: Model, net: Network, omega: np.ndarray) -> ReductionCurve:
    """The reduction over ``omega`` by batched complex solves (numpy)."""
    w = np.asarray(omega, dtype=float)
    o = model.mass_names.index(model.impedance.output)
    M, B, C = (np.array(x.tolist(), dtype=float) for x in (net.M, net.B, net.C))
    K = C[None] - (w**2)[:, None, None] * M[None] + 1j * w[:, None, None] * B[None]
    n = M.shape[0]
    if n == 1:
        Kred = K[:, 0, 0]
    else:
        rest = [i for i in range(n) if i != o]
        Krr = K[:, rest][:, :, rest]
        Kro = K[:, rest, o][:, :, None]
        Kor = K[:, o, rest][:, None, :]
        Kred = K[:, o, o] - (Kor @ np.linalg.solve(Krr, Kro))[:, 0, 0]
    m = float(net.mass(o))
    Ks = Kred + w**2 * m
    return ReductionCurve(model.impedance.output, w, Ks.real, Ks.imag / w, m)


def paper_printed_reduction(m1, b, b1, c0, c1, w):
    """The closed forms for c and b printed under the paper's eq. (11), transcribed term by term.

    Works on numbers or SymPy symbols; returns ``(c, b)``. This is data from the paper, not a derivation:
    :mod:`derive.audit.paper` compares it with the condensation.
    """
    D = 2 * b * b1 * m1**2 * w**5 + m1**2 * w**3 * (c1**2 + b1**2 * w**2) + b**2 * w * (
        c1**2 + b1**2 * w**2 - 2 * c1 * m1 * w**2 + m1**2 * w**4)
    c = w * (b**2 * (m1 * w**2 * (-c1**2 - b1**2 * w**2 + c1 * m1 * w**2)
                     + c0 * (c1**2 + b1**2 * w**2 - 2 * c1 * m1 * w**2 + m1**2 * w**4))) / D \
        + w * (2 * b * b1 * c0 * m1**2 * w**4 + c0 * m1**2 * w**2 * (c1**2 + b1**2 * w**2)) / D
    bb = (b * c1**2 * m1**2 * w**3 + b**2 * b1 * m1**2 * w**5 + b * b1**2 * m1**2 * w**5) / D
    return c, bb
