"""Random vibration: RMS responses to one-sided load spectra, by accurate integration of |H|^2 G.

A load's PSD ``[[hz, G], ...]`` (unit^2/Hz) is log-log interpolated between its points and zero outside them.
Every response's variance is ``sum over loads of integral |H(2 pi f)|^2 G(f) df``, the loads uncorrelated. The
integral runs segment by segment of each PSD, in log frequency, with every lightly damped resonance inside a
segment made a breakpoint (its half-power band too), by Gauss-Legendre panels bisected until two levels agree
to ``1e-11`` of the total: the integrand is smooth on each panel, so the panels converge geometrically.

>>> from derive import preset
>>> from derive.core import derivation as dv
>>> m = preset()
>>> num = dv.numeric(m)
>>> r = respond(m, num.network, num.char, [("base_acceleration", None, PSD.of([[1, 0.01], [100, 0.01]]))])
>>> round(r.rms[1].acceleration, 4)
0.3732
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..derivation import Characteristic, Network
from ...errors import ModelError
from ..model import Model, Variant
from ..response import frequency_response
from .signals import PSD, psd_from

__all__ = ["PSD", "RMS", "RandomResponse", "respond", "random_response", "response_psd", "psd_from", "TOLERANCE"]

TOLERANCE = 1e-11
_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)


@dataclass(frozen=True)
class RMS:
    """RMS values of one mass coordinate: absolute displacement, displacement relative to the base, absolute
    acceleration."""

    coordinate: str
    displacement: float
    relative_displacement: float
    acceleration: float

    def as_dict(self) -> dict[str, Any]:
        return {"coordinate": self.coordinate, "displacement": self.displacement,
                "relative_displacement": self.relative_displacement, "acceleration": self.acceleration}


@dataclass(frozen=True)
class RandomResponse:
    """RMS responses of a random variant (``force_rms``: the force the network puts on the base)."""

    variant: str
    rms: tuple[RMS, ...]
    force_rms: float

    def as_dict(self) -> dict[str, Any]:
        """The JSON keys of ``variants.<name>`` (schema derive.results/1)."""
        return {"rms": [r.as_dict() for r in self.rms], "transmitted_force": {"rms": self.force_rms}}


def _transfer(model: Model, net: Network, char: Characteristic, kind: str, on: str | None,
              f: np.ndarray) -> np.ndarray:
    """(3 n + 1, len(f)) complex responses per unit load: x_i, x_i - x0, x_i'' of each mass, the base force."""
    w = 2 * math.pi * f
    fr = frequency_response(char, net, model.dofs, w)
    n = model.n
    iw = 1j * w
    if kind in ("force", "specific_force"):
        j = model.dofs.index(on)
        scale = 1.0 if kind == "force" else float(net.mass(j))
        X, F, X0 = fr.H[j, :n] * scale, fr.transmitted[j] * scale, np.zeros_like(iw)
    else:  # per unit base acceleration, then per unit of the load's own quantity
        per = {"base_acceleration": np.ones_like(iw), "base_velocity": iw, "base_displacement": iw * iw}[kind]
        X, F = fr.H[-1, :n] * per, fr.transmitted[-1] * per
        X0 = per / (iw * iw)
    return np.vstack([X, X - X0, X * (iw * iw), F[None]])


def _breaks(lo: float, hi: float, roots: np.ndarray) -> np.ndarray:
    """A segment's breakpoints: its ends, each resonance inside and the edges of its half-power bands."""
    pts = [lo, hi]
    for z in roots:
        if z.imag <= 0:
            continue
        fn = abs(z) / (2 * math.pi)
        zeta = max(-z.real / abs(z), 1e-12)
        for m in (0.0, 1.0, 3.0, 10.0, 30.0):
            for sgn in (-1.0, 1.0):
                p = fn * (1 + sgn * m * zeta)
                if lo < p < hi:
                    pts.append(p)
    return np.unique(pts)


def respond(model: Model, net: Network, char: Characteristic, loads: Sequence[tuple[str, str | None, PSD]],
            *, name: str = "", tol: float = TOLERANCE) -> RandomResponse:
    """RMS responses to uncorrelated random ``loads`` ``(kind, on, psd)`` (see the module)."""
    roots = np.roots([float(c) for c in reversed(char.delta)])
    for z in roots:  # a resonance without damping inside a band: |H|^2 is not integrable there
        f = abs(z.imag) / (2 * math.pi)
        if z.imag and abs(z.real) <= 1e-12 * abs(z) and any(psd.hz[0] <= f <= psd.hz[-1] for _, _, psd in loads):
            raise ModelError(f"variant {name}: the undamped mode at {f:.6g} Hz lies inside a load's PSD band: its "
                             "RMS response is infinite (add damping, or end the band below it)")
    n = model.n
    var = np.zeros(3 * n + 1)
    for kind, on, psd in loads:
        lo = []
        for a, b in zip(psd.hz[:-1], psd.hz[1:]):
            br = np.log(_breaks(a, b, roots))
            lo.append(np.column_stack([br[:-1], br[1:]]))
        todo = np.vstack(lo)
        total = np.zeros(3 * n + 1)
        est = None
        for _ in range(60):
            if not todo.size:
                break
            coarse, fine = _panels(model, net, char, kind, on, psd, todo)
            if est is None:
                est = np.maximum(fine.sum(axis=0), 1e-300)
            ok = np.all(np.abs(fine - coarse) <= tol * est / 8, axis=1)
            total += fine[ok].sum(axis=0)
            bad = todo[~ok]
            mid = 0.5 * (bad[:, 0] + bad[:, 1])
            todo = np.vstack([np.column_stack([bad[:, 0], mid]), np.column_stack([mid, bad[:, 1]])])
        else:
            total += fine[~ok].sum(axis=0)  # pragma: no cover - 60 bisections: accept the finest
        var += total
    sd = np.sqrt(var)
    rms = tuple(RMS(model.coordinates[i], float(sd[i]), float(sd[n + i]), float(sd[2 * n + i])) for i in range(n))
    return RandomResponse(name, rms, float(sd[-1]))


def _panels(model, net, char, kind, on, psd, todo) -> tuple[np.ndarray, np.ndarray]:
    """Each log-frequency panel's integral by one 16-point Gauss rule and by two (its halves)."""
    a, b = todo[:, :1], todo[:, 1:]
    m = 0.5 * (a + b)
    h = 0.5 * (b - a)
    nodes = np.hstack([m + h * _GL_X, 0.5 * (a + m) + 0.5 * h * _GL_X, 0.5 * (m + b) + 0.5 * h * _GL_X])
    f = np.exp(nodes.ravel())
    H = _transfer(model, net, char, kind, on, f)
    y = (np.abs(H) ** 2) * (psd(f) * f)[None]  # df = f d(ln f)
    y = y.reshape(H.shape[0], todo.shape[0], 3, _GL_X.size)
    coarse = np.einsum("opk,k->po", y[:, :, 0], _GL_W) * h
    fine = (np.einsum("opk,k->po", y[:, :, 1], _GL_W) + np.einsum("opk,k->po", y[:, :, 2], _GL_W)) * (0.5 * h)
    return coarse, fine


def response_psd(model: Model, net: Network, char: Characteristic, loads: Sequence[tuple[str, str | None, PSD]],
                 hz: np.ndarray) -> np.ndarray:
    """One-sided PSDs of the responses at frequencies ``hz``: (3 n + 1, len(hz)), the rows x_i (m^2/Hz),
    x_i - x0, x_i'' ((m/s^2)^2/Hz) of each mass and the transmitted force (N^2/Hz), the loads uncorrelated."""
    hz = np.asarray(hz, dtype=float)
    out = np.zeros((3 * model.n + 1, hz.size))
    for kind, on, psd in loads:
        out += np.abs(_transfer(model, net, char, kind, on, hz)) ** 2 * psd(hz)[None]
    return out


def random_response(model: Model, net: Network, char: Characteristic, variant: Variant) -> RandomResponse:
    """:func:`respond` for a variant of the file (its loads' ``psd``)."""
    loads = [(ld.kind, ld.on, ld.psd if isinstance(ld.psd, PSD) else PSD.of(ld.psd)) for ld in variant.loads]
    return respond(model, net, char, loads, name=variant.name)
