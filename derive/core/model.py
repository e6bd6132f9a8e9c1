"""Parameter files: read once, validate once, and turn into a typed, frozen :class:`Model`.

Every number becomes an exact :class:`sympy.Rational` written the way the file writes it
(``0.08`` is ``2/25``, not the nearest double), so every derived number stays exact until printed.
Nothing from a file is ever evaluated or parsed as an expression: strings stay strings.

>>> m = loads('''
... title = "One mass"
... [masses]
... m = 2.0
... [[elements]]
... name = "k"
... kind = "spring"
... between = ["base", "m"]
... value = 8.0
... ''')
>>> m.mass_names, m.elements[0].value
(('m',), 8)
"""
from __future__ import annotations

import difflib
import json
import math
import re
import tomllib
import unicodedata
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import sympy as sp

from ..errors import ModelError, ParameterError
from .transient.signals import case_of, load_fields
from .sweep_schema import parse_table

__all__ = [
    "Element",
    "Load",
    "Variant",
    "Impedance",
    "Settings",
    "Model",
    "load",
    "loads",
    "with_values",
    "preset",
    "preset_path",
    "PRESETS",
    "MAX_FILE_BYTES",
    "check_title",
    "dumps",
]

MAX_FILE_BYTES = 1_000_000
#: a number written as text (papermill's YAML gives 1.5e4 as a string): a plain decimal, nothing else
_DECIMAL = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
#: The numeric stages are exact and take seconds at this size (benchmarks/bench_scale.py).
MAX_MASSES = 40
#: The report's element table must fit TeX's dimensions (2000 elements: "Dimension too large"); 500 compile.
MAX_ELEMENTS = 500
#: Magnitudes outside this window would overflow or underflow the double-precision stages.
MAX_MAGNITUDE, MIN_MAGNITUDE = 1e15, 1e-15
RESERVED = frozenset({"base", "t", "lambda", "D", "omega"})
#: Unicode categories refused in every text: controls (Cc: newline, U+0085), format characters (Cf: bidi
#: overrides, zero-width, BOM) and line/paragraph separators (Zl, Zp): they restructure or hide text.
_INVISIBLE = frozenset({"Cc", "Cf", "Zl", "Zp"})
#: What every output can typeset (CMU fonts in the PDF, DejaVu in the figures): Latin with its extensions,
#: Greek, Cyrillic, general punctuation, currency and letterlike symbols. Anything else is refused when read.
COVERED = ((0x20, 0x7E), (0xA0, 0x24F), (0x370, 0x3FF), (0x400, 0x4FF), (0x2010, 0x205E), (0x20A0, 0x20BF),
           (0x2100, 0x214F))
ELEMENT_KINDS = ("spring", "damper", "inerter")
#: what each kind's value is in, and which matrix it enters (K(lambda) = lambda^2 M + lambda B + C)
UNITS = {"spring": "N/m", "damper": "N s/m", "inerter": "kg"}
#: standard gravity (m/s^2): accelerations are also given in g
STANDARD_GRAVITY = 9.80665
LOAD_KINDS = ("force", "specific_force", "base_acceleration", "base_displacement", "base_velocity")
#: the loads that move the base, and the unit of each one's amplitude
BASE_KINDS = {"base_acceleration": "m/s^2", "base_displacement": "m", "base_velocity": "m/s"}
FREQUENCY_UNITS = ("rad/s", "Hz")
AMPLITUDE_SCALES = ("linear", "dB")
SHAPES = ("sin", "cos")
PRESETS = ("paper", "hydromount")

_TOP_KEYS = ("title", "masses", "nodes", "elements", "variants", "impedance", "analysis", "sweep")
_ELEMENT_KEYS = ("name", "kind", "between", "value", "ratio")
_ELEMENT_REQUIRED = ("name", "kind", "between", "value")
_VARIANT_KEYS = ("name", "loads", "initial")
_LOAD_KEYS = ("kind", "on", "amplitude", "omega", "hz", "shape", "phase", "phase_deg", "symbol",
              "duration", "file", "psd", "psd_file")  # the last four: transient and random loads (core.signals)
_IMPEDANCE_KEYS = ("output", "omega", "hz")
_ANALYSIS_KEYS = ("t_end", "samples", "omega_min", "omega_max", "hz_min", "hz_max", "n_omega", "frequency_unit",
                  "amplitude_scale")
#: the top-level keys that are not tables: TOML puts one written after a table header inside that table
_TOP_VALUES = ("title", "nodes")


@dataclass(frozen=True)
class Element:
    """A spring (N/m), a viscous damper (N s/m) or an inerter (kg = N s^2/m) between two nodes (``"base"``,
    mass names or massless node names).

    With ``nodes = (a, b)`` it acts on the deformation ``x_b - ratio * x_a`` (``x_base = x0``): a spring
    stores ``value/2 (x_b - r x_a)^2``; a damper and an inerter act on the same combination of velocities
    and accelerations. ``ratio = 1`` is the ordinary element; another ratio is an area-ratio transformer
    (a lever) in series with it.
    """

    name: str
    kind: str
    nodes: tuple[str, str]
    value: sp.Rational
    ratio: sp.Rational = sp.S.One


def hz_to_omega(hz: sp.Rational) -> sp.Rational:
    """``2 pi hz`` as the rational of its nearest double (written as the shortest decimal that round-trips).

    The exact stages (FLINT over the rationals) need a rational frequency and ``2 pi hz`` is not one: the
    analysis is exact for this omega, within 1.2e-16 relative of ``2 pi hz``.

    >>> hz_to_omega(sp.Integer(20))
    3141592653589793/25000000000000
    """
    return sp.Rational(repr(float(2 * sp.pi * hz)))


@dataclass(frozen=True)
class Load:
    """One harmonic load ``amplitude * shape(omega t + phase)``.

    ``kind`` is ``force`` (N on mass ``on``), ``specific_force`` (N/kg, the paper's f_i = F_i/m_i),
    ``base_acceleration`` (x0'' in m/s^2; x0' and x0 follow by integration with zero mean),
    ``base_displacement`` (x0 in m) or ``base_velocity`` (x0' in m/s).
    ``symbol`` names the frequency in symbolic output (the paper's eta, mu, omega). ``hz`` and ``phase_deg``
    are the frequency and the phase as the file gave them, when it gave them so (``omega`` is then
    :func:`hz_to_omega` of ``hz``; ``phase`` is ``pi phase_deg / 180`` exactly).
    """

    kind: str
    on: str | None
    amplitude: sp.Rational
    omega: sp.Rational
    shape: str
    phase: sp.Expr
    symbol: str
    hz: sp.Rational | None = None
    phase_deg: sp.Rational | None = None
    # a transient or random load (shape beyond sin/cos; omega and phase are then 0, symbol ""): the pulse's
    # duration (s), a measured record (core.signals.Record) and its file, a PSD (core.signals.PSD)
    duration: sp.Rational | None = None
    record: Any = None
    file: str | None = None
    psd: Any = None

    def describe(self) -> str:
        """Human-readable one-liner, e.g. ``specific force on m1: 10 sin(15.7 t)``."""
        if case_of(self.shape) != "harmonic":
            where = f" on {self.on}" if self.on else ""
            psd = f"from {self.file}" if self.file else (f"over {self.psd.hz[0]:g} to {self.psd.hz[-1]:g} Hz"
                                                         if self.psd else "")
            what = {"signal": f"the record {self.file}", "random": f"a random load, PSD {psd}",
                    "step": f"a step of {float(self.amplitude):g}"}.get(
                self.shape, f"a {self.shape.replace('_', ' ')} pulse of {float(self.amplitude or 0):g} for "
                            f"{float(self.duration or 0):g} s")
            return f"{self.kind.replace('_', ' ')}{where}: {what}"
        where = f" on {self.on}" if self.on else ""
        ph = f" + {float(self.phase):g}" if self.phase else ""
        if self.phase_deg is not None:
            ph = f" + {float(self.phase_deg):g} deg" if self.phase_deg else ""
        unit = {"base_displacement": " m", "base_velocity": " m/s"}.get(self.kind, "")
        hz = f", {float(self.hz):g} Hz" if self.hz is not None else ""
        return (f"{self.kind.replace('_', ' ')}{where}: {float(self.amplitude):g}{unit} "
                f"{self.shape}({float(self.omega):g} t{ph}){hz}")


@dataclass(frozen=True)
class Variant:
    """A load case: its loads and the initial state (x, x' at t = 0) of the general solution."""

    name: str
    loads: tuple[Load, ...]
    x_init: tuple[sp.Rational, ...]
    v_init: tuple[sp.Rational, ...]

    @property
    def case(self) -> str:
        """What its loads are (never mixed): ``harmonic`` (sin, cos), ``transient`` (pulses, steps, records)
        or ``random`` (PSDs)."""
        return case_of(self.loads[0].shape) if self.loads else "harmonic"


@dataclass(frozen=True)
class Impedance:
    """Single-mass reduction onto mass ``output``, evaluated at ``omega`` (rad/s; ``hz`` when given so)."""

    output: str
    omega: sp.Rational
    hz: sp.Rational | None = None


@dataclass(frozen=True)
class Settings:
    """Grids for the time and frequency plots; ``None`` means chosen from the roots.

    ``frequency_unit`` is the unit of every frequency axis and table of the report (``"rad/s"`` or ``"Hz"``);
    ``amplitude_scale`` draws the amplitude-frequency characteristics ``"linear"`` (log axes) or in ``"dB"``.
    """

    t_end: sp.Rational | None = None
    samples: int = 2001
    omega_min: sp.Rational | None = None
    omega_max: sp.Rational | None = None
    n_omega: int = 801
    frequency_unit: str = "rad/s"
    amplitude_scale: str = "linear"
    hz_min: sp.Rational | None = None  # as the file gave them (then omega_min = hz_to_omega(hz_min))
    hz_max: sp.Rational | None = None


@dataclass(frozen=True)
class Model:
    """A validated lumped network on a moving base with its load cases."""

    title: str
    name: str
    source: str
    masses: tuple[tuple[str, sp.Rational], ...]
    elements: tuple[Element, ...]
    variants: tuple[Variant, ...]
    impedance: Impedance
    settings: Settings = field(default_factory=Settings)
    nodes: tuple[str, ...] = ()
    sweep: str | None = None  # the [sweep] table, checked when read, as JSON text (derive.core.sweep_schema)

    @property
    def mass_names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.masses)

    @property
    def n(self) -> int:
        """The number of masses (the massless nodes are counted by ``len(nodes)``)."""
        return len(self.masses)

    @property
    def dofs(self) -> tuple[str, ...]:
        """Every junction with a coordinate, in matrix order: the masses, then the massless nodes."""
        return self.mass_names + self.nodes

    @property
    def coordinates(self) -> tuple[str, ...]:
        """x1, x2, ...: the displacement of each mass, in the order of ``masses``; then each massless node's,
        under the node's name."""
        return tuple(f"x{i + 1}" for i in range(self.n)) + self.nodes

    @property
    def is_plain(self) -> bool:
        """Masses, springs and dampers only, every ratio 1: the paper's kind of network (per-mass forms apply)."""
        return not self.nodes and all(e.kind != "inerter" and e.ratio == 1 for e in self.elements)

    def topology(self) -> tuple:
        """What the symbolic derivation depends on: names, kinds and connections (and ratios), not values."""
        if self.is_plain:
            return (self.mass_names, tuple((e.name, e.kind, e.nodes) for e in self.elements))
        return (self.mass_names, tuple((e.name, e.kind, e.nodes, e.ratio) for e in self.elements), self.nodes)

    def values(self) -> dict[str, sp.Rational]:
        """Every physical parameter by name (masses and elements)."""
        return {**dict(self.masses), **{e.name: e.value for e in self.elements}}

    def as_dict(self) -> dict[str, Any]:
        """Plain data (floats) for JSON."""
        return {
            "title": self.title,
            "masses": {n: float(v) for n, v in self.masses},
            **({"nodes": list(self.nodes)} if self.nodes else {}),
            "elements": [
                {"name": e.name, "kind": e.kind, "between": list(e.nodes), "value": float(e.value),
                 **({"ratio": float(e.ratio)} if e.ratio != 1 else {})}
                for e in self.elements
            ],
            "variants": [
                {
                    "name": v.name,
                    "loads": [
                        _transient_dict(ld) if case_of(ld.shape) != "harmonic" else
                        {"kind": ld.kind, "on": ld.on, "amplitude": float(ld.amplitude),
                         "omega": float(ld.omega), **({"hz": float(ld.hz)} if ld.hz is not None else {}),
                         "shape": ld.shape, "phase": float(ld.phase),
                         **({"phase_deg": float(ld.phase_deg)} if ld.phase_deg is not None else {}),
                         "symbol": ld.symbol}
                        for ld in v.loads
                    ],
                    "initial": {"x": [float(x) for x in v.x_init], "v": [float(x) for x in v.v_init]},
                }
                for v in self.variants
            ],
            "impedance": {"output": self.impedance.output, "omega": float(self.impedance.omega),
                          **({"hz": float(self.impedance.hz)} if self.impedance.hz is not None else {})},
        }


def with_values(model: Model, overrides: dict[str, Any], *, source: str = "overrides") -> Model:
    """A copy of ``model`` with some masses or element values replaced (validated like a file's).

    >>> m = with_values(preset(), {"c0": 30000.0})
    >>> dict(m.values())["c0"]
    30000
    """
    r = _Reader(source)
    if not isinstance(overrides, dict):
        r.fail("overrides", f"must be a table of name = value (a dict or its JSON text), not {_kind(overrides)}")
    known = dict(model.values())
    for k, v in overrides.items():
        if k not in known:
            near = difflib.get_close_matches(str(k), list(known), n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else f" (known: {', '.join(known)})"
            r.fail(str(k), f"unknown parameter{hint}")
    masses = tuple((n, r.number(overrides[n], n, rule="positive", text_ok=True) if n in overrides else v)
                   for n, v in model.masses)
    elements = tuple(Element(e.name, e.kind, e.nodes, r.number(overrides[e.name], e.name, rule="nonnegative",
                                                               text_ok=True),
                             e.ratio) if e.name in overrides else e for e in model.elements)
    return Model(model.title, model.name, model.source, masses, elements, model.variants, model.impedance,
                 model.settings, model.nodes, model.sweep)


def check_title(title: str) -> str:
    """A title given on the command line, validated by the rules of the file's ``title`` (ParameterError).

    >>> check_title("Гидроопора")
    'Гидроопора'
    """
    return _Reader("--title").text(title, "", limit=200)


def _toml_value(v) -> str:
    if isinstance(v, list):  # a PSD's [[hz, G], ...]
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(float(v))


def dumps(model: Model) -> str:
    """A parameter file of ``model`` (its values as they stand, without its ``[sweep]``): :func:`loads` reads it
    back to the same model.

    >>> loads(dumps(preset()), source="x").values() == preset().values()
    True
    """
    d = model.as_dict()
    lines = [f"title = {_toml_value(d['title'])}"]
    if model.nodes:
        lines.append("nodes = [" + ", ".join(_toml_value(n) for n in model.nodes) + "]")
    lines.append("[masses]")
    lines += [f"{_toml_value(n)} = {_toml_value(v)}" for n, v in d["masses"].items()]
    for e in d["elements"]:
        lines += ["[[elements]]", f"name = {_toml_value(e['name'])}", f"kind = {_toml_value(e['kind'])}",
                  f"between = [{_toml_value(e['between'][0])}, {_toml_value(e['between'][1])}]",
                  f"value = {_toml_value(e['value'])}"]
        if "ratio" in e:
            lines.append(f"ratio = {_toml_value(e['ratio'])}")
    for v in d["variants"]:
        # a load given in hz / phase_deg is written back so (omega and phase follow from them)
        loads = ", ".join("{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in ld.items() if x is not None
                                           and not (k == "phase" and (x == 0 or "phase_deg" in ld))
                                           and not (k == "omega" and "hz" in ld)) + " }" for ld in v["loads"])
        lines += ["[[variants]]", f"name = {_toml_value(v['name'])}", f"loads = [ {loads} ]",
                  "initial = { x = [" + ", ".join(map(_toml_value, v["initial"]["x"])) + "], v = ["
                  + ", ".join(map(_toml_value, v["initial"]["v"])) + "] }"]
    imp = d["impedance"]
    lines += ["[impedance]", f"output = {_toml_value(imp['output'])}",
              f"hz = {_toml_value(imp['hz'])}" if "hz" in imp else f"omega = {_toml_value(imp['omega'])}"]
    st = model.settings
    an = {k: getattr(st, k) for k in ("t_end", "omega_min", "omega_max", "hz_min", "hz_max")
          if getattr(st, k) is not None and not (k == "omega_min" and st.hz_min is not None)
          and not (k == "omega_max" and st.hz_max is not None)}
    if st.frequency_unit != _default_unit(model) or st.amplitude_scale != "linear":
        an |= {"frequency_unit": st.frequency_unit, "amplitude_scale": st.amplitude_scale}
    if an or st.samples != 2001 or st.n_omega != 801:
        lines.append("[analysis]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in an.items()]
        if st.samples != 2001:
            lines.append(f"samples = {st.samples}")
        if st.n_omega != 801:
            lines.append(f"n_omega = {st.n_omega}")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- reading

def preset_path(name: str) -> Path:
    """Path of a packaged preset (``paper``)."""
    if name not in PRESETS:
        raise ParameterError(name, "", f"unknown preset (known: {', '.join(PRESETS)})")
    return Path(str(resources.files("derive.presets").joinpath(f"{name}.toml")))


def preset(name: str = "paper") -> Model:
    """Load a packaged preset; ``preset()`` is the paper's parameter set."""
    return load(preset_path(name), name=name)


def load(path: str | Path, *, name: str | None = None) -> Model:
    """Read and validate a TOML parameter file.

    Raises
    ------
    ParameterError
        With the file, the key and the broken rule in one line.
    """
    p = Path(path)
    src = str(path)
    if not p.exists():
        raise ParameterError(src, "", "file not found")
    if p.is_dir():
        raise ParameterError(src, "", "is a directory, not a parameter file")
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ParameterError(src, "", f"file is {size} bytes; parameter files are limited to 1 MB")
        raw = p.read_bytes()
    except OSError as exc:
        raise ParameterError(src, "", f"cannot be read ({exc.strerror or exc})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ParameterError(src, "", "file is larger than 1 MB")
    if b"\x00" in raw:
        raise ParameterError(src, "", "is a binary file (contains NUL bytes), not a TOML text file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(src, "", f"is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") from None
    return loads(text, source=src, name=name or p.stem)


def loads(text: str, *, source: str = "<string>", name: str = "model") -> Model:
    """Validate TOML text (see :func:`load`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(source, "", f"TOML syntax error: {exc}") from None
    return _Reader(source).model(data, name)


class _Reader:
    """Turns parsed TOML into a Model; every failure names ``source``, the key path and the rule."""

    def __init__(self, source: str):
        self.source = source
        self.units: list[bool] = []  # for each frequency the file gives: in Hz (True) or in rad/s

    def fail(self, key: str, rule: str) -> None:
        raise ParameterError(self.source, key, rule)

    # -- primitives
    def keys(self, table: Any, allowed: tuple[str, ...], where: str) -> None:
        if not isinstance(table, dict):
            self.fail(where, f"must be a table, not {_kind(table)}")
        for k in table:
            if k not in allowed:
                self.misplaced(k, where)
                near = difflib.get_close_matches(k, allowed, n=1)
                hint = f" (did you mean '{near[0]}'?)" if near else f" (allowed: {', '.join(allowed)})"
                self.fail(_join(where, k), f"unknown key{hint}")

    def misplaced(self, key: str, where: str) -> None:
        """A top-level key or an [analysis] key found inside another table: say where it belongs."""
        table = where.split(".")[0].split("[")[0]
        header = f"[[{table}]]" if "[" in where else f"[{table}]"
        if key in _TOP_VALUES and where:
            self.fail(_join(where, key), f"'{key}' is a top-level key: written after the {header} header, TOML puts "
                                         "it inside that table; move it to the top of the file, before any [table]")
        if key in _ANALYSIS_KEYS and table != "analysis":
            self.fail(_join(where, key), f"'{key}' belongs in the [analysis] table (write it after an [analysis] "
                                         "header)")

    def text(self, value: Any, key: str, *, limit: int = 64) -> str:
        if not isinstance(value, str):
            self.fail(key, f"must be a string, not {_kind(value)}")
        if not value.strip():
            self.fail(key, "must not be empty")
        if len(value) > limit:
            self.fail(key, f"must be at most {limit} characters")
        bad = next((ch for ch in value if unicodedata.category(ch) in _INVISIBLE), None)
        if bad is not None:
            self.fail(key, f"must not contain U+{ord(bad):04X} ({unicodedata.name(bad, 'a control character')}): "
                           "control, format (bidirectional, zero-width, BOM) and line-separator characters are refused")
        bad = next((ch for ch in value if not any(lo <= ord(ch) <= hi for lo, hi in COVERED)), None)
        if bad is not None:
            self.fail(key, f"U+{ord(bad):04X} ({unicodedata.name(bad, 'unnamed')}) is not in the report's fonts, "
                           "which cover Latin, Greek and Cyrillic")
        return value

    def number(self, value: Any, key: str, *, rule: str = "any", text_ok: bool = False) -> sp.Rational:
        if isinstance(value, bool):
            self.fail(key, f"must be a number, not a boolean ({str(value).lower()})")
        if isinstance(value, str) and text_ok and _DECIMAL.fullmatch(value.strip()):
            # papermill's YAML reads 1.5e4 as a string: a plain decimal is unambiguous, and exact as written
            exact = sp.Rational(value.strip())
            self.number(float(exact), key, rule=rule)
            return exact
        if isinstance(value, str):
            self.fail(key, f"must be a number, not a string ({value[:30]!r}); write it without quotes"
                      + (" (or as a decimal such as 1.5e4)" if text_ok else ""))
        if not isinstance(value, (int, float)):
            self.fail(key, f"must be a number, not {_kind(value)}")
        if isinstance(value, float) and not math.isfinite(value):
            self.fail(key, f"must be a finite number, not {value}")
        mag = abs(value)
        if mag > MAX_MAGNITUDE or (0 < mag < MIN_MAGNITUDE):
            self.fail(key, f"magnitude {value:g} is outside [1e-15, 1e15] (the numeric stages use doubles)")
        if rule == "positive" and not value > 0:
            self.fail(key, f"must be > 0, got {value:g}")
        if rule == "nonnegative" and value < 0:
            self.fail(key, f"must be >= 0, got {value:g}")
        # repr() is the shortest decimal that round-trips: the digits the file wrote.
        # (float(): a numpy float is a float whose repr is "np.float64(...)")
        return sp.Rational(repr(float(value))) if isinstance(value, float) else sp.Integer(int(value))

    def integer(self, value: Any, key: str, lo: int, hi: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, f"must be an integer, not {_kind(value)}")
        if not lo <= value <= hi:
            self.fail(key, f"must be between {lo} and {hi}, got {value}")
        return value

    def array(self, value: Any, key: str) -> list:
        if not isinstance(value, list):
            self.fail(key, f"must be an array, not {_kind(value)}")
        return value

    # -- sections
    def model(self, data: dict, name: str) -> Model:
        self.keys(data, _TOP_KEYS, "")
        title = self.text(data.get("title", name), "title", limit=200)
        masses = self.masses(data.get("masses"))
        mass_names = [n for n, _ in masses]
        nodes = self.nodes(data.get("nodes", []), mass_names)
        elements = self.elements(data.get("elements", []), mass_names, nodes)
        self.connectivity(mass_names, elements, nodes)
        variants = self.variants(data.get("variants", []), mass_names, {e.name for e in elements}, nodes)
        impedance = self.impedance(data.get("impedance"), mass_names, variants)
        settings = self.settings(data.get("analysis", {}))
        sweep = None
        if "sweep" in data:  # checked now, with the names it may vary; parsed again by derive sweep
            known = {n for n, _ in masses} | {e.name for e in elements}
            if not isinstance(data["sweep"], dict):
                self.fail("sweep", f"must be a table, not {_kind(data['sweep'])}")
            parse_table(data["sweep"], known, source=self.source)
            sweep = json.dumps(data["sweep"], sort_keys=True)
        return Model(title, name, self.source, tuple(masses), tuple(elements), tuple(variants), impedance, settings,
                     tuple(nodes), sweep)

    def nodes(self, items: Any, mass_names: list[str]) -> list[str]:
        items = self.array(items, "nodes")
        if len(items) + len(mass_names) > MAX_MASSES:
            self.fail("nodes", f"{len(mass_names)} masses and {len(items)} nodes; derive handles at most "
                               f"{MAX_MASSES} coordinates")
        out: list[str] = []
        for i, n in enumerate(items):
            key = f"nodes[{i}]"
            self.text(n, key, limit=40)
            if n in RESERVED:
                self.fail(key, f"'{n}' is reserved (reserved names: {', '.join(sorted(RESERVED))})")
            if n in mass_names or n in out:
                self.fail(key, f"duplicate name '{n}' (names of masses, nodes and elements must be unique)")
            out.append(n)
        return out

    def masses(self, table: Any) -> list[tuple[str, sp.Rational]]:
        if table is None:
            self.fail("masses", "missing: give at least one mass, e.g. [masses] m1 = 0.08")
        if not isinstance(table, dict):
            self.fail("masses", f"must be a table of name = kg, not {_kind(table)}")
        if not table:
            self.fail("masses", "is empty: give at least one mass")
        if len(table) > MAX_MASSES:
            self.fail("masses", f"{len(table)} masses; derive handles at most {MAX_MASSES}")
        out = []
        for n, v in table.items():
            key = f"masses.{n}"
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                self.misplaced(n, "masses")
            self.text(n, key, limit=40)
            if n in RESERVED:
                self.fail(key, f"'{n}' is reserved (reserved names: {', '.join(sorted(RESERVED))})")
            out.append((n, self.number(v, key, rule="positive")))
        return out

    def elements(self, items: Any, mass_names: list[str], node_names: list[str]) -> list[Element]:
        items = self.array(items, "elements")
        if len(items) > MAX_ELEMENTS:
            self.fail("elements", f"{len(items)} elements; derive handles at most {MAX_ELEMENTS} (the report's "
                                  "tables must fit a page)")
        nodes = {"base", *mass_names, *node_names}
        seen = set(mass_names) | set(node_names)
        out = []
        for i, it in enumerate(items):
            where = f"elements[{i}]"
            self.keys(it, _ELEMENT_KEYS, where)
            for k in _ELEMENT_REQUIRED:
                if k not in it:
                    self.fail(where, f"missing key '{k}'")
            nm = self.text(it["name"], f"{where}.name", limit=40)
            if nm in RESERVED:
                self.fail(f"{where}.name", f"'{nm}' is reserved (reserved names: {', '.join(sorted(RESERVED))})")
            if nm in seen:
                self.fail(f"{where}.name", f"duplicate name '{nm}' (names of masses, nodes and elements must be unique)")
            seen.add(nm)
            kind = it["kind"]
            if kind not in ELEMENT_KINDS:
                self.fail(f"{where}.kind", f"unknown element kind {kind!r} (allowed: {', '.join(ELEMENT_KINDS)})")
            btw = self.array(it["between"], f"{where}.between")
            if len(btw) != 2 or not all(isinstance(b, str) for b in btw):
                self.fail(f"{where}.between", "must be two node names, e.g. [\"base\", \"m1\"]")
            for j, b in enumerate(btw):
                if b not in nodes:
                    near = difflib.get_close_matches(b, sorted(nodes), n=1)
                    hint = (f" (did you mean '{near[0]}'?)" if near
                            else f" (nodes: {', '.join(['base', *mass_names, *node_names])})")
                    self.fail(f"{where}.between[{j}]", f"unknown node {b!r}{hint}")
            if btw[0] == btw[1]:
                self.fail(f"{where}.between", f"connects {btw[0]!r} to itself")
            val = self.number(it["value"], f"{where}.value", rule="nonnegative")
            ratio = self.number(it["ratio"], f"{where}.ratio", rule="positive") if "ratio" in it else sp.S.One
            out.append(Element(nm, kind, (btw[0], btw[1]), val, ratio))
        return out

    def connectivity(self, mass_names: list[str], elements: list[Element], node_names: list[str] = ()) -> None:
        touched = {n for e in elements for n in e.nodes}
        for i, m in enumerate(mass_names):
            if m not in touched:
                self.fail(f"masses.{m}", "is connected to nothing (add an element between it and a node)")
        for i, m in enumerate(node_names):
            if m not in touched:
                self.fail(f"nodes[{i}]", f"node '{m}' is connected to nothing (add an element between it and "
                                         "another node)")
            kinds = {e.kind for e in elements if m in e.nodes and e.value != 0}
            if kinds <= {"inerter"}:
                self.fail(f"nodes[{i}]", f"massless node '{m}' has nothing but inerters: its motion is not "
                                         "determined (add a spring or a damper to it, or make it a mass)")
        reach, frontier = {"base"}, ["base"]
        while frontier:
            a = frontier.pop()
            for e in elements:
                if a in e.nodes:
                    b = e.nodes[1] if e.nodes[0] == a else e.nodes[0]
                    if b not in reach:
                        reach.add(b)
                        frontier.append(b)
        lost = [m for m in [*mass_names, *node_names] if m not in reach]
        if lost:
            raise ModelError(
                f"{self.source}: elements: no path from {', '.join(lost)} to the base: "
                "the network has a rigid-body mode (connect it to the base)"
            )

    def variants(self, items: Any, mass_names: list[str], element_names: set[str], node_names: list[str] = ()
                 ) -> list[Variant]:
        items = self.array(items, "variants")
        out, names = [], set()
        symbols: dict[str, sp.Rational] = {}
        auto: dict[sp.Rational, str] = {}
        for i, it in enumerate(items):
            where = f"variants[{i}]"
            self.keys(it, _VARIANT_KEYS, where)
            vname = self.text(it.get("name", f"{i + 1}"), f"{where}.name", limit=40)
            if vname in names:
                self.fail(f"{where}.name", f"duplicate variant name '{vname}'")
            names.add(vname)
            loads = []
            for j, ld in enumerate(self.array(it.get("loads", []), f"{where}.loads")):
                loads.append(self.load(ld, f"{where}.loads[{j}]", mass_names, element_names, symbols, auto,
                                       node_names))
            cases = sorted({case_of(ld.shape) for ld in loads})
            if len(cases) > 1:
                self.fail(f"{where}.loads", f"mixes {' and '.join(cases)} loads: a variant's loads are all "
                                            "harmonic (sin, cos), all transient (pulses, step, signal) or all "
                                            "random; make one variant of each")
            x0, v0 = self.initial(it.get("initial", {}), f"{where}.initial", len(mass_names), len(node_names))
            out.append(Variant(vname, tuple(loads), x0, v0))
        return out

    def load(self, ld: Any, where: str, mass_names: list[str], element_names: set[str],
             symbols: dict[str, sp.Rational], auto: dict[sp.Rational, str], node_names=()) -> Load:
        self.keys(ld, _LOAD_KEYS, where)
        for k in ("kind", "amplitude") if ld.get("shape") not in ("signal", "random") else ("kind",):
            if k not in ld:
                self.fail(where, f"missing key '{k}'")
        kind = ld["kind"]
        if kind not in LOAD_KINDS:
            self.fail(f"{where}.kind", f"unknown load kind {kind!r} (allowed: {', '.join(LOAD_KINDS)})")
        on = ld.get("on")
        if kind in BASE_KINDS:
            if on is not None:
                self.fail(f"{where}.on", f"a {kind} acts on the base: leave 'on' out")
        else:
            if on is None:
                self.fail(where, f"missing key 'on' (the mass a {kind} acts on)")
            if on in node_names and kind == "specific_force":
                self.fail(f"{where}.on", f"'{on}' is a massless node: a specific force (N/kg) needs a mass; "
                                         "use kind = \"force\"")
            if on not in mass_names and on not in node_names:
                near = difflib.get_close_matches(str(on), [*mass_names, *node_names], n=1)
                hint = f" (did you mean '{near[0]}'?)" if near else f" (masses: {', '.join(mass_names)})"
                self.fail(f"{where}.on", f"unknown mass {on!r}{hint}")
        if ld.get("shape", "sin") not in SHAPES:  # pulses, steps, records, PSDs: derive.core.transient.signals
            f = load_fields(ld, where, ld["shape"], self.source, self.number)
            return Load(kind, on, f.get("amplitude", sp.S.One), sp.S.Zero, ld["shape"], sp.S.Zero, "",
                        duration=f.get("duration"), record=f.get("record"), file=f.get("file"),
                        psd=f.get("psd"))
        for k in ("duration", "file", "psd", "psd_file"):
            if k in ld:
                self.fail(f"{where}.{k}", "is for transient and random loads (shape half_sine, "
                                          "haversine, rectangular, triangular, step, signal or random), not a "
                                          "harmonic one")
        amp = self.number(ld["amplitude"], f"{where}.amplitude")
        om, hz = self.frequency(ld, where, "omega", "hz")
        shape = ld.get("shape", "sin")
        if shape not in SHAPES:
            self.fail(f"{where}.shape", f"unknown shape {shape!r} (allowed: sin, cos)")
        if "phase" in ld and "phase_deg" in ld:
            self.fail(where, "give at most one of 'phase' (rad) or 'phase_deg' (degrees), not both")
        deg = self.number(ld["phase_deg"], f"{where}.phase_deg") if "phase_deg" in ld else None
        # degrees stay exact: pi/6 for 30 (its sine and cosine are algebraic numbers)
        phase = self.number(ld.get("phase", 0.0), f"{where}.phase") if deg is None else sp.pi * deg / 180
        if "symbol" in ld:
            sym = self.text(ld["symbol"], f"{where}.symbol", limit=20)
            if sym in RESERVED - {"omega"} or sym in mass_names or sym in element_names:
                self.fail(f"{where}.symbol", f"'{sym}' is already a mass, element or reserved name")
        else:
            sym = auto.setdefault(om, f"omega_{len(auto) + 1}")
        if symbols.setdefault(sym, om) != om:
            self.fail(f"{where}.symbol", f"'{sym}' already names the frequency {float(symbols[sym]):g} rad/s")
        return Load(kind, on, amp, om, shape, phase, sym, hz, deg)

    def frequency(self, tab: dict, where: str, key: str, key_hz: str) -> tuple[sp.Rational, sp.Rational | None]:
        """(omega, hz as given or None) from exactly one of ``key`` (rad/s) or ``key_hz`` (Hz)."""
        if (key in tab) == (key_hz in tab):
            self.fail(where, f"give exactly one of '{key}' (rad/s) or '{key_hz}' (Hz)"
                             + (", not both" if key in tab else ""))
        self.units.append(key_hz in tab)
        if key in tab:
            return self.number(tab[key], _join(where, key), rule="positive"), None
        hz = self.number(tab[key_hz], _join(where, key_hz), rule="positive")
        om = hz_to_omega(hz)
        if om > MAX_MAGNITUDE:
            self.fail(_join(where, key_hz), f"2 pi {key_hz} = {float(om):g} rad/s is outside [1e-15, 1e15]")
        return om, hz

    def initial(self, tab: Any, where: str, n: int, p: int = 0) -> tuple[tuple, tuple]:
        """x(0), v(0): one value per mass, then optionally one per massless node (nodes left out start at 0;
        a value for a node that is not a state of the network must be the one the network imposes)."""
        self.keys(tab, ("x", "v"), where)
        out = []
        for k in ("x", "v"):
            vals = self.array(tab.get(k, [0.0] * n), f"{where}.{k}")
            if not n <= len(vals) <= n + p:
                self.fail(f"{where}.{k}", f"must list {n} values, one per mass" if not p else
                          f"must list {n} to {n + p} values: one per mass, then one per node in the order of "
                          "'nodes' (nodes left out start at 0)")
            out.append(tuple(self.number(v, f"{where}.{k}[{j}]") for j, v in enumerate(vals)))
        return out[0], out[1]

    def impedance(self, tab: Any, mass_names: list[str], variants: list[Variant]) -> Impedance:
        tab = {} if tab is None else tab
        self.keys(tab, _IMPEDANCE_KEYS, "impedance")
        out = tab.get("output", mass_names[-1])
        if out not in mass_names:
            near = difflib.get_close_matches(str(out), mass_names, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else f" (masses: {', '.join(mass_names)})"
            self.fail("impedance.output", f"unknown mass {out!r}{hint}")
        if "omega" in tab or "hz" in tab:
            om, hz = self.frequency(tab, "impedance", "omega", "hz")
        else:  # the fastest load frequency (as it was given), else 1 Hz
            fastest = max((ld for v in variants for ld in v.loads if ld.shape in SHAPES),
                          key=lambda ld: ld.omega, default=None)
            om, hz = (fastest.omega, fastest.hz) if fastest else (sp.Rational(6283, 1000), None)
        return Impedance(out, om, hz)

    def settings(self, tab: Any) -> Settings:
        self.keys(tab, _ANALYSIS_KEYS, "analysis")
        kw: dict[str, Any] = {}
        if "t_end" in tab:
            kw["t_end"] = self.number(tab["t_end"], "analysis.t_end", rule="positive")
        for end in ("min", "max"):
            if f"omega_{end}" in tab or f"hz_{end}" in tab:
                kw[f"omega_{end}"], kw[f"hz_{end}"] = self.frequency(tab, "analysis", f"omega_{end}", f"hz_{end}")
        if "samples" in tab:
            kw["samples"] = self.integer(tab["samples"], "analysis.samples", 11, 200_001)
        if "n_omega" in tab:
            kw["n_omega"] = self.integer(tab["n_omega"], "analysis.n_omega", 11, 200_001)
        if "omega_min" in kw and "omega_max" in kw and kw["omega_min"] >= kw["omega_max"]:
            lo, hi = ("hz_min" if "hz_min" in tab else "omega_min"), ("hz_max" if "hz_max" in tab else "omega_max")
            self.fail(f"analysis.{hi}", f"must be greater than analysis.{lo}")
        for k, allowed in (("frequency_unit", FREQUENCY_UNITS), ("amplitude_scale", AMPLITUDE_SCALES)):
            if k in tab:
                if tab[k] not in allowed:
                    self.fail(f"analysis.{k}", f"must be {' or '.join(repr(x) for x in allowed)}, not "
                                               f"{tab[k]!r}" if isinstance(tab[k], str) else
                              f"must be {' or '.join(repr(x) for x in allowed)}, not {_kind(tab[k])}")
                kw[k] = tab[k]
        if "frequency_unit" not in kw:  # the unit the file writes its frequencies in, when it uses one
            kw["frequency_unit"] = "Hz" if self.units and all(self.units) else "rad/s"
        return Settings(**kw)


def _default_unit(model: Model) -> str:
    """Hz when every frequency the file gives is in Hz (``hz``, ``hz_min``, ``hz_max``), else rad/s."""
    st = model.settings
    given = [ld.hz is not None for v in model.variants for ld in v.loads] + [model.impedance.hz is not None]
    given += [h is not None for w, h in ((st.omega_min, st.hz_min), (st.omega_max, st.hz_max)) if w is not None]
    return "Hz" if all(given) else "rad/s"


def _transient_dict(ld: Load) -> dict[str, Any]:
    """A transient or random load as the file gives it (the keys of derive.core.transient.signals)."""
    out: dict[str, Any] = {"kind": ld.kind, "on": ld.on, "shape": ld.shape}
    if ld.shape == "random":
        return out | ({"psd_file": ld.file} if ld.file else {"psd": ld.psd.as_list()})
    if ld.shape == "signal":
        return out | {"file": ld.file}
    out["amplitude"] = float(ld.amplitude)
    return out | ({"duration": float(ld.duration)} if ld.duration else {})


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _kind(v: Any) -> str:
    return {bool: "a boolean", str: "a string", int: "an integer", float: "a number", list: "an array",
            dict: "a table"}.get(type(v), type(v).__name__)
