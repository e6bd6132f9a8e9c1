"""The load-case metrics of a sweep: a transient or random variant's response of the isolated mass, per design.

``[sweep] variant = "pothole"`` (or ``--variant pothole``) names one variant of the file; the metrics refer to
the impedance output (``[impedance] output``, the isolated mass), coordinate ``x_o``:

- ``peak_relative_displacement``: max |x_o - x0| over [0, t_end] (m) -- a transient variant (pulse, step, signal);
- ``peak_acceleration``: max |x_o''| over [0, t_end] (m/s^2) -- a transient variant;
- ``rms_acceleration``: the RMS of x_o'' (m/s^2) -- a random variant (PSD).

Each design is the single-design analysis's own computation (:attr:`derive.core.analysis.Analysis.load_cases`):
its exact network (:func:`derive.core.derivation.numeric`), then the exact matrix-exponential stepping of
:mod:`derive.core.transient.shocks` or the |H|^2 G integration of :mod:`derive.core.transient.random_vibration`,
on the design's own time window (``[analysis] t_end``, else five slowest decay times). A design that is not
asymptotically stable (the sweep's ``stable``) has no bounded response: NaN, and the report counts them; so is
a design the core refuses (a rigid-body mode, an undamped mode in a PSD's band). Per design this is a matrix
exponential problem (tens of ms), not a closed form: a run with these metrics is bounded
(:data:`MAX_DESIGNS`), chunked finely (:data:`CHUNK`), and runs each chunk's loop with one BLAS thread per
thread (scipy's OpenBLAS threads stall small products on a busy machine: 20 ms for a 6 x 6 ``expm``).

The stage imports scipy (``derive.core.transient``, about 0.9 s): only a run with these metrics loads it.
"""
from __future__ import annotations

import contextlib
import ctypes
import glob
import math
import os

import numpy as np

from ..core import derivation as dv
from ..core.analysis import analyze
from ..core.model import Model, with_values
from ..core.sweep_schema import LOAD_CASE_METRICS
from ..errors import DeriveError, ParameterError

__all__ = ["LOAD_CASE_METRICS", "MAX_DESIGNS", "CHUNK", "RATE", "variant_case", "check_metrics", "wanted",
           "evaluate", "exact", "check", "LoadCaseMismatch", "run_columns", "check_goal",
           "metrics_at"]

#: designs a run with load-case metrics may have without a scheduler (about 17 minutes at :data:`RATE`)
MAX_DESIGNS = 10_000
#: designs per chunk (part file) of such a run: seconds each, so a stop or a resume loses little
CHUNK = 100
#: designs per second a run of a transient variant is quoted at by the size refusal (benchmarks/
#: bench_sweep_transient.py, the paper's network, two busy shared cores: a half-sine 29 /s on one thread and a
#: whole 100-design run 15 /s; a flat PSD 104 /s and 44 /s): a cautious round figure
RATE = 10.0


class LoadCaseMismatch(DeriveError):
    """A design's load-case metric disagrees with its single-design analysis: a bug, never a result."""

    exit_code = 70


def variant_case(model: Model, name: str, source: str, key: str) -> str:
    """The kind (``transient`` or ``random``) of the variant ``name`` of ``model``; a one-line ParameterError
    when there is none of that name or it is harmonic."""
    cases = {v.name: v.case for v in model.variants}
    if name not in cases:
        raise ParameterError(source, key, f"no variant named {name!r} (variants: {', '.join(cases) or 'none'})")
    if cases[name] == "harmonic":
        raise ParameterError(source, key, f"variant {name!r} is harmonic: the load-case metrics need a transient "
                                          "variant (pulse, step, signal: peak_relative_displacement, "
                                          "peak_acceleration) or a random one (psd: rms_acceleration)")
    return cases[name]


def check_metrics(names, case: str | None, variant: str | None, source: str) -> None:
    """Every load-case metric among ``names`` (a goal's, a constraint's, a column asked for) fits the variant's
    kind ``case``; else one line: which variant it needs."""
    for n in names:
        need = LOAD_CASE_METRICS.get(n)
        if need is None:
            continue
        if variant is None:
            raise ParameterError(source, "", f"{n} needs a {need} variant: give --variant NAME or [sweep] "
                                             "variant = \"NAME\"")
        if case != need:
            raise ParameterError(source, "", f"{n} needs a {need} variant; {variant!r} is {case}")


def wanted(spec, case: str | None) -> tuple[str, ...]:
    """The load-case metric columns a run of ``spec`` writes (its variant's kind ``case``; none without one)."""
    if spec.variant is None or case is None:
        return ()
    return tuple(n for n, need in LOAD_CASE_METRICS.items() if need == case and spec.keeps(n))


def run_columns(spec, model: Model) -> tuple[str, ...]:
    """:func:`wanted` for a run of ``spec`` over ``model`` (its variant checked already)."""
    if spec.variant is None:
        return ()
    return wanted(spec, {v.name: v.case for v in model.variants}.get(spec.variant))


def _variant(model: Model, name: str):
    return next(v for v in model.variants if v.name == name)


def _output(model: Model) -> int:
    return model.dofs.index(model.impedance.output)


def _one(model: Model, variant: str, vals: dict[str, float], names: tuple[str, ...]) -> dict[str, float]:
    """The metrics ``names`` of one design (the core's computation; NaN where it refuses the design)."""
    from ..core.transient import random_vibration as rnd, shocks  # scipy: only for these metrics

    nan = {n: math.nan for n in names}
    try:
        m = with_values(model, vals, source="sweep")
        num = dv.numeric(m)
        v = _variant(m, variant)
        o = _output(m)
        if v.case == "transient":
            p = shocks.transient_response(m, num.network, num.char.degree, v, histories=False).peaks[o]
            got = {"peak_relative_displacement": p.relative_displacement, "peak_acceleration": p.acceleration}
        else:
            got = {"rms_acceleration": rnd.random_response(m, num.network, num.char, v).rms[o].acceleration}
    except (DeriveError, np.linalg.LinAlgError, ValueError, ZeroDivisionError, OverflowError):
        return nan
    return {n: float(got[n]) if math.isfinite(got[n]) else math.nan for n in names}


def evaluate(model: Model, variant: str, params: dict[str, np.ndarray], stable: np.ndarray,
             names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The columns ``names`` for the designs ``params`` (name -> values, the rest at the file's values); NaN
    where ``stable`` is False (no bounded response)."""
    size = len(stable)
    out = {n: np.full(size, np.nan) for n in names}
    if not names:
        return out
    arrays = {k: np.broadcast_to(np.asarray(v, dtype=float), (size,)) for k, v in params.items()}
    with one_blas_thread():
        for k in np.nonzero(np.asarray(stable, dtype=bool))[0]:
            got = _one(model, variant, {n: float(a[k]) for n, a in arrays.items()}, names)
            for n in names:
                out[n][k] = got[n]
    return out


def exact(model: Model, variant: str, vals: dict[str, float]) -> dict[str, float]:
    """Every load-case metric of the variant's kind for one design, from ``derive.analyze`` of it."""
    a = analyze(with_values(model, vals, source="sweep"))
    r = a.load_cases[variant]
    o = _output(model)
    if _variant(model, variant).case == "transient":
        p = r.peaks[o]
        return {"peak_relative_displacement": p.relative_displacement, "peak_acceleration": p.acceleration}
    return {"rms_acceleration": r.rms[o].acceleration}


def check(model: Model, variant: str, params: dict[str, np.ndarray], metrics: dict[str, np.ndarray], picks,
          names: tuple[str, ...], rel: float = 1e-9) -> None:
    """The load-case metrics of the designs at ``picks`` against ``derive.analyze`` of the same values (its
    ``load_cases``); raise on any disagreement beyond ``rel``. A design the sweep left NaN must be unstable."""
    for k in picks:
        vals = {n: float(np.asarray(a, dtype=float).reshape(-1)[k if np.size(a) > 1 else 0])
                for n, a in params.items()}
        if not bool(metrics["stable"][k]):
            if not all(np.isnan(metrics[n][k]) for n in names):
                raise LoadCaseMismatch(f"sweep: design {vals} is unstable but has load-case metrics (a bug)")
            continue
        ref = exact(model, variant, vals)
        for n in names:
            got = float(metrics[n][k])
            if not (got == ref[n] or abs(got - ref[n]) <= rel * abs(ref[n])):
                raise LoadCaseMismatch(f"sweep: design {vals} disagrees with its single-design analysis on {n}: "
                                       f"{got!r} against {ref[n]!r} (a bug: please report it)")


def _blas_libraries() -> list:
    """The OpenBLAS libraries numpy and scipy load (their wheels' own), for their per-thread thread count."""
    import scipy

    libs = []
    for pkg in (np, scipy):
        for path in glob.glob(os.path.join(os.path.dirname(pkg.__file__) + ".libs", "*openblas*")):
            with contextlib.suppress(OSError):
                lib = ctypes.CDLL(path)
                if hasattr(lib, "openblas_set_num_threads_local"):
                    lib.openblas_set_num_threads_local.restype = ctypes.c_int
                    lib.openblas_set_num_threads_local.argtypes = [ctypes.c_int]
                    libs.append(lib)
    return libs


_LIBS: list | None = None


@contextlib.contextmanager
def one_blas_thread():
    """This thread's BLAS calls on one thread for the block (OpenBLAS >= 0.3.27's thread-local setting; where
    the libraries lack it, nothing changes). The matrices of a design are tiny: threads only wait."""
    global _LIBS
    if _LIBS is None:
        try:
            _LIBS = _blas_libraries()
        except Exception:  # noqa: BLE001 - an unusual install: run with BLAS as it is
            _LIBS = []
    before = [lib.openblas_set_num_threads_local(1) for lib in _LIBS]
    try:
        yield
    finally:
        for lib, n in zip(_LIBS, before):
            lib.openblas_set_num_threads_local(max(1, n))


def check_goal(model: Model, spec, goal) -> None:
    """A goal's metric and constraints fit the sweep's variant (one line naming the option otherwise)."""
    if goal is None:
        return
    case = {v.name: v.case for v in model.variants}.get(spec.variant) if spec.variant is not None else None
    check_metrics([goal.metric], case, spec.variant, "--minimize" if goal.sense == "min" else "--maximize")
    check_metrics([c[0] for c in goal.constraints], case, spec.variant, "--subject-to")


def metrics_at(cp, spec, vals: dict[str, float], needed=None) -> dict[str, np.ndarray]:
    """Every metric of one design (the varied values ``vals``): the compiled ones and, where the run has them
    (and ``needed`` names one, or always when None), the load-case ones; arrays of one value, and ``design``."""
    params = {k: np.array([float(v)]) for k, v in vals.items()}
    cols = cp.evaluate(params)
    names = run_columns(spec, cp.model)
    if names and (needed is None or any(n in names for n in needed)):
        cols.update(evaluate(cp.model, spec.variant, params, cols["stable"], names))
    cols["design"] = np.array([0])
    return cols
