"""Roots of Q(lambda) with exact multiplicities, and what they mean: natural frequencies, damping, time constants.

Multiplicities come from the exact square-free factorisation; each factor's roots are found to 30 digits
(mpmath through ``Poly.nroots``, or polished companion eigenvalues), so the stiff spread of the paper's roots (0.076 .. 312514) costs no accuracy.

>>> sp_ = spectrum([2, 3, 1])          # lambda^2 + 3 lambda + 2 = (lambda + 1)(lambda + 2)
>>> [m.root for m in sp_.modes], sp_.classification
([(-2+0j), (-1+0j)], 'asymptotically stable, aperiodic')
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import mpmath
import numpy as np
import sympy as sp
from mpmath.libmp.libhyper import NoConvergence

from .derivation import LAMBDA

__all__ = ["Mode", "Spectrum", "spectrum"]

_DIGITS = 30


@dataclass(frozen=True)
class Mode:
    """One root (complex pairs appear as two modes) and its physical reading."""

    root: complex
    multiplicity: int

    @property
    def kind(self) -> str:
        re, im = self.root.real, self.root.imag
        if im == 0:
            return "zero" if re == 0 else "real"
        return "imaginary" if re == 0 else "complex"

    @property
    def natural_frequency(self) -> float:
        """|lambda| in rad/s (undamped natural frequency of an oscillatory pair)."""
        return abs(self.root)

    @property
    def damping_ratio(self) -> float | None:
        """zeta = -Re(lambda)/|lambda| for an oscillatory root, None for a real one."""
        return None if self.root.imag == 0 else -self.root.real / abs(self.root)

    @property
    def damped_frequency(self) -> float:
        return abs(self.root.imag)

    @property
    def time_constant(self) -> float | None:
        """-1/Re(lambda) in s (None when Re = 0)."""
        return None if self.root.real == 0 else -1.0 / self.root.real

    def as_dict(self) -> dict:
        return {
            "root": [self.root.real, self.root.imag], "multiplicity": self.multiplicity, "kind": self.kind,
            "natural_frequency": self.natural_frequency, "damping_ratio": self.damping_ratio,
            "time_constant": self.time_constant,
        }


@dataclass(frozen=True)
class Spectrum:
    """The distinct roots (with multiplicities), sorted by real part then imaginary part."""

    modes: tuple[Mode, ...]

    @property
    def roots(self) -> list[complex]:
        """All 2N roots, each repeated by its multiplicity."""
        return [m.root for m in self.modes for _ in range(m.multiplicity)]

    @property
    def stable(self) -> bool:
        return all(m.root.real < 0 for m in self.modes)

    @property
    def marginal(self) -> bool:
        return not self.stable and all(m.root.real <= 0 for m in self.modes) and all(
            m.multiplicity == 1 for m in self.modes if m.root.real == 0)

    @property
    def all_real(self) -> bool:
        return all(m.root.imag == 0 for m in self.modes)

    @property
    def repeated(self) -> bool:
        return any(m.multiplicity > 1 for m in self.modes)

    @property
    def classification(self) -> str:
        s = "asymptotically stable" if self.stable else "marginally stable" if self.marginal else "unstable"
        return s + (", aperiodic" if self.all_real and self.stable else "")

    def oscillatory(self) -> list[Mode]:
        """One mode per complex pair (positive imaginary part)."""
        return [m for m in self.modes if m.root.imag > 0]


def spectrum(a: Sequence[sp.Expr]) -> Spectrum:
    """Roots of sum a_k lambda^k with exact multiplicities (``a`` exact rationals, lowest power first)."""
    poly = sp.Poly(list(reversed([sp.sympify(x) for x in a])), LAMBDA)
    axis = _axis_frequencies(poly)
    modes: list[Mode] = []
    _, factors = poly.sqf_list()
    for factor, mult in factors:
        if factor.degree() == 0:
            continue
        for z in _roots(factor, axis):
            w = _on_axis(z, axis)
            modes.append(Mode(z if w is None else complex(0.0, w), mult))  # exactly on the axis: Re exactly 0
    modes.sort(key=lambda m: (m.root.real, m.root.imag))
    return Spectrum(tuple(modes))


def _on_axis(z: complex, axis: Sequence[float]) -> float | None:
    """The exact imaginary-axis frequency w that the numeric root z stands for (to 1e-20 relative), if any."""
    return next((w for w in axis if abs(z - 1j * w) <= 1e-20 * max(1.0, abs(w))), None)


def _resolved(r, digits: int, axis: Sequence[float]) -> bool:
    """Is the sign of Re r known at this precision? (Real roots and exact imaginary-axis roots are.)"""
    if sp.im(r) == 0 or _on_axis(complex(r), axis) is not None:
        return True
    return abs(sp.re(r)) > abs(r) * sp.Float(10) ** (4 - digits)


def _roots(factor: sp.Poly, axis: Sequence[float] = ()) -> list[complex]:
    """Roots of a square-free factor to 30 digits or more; real roots come out with an exact zero imaginary part.

    mpmath's Durand-Kerner (``nroots``) first, with the precision doubled (up to 480 digits) while a complex
    root's real part is below it: a root off the imaginary axis (``axis``: the exact axis frequencies) has a
    nonzero real part, whose sign decides stability (a weakly coupled mode can have Re ~ 1e-31 |root|).
    For the rare stiff factor where it does not converge, numpy's companion eigenvalues polished by Newton's
    method at 40 digits.
    """
    rs, digits = None, _DIGITS
    while digits <= 480:
        try:
            rs = factor.nroots(n=digits, maxsteps=500)
        except NoConvergence:
            break
        if all(_resolved(r, digits, axis) for r in rs):
            break
        digits *= 2
    if rs is not None:
        return [complex(float(sp.re(r)), 0.0) if sp.im(r) == 0 else complex(r) for r in rs]
    coeffs = factor.all_coeffs()
    n_real = len(factor.real_roots())  # exact count (isolation intervals), decides which roots are real
    with mpmath.workdps(40):
        mc = [mpmath.mpf(int(c.p)) / int(c.q) for c in (sp.Rational(x) for x in coeffs)]
        guesses = np.roots(np.array([float(c) for c in coeffs]))
        out = []
        for g in guesses:
            z = mpmath.mpc(g)
            for _ in range(100):
                p, dp = mpmath.polyval(mc, z, derivative=True)
                if dp == 0:
                    break
                step = p / dp
                z -= step
                if abs(step) <= abs(z) * mpmath.mpf(10) ** -35:
                    break
            out.append(complex(z))
    out.sort(key=lambda z: abs(z.imag))
    return [complex(z.real, 0.0) if k < n_real else z for k, z in enumerate(out)]


def _axis_frequencies(poly: sp.Poly) -> list[float]:
    """Real w with Q(i w) = 0, exactly: the real roots of gcd(Re Q(i w), Im Q(i w)) over the rationals."""
    w = sp.Symbol("w", real=True)
    a = list(reversed(poly.all_coeffs()))
    re = sp.Poly(sum((c * (-1) ** (k // 2) * w**k for k, c in enumerate(a) if k % 2 == 0), sp.S.Zero), w, domain="QQ")
    im = sp.Poly(sum((c * (-1) ** (k // 2) * w**k for k, c in enumerate(a) if k % 2 == 1), sp.S.Zero), w, domain="QQ")
    g = re.gcd(im) if not im.is_zero else re
    if g.degree() <= 0:
        return []
    return [z.real for z in _roots(g) if z.imag == 0]
