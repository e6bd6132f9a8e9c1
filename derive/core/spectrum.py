"""Roots of Q(lambda) with exact multiplicities, and what they mean: natural frequencies, damping, time constants.

Q is factored exactly over the integers (FLINT); each irreducible factor's roots are isolated with certified
error bounds (arb balls, 30 digits and more), so the stiff spread of the paper's roots (0.076 .. 312514) costs
no accuracy, a real root is certified real, a zero root is exactly zero, and a root on the imaginary axis
(decided exactly: gcd(Re Q(i w), Im Q(i w))) has a real part of exactly zero. The precision is raised until the
sign of every other root's real part is certified. Marginal stability of a repeated root on the axis is decided
from the network: the root is semisimple (bounded free motion) when its geometric multiplicity, N minus the
rank of K(lambda_0) over the factor's number field, equals its multiplicity.

>>> sp_ = spectrum([2, 3, 1])          # lambda^2 + 3 lambda + 2 = (lambda + 1)(lambda + 2)
>>> [m.root for m in sp_.modes], sp_.classification
([(-2+0j), (-1+0j)], 'asymptotically stable, aperiodic')
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import flint
import sympy as sp

from .exact import FLINT_CONTEXT, integer_poly, rank_mod

__all__ = ["Mode", "Spectrum", "spectrum"]

_DIGITS = 30
_MAX_DIGITS = 4000


@dataclass(frozen=True)
class Mode:
    """One root (complex pairs appear as two modes) and its physical reading."""

    root: complex
    multiplicity: int
    geometric: int | None = None  #: for a root on the imaginary axis: N - rank K(root), when known

    @property
    def semisimple(self) -> bool:
        """Jordan chains of length one (free motion bounded); unknown geometric multiplicity: only if simple."""
        return self.multiplicity == 1 or self.geometric == self.multiplicity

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
            "root": [self.root.real, self.root.imag], "multiplicity": self.multiplicity,
            "geometric_multiplicity": self.geometric, "kind": self.kind,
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
            m.semisimple for m in self.modes if m.root.real == 0)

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


def spectrum(a: Sequence[sp.Expr], K: Sequence | None = None) -> Spectrum:
    """Roots of sum a_k lambda^k with exact multiplicities (``a`` exact rationals, lowest power first).

    ``K[i][j]`` (optional) lists the coefficients of K(lambda)_ij, lowest first: with it the geometric
    multiplicity of every repeated root on the imaginary axis is found, which decides marginal stability.
    """
    a = [sp.Rational(x) for x in a]
    zeros = next(k for k, x in enumerate(a) if x != 0)
    _, factors = integer_poly(a[zeros:]).factor()
    if zeros:
        factors = [(flint.fmpz_poly([0, 1]), zeros)] + list(factors)
    modes: list[Mode] = []
    for p, mult in factors:
        if p.degree() <= 0:
            continue
        geo = None
        for z, on_axis in _factor_roots(p):
            if on_axis and mult > 1 and K is not None:
                if geo is None:
                    geo = len(K) - rank_mod(K, p)
                modes.append(Mode(z, mult, geo))
            else:
                modes.append(Mode(z, mult))
    modes.sort(key=lambda m: (m.root.real, m.root.imag))
    return Spectrum(tuple(modes))


def _axis_count(p: flint.fmpz_poly) -> int:
    """How many roots of p lie on the imaginary axis, exactly: real roots of gcd(Re p(i w), Im p(i w))."""
    c = [int(x) for x in p.coeffs()]
    if c and c[0] == 0:
        return 1 if p.degree() == 1 else 0  # p = lambda (irreducible factors only)
    re = flint.fmpz_poly([x * (-1) ** (k // 2) if k % 2 == 0 else 0 for k, x in enumerate(c)])
    im = flint.fmpz_poly([x * (-1) ** (k // 2) if k % 2 == 1 else 0 for k, x in enumerate(c)])
    g = re.gcd(im) if not im.is_zero() else re
    if g.degree() <= 0:
        return 0
    return sum(1 for r, _ in g.complex_roots() if _is_real(r))  # real w: one root i w each


def _is_real(r: flint.acb) -> bool:
    """FLINT isolates an integer polynomial's real roots with an exactly zero imaginary part: certified real."""
    return r.imag.is_exact() and r.imag == 0


def _factor_roots(p: flint.fmpz_poly) -> list[tuple[complex, bool]]:
    """The roots of an irreducible integer polynomial, each with whether it lies exactly on the imaginary axis.

    Certified balls (arb/acb) at 30 digits, then at twice the digits while the sign of a real part that is not
    zero is still unknown: a weakly coupled mode can have Re ~ 1e-31 |root|.
    """
    if p.degree() == 1 and int(p.coeffs()[0]) == 0:
        return [(0j, True)]
    on_axis = _axis_count(p)
    digits = _DIGITS
    with FLINT_CONTEXT:
        old = flint.ctx.dps
        try:
            while True:
                flint.ctx.dps = digits
                found = [r for r, _ in p.complex_roots()]
                unknown = [k for k, r in enumerate(found) if not _is_real(r) and 0 in r.real]
                if len(unknown) == on_axis or digits >= _MAX_DIGITS:
                    break
                digits *= 2
        finally:
            flint.ctx.dps = old
    axis = set(sorted(unknown, key=lambda k: abs(float(found[k].real.mid())))[:on_axis])
    out = []
    for k, r in enumerate(found):
        if _is_real(r):
            out.append((complex(float(r.real.mid()), 0.0), False))
        elif k in axis:
            out.append((complex(0.0, float(r.imag.mid())), True))
        else:
            out.append((complex(float(r.real.mid()), float(r.imag.mid())), False))
    return out
