"""The report's content, built once: sections of typed blocks (paragraphs, displays, tables, figures, lists,
code), every text a notation string (:mod:`derive.core.notation`) and every formula LaTeX holding the
Latexer's name placeholders. The Markdown and LaTeX templates only lay the blocks out, so both formats have
the same sections, sentences and numbers in the same order.

What is said is chosen from what the network is: the paper's per-mass forms (1)-(2) for a plain network of
masses, springs and dampers, its 2x2-determinant forms only for the plain two-mass network, the force form
and the order of Q for networks with inerters, massless nodes or levers; mathematics too wide for a line is
broken by :mod:`derive.outputs.mathbreak`, and a formula that cannot be broken (a single term wider than the
page, or more terms than a reader can use) is not printed: the text says how long it is and where it is.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from .. import __version__
from ..core.analysis import Analysis, harmonics
from ..core.derivation import (assemble, coefficient_key, coefficients, paper_determinant_forms, symbols_of,
                               term_counts)
from ..core.formatting import Latexer, num_tex
from ..core.impedance import reduction_symbolic
from ..core.model import UNITS, preset_path
from ..core.mounts import has_base_inerters, scheme_comparison, stiffness_curve
from ..core.names import coordinate_sub
from ..core.notation import quote
from ..core.solution import steady_state
from ..core.verdicts import conclusions, peaks
from ..audit.paper import report_data
from ..sweep.report import report_section
from . import load_cases
from .blocks import Code, Display, Figure, Heading, Items, Para, Section, Table
from .figures import MANY, figure_names, shown_channels, shown_coordinates
from .formulas import (MATRIX_BUDGET, SIG, TERM_BUDGET, coefficient_sub, deriv, in_maths, inline_ratio, key_sub,
                       matrix_rows, num_terms, operator_terms, pack, printable, sym_terms)
from .mathbreak import break_sum, fits
from .render import one_line

__all__ = ["Para", "Display", "Table", "Figure", "Items", "Heading", "Code", "Section", "Report", "build",
           "TERM_BUDGET", "MATRIX_BUDGET"]

#: What the paper's equation numbers refer to (said once, in the model section of a plain network).
PAPER_NOTE = ("The method and the equation numbers quoted below, (1) to (11), are those of the paper \u201cNonnatural "
              "vibrations of hydraulic shock-absorbers\u201d, which analyses a two-mass network of this kind by hand; "
              "derive carries its steps out exactly, for any number of masses.")

UNIT_TEX = {"N/m": r"\mathrm{N/m}", "N s/m": r"\mathrm{N\,s/m}", "kg": r"\mathrm{kg}", "rad/s": r"\mathrm{rad/s}",
            "Hz": r"\mathrm{Hz}", "s": r"\mathrm{s}", "m/N": r"\mathrm{m/N}", "m/(m/s^2)": r"\mathrm{m/(m/s^2)}",
            "m s^2/m": r"\mathrm{m\,s^2/m}", "deg": r"^{\circ}"}


# --------------------------------------------------------------------------- the report (its blocks: .blocks)

@dataclass(frozen=True)
class Report:
    """The whole report as data: title, source, the sections; ``latexer`` finishes names per format."""

    title: str
    source: str
    version: str
    subject: str
    sections: tuple[Section, ...]
    latexer: Latexer = field(repr=False, compare=False)


# --------------------------------------------------------------------------- maths helpers

def _num(x, digits: int = 6) -> str:
    return r"\text{--}" if x is None else num_tex(x, digits)


def _numcell(x, digits: int = 6) -> str:
    return "--" if x is None else in_maths(num_tex(x, digits))


def _unit(u: str) -> str:
    return UNIT_TEX.get(u, r"\mathrm{" + u.replace(" ", r"\,") + "}")


def _fixed(x: float, decimals: int) -> str:
    """``x`` to a fixed number of decimals (degrees to 0.1, decibels to 0.01), as the maths prints numbers."""
    return num_tex(round(float(x), decimals) + 0.0, 12)  # + 0.0: no "-0"


def _phase_deg(z: complex) -> float:
    """The phase (deg) of ``Re(z e^{i w t}) = |z| sin(w t + phase)``."""
    return float(np.degrees(np.arctan2(z.real, -z.imag)))


# --------------------------------------------------------------------------- the builder

@dataclass(frozen=True)
class _Light:
    """What the report needs of the derivation when Q is too long to print: the matrices and the per-mass
    coefficients in the symbols (no determinant, no adjugate)."""

    network: Any
    coefficients: Any


class _Builder:
    """Collects the sections; figures are numbered as they are placed."""

    def __init__(self, a: Analysis, title: str | None):
        self.a, self.m, self.num = a, a.model, a.numeric
        m = self.m
        self.L = Latexer.for_model(m)
        self.names = figure_names(a)  # the figure files the drawing makes, parts included
        self.title = title or m.title
        self.figures = 0
        self.network = not m.is_plain
        self.hz = m.settings.frequency_unit == "Hz"  # every frequency of the report in Hz, else in rad/s
        self.funit = "Hz" if self.hz else "rad/s"
        self.coord: dict[str, str] = {}
        for i, (nm, _) in enumerate(m.masses):
            sub = coordinate_sub(nm, i + 1)
            self.coord[m.coordinates[i]] = f"x_{{{sub if sub is not None else self.L.name(nm)}}}"
        for nd in m.nodes:
            sub = coordinate_sub(nd, None)
            self.coord[nd] = f"x_{{{sub if sub is not None else self.L.name(nd)}}}"

    def fig(self, name: str, caption: str) -> Figure:
        self.figures += 1
        return Figure(name, caption, self.figures)

    def figset(self, of: str, caption: str) -> list[Figure]:
        """A figure that the drawing splits into parts (many channels or coordinates): one captioned figure
        per part, each caption saying which part it is."""
        parts = [(n, d) for n, d in self.names if n == of or re.fullmatch(re.escape(of) + r"_\d+", n)]
        if len(parts) <= 1:
            return [self.fig(of, caption)]
        return [self.fig(n, caption.rstrip(".") + f"; {quote(d.split(', ', 1)[1] if ', ' in d else d)}.")
                for n, d in parts]

    def refs(self, count: int = 1, skip: int = 0) -> str:
        """"Figure n" or "Figures n-m" for the ``count`` figures placed after the next ``skip`` ones."""
        first = self.figures + skip + 1
        return f"Figure {first}" if count == 1 else f"Figures {first}-{first + count - 1}"

    def count(self, of: str) -> int:
        return max(1, sum(1 for n, _ in self.names if n == of or re.fullmatch(re.escape(of) + r"_\d+", n)))

    def channel(self, p: dict) -> str:
        """A load channel of the frequency responses in words with its junction's symbol."""
        on = p.get("on")
        if on is None:
            return quote(p["channel"])
        sym = self.L.mass(on) if on in self.m.mass_names else self.cx(on)
        return f"unit force on ${sym}$"

    def cx(self, c: str, k: int = 0) -> str:
        return deriv(self.coord[c], k)

    # ------------------------------------------------------------------ derivation needed
    def prepare(self) -> None:
        m = self.m
        if self.network:
            counts = term_counts(m) if len(m.dofs) <= MATRIX_BUDGET else None
        else:
            counts = term_counts(m)
        self.counts = counts
        self.kappa = sp.S.One  # the common denominator of the Delta_k (networks), set by the determinants
        self.full = counts is not None and sum(counts) <= TERM_BUDGET
        if self.full:
            self.d = self.a.derivation
        elif len(m.dofs) <= MATRIX_BUDGET or not self.network:
            net = assemble(m, symbols_of(m))
            self.d = _Light(net, coefficients(net) if not self.network else {})
        else:
            self.d = None

    # ------------------------------------------------------------------ 1. model
    def model_section(self) -> Section:
        m, L = self.m, self.L
        n = m.n
        masses = f"{n} mass{'es' if n > 1 else ''}"
        blocks: list[Any] = []
        if self.network:
            extra = ""
            if m.nodes:
                k = len(m.nodes)
                extra = (f" and {k} massless node{'s' if k > 1 else ''} ("
                         + ", ".join(in_maths(self.cx(x)) for x in m.nodes) + ")")
            kinds = sorted({e.kind for e in m.elements})
            what = ", ".join({"spring": "springs", "damper": "viscous dampers", "inerter": "inerters"}[k] for k in kinds)
            text = (f"{masses}{extra} on a moving base (displacement $x_0$), connected by {what}"
                    + (" (an inerter's force is its value times the relative acceleration)" if "inerter" in kinds else ""))
            if any(e.ratio != 1 for e in m.elements):
                text += ("; an element between $a$ and $b$ with ratio $r$ acts on $x_b - r\\,x_a$ (an area-ratio "
                         "transformer, or lever, in series with it)")
            blocks.append(Para(text + f". {self.refs()} shows the network."))
        else:
            blocks.append(Para(f"{masses} on a moving base (displacement $x_0$), connected by springs and viscous "
                               f"dampers. {self.refs()} shows the network."))
        blocks.append(Para(PAPER_NOTE))
        blocks.append(self.fig("schematic", "The network: masses as boxes" + (", massless nodes as white boxes"
                               if m.nodes else "") + ", the base at the bottom, each element between the two "
                               "junctions it joins."))
        blocks.append(Table(("mass", "name", "coordinate", "value (kg)"),
                            tuple((in_maths(L.mass(nm)), quote(nm), in_maths(self.cx(m.coordinates[i])), _numcell(v))
                                  for i, (nm, v) in enumerate(m.masses)), "lllr"))
        ratio = any(e.ratio != 1 for e in m.elements)
        head = ("element", "name", "kind", "between") + (("ratio",) if ratio else ()) + ("value", "unit")
        rows = []
        for e in m.elements:
            r = ((in_maths(num_tex(e.ratio)) if e.ratio != 1 else "1"),) if ratio else ()
            rows.append((in_maths(L.name(e.name)), quote(e.name), e.kind, f"{quote(e.nodes[0])} -- {quote(e.nodes[1])}")
                        + r + (_numcell(e.value), in_maths(_unit(UNITS[e.kind]))))
        blocks.append(Table(head, tuple(rows), "llll" + ("r" if ratio else "") + "rl"))
        starts = []
        for v in m.variants:
            if any(v.x_init) or any(v.v_init):
                xs = ", ".join(f"{self.cx(c)}(0) = {num_tex(x)}" for c, x in zip(m.coordinates, v.x_init) if x)
                vs = ", ".join(f"{deriv(self.coord[c], 1)}(0) = {num_tex(x)}" for c, x in zip(m.coordinates, v.v_init)
                               if x)
                starts.append(f"variant {quote(v.name)}: " + "; ".join(f"${t}$" for t in (xs, vs) if t))
        blocks.append(Para("The general solution of each variant starts from rest." if not starts else
                           "The general solution of each variant starts from rest, except " + "; ".join(starts)
                           + " (m, m/s; every other coordinate and velocity zero)."))
        return Section("Model", tuple(blocks))

    # ------------------------------------------------------------------ 2. equations of motion
    def motion_section(self) -> Section:
        m, L, num, d = self.m, self.L, self.num, self.d
        n = m.n
        blocks: list[Any] = []
        if self.network:
            inerters = any(e.kind == "inerter" for e in m.elements)
            why = ", ".join(w for w, has in (("inerters", inerters), ("massless nodes", bool(m.nodes)),
                                             ("levers (ratios)", any(e.ratio != 1 for e in m.elements))) if has)
            blocks.append(Para("Force form over the masses' coordinates" + (" and then the nodes'" if m.nodes else "")
                               + ": $M\\ddot{x} + B\\dot{x} + Cx = m_0\\ddot{x}_0 + b_0\\dot{x}_0 + c_0 x_0 + F$; $M$ "
                               "holds the masses" + (" and the inerters" if inerters else "")
                               + (" (a massless node's row has only inerters, or nothing)" if m.nodes else "")
                               + f". With {why} there is no per-mass form (the paper's (1)-(2)): the equations are "
                               "used as they stand."))
            keys = ("M", "B", "C", "m0", "b0", "c0")
        else:
            blocks.append(Para("Force form: $M\\ddot{x} + B\\dot{x} + Cx = b_0\\dot{x}_0 + c_0 x_0 + F$."))
            keys = ("M", "B", "C", "b0", "c0")
        if d is not None and len(m.dofs) <= MATRIX_BUDGET:
            mats: list[tuple[list[str], float | None]] = []
            missing = []
            for k in keys:
                M = d.network.base_inertance if k == "m0" else getattr(d.network, k)
                name = {"m0": "m_0", "b0": "b_0", "c0": "c_0"}.get(k, k)
                tex = matrix_rows(L, name, sp.Matrix(M))
                if tex is None:
                    missing.append(k)
                else:
                    mats.append(tex)
            if mats:
                blocks.append(Display(tuple(pack(mats))))
            if missing:
                blocks.append(Para("Not printed, an entry being wider than the page: " + ", ".join(f"${k}$" for k in missing)
                                   + " (exact in the API: `derive.analyze(derive.load(FILE)).derivation.network`)."))
        else:
            blocks.append(Para(f"The ${len(m.dofs)} \\times {len(m.dofs)}$ matrices are printed up to {MATRIX_BUDGET} "
                               "coordinates; their numbers are `matrices` in `results.json`, in the symbols "
                               "`derive.analyze(derive.load(FILE)).derivation.network`."))
        if self.network:
            return Section("Equations of motion", tuple(blocks))
        # the paper's per-mass form (plain networks only)
        blocks.append(Para("Divided by the masses, in the paper's form (1)-(2), with $f_i = F_i/m_i$:"))
        coords = m.coordinates
        eom, eom_num = [], []
        for i in range(n):
            terms = [rf"b_{{{coefficient_sub(i + 1, 0, n)}}} \dot{{x}}_{{0}}", rf"+ c_{{{coefficient_sub(i + 1, 0, n)}}} x_{{0}}"]
            nterms = []
            for p, dk in (("b", 1), ("c", 0)):
                for j in range(n):
                    sgn = "-" if i == j else "+"
                    if d.coefficients[coefficient_key(p, i + 1, j + 1, n)] != 0:
                        terms.append(rf"{sgn} {p}_{{{coefficient_sub(i + 1, j + 1, n)}}} {self.cx(coords[j], dk)}")
                    val = num.coefficients[coefficient_key(p, i + 1, j + 1, n)] * (-1 if i == j else 1)
                    if val != 0:
                        nterms.append(rf"{'-' if val < 0 else '+'} {num_tex(abs(val), SIG)}\, {self.cx(coords[j], dk)}")
                base = num.coefficients[coefficient_key(p, i + 1, 0, n)]
                if base != 0:
                    x0 = r"\dot{x}_{0}" if p == "b" else "x_{0}"
                    nterms.append(rf"+ {num_tex(base, SIG)}\, {x0}")
            terms.append(f"+ f_{{{i + 1}}}")
            nterms.append(f"+ f_{{{i + 1}}}")  # f_i: the specific force on mass i
            if nterms[0].startswith("+ "):
                nterms[0] = nterms[0][2:]
            eom += break_sum(self.cx(coords[i], 2), terms)
            eom_num += break_sum(self.cx(coords[i], 2), nterms)
        blocks.append(Display(tuple(eom)))
        rows = []  # b_ij beside c_ij: half the length
        for ij in dict.fromkeys(k[1:] for k in d.coefficients):  # the keys' subscripts, b's and c's alike
            cells: tuple[str, ...] = ()
            for p in ("b", "c"):
                v = d.coefficients.get(p + ij)
                if v is None or (v == 0 and n > 2):
                    cells += ("", "", "")
                else:
                    cells += (in_maths(f"{p}_{{{key_sub(ij)}}}"), inline_ratio(L, v),
                              _numcell(num.coefficients[p + ij], 7))
            if any(cells):
                rows.append(cells)
        blocks.append(Table(("", "formula", "value (1/s)", "", "formula", "value (1/s$^2$)"), tuple(rows),
                            "lprlpr", (0, 4.2, 0, 0, 4.2, 0)))
        if n > 2:
            blocks.append(Para("Coefficients not listed are zero (no element joins the two masses)."))
        blocks.append(Para("With the numbers (the paper's (6)):"))
        blocks.append(Display(tuple(eom_num)))
        return Section("Equations of motion", tuple(blocks))

    # ------------------------------------------------------------------ 3. determinants
    def determinant_section(self) -> Section:
        m, L, num = self.m, self.L, self.num
        deg = num.char.degree
        blocks: list[Any] = []
        general = " + ".join([rf"\lambda^{{{deg}}}"] + [rf"\Delta_{{{k}}} \lambda^{{{k}}}" if k > 1 else
                                                        (r"\Delta_{1} \lambda" if k == 1 else r"\Delta_{0}")
                                                        for k in range(deg - 1, -1, -1)])
        nd = len(m.dofs)
        if self.network:
            order = ""
            if deg < 2 * nd:
                order = (f" (below $2 \\times {nd}$: " + ("a massless node adds one state with a damper, none with "
                                                          "springs only" if m.nodes else "the mass matrix is singular")
                         + ")")
            blocks.append(Para("With $K(\\lambda) = \\lambda^2 M + \\lambda B + C$ the characteristic polynomial is "
                               f"$Q(\\lambda) = \\det K(\\lambda)/\\kappa = {general}$, $\\kappa$ the leading "
                               f"coefficient of $\\det K$: the system has order {deg} for {nd} coordinates{order}."))
        else:
            blocks.append(Para("With $Z(\\lambda) = \\lambda^2 I + \\lambda \\tilde{B} + \\tilde{C}$ the "
                               f"characteristic polynomial is $Q(\\lambda) = \\det Z(\\lambda) = {general}$ (the "
                               "paper's (5))."))
        counts = self.counts
        delta_rows: list[str] = []
        kappa = sp.S.One
        if self.full:
            fr = [sp.fraction(sp.together(self.d.char.delta[k])) for k in range(deg + 1)]
            dens = {sp.expand(den) for num_, den in fr if num_ != 0}
            if len(dens) == 1:  # one common denominator: print it once, and each numerator as a sum
                kappa = dens.pop()
            if kappa != 1:
                delta_rows += break_sum(r"\kappa", sym_terms(L, kappa))
            for k in range(deg + 1):
                expr = sp.expand(fr[k][0] * kappa / fr[k][1]) if kappa != 1 else sp.expand(self.d.char.delta[k])
                terms = sym_terms(L, expr)
                if not printable(terms):
                    delta_rows = []
                    break
                delta_rows += break_sum(rf"\kappa\,\Delta_{{{k}}}" if kappa != 1 else rf"\Delta_{{{k}}}", terms)
        self.kappa = kappa
        if delta_rows:
            blocks.append(Para("In the physical symbols" + (", with $\\kappa$ the leading coefficient of "
                                                           "$\\det K$:" if kappa != 1 else ":")))
            blocks.append(Display(tuple(delta_rows)))
        elif counts is not None:
            blocks.append(Para(f"In the physical symbols $Q$ has {sum(counts)} terms in all, too long to print (the "
                               "table gives each $\\Delta_k$'s count" + ("" if self.network else "; every term is one "
                               "spanning tree of the network, a product of masses, springs and dampers") + "). They "
                               "are exact in the API: `derive.analyze(derive.load(FILE)).derivation.char.delta[k]`, "
                               "and `.adj[i][j]` for the decoupled equations."))
        else:
            blocks.append(Para(f"Its coefficients in the symbols are not derived by the report for more than "
                               f"{MATRIX_BUDGET} coordinates (exact in the API: "
                               "`derive.analyze(derive.load(FILE)).derivation.char.delta[k]`)."))
        if m.is_plain and m.n == 2:  # the paper's own network kind: its forms apply
            forms = paper_determinant_forms()
            rows = [rf"\Delta_{{{k}}} &= " + " + ".join(sp.latex(M, mat_delim="", mat_str="vmatrix") for M in mats)
                    for k, mats in sorted(forms.items(), reverse=True)]
            blocks.append(Para("As the paper writes them, sums of $2\\times2$ determinants of the coefficients:"))
            blocks.append(Display(tuple(rows)))
        head = ("$k$",) + (("terms in the symbols",) if counts is not None else ()) + ("$\\Delta_k$",)
        rows = tuple((str(k),) + ((str(counts[k]),) if counts is not None else ()) + (_numcell(num.char.delta[k], 10),)
                     for k in range(deg + 1))
        blocks.append(Table(head, rows, "r" + ("r" if counts is not None else "") + "r"))
        # the characteristic equation with the numbers
        terms = []
        for k in range(deg, -1, -1):
            c = num.char.delta[k]
            if c == 0:
                continue
            lam = "" if k == 0 else (r"\lambda" if k == 1 else rf"\lambda^{{{k}}}")
            mag = num_tex(abs(c), SIG)
            body = lam if (c == 1 or c == -1) and lam else (mag + (r"\, " + lam if lam else ""))
            terms.append(("- " if c < 0 else "+ ") + body)
        terms[0] = terms[0][2:] if terms[0].startswith("+ ") else terms[0]
        blocks.append(Para("The characteristic equation with the numbers:"))
        blocks.append(Display(tuple(break_sum(r"Q(\lambda)", terms)[:-1] + [break_sum(r"Q(\lambda)", terms)[-1] + " = 0"])))
        blocks += self.decoupled()
        return Section("Determinants and the decoupled equations", tuple(blocks))

    def decoupled(self) -> list[Any]:
        m, L = self.m, self.L
        nd = len(m.dofs)
        deg = self.num.char.degree
        blocks: list[Any] = []
        D = sp.Symbol("D")
        if self.network:
            intro = (f"Every coordinate obeys its own decoupled equation of order {deg}, "
                     "$Q(D)\\,x_i = \\sum_j \\operatorname{adj} K(D)_{ij}\\, F_j/\\kappa$, with the forces "
                     "$F_j = f_j + m_{0j}\\ddot{x}_0 + b_{0j}\\dot{x}_0 + c_{0j} x_0$ on each coordinate")
            g = "F"
        else:
            intro = (f"Every coordinate obeys its own decoupled equation of order {deg} (the paper's (3)-(4)), "
                     "$Q(D)\\,x_i = \\sum_j \\operatorname{adj} Z(D)_{ij}\\, g_j$, with $g_i = f_i + b_{i0} \\dot{x}_0 "
                     "+ c_{i0} x_0$ (the load and the base's pull on mass $i$ per unit mass)")
            g = "g"
        rows: list[str] = []
        if self.full:
            for i in range(nd):
                rhs = []
                for j in range(nd):
                    op = sp.expand(sp.cancel(self.d.char.adj_entry(i, j, D) * self.kappa))
                    if op == 0:
                        continue
                    rhs += operator_terms(L, op, D, f"{g}_{{{j + 1}}}")
                if rhs and rhs[0].startswith("+ "):
                    rhs[0] = rhs[0][2:]
                if not printable(rhs):
                    rows = []
                    break
                lhs = (r"\kappa\, " if self.kappa != 1 else "") + rf"Q(D)\, {self.cx(m.coordinates[i])}"
                rows += break_sum(lhs, rhs)
        if rows:
            blocks.append(Para(intro + ":"))
            blocks.append(Display(tuple(rows), small=True))
        else:
            blocks.append(Para(intro + "; the operators are as long as $Q$ and are not printed (exact in the API: "
                               "`.derivation.char.adj`)."))
        # per variant, with the numbers and the load frequencies as symbols (the paper's (7), (9))
        if self.full and not self.network:
            for v in m.variants:
                if self.a.steady.get(v.name) is None:
                    continue
                sym = steady_state(m, self.num.network, self.num.char, v, symbolic_frequency=True)
                vrows: list[str] = []
                for c in m.coordinates:
                    terms = []
                    for t in (t for t in sym.rhs if t.coordinate == c):
                        w = L.name(t.symbol)
                        for coef, fn in ((t.sin, r"\sin"), (t.cos, r"\cos")):
                            if coef == 0:
                                continue
                            for s in num_terms(L, coef, SIG):
                                terms.append(rf"{s} {fn}({w} t)")
                    terms = [t if t.startswith(("-", "+")) or k == 0 else "+ " + t for k, t in enumerate(terms)]
                    if not printable(terms):
                        vrows = []
                        break
                    vrows += break_sum(rf"Q(D)\, {self.cx(c)}", terms or ["0"])
                if vrows:
                    blocks.append(Para(f"Variant {quote(v.name)} ({'; '.join(self.load(ld) for ld in v.loads)}), "
                                       "the load frequencies kept as symbols (the paper's (7), (9)), $Q(D)$ as in "
                                       "the characteristic equation above:"))
                    blocks.append(Display(tuple(vrows), small=True))
        return blocks

    # ------------------------------------------------------------------ 4. stability
    def stability_section(self) -> Section:
        a = self.a
        blocks: list[Any] = [Para(f"Roots of $Q(\\lambda)$: {quote(a.spectrum.classification)}.")]
        rows = []
        for md in a.spectrum.modes:
            r = md.root
            z = num_tex(r.real, 10)
            if r.imag:
                z += rf" {'+' if r.imag > 0 else '-'} {num_tex(abs(r.imag), 10)}\,i"
            fn = None if md.natural_frequency is None else self.freq(md.natural_frequency)
            rows.append((in_maths(z), md.kind, str(md.multiplicity), _numcell(fn, 4 if self.hz else 6),
                         _numcell(md.damping_ratio, 4), _numcell(md.time_constant)))
        blocks.append(Table(("root", "kind", "mult.", "$f_n$ (Hz)" if self.hz else "$\\omega_n$ (rad/s)", "$\\zeta$",
                             "$\\tau$ (s)"), tuple(rows), "llrrrr", small=True))
        blocks.append(Para("With $Q(\\lambda) = a_n \\lambda^n + \\ldots + a_0$ the tests below use the paper's indices "
                           "$s_i = a_{i-1}/a_{i+1}$, $W_i = s_{i+1}/s_i$, $\\alpha_i = 1/W_i$ and "
                           "$\\Omega_i = a_i^2/(a_{i-1} a_{i+1})$, and the Hurwitz minors $H_k$; each test says what "
                           "it proves (necessary, sufficient, both, or a heuristic)."))
        crit = []
        for c in a.stability.criteria:
            vals = ", ".join(in_maths(_num(v)) for v in c.values) if c.values else "--"
            if len(c.values) > 8:  # a 12-mass network's Hurwitz minors: say the range, results.json has them all
                known = [v for v in c.values if v is not None]
                lo, hi = min(known, key=abs), max(known, key=abs)
                vals = (f"{len(c.values)} values, from {in_maths(_num(lo))} to {in_maths(_num(hi))} in magnitude "
                        "(all in `results.json`)")
            crit.append((c.name, f"{c.logic} for {quote(c.property)}", vals, c.threshold,
                         "holds" if c.holds else "fails"))
        blocks.append(Table(("test", "proves", "values", "threshold", "verdict"), tuple(crit), "ppppl",
                            (3.8, 3.0, 4.6, 2.6, 0), small=True, bold=(4,)))
        notes = tuple(f"{c.name}: {c.note}." for c in a.stability.criteria if c.note)
        if notes:
            blocks.append(Items(notes))
        return Section("Roots and stability", tuple(blocks))

    # ------------------------------------------------------------------ 5. solutions
    def solution_section(self) -> Section:
        m, a = self.m, self.a
        blocks: list[Any] = []
        for vi, v in enumerate(m.variants, 1):
            blocks.append(Heading(f"Variant {quote(v.name)}"))
            loads = [self.load(ld) for ld in v.loads]
            blocks.append(Para("Loads: " + "; ".join(loads) + "."))
            if a.resonance.get(v.name):
                blocks.append(Para(load_cases.pointer(self, v) or quote(a.resonance[v.name])))
                continue
            ss = a.steady[v.name]
            rows: list[str] = []
            for c in m.coordinates:
                terms = []
                for t in ss.for_coordinate(c):
                    for coef, fn in ((t.sin, r"\sin"), (t.cos, r"\cos")):
                        if coef == 0:
                            continue
                        s = num_tex(abs(coef), 10)
                        terms.append(("- " if coef < 0 else "+ ") + rf"{s} {fn}({num_tex(t.omega, SIG)}\, t)")
                if terms and terms[0].startswith("+ "):
                    terms[0] = terms[0][2:]
                rows += break_sum(rf"{self.cx(c)}(t)", terms or ["0"])
            n_time = self.count(f"time_v{vi}")
            nt, nf = self.refs(n_time), self.refs(self.count(f"phase_v{vi}"), skip=n_time)
            ref = "; the paper's (8), (10)" if not self.network else ""
            blocks.append(Para(f"Steady state (particular solution{ref}), in metres; {nt} shows the motion from "
                               f"the variant's initial state, {nf} its phase trajectories:"))
            blocks.append(Display(tuple(rows), small=True))
            blocks += self.engineering(v)
            shown = shown_coordinates(a, v)
            sel = ""
            if len(shown) < len(m.coordinates):
                sel = ("; shown for " + ", ".join(f"${self.cx(m.coordinates[i])}$" for i in shown)
                       + " (the loaded junctions, the impedance output and the largest amplitudes; every coordinate: "
                       "`derive.analyze(...).general_solution(variant)`)")
            blocks += self.figset(f"time_v{vi}", f"Variant {quote(v.name)}: displacements against time from the "
                                  "initial state (general solution), and the steady state alone" + sel + ".")
            blocks += self.figset(f"phase_v{vi}", f"Variant {quote(v.name)}: phase trajectories, velocity "
                                  "against displacement" + sel + ".")
        return Section("Solutions", tuple(blocks))

    def load(self, ld) -> str:
        """A load as the file gives it: its quantity, amplitude with unit, phase (rad or degrees), frequency."""
        if ld.shape not in ("sin", "cos"):  # a pulse, step, record or PSD (issue 21): its one-line description
            return quote(ld.describe())
        m = self.m
        w = self.L.name(ld.symbol)
        fn = r"\sin" if ld.shape == "sin" else r"\cos"
        deg = ld.phase_deg is not None
        p = ld.phase_deg if deg else ld.phase
        ph = (f" {'-' if p < 0 else '+'} {num_tex(abs(p), SIG)}" + (r"^{\circ}" if deg else "")) if p else ""
        where = {"force": rf"F_{{{m.dofs.index(ld.on) + 1}}}" if ld.on else "",
                 "specific_force": rf"f_{{{m.dofs.index(ld.on) + 1}}}" if ld.on else "",
                 "base_acceleration": r"\ddot{x}_{0}", "base_displacement": r"x_{0}",
                 "base_velocity": r"\dot{x}_{0}"}[ld.kind]
        unit = {"force": "N", "specific_force": "N/kg", "base_acceleration": "m/s^2", "base_displacement": "m",
                "base_velocity": "m/s"}[ld.kind]
        amp = "" if ld.amplitude == 1 else ("-" if ld.amplitude == -1 else num_tex(ld.amplitude, SIG) + r"\,")
        tail = r"\ " + _unit(unit)
        if self.hz:
            hz = ld.hz if ld.hz is not None else float(ld.omega) / (2 * np.pi)
            freq = rf"{w} = 2\pi \cdot {num_tex(hz, SIG)}\ \mathrm{{Hz}}"
        else:
            freq = rf"{w} = {num_tex(ld.omega, SIG)}\ \mathrm{{rad/s}}"
        return in_maths(rf"{where} = {amp}{fn}({w} t{ph}){tail},\ {freq}")

    def engineering(self, v) -> list[Any]:
        """A variant's steady state as an engineer reads it: amplitude (m, mm or um), phase in degrees, the
        transmissibility where base motion alone acts, and the force transmitted to the base."""
        m = self.m
        hs = harmonics(self.a, v.name)
        if not hs:
            return []
        top = max(abs(x) for h in hs for x in h.x)
        scale, unit = (1.0, r"$\mathrm{m}$") if top >= 0.1 else (1e3, r"$\mathrm{mm}$") if top >= 1e-4 else (
            1e6, r"$\mu\mathrm{m}$")
        many = len(hs) > 1
        base = any(h.base_only for h in hs)
        rows = []
        for h in hs:
            f = in_maths(num_tex(self.freq(h.omega), 5))
            for i, c in enumerate(m.coordinates):
                row = ([f] if many else []) + [in_maths(self.cx(c)), in_maths(num_tex(abs(h.x[i]) * scale, 5)),
                                               in_maths(_fixed(_phase_deg(h.x[i]), 1))]
                if base:
                    tr = h.transmissibility(i)
                    row += ["--", "--"] if tr is None else [in_maths(num_tex(tr, 5)), in_maths(_fixed(20 * np.log10(tr), 2))
                                                            if tr > 0 else "--"]
                rows.append(tuple(row))
        head = ((f"frequency ({self.funit})",) if many else ()) + ("coord.", f"amplitude ({unit})", "phase (deg)")
        if base:
            head += ("$|X/X_0|$", "$|X/X_0|$ (dB)")
        out: list[Any] = [Para(r"The same steady state as amplitude and phase, $x = A \sin(\omega t + \varphi)$"
                               + (", and the motion transmissibility $|X/X_0|$ to the base motion"
                                  if base else "") + ":"),
                          Table(head, tuple(rows), "l" * many + "l" + "r" * (len(head) - 1 - many))]
        forces = "; ".join(in_maths(rf"|F_{{\mathrm{{T}}}}| = {num_tex(abs(h.force), 5)}\ \mathrm{{N}}") + " at "
                           + in_maths(rf"\varphi = {_fixed(_phase_deg(h.force), 1)}^{{\circ}}")
                           + (f" ({in_maths(num_tex(self.freq(h.omega), 5))} {self.funit})" if many else "")
                           for h in hs)
        out.append(Para(r"Force transmitted to the base, $F_{\mathrm{T}} = |F_{\mathrm{T}}| \sin(\omega t + "
                        r"\varphi)$: " + forces + "."))
        return out

    def freq(self, omega: float) -> float:
        """A frequency given in rad/s, in the report's unit."""
        return float(omega) / (2 * np.pi) if self.hz else omega

    def fhz(self, hz: float) -> float:
        """A frequency given in Hz, in the report's unit."""
        return hz if self.hz else float(hz) * (2 * np.pi)

    # ------------------------------------------------------------------ 6. frequency response
    def response_section(self) -> Section:
        a = self.a
        na, nph = self.count("afc"), self.count("phase_response")
        fa, fp, ft = self.refs(na), self.refs(nph, skip=na), self.refs(skip=na + nph)
        blocks: list[Any] = [Para(f"Receptances of every coordinate to a unit force on each mass and to a unit base "
                                  f"acceleration ({fa}), their phases ({fp}) and the transmissibility ({ft}); the "
                                  "peaks and notches are the interior extrema of each curve.")]
        m = self.m
        chans = shown_channels(m)
        sel = ""
        if len(chans) < len(m.dofs) + 1:
            words = [f"unit force on ${self.cx(m.coordinates[i])}$" for i in chans if i < len(m.dofs)]
            sel = ("; shown for the loads the variants apply (" + ", ".join(words + ["unit base acceleration"])
                   + f"): above {MANY} coordinates the other channels are in the API, "
                   "`derive.analyze(...).frequency_response()`")
        blocks += self.figset("afc", "Amplitude-frequency characteristics: the amplitude of each coordinate per unit "
                              "load, for each load channel; vertical lines mark the load frequencies" + sel + ".")
        blocks += self.figset("phase_response", "Phase of each receptance against frequency" + sel + ".")
        blocks.append(self.fig("transmissibility", "Force transmitted to the base per unit force on each junction, "
                               "and the motion transmissibility $|X/X_0|$ of each coordinate under base motion."))
        rows = []
        pk_all = peaks(a)
        edge = {"low": " (band's lower edge)", "high": " (band's upper edge)"}
        if len(pk_all) <= 12:  # one row per curve; beyond, one row per load channel
            for p in pk_all:
                pk = ", ".join(in_maths(num_tex(self.freq(w), 4)) for w in p["peaks"]) or "none"
                nt = ", ".join(in_maths(num_tex(self.freq(w), 4)) for w in p["notches"]) or "none"
                rows.append((self.channel(p), in_maths(self.cx(p["coordinate"])), pk, nt,
                             in_maths(num_tex(p["max"], 4) + r"\ " + _unit(p["unit"])),
                             in_maths(num_tex(self.freq(p["at"]), 4)) + edge.get(p["where"], "")))
            u = self.funit
            blocks.append(Table(("load channel", "coord.", f"peaks ({u})", f"notches ({u})", "largest amplitude",
                                 f"at ({u})"), tuple(rows), "plpprp", (2.7, 0, 2.5, 2.5, 0, 3.3), small=True))
        else:  # one row per load channel: a table of every coordinate would run for pages
            for ch in dict.fromkeys(p["channel"] for p in pk_all):
                group = [p for p in pk_all if p["channel"] == ch]
                ch = self.channel(group[0])
                ws = sorted({round(float(w), 9) for p in group for w in p["peaks"]})
                top = max(group, key=lambda p: p["max"])
                pk = ", ".join(in_maths(num_tex(self.freq(w), 4)) for w in ws) or "none"
                rows.append((ch, pk, in_maths(self.cx(top["coordinate"])),
                             in_maths(num_tex(top["max"], 4) + r"\ " + _unit(top["unit"])),
                             in_maths(num_tex(self.freq(top["at"]), 4)) + edge.get(top["where"], "")))
            blocks.append(Para("With this many curves the table gives, for each load channel, the frequencies at "
                               "which any coordinate peaks and the coordinate that moves most; every coordinate's "
                               "peaks and notches are `derive.core.verdicts.peaks(a)` in the API."))
            blocks.append(Table(("load channel", f"peaks of any coordinate ({self.funit})", "largest", "amplitude",
                                 f"at ({self.funit})"), tuple(rows), "pplrp", (3.0, 6.0, 0, 0, 2.6), small=True))
        return Section("Amplitude-frequency characteristics", tuple(blocks))

    # ------------------------------------------------------------------ 7. reduction
    def reduction_section(self) -> Section:
        a, m, L = self.a, self.m, self.L
        r = a.reduction
        out = self.cx(m.coordinates[m.dofs.index(r.output)]) if r.output in m.dofs else quote(r.output)
        blocks: list[Any] = [Para("Dynamic condensation of $K(\\omega) = C - \\omega^2 M + i\\omega B$ onto "
                                  f"${out}$, less its own inertia, gives the complex stiffness "
                                  "$K^*(\\omega) = c(\\omega) + i\\omega\\, b(\\omega)$.")]
        if m.n <= 2 and self.full and not m.nodes:
            cs, bs = reduction_symbolic(m)
            rows: list[str] = []
            for name, e in (("c", cs), ("b", bs)):
                num_, den = sp.fraction(sp.together(e))
                nt, dt = sym_terms(L, sp.expand(num_)), sym_terms(L, sp.expand(den))
                if not (printable(nt) and printable(dt)):
                    rows = []
                    break
                whole = rf"\frac{{{' '.join(nt)}}}{{{' '.join(dt)}}}"
                if fits(whole):
                    rows.append(rf"{name}(\omega) &= {whole}")
                else:
                    rows.append(rf"{name}(\omega) &= \frac{{N_{name}}}{{D_{name}}}")
                    rows += break_sum(f"N_{name}", nt) + break_sum(f"D_{name}", dt)
            if rows:
                blocks.append(Display(tuple(rows), small=True))
        ratio = "--" if r.damping_ratio is None else in_maths(num_tex(r.damping_ratio, 4))
        blocks.append(Table(("quantity", "value", "unit"), (
            (("$f$", _numcell(self.freq(float(r.omega))), "$\\mathrm{Hz}$") if self.hz else
             ("$\\omega$", _numcell(r.omega), "$\\mathrm{rad/s}$")),
            ("$c$", _numcell(r.c, 7), "$\\mathrm{N/m}$"),
            ("$b$", _numcell(r.b, 7), "$\\mathrm{N\\,s/m}$"),
            ("$m$", _numcell(r.m), "$\\mathrm{kg}$"),
            ("$|K^*|$", _numcell(r.modulus, 7), "$\\mathrm{N/m}$"),
            ("loss angle", _numcell(r.loss_angle_deg, 5), "$^{\\circ}$"),
            ("$2\\sqrt{cm}$", _numcell(r.bound, 7), "$\\mathrm{N\\,s/m}$"),
            ("ratio $b / 2\\sqrt{cm}$", ratio, ""),
            ("criterion (11) $b > 2\\sqrt{cm}$", "holds" if r.holds else "fails" if r.bound is not None else
             "undefined ($c \\le 0$)", "")), "lrl"))
        blocks.append(Para(f"{self.refs()} shows $c$, $b$ and the loss angle over frequency, {self.refs(skip=1)} the two "
                           "sides of criterion (11)."))
        blocks.append(self.fig("reduction", "The single-mass reduction over frequency: reduced stiffness $c(\\omega)$, "
                               "damping $b(\\omega)$ and loss angle."))
        blocks.append(self.fig("criterion", "Criterion (11): the reduced damping $b(\\omega)$ against "
                               "$2\\sqrt{c(\\omega)\\, m}$."))
        return Section("Single-mass reduction (impedance method)", tuple(blocks))

    # ------------------------------------------------------------------ 8. mount
    def mount_section(self) -> Section:
        a, m = self.a, self.m
        r = a.reduction
        out = self.cx(m.coordinates[m.dofs.index(r.output)]) if r.output in m.dofs else quote(r.output)
        sc = stiffness_curve(a)
        text = (f"The driving-point dynamic stiffness $K^*(\\omega)$ at ${out}$, the base fixed (the whole path to "
                f"the base, not one element), from {in_maths(num_tex(self.fhz(sc.f_hz[0]), 3))} to "
                f"{in_maths(num_tex(self.fhz(sc.f_hz[-1]), 3))} {self.funit}")
        if sc.notches_hz:
            text += (": notch (smallest $|K^*|$) at " + ", ".join(in_maths(num_tex(self.fhz(x), 4)) for x in sc.notches_hz)
                     + f" {self.funit}")
        if sc.peaks_hz:
            text += ", peak at " + ", ".join(in_maths(num_tex(self.fhz(x), 4)) for x in sc.peaks_hz) + f" {self.funit}"
        if sc.loss_peak:
            deg = num_tex(sc.loss_peak[1], 3) + r"^{\circ}"
            text += (f"; the loss angle is largest, {in_maths(deg)}, at "
                     f"{in_maths(num_tex(self.fhz(sc.loss_peak[0]), 4))} {self.funit}")
        text += (f". $|K^*|$ is {in_maths(num_tex(sc.modulus[0], 4))} N/m at the low end and "
                 f"{in_maths(num_tex(sc.modulus[-1], 4))} N/m at the high end ({self.refs()}).")
        if sc.loss_peak and sc.loss_peak[1] > 90:
            text += (" A loss angle above $90^{\\circ}$ means $\\mathrm{Re}\\, K^* < 0$: there the path is "
                     "mass-controlled (inertia outweighs stiffness).")
        blocks: list[Any] = [Para(text), self.fig("stiffness", "Dynamic stiffness $|K^*|$ and loss angle of the "
                                                  "mount against frequency, the base fixed.")]
        if has_base_inerters(m):
            c = scheme_comparison(a)
            with np.errstate(invalid="ignore", divide="ignore"):  # equal values (0 and 0 too) differ by 0
                rel = np.where(c.t_network == c.t_mass_only, 0.0,
                               np.abs(c.t_network - c.t_mass_only) / np.abs(c.t_mass_only))
                kd = float(np.max(np.where(c.k_network == c.k_mass_only, 0.0,
                                           np.abs(c.k_network - c.k_mass_only) / c.k_mass_only)))
            i = int(np.argmax(rel))
            agree = "exactly on the grid" if kd == 0 else f"to {in_maths(num_tex(kd, 2))} (largest relative difference)"
            if float(rel[i]) == 0:  # e.g. every inerter to the base of value 0: the schemes are one network
                moving = (f"With the base moving they agree too: the motion transmissibility $|X/X_0|$ at ${out}$ "
                          f"is the same on the grid ({self.refs()}).")
            else:
                moving = (f"With the base moving it does not: the motion transmissibility $|X/X_0|$ at ${out}$ "
                          f"differs by up to {in_maths(num_tex(100 * float(rel[i]), 3))} % (at "
                          f"{in_maths(num_tex(self.fhz(float(c.f_hz[i])), 3))} {self.funit}: "
                          f"{in_maths(num_tex(float(c.t_network[i]), 4))} against "
                          f"{in_maths(num_tex(float(c.t_mass_only[i]), 4))}; {self.refs()}).")
            blocks.append(Heading("The same mount as the paper's mass-only scheme"))
            blocks.append(Para("Taking each inerter to the base as a mass on its node (the paper's scheme: the fluid's "
                               "inertia against the inertial frame) gives the same $K(\\lambda)$ with the base fixed: "
                               f"$|K^*|$ agrees {agree}. " + moving))
            blocks.append(self.fig("schemes", "The network against the paper's mass-only scheme: dynamic stiffness "
                                   "(equal) and motion transmissibility (different)."))
        return Section("Dynamic stiffness at the impedance output", tuple(blocks))

    # ------------------------------------------------------------------ 9. sweep
    def sweep_section(self) -> Section | None:
        m = self.m
        if not m.sweep:
            return None
        sec = report_section(m)
        axes = ", ".join(f"`{quote(ax['name'])}` from {in_maths(num_tex(ax['lo']))} to {in_maths(num_tex(ax['hi']))} "
                         f"({ax['n']} points{', log' if ax['log'] else ''})" for ax in sec["axes"])
        shares = "; ".join(f"{quote(s['label'])}: " + f"{100 * s['share']:.1f}".removesuffix(".0") + " %"
                           for s in sec["summary"])
        coarse = ("" if sec["evaluated"] == sec["designs"] else
                  f" (the report evaluates {sec['evaluated']} of them, a coarser grid over the same ranges or the "
                  "first designs of the sample; `derive sweep` evaluates all)")
        blocks: list[Any] = [Para(f"Criterion (11) and the margins over {sec['designs']} designs{coarse}: {axes}. "
                                  f"{shares}. "
                                  "The lines are the verdicts' boundaries from their closed forms (that "
                                  f"of (11) is $b(\\omega) = 2\\sqrt{{c(\\omega)\\,m}}$); `{quote(one_line(sec['command']))}` writes every "
                                  "design (Parquet), the sensitivities and a report of its own"
                                  + (f" ({self.refs()})." if sec["map"] is not None else "."))]
        if sec["map"] is not None:
            blocks.append(self.fig("sweep_map", "Design map of the file's [sweep]: stable, margin $W > 3$ and "
                                   "criterion (11) regions, with the boundaries from their closed forms."))
        return Section("Design map (the file's [sweep])", tuple(blocks))

    # ------------------------------------------------------------------ 11. errata
    def errata_section(self) -> Section | None:
        a = self.a
        if Path(a.model.source).resolve() != preset_path("paper").resolve():
            return None
        data = report_data(a, notation=True)
        s = data["summary"]
        blocks: list[Any] = [Para(
            "Every number the paper prints, against the value derived here (`derive check-paper`). Match: agrees "
            "to the printed precision; rounding: agrees to the given number of digits; mismatch: with the "
            "simplest hypothesis that reproduces it, found by a search over typos, swapped or flipped loads and "
            f"rounded coefficients. {s['match']} match, {s['rounding']} agree to fewer digits, {s['mismatch']} "
            "mismatch.")]
        rows = []
        for it in data["items"]:
            rows.append((quote(it["where"]), it["label"], _printed(it["printed"]),
                         in_maths(num_tex(it["derived"], 10)), f"{it['digits']:.1f}".removesuffix(".0"), quote(it["verdict"]),
                         it["explanation"] or ""))
        blocks.append(Table(("where", "quantity", "printed", "derived", "digits", "verdict", "explanation"),
                            tuple(rows), "pprrrlp", (1.2, 2.7, 0, 0, 0, 0, 3.4), small=True))
        cf = data["closed_form"]
        w = in_maths(num_tex(a.reduction.omega))
        text = "The closed forms for $c$ and $b$ printed under (11) "
        code = None
        if cf["same_c"] and cf["same_b"]:
            text += "equal the condensation."
        else:
            text += "differ from the exact condensation"
            if cf.get("arrangement"):
                text += f"; they are reproduced by {quote(cf['arrangement'])}"
            elif cf.get("node_arrangement"):
                text += ("; no arrangement of the elements on the stated node pairs reproduces them, but one with an "
                         f"extra massless node $n$ does, exactly (symbolically): {quote(cf['node_arrangement']['text'])}. "
                         "The paper's closed forms are the condensation of that network, not of the one it draws; "
                         "as a parameter file (`derive check-paper` prints it) it is below")
                code = cf["node_arrangement"]["toml"]
            else:
                text += (", and no arrangement of the elements on the node pairs, in parallel or in series, "
                         "reproduces them (unexplained)")
            text += (f". At $\\omega =$ {w} rad/s they give $c =$ {in_maths(num_tex(cf['printed']['c']))} N/m and "
                     f"$b =$ {in_maths(num_tex(cf['printed']['b']))} N s/m (the condensation: $c =$ "
                     f"{in_maths(num_tex(cf['derived']['c']))}, $b =$ {in_maths(num_tex(cf['derived']['b']))}).")
        blocks.append(Para(text))
        if code:
            blocks.append(Code(code))
        leads = tuple("partly true" if cl["verdict"].startswith("partly true") else "true" if cl["holds"] else "false"
                      for cl in data["claims"])
        blocks.append(Items(tuple(f"({quote(cl['where'])}) \u201c{cl['claim']}\u201d: "
                                  + cl["verdict"].removeprefix("partly true: ") for cl in data["claims"]), leads))
        return Section("Errata and verification", tuple(blocks))

    def build(self) -> Report:
        self.prepare()
        secs = [self.model_section(), self.motion_section(), self.determinant_section(), self.stability_section(),
                self.solution_section(), *load_cases.sections(self), self.response_section(),
                self.reduction_section()]
        if self.network:
            secs.append(self.mount_section())
        sw = self.sweep_section()
        if sw is not None:
            secs.append(sw)
        secs.append(Section("Conclusions", (Items(tuple(conclusions(self.a))),)))
        er = self.errata_section()
        if er is not None:
            secs.append(er)
        m = self.m
        subject = (f"Vibration analysis of a {m.n}-mass isolator network on a moving base: equations of motion, "
                   "characteristic polynomial, stability, steady state, impedance reduction")
        return Report(self.title, Path(m.source).name, __version__, subject, tuple(secs), self.L)


def _printed(printed: str) -> str:
    """A number as the paper printed it, digits and all (``62000.0`` stays ``62000.0``: it is the paper's
    text, not a number of ours), its exponent as maths: ``0.71e-4`` -> 0.71 $\\cdot 10^{-4}$.

    >>> print(_printed("0.7146466721e-4"), _printed("-2.5"))
    0.7146466721 $\\cdot 10^{-4}$ -2.5
    """
    mant, _, exp = printed.lower().partition("e")
    if exp and re.fullmatch(r"[-+]?\d+", exp) and re.fullmatch(r"[-+]?\d*\.?\d*", mant):
        return quote(mant) + rf" $\cdot 10^{{{int(exp)}}}$"
    return quote(printed)


def build(a: Analysis, title: str | None = None) -> Report:
    """The report of an analysis as data (sections of blocks)."""
    return _Builder(a, title).build()
