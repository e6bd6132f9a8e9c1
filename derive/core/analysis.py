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
from .model import Model
from ..progress import NO_PROGRESS, Progress
from .spectrum import Spectrum, spectrum
from .stability import Stability, assess

__all__ = ["Analysis", "analyze", "SCHEMA", "to_json", "frequency_grid"]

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
    marks = [float(ld.omega) for v in a.model.variants for ld in v.loads] + [float(a.model.impedance.omega)]
    marks += [m.natural_frequency for m in a.spectrum.modes if m.root.imag != 0]
    lo = float(st.omega_min) if st.omega_min is not None else min(marks) / 10
    hi = float(st.omega_max) if st.omega_max is not None else max(marks) * 10
    if st.omega_min is None and st.omega_max is None and hi / lo < 1e3:
        mid = math.sqrt(lo * hi)
        lo, hi = mid / math.sqrt(1e3), mid * math.sqrt(1e3)
    return np.logspace(math.log10(lo), math.log10(hi), st.n_omega)


def _f(x: sp.Expr) -> float | str:
    return json_number(x)


def _document(a: Analysis) -> dict[str, Any]:
    m = a.model
    st = a.stability
    spec = a.spectrum
    variants = {}
    for v in m.variants:
        ss = a.steady[v.name]
        if ss is None:
            variants[v.name] = {"terms": None, "rhs": None, "error": a.resonance[v.name]}
        else:
            variants[v.name] = {"terms": [t.as_dict() for t in ss.terms], "rhs": [t.as_dict() for t in ss.rhs]}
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
