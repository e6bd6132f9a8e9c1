"""Numeric results over a grid (frequency or time): the data the figures draw.

Plain frozen dataclasses of numpy arrays, importable without SymPy, so that a drawing process needs
nothing but numpy and matplotlib. They are computed in :mod:`derive.core.response`, :mod:`derive.core.impedance`
and :mod:`derive.core.solution` (which re-export them).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Channel", "FrequencyResponse", "ReductionCurve", "GeneralSolution", "StiffnessCurve",
           "SchemeComparison", "RegionMap", "Boundary", "Study", "Scatter", "ShockHistory", "ShockSpectrum",
           "ResponsePSD"]


@dataclass(frozen=True)
class Channel:
    """One unit load: ``kind`` is ``force`` (on mass ``on``) or ``base_acceleration``."""

    kind: str
    on: str | None

    @property
    def label(self) -> str:
        return f"unit force on {self.on}" if self.kind == "force" else "unit base acceleration"

    @property
    def unit(self) -> str:
        return "m/N" if self.kind == "force" else "s^2"


@dataclass(frozen=True)
class FrequencyResponse:
    """Complex responses on a frequency grid; arrays are (channel, coordinate, frequency)."""

    omega: np.ndarray
    names: tuple[str, ...]
    channels: tuple[Channel, ...]
    H: np.ndarray
    transmitted: np.ndarray
    base_motion: np.ndarray  # X_i / X_0 under base motion (displacement transmissibility, complex)

    @property
    def amplitude(self) -> np.ndarray:
        return np.abs(self.H)

    @property
    def phase_deg(self) -> np.ndarray:
        """Unwrapped along frequency."""
        return np.degrees(np.unwrap(np.angle(self.H), axis=-1))

    @property
    def transmissibility(self) -> np.ndarray:
        """|F_T / F| for force channels; for the base channel |F_T / (m_total a)| is not defined: NaN."""
        out = np.abs(self.transmitted).astype(float)
        for k, ch in enumerate(self.channels):
            if ch.kind != "force":
                out[k] = np.nan
        return out


@dataclass(frozen=True)
class ReductionCurve:
    """c(w), b(w), |K*|, loss angle and the criterion bound over a frequency grid (floats)."""

    output: str
    omega: np.ndarray
    c: np.ndarray
    b: np.ndarray
    m: float

    @property
    def modulus(self) -> np.ndarray:
        return np.hypot(self.c, self.omega * self.b)

    @property
    def loss_angle_deg(self) -> np.ndarray:
        return np.degrees(np.arctan2(self.omega * self.b, self.c))

    @property
    def bound(self) -> np.ndarray:
        """2 sqrt(c m), NaN where c <= 0."""
        with np.errstate(invalid="ignore"):
            return np.where(self.c > 0, 2.0 * np.sqrt(np.abs(self.c) * self.m), np.nan)

    @property
    def holds(self) -> np.ndarray:
        return np.nan_to_num(self.b - self.bound, nan=-1.0) > 0


@dataclass(frozen=True)
class GeneralSolution:
    """x(t), v(t) = steady state + homogeneous part, sampled on ``t``; ``modal`` = (root, C_i) per root."""

    variant: str
    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    x_steady: np.ndarray
    v_steady: np.ndarray
    method: str
    modal: tuple[tuple[complex, tuple[complex, ...]], ...] | None


@dataclass(frozen=True)
class StiffnessCurve:
    """A mount's dynamic stiffness |K*| and loss angle over frequency (Hz), with its notches and peaks."""

    output: str
    f_hz: np.ndarray
    modulus: np.ndarray
    loss_deg: np.ndarray
    notches_hz: tuple[float, ...]  # interior minima of |K*|
    peaks_hz: tuple[float, ...]  # interior maxima of |K*|
    loss_peak: tuple[float, float] | None  # (Hz, deg) of the largest loss angle inside the range


@dataclass(frozen=True)
class SchemeComparison:
    """The network against the same mount as the paper's mass-only scheme: |K*| (base fixed) and the output's
    motion transmissibility |X/X0| (base moving), over frequency (Hz)."""

    output: str
    f_hz: np.ndarray
    k_network: np.ndarray
    k_mass_only: np.ndarray
    t_network: np.ndarray
    t_mass_only: np.ndarray


@dataclass(frozen=True)
class RegionMap:
    """Verdicts of a grid of designs in the plane of two parameters (rows: y, columns: x)."""

    x_name: str
    y_name: str
    x: np.ndarray
    y: np.ndarray
    x_log: bool
    y_log: bool
    code: np.ndarray  # 0 unstable, 1 stable, 2 stable and one of (margin, (11)), 3 all three
    ratio: np.ndarray  # b / (2 sqrt(c m)): its level 1 is the boundary of criterion (11)
    peak: np.ndarray  # peak transmissibility
    point: tuple[float, float]  # the file's design
    curves: tuple["Boundary", ...] = ()  # the verdicts' boundaries from their closed forms
    best: tuple[float, float] | None = None  # the optimisation's refined best design, when there is a goal


@dataclass(frozen=True)
class Boundary:
    """One verdict's boundary in the plane of a region map: points along its branches, NaN between them."""

    label: str  # words with $maths$ (derive.core.notation), for the report
    text: str  # the same in plain Unicode, for the figure (the drawing process does not load SymPy)
    key: str  # criterion_11, margin, aperiodic, stable
    x: np.ndarray
    y: np.ndarray


@dataclass(frozen=True)
class Study:
    """A one-parameter grid sweep: margins, the criterion ratio, the peak and every root of Q against it."""

    name: str
    log: bool
    x: np.ndarray
    W_min: np.ndarray
    criterion_ratio: np.ndarray
    peak: np.ndarray
    roots: np.ndarray  # (designs, degree), complex
    point: float  # the file's value


@dataclass(frozen=True)
class Scatter:
    """Metrics of a Monte-Carlo tolerance run, with their values at the nominal design."""

    names: tuple[str, ...]  # metric columns
    values: tuple[np.ndarray, ...]
    nominal: tuple[float, ...]
    limits: tuple[float | None, ...]  # the verdict's threshold on each (None: none)


@dataclass(frozen=True)
class ShockHistory:
    """A transient variant's response in time (pulse, step or record): each shown mass coordinate's
    displacement relative to the base ``x_i - x0`` (m) and absolute acceleration ``x_i''`` (m/s^2), the base
    acceleration (m/s^2; None without base motion) and the force the network puts on the base (N).

    ``items`` are the coordinates shown (0-based, of the frame's coordinates); ``record_t``, ``record_y``
    the measured record as given (a ``signal`` variant; min-max decimated past a few thousand samples) and
    ``record_label`` what it is, with its unit."""

    variant: str
    t: np.ndarray
    items: tuple[int, ...]
    relative: np.ndarray  # (shown, time)
    acceleration: np.ndarray  # (shown, time)
    base_acceleration: np.ndarray | None
    force: np.ndarray
    record_t: np.ndarray | None = None
    record_y: np.ndarray | None = None
    record_label: str = ""


@dataclass(frozen=True)
class ShockSpectrum:
    """The maximax absolute-acceleration shock response spectrum (m/s^2) of the isolated mass's acceleration
    (coordinate ``output``, 0-based) over natural frequencies ``f_hz``, damping ratio ``zeta``; ``base`` the
    same of the base acceleration (None without base motion)."""

    variant: str
    f_hz: np.ndarray
    response: np.ndarray
    base: np.ndarray | None
    zeta: float
    output: int


@dataclass(frozen=True)
class ResponsePSD:
    """A random variant's one-sided response PSDs over ``f_hz`` (Hz): each shown coordinate's absolute
    acceleration ((m/s^2)^2/Hz) and displacement relative to the base (m^2/Hz), the transmitted force (N^2/Hz)
    and the base acceleration's own PSD (None without base motion)."""

    variant: str
    f_hz: np.ndarray
    items: tuple[int, ...]
    acceleration: np.ndarray  # (shown, frequency)
    relative: np.ndarray  # (shown, frequency)
    force: np.ndarray
    base_acceleration: np.ndarray | None
