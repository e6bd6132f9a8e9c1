"""The whole analysis of a model as plain data, and its JSON document (schema ``derive.results/1``).

>>> from derive import analyze, preset
>>> a = analyze(preset())
>>> a.spectrum.classification, a.stability.hurwitz, a.reduction.holds
('asymptotically stable, aperiodic', True, True)
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import sympy as sp

from . import derivation as dv
from . import impedance as imp
from . import response as rsp
from . import solution as sol
from ..errors import ResonanceError
from .formatting import json_number
from .model import BASE_KINDS, Load, Model
from ..progress import NO_PROGRESS, Progress
from .spectrum import Spectrum, spectrum
from .stability import Stability, assess

__all__ = ["Analysis", "analyze", "SCHEMA", "to_json", "frequency_grid", "Harmonic", "harmonics", "base_amplitude"]

SCHEMA = "derive.results/1"


@dataclass(frozen=True)
class Analysis:
    """Every result of one model. Exact numbers are in ``numeric``; the symbolic ``derivation`` is derived on
    first use (numbers never wait for symbols)."""

    model: Model
    numeric: dv.Numeric
    stability: Stability
    spectrum: Spectrum
    steady: dict[str, sol.SteadyState | None]
    resonance: dict[str, str]
    reduction: imp.Reduction

    @cached_property
    def derivation(self) -> dv.Derivation:
        """The symbolic derivation of the model's topology (cached per topology)."""
        return dv.derive(self.model)

    # -- on-demand numeric products (figures, notebooks)
    def frequency_response(self, omega: np.ndarray | None = None) -> rsp.FrequencyResponse:
        w = frequency_grid(self) if omega is None else omega
        return rsp.frequency_response(self.numeric.char, self.numeric.network, self.model.dofs, w)

    def reduction_curve(self, omega: np.ndarray | None = None) -> imp.ReductionCurve:
        w = frequency_grid(self) if omega is None else omega
        return imp.reduction_curve(self.model, self.numeric.network, w)

    def time_grid(self, variant: str) -> np.ndarray:
        return sol.default_time_grid(self.model, self.spectrum.roots, self.steady.get(variant))

    def general_solution(self, variant: str, t: np.ndarray | None = None) -> sol.GeneralSolution:
        ss = self.steady.get(variant)
        if ss is None:
            raise ResonanceError(self.resonance[variant])
        v = next(v for v in self.model.variants if v.name == variant)
        grid = self.time_grid(variant) if t is None else t
        return sol.general_solution(self.model, self.numeric.network, ss, v, grid, self.numeric.char.degree)

    @cached_property
    def load_cases(self) -> dict[str, Any]:
        """The transient variants' peaks (:class:`~derive.core.transient.shocks.TransientResponse`) and the random
        variants' RMS values (:class:`~derive.core.transient.random_vibration.RandomResponse`), by variant name,
        computed on first use; the time histories: :func:`derive.core.transient.shocks.transient_response`."""
        if all(v.case == "harmonic" for v in self.model.variants):
            return {}
        # only here: the transient stage imports scipy.signal and scipy.linalg (~0.9 s), which no harmonic file needs
        from .transient import random_vibration as rnd, shocks

        net, char = self.numeric.network, self.numeric.char
        out: dict[str, Any] = {}
        for v in self.model.variants:
            if v.case == "transient":
                out[v.name] = shocks.transient_response(self.model, net, char.degree, v, histories=False)
            elif v.case == "random":
                out[v.name] = rnd.random_response(self.model, net, char, v)
        return out

    def as_dict(self) -> dict[str, Any]:
        return _document(self)


def analyze(model: Model, progress: Progress = NO_PROGRESS) -> Analysis:
    """Evaluate everything for ``model`` exactly; the symbolic derivation waits until it is asked for.

    ``progress`` names the stages that take long (the CLI passes one that writes to a terminal).
    """
    with progress.stage("characteristic polynomial"):
        num = dv.numeric(model)
    with progress.stage("stability tests"):
        stab = assess(num.char.delta)
    with progress.stage("roots"):
        net = num.network
        K = [[[net.C[i, j], net.B[i, j], net.M[i, j]] for j in range(net.n)] for i in range(net.n)]
        spec = spectrum(num.char.delta, K)
    steady: dict[str, sol.SteadyState | None] = {}
    resonance: dict[str, str] = {}
    with progress.stage("steady states"):
        for v in model.variants:
            if v.case != "harmonic":  # no steady state: Analysis.load_cases has its peaks or RMS values
                steady[v.name] = None
                what = "peaks" if v.case == "transient" else "rms"
                resonance[v.name] = (f"A {v.case} load case: no steady state; its {'RMS values' if what == 'rms' else what} "
                                     f"are in Analysis.load_cases (JSON: variants.{v.name}.{what}) and in the report's "
                                     "section on it")
                continue
            try:
                steady[v.name] = sol.steady_state(model, num.network, num.char, v)
            except ResonanceError as exc:
                steady[v.name] = None
                resonance[v.name] = str(exc)
    with progress.stage("single-mass reduction"):
        red = imp.reduction(model, num.network)
    return Analysis(model, num, stab, spec, steady, resonance, red)


def frequency_grid(a: Analysis) -> np.ndarray:
    """Log grid covering the loads, the impedance frequency and the oscillatory modes (at least 3 decades)."""
    st = a.model.settings
    marks = [float(ld.omega) for v in a.model.variants for ld in v.loads if ld.omega > 0]
    marks += [float(a.model.impedance.omega)]
    marks += [m.natural_frequency for m in a.spectrum.modes if m.root.imag != 0]
    lo = float(st.omega_min) if st.omega_min is not None else min(marks) / 10
    hi = float(st.omega_max) if st.omega_max is not None else max(marks) * 10
    if st.omega_min is None and st.omega_max is None and hi / lo < 1e3:
        mid = math.sqrt(lo * hi)
        lo, hi = mid / math.sqrt(1e3), mid * math.sqrt(1e3)
    return np.logspace(math.log10(lo), math.log10(hi), st.n_omega)


@dataclass(frozen=True)
class Harmonic:
    """One frequency of a variant's steady state in engineering form, every motion ``Re(X e^{i omega t})``.

    ``x`` holds the complex amplitude of each coordinate (m), ``x0`` the base's (m; 0 without base motion),
    ``force`` the force the network puts on the base (N); ``base_only`` says that only base motion acts at
    this frequency, so that ``|x_i / x0|`` is the motion transmissibility.
    """

    omega: float
    symbol: str
    x: tuple[complex, ...]
    x0: complex
    force: complex
    base_only: bool

    def transmissibility(self, i: int) -> float | None:
        """|X_i / X0| under base motion alone, else None."""
        return abs(self.x[i]) / abs(self.x0) if self.base_only else None


def base_amplitude(ld: Load) -> complex:
    """The complex base displacement X0 (m) of one base load, ``x0 = Re(X0 e^{i omega t})``; 0 for a force."""
    return complex(sp.N(_base_amplitude(ld), 17))


def _base_amplitude(ld: Load) -> sp.Expr:
    """:func:`base_amplitude`, exact."""
    if ld.kind not in BASE_KINDS:
        return sp.S.Zero
    g = ld.amplitude * (sp.cos(ld.phase) + sp.I * sp.sin(ld.phase))
    g = g if ld.shape == "cos" else -sp.I * g  # sin(u) = Re(-i e^{iu})
    # x0 is the load itself, or its zero-mean integral once or twice
    return {"base_displacement": g, "base_velocity": g / (sp.I * ld.omega),
            "base_acceleration": -g / ld.omega**2}[ld.kind]


def harmonics(a: Analysis, variant: str) -> list[Harmonic]:
    """The steady state of ``variant`` per load frequency: amplitudes, base motion and transmitted force.

    The force on the base is ``z0 . X - z00 X0`` with ``z0_j = c0_j + i w b0_j - w^2 m0_j`` (see
    :class:`derive.core.derivation.Network`); an empty list when the variant has no steady state.
    """
    ss = a.steady.get(variant)
    if ss is None:
        return []
    m, net = a.model, a.numeric.network
    v = next(v for v in m.variants if v.name == variant)
    c00, b00, m00 = net.base_stiffness
    m0 = net.base_inertance
    out = []
    for w in dict.fromkeys(t.omega for t in ss.terms):
        lds = [ld for ld in v.loads if ld.omega == w]
        x0 = sum((_base_amplitude(ld) for ld in lds), sp.S.Zero)
        terms = {t.coordinate: t for t in ss.terms if t.omega == w}
        x = [terms[c].cos - sp.I * terms[c].sin for c in m.coordinates]
        # exact, then rounded once: at low frequency z0 . X and z00 X0 are nearly equal (the force tends to 0
        # like w^2 while each tends to a constant), so in floats their difference keeps only a few digits
        z0 = [net.c0[j] + sp.I * w * net.b0[j] - w**2 * m0[j] for j in range(net.n)]
        force = sum((z * xj for z, xj in zip(z0, x)), sp.S.Zero) - (c00 + sp.I * w * b00 - w**2 * m00) * x0
        base_only = all(ld.kind in BASE_KINDS for ld in lds) and x0 != 0
        out.append(Harmonic(float(w), terms[m.coordinates[0]].symbol,
                            tuple(complex(sp.N(xj, 17)) for xj in x), complex(sp.N(x0, 17)),
                            complex(sp.N(force, 17)), base_only))
    return out


def _f(x: sp.Expr) -> float | str:
    return json_number(x)


def _document(a: Analysis) -> dict[str, Any]:
    m = a.model
    st = a.stability
    spec = a.spectrum
    variants = {}
    for v in m.variants:
        ss = a.steady[v.name]
        if v.name in a.load_cases:
            variants[v.name] = {"terms": None, "rhs": None, **a.load_cases[v.name].as_dict()}
        elif ss is None:
            variants[v.name] = {"terms": None, "rhs": None, "error": a.resonance[v.name]}
        else:
            terms = [t.as_dict() for t in ss.terms]
            forces = []
            for h in harmonics(a, v.name):
                for i, c in enumerate(m.coordinates):
                    if h.base_only:  # |X/X0| where base motion alone acts at this frequency
                        tr = h.transmissibility(i)
                        entry = next(d for d in terms if d["coordinate"] == c and d["omega"] == h.omega)
                        entry["transmissibility"] = tr
                        entry["transmissibility_db"] = 20 * math.log10(tr) if tr > 0 else None
                forces.append({"omega": h.omega, "hz": h.omega / (2 * math.pi), "symbol": h.symbol,
                               "amplitude": abs(h.force),
                               "phase_deg": math.degrees(math.atan2(h.force.real, -h.force.imag))})
            variants[v.name] = {"terms": terms, "rhs": [t.as_dict() for t in ss.rhs], "transmitted_force": forces}
    return {
        "schema": SCHEMA,
        "model": m.as_dict(),
        "coefficients": {k: _f(v) for k, v in a.numeric.coefficients.items()},
        "matrices": _matrices(a.numeric.network),
        "characteristic": {
            "Delta": [_f(x) for x in a.numeric.char.delta],
            "roots": [[r.real, r.imag] for r in spec.roots],
            "modes": [md.as_dict() for md in spec.modes],
            "classification": spec.classification,
        },
        "stability": {
            "hurwitz": st.hurwitz,
            "lienard_chipart": st.verdict("lienard_chipart"),
            "hurwitz_minors": [_f(x) for x in st.minors],
            "s": [None if x is None else _f(x) for x in st.s],
            "W": [None if x is None else _f(x) for x in st.W],
            "Omega": [None if x is None else _f(x) for x in st.Omega],
            "alpha": [None if x is None else _f(x) for x in st.alpha],
            "aperiodic": spec.all_real and spec.stable,
            "aperiodic_sufficient": st.aperiodic_sufficient,
            "stable": spec.stable,
            "marginal": spec.marginal,
            "criteria": [c.as_dict() for c in st.criteria],
        },
        "variants": variants,
        "impedance": a.reduction.as_dict(),
    }


def _matrices(net: dv.Network) -> dict[str, Any]:
    """M, B, C over every coordinate (masses, then nodes), b0, c0, and m0 for a network that has one."""
    out = {k: [[_f(x) for x in getattr(net, k).row(i)] for i in range(net.n)] for k in ("M", "B", "C")}
    out |= {k: [_f(x) for x in getattr(net, k)] for k in ("b0", "c0")}
    if not net.plain:
        out["m0"] = [_f(x) for x in net.base_inertance]
    return out


def to_json(a: Analysis) -> str:
    """The JSON document: floats with full double precision (``repr``), keys in a fixed order."""
    return json.dumps(_document(a), indent=2, allow_nan=False) + "\n"
