"""``derive report``: one shared context rendered by strict Jinja templates into Markdown and LaTeX (and PDF).

The context is plain data: numbers as floats, maths as LaTeX strings (from ``sympy.latex``), user text raw;
each template escapes text with its own ``text`` filter. Reports are built in a temporary folder and moved
into place only when complete, so a failure leaves the previous report untouched.
"""
from __future__ import annotations

import json
import re
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable

import jinja2
import sympy as sp

from .. import __version__
from ..core import notation
from ..core.analysis import Analysis, to_json
from ..core.derivation import LAMBDA, paper_determinant_forms, term_counts
from ..errors import OutputError, RenderError, writing
from ..guard import MARKER, check_report_folder, foreign_entries, is_derive_notebook, umask
from ..core.formatting import Latexer, md_escape, num_tex, tex_escape
from ..core.model import UNITS
from ..core.impedance import reduction_symbolic
from ..core.solution import steady_state
from ..stopping import checkpoint, deferred
from ..core.verdicts import conclusions, peaks

__all__ = ["context", "render", "write_report", "templates_dir", "FORMATS", "MARKER"]

FORMATS = ("md", "tex", "pdf")
SIG = 7
#: Q(lambda) is printed in the physical symbols (with the decoupled equations) up to this many terms in all;
#: above it the report shows the term counts next to the exact numbers and says where the expressions are.
TERM_BUDGET = 600
#: The matrices M, B, C are printed in full up to this many masses.
MATRIX_BUDGET = 6


def templates_dir() -> Path:
    """The templates: installed as ``derive.templates``, or ``templates/`` beside the package in a checkout."""
    here = Path(__file__).resolve().parent.parent  # the derive package
    for cand in (here / "templates", here.parent / "templates"):
        if (cand / "report.md.j2").is_file():
            return cand
    try:
        from importlib import resources

        p = Path(str(resources.files("derive.templates")))
        if (p / "report.md.j2").is_file():
            return p
    except (ModuleNotFoundError, TypeError):
        pass
    raise RenderError("cannot find the report templates (report.md.j2); reinstall derive")


# --------------------------------------------------------------------------- maths helpers

def _n(expr: sp.Expr, digits: int = SIG) -> sp.Expr:
    return sp.N(expr, digits)


def _lines(lhs: str, terms: list[str], per_line: int = 3) -> list[str]:
    """Rows of an aligned equation: ``lhs &= t1 + t2 + t3``, then ``&\\quad + t4 ...``."""
    rows, cur = [], []
    for k, t in enumerate(terms):
        if k and not t.startswith(("-", "+")):
            t = "+ " + t
        cur.append(t)
        if len(cur) == per_line:
            rows.append(" ".join(cur))
            cur = []
    if cur:
        rows.append(" ".join(cur))
    if not rows:
        rows = ["0"]
    return [f"{lhs} &= {rows[0]}"] + [f"&\\quad {r}" for r in rows[1:]]


def _terms(L: Latexer, expr: sp.Expr, **kw) -> list[str]:
    expr = sp.sympify(expr)
    parts = expr.as_ordered_terms() if isinstance(expr, sp.Add) else [expr]
    return [L(p, **kw) for p in parts]


def _deriv(c: str, k: int) -> str:
    x, sub = c[0], f"_{{{c[1:]}}}"
    return {0: x + sub, 1: rf"\dot{{{x}}}{sub}", 2: rf"\ddot{{{x}}}{sub}", 3: rf"\dddot{{{x}}}{sub}",
            4: rf"\ddddot{{{x}}}{sub}"}.get(k, rf"{x}{sub}^{{({k})}}")


def _trig_terms(L: Latexer, terms, value: Callable[[Any], sp.Expr], freq: Callable[[Any], str],
                split: bool = False) -> list[str]:
    """LaTeX terms ``c sin(w t)``, ``c cos(w t)``; with ``split`` a sum c is spread over one term per monomial."""
    out = []
    for t in terms:
        for coef, fn in ((t.sin, r"\sin"), (t.cos, r"\cos")):
            c = value(coef)
            if c == 0:
                continue
            parts = sp.Add.make_args(sp.expand(c)) if split else (c,)
            for p in parts:
                s = L(p, min=-3, max=5)
                if isinstance(p, sp.Add):
                    s = rf"\left({s}\right)"
                out.append(rf"{s} {fn}({freq(t)} t)")
    return out


# --------------------------------------------------------------------------- the context

def context(a: Analysis, *, title: str | None = None) -> tuple[dict[str, Any], Latexer]:
    """Everything the templates show, as plain data (maths still holding name placeholders)."""
    m = a.model
    num = a.numeric
    network = not m.is_plain  # inerters, massless nodes or ratios: the force form only
    if network:  # no tree count (a ratio breaks the Laplacian structure): derived to count, up to 6 coordinates
        counts = term_counts(m) if len(m.dofs) <= MATRIX_BUDGET else ("--",) * (num.char.degree + 1)
        full = "--" not in counts and sum(counts) <= TERM_BUDGET
        d = a.derivation if full else SimpleNamespace(network=num.network, coefficients={})
    else:
        counts = term_counts(m)
        full = sum(counts) <= TERM_BUDGET  # only then is the symbolic derivation needed (and derived)
        d = a.derivation if full else _light_derivation(m)
    syms = list(m.values()) + [ld.symbol for v in m.variants for ld in v.loads] + list(m.nodes)
    L = Latexer(syms)
    n = m.n
    coords = m.coordinates
    node_tex = {c: L.name(c) for c in m.nodes}

    def cx(c: str, k: int) -> str:  # a coordinate's k-th derivative; a node's coordinate is x with its name
        return _deriv("x" + node_tex[c], k) if c in node_tex else _deriv(c, k)
    unit = UNITS
    ctx: dict[str, Any] = {"title": title or m.title, "source": Path(m.source).name, "version": __version__,
                           "n": n, "degree": num.char.degree, "coordinates": [cx(c, 0) for c in coords],
                           "network": network, "nodes": [{"name": x, "tex": L.name(x)} for x in m.nodes],
                           "dofs": len(m.dofs),
                           "subject": f"Vibration analysis of a {n}-mass isolator network on a moving base: equations "
                                      "of motion, characteristic polynomial, stability, steady state, impedance "
                                      "reduction"}
    ctx["masses"] = [{"name": nm, "tex": L.name(nm), "value": float(v), "coordinate": cx(coords[i], 0)}
                     for i, (nm, v) in enumerate(m.masses)]
    ctx["elements"] = [{"name": e.name, "tex": L.name(e.name), "kind": e.kind, "a": e.nodes[0], "b": e.nodes[1],
                        "value": float(e.value), "unit": unit[e.kind], "ratio": float(e.ratio)} for e in m.elements]
    # equations of motion, general (paper (1)-(2)) and with numbers
    eom, eom_num = [], []
    for i in range(0 if network else n):
        terms = [rf"b_{{{i + 1}0}} \dot{{x}}_{{0}}", rf"c_{{{i + 1}0}} x_{{0}}"]
        nterms = []
        for p, dk in (("b", 1), ("c", 0)):
            for j in range(n):
                sgn = "-" if i == j else "+"
                if n <= MATRIX_BUDGET or d.coefficients[f"{p}{i + 1}{j + 1}"] != 0:  # large: no zero terms
                    terms.append(rf"{sgn} {p}_{{{i + 1}{j + 1}}} {cx(coords[j], dk)}")
                val = num.coefficients[f"{p}{i + 1}{j + 1}"] * (-1 if i == j else 1)
                if val != 0:
                    nterms.append(rf"{'-' if val < 0 else '+'} {num_tex(abs(val), SIG)} {cx(coords[j], dk)}")
            base = num.coefficients[f"{p}{i + 1}0"]
            if base != 0:
                x0 = r"\dot{x}_{0}" if p == "b" else "x_{0}"
                nterms.append(rf"+ {num_tex(base, SIG)} {x0}")
        terms[1] = "+ " + terms[1]
        terms.append(f"+ f_{{{i + 1}}}")
        nterms.append(f"+ f_{{{i + 1}}}")
        if nterms[0].startswith("+ "):
            nterms[0] = nterms[0][2:]
        eom.append(_lines(cx(coords[i], 2), terms, per_line=4))
        eom_num.append(_lines(cx(coords[i], 2), nterms, per_line=4))
    ctx["eom"], ctx["eom_numbers"] = eom, eom_num
    ctx["full"], ctx["term_total"] = full, (None if "--" in counts else sum(counts))
    ctx["matrices"] = ({k: L(getattr(d.network, k)) for k in ("M", "B", "C", "b0", "c0")}
                       if len(m.dofs) <= MATRIX_BUDGET else None)
    if ctx["matrices"] is not None and network:
        ctx["matrices"]["m0"] = L(d.network.base_inertance)
    ctx["coefficients"] = [{"tex": f"{k[0]}_{{{k[1:]}}}", "name": k, "formula": L(v), "value": float(num.coefficients[k])}
                           for k, v in d.coefficients.items() if n <= MATRIX_BUDGET or v != 0]
    ctx["coefficients_note"] = n > MATRIX_BUDGET
    # determinants and the characteristic equation
    ctx["delta"] = [{"k": k, "terms": counts[k], "value": num.char.delta[k],
                     "lines": _lines(rf"\Delta_{{{k}}}", _terms(L, d.char.delta[k]), per_line=4) if full else None}
                    for k in range(len(counts))]
    if n == 2:
        forms = paper_determinant_forms()
        ctx["paper_forms"] = [{"k": k, "tex": " + ".join(sp.latex(M, mat_delim="", mat_str="vmatrix") for M in mats)}
                              for k, mats in sorted(forms.items(), reverse=True)]
    else:
        ctx["paper_forms"] = []
    Qnum = sum((_n(c) * LAMBDA**k for k, c in enumerate(num.char.delta)), sp.S.Zero)
    ctx["char_eq"] = _lines("Q(\\lambda)", _terms(L, sp.Poly(Qnum, LAMBDA).as_expr(), min=-3, max=5), per_line=3)
    ctx["char_general"] = " + ".join(
        [rf"\lambda^{{{ctx['degree']}}}"] + [rf"\Delta_{{{k}}} \lambda^{{{k}}}" if k > 1 else
                                             (r"\Delta_{1} \lambda" if k == 1 else r"\Delta_{0}")
                                             for k in range(ctx["degree"] - 1, -1, -1)])
    # decoupled equations: general, and per variant with numbers (frequencies kept as symbols, paper (7), (9))
    D = sp.Symbol("D")
    dec = []
    nd = len(m.dofs)
    for i in range(nd if full else 0):
        rhs = []
        for j in range(nd):
            op = d.char.adj_entry(i, j, D)
            if op == 0:
                continue
            if network:  # force form: one bracket per F_j (the operators are rational in the symbols)
                rhs.append(rf"\left({L(sp.collect(sp.expand(op), D))}\right) F_{{{j + 1}}}")
            elif n <= 2:  # short: one bracket per g_j, as the paper writes it
                rhs.append(rf"\left({L(sp.collect(sp.expand(op), D))}\right) g_{{{j + 1}}}")
            else:  # long: one monomial per term so that the lines can break
                g = sp.Symbol(f"g{j + 1}")
                rhs += [L(t) for t in sp.Add.make_args(sp.expand(op * g))]
        dec.append(_lines(rf"Q(D)\, {cx(coords[i], 0)}", rhs, per_line=1 if n <= 2 else 4))
    ctx["decoupled"] = dec
    ctx["g_definition"] = [rf"g_{{{i + 1}}} = f_{{{i + 1}}} + b_{{{i + 1}0}} \dot{{x}}_{{0}} + c_{{{i + 1}0}} x_{{0}}"
                           for i in range(n)]
    def Qlhs(c: str) -> str:  # Q(D) with the numbers is printed once, above: keep each equation narrow
        return rf"Q(D)\, {cx(c, 0)}"

    variants = []
    for vi, v in enumerate(m.variants, 1):
        entry: dict[str, Any] = {"name": v.name, "index": vi, "loads": [ld.describe() for ld in v.loads],
                                 "load_tex": [], "resonance": a.resonance.get(v.name), "decoupled": [],
                                 "solution": [], "figures": {}}
        for ld in v.loads:
            w = L.name(ld.symbol)
            fn = r"\sin" if ld.shape == "sin" else r"\cos"
            ph = f" + {num_tex(ld.phase, SIG)}" if ld.phase else ""
            where = {"force": rf"F_{{{m.dofs.index(ld.on) + 1}}}" if ld.on else "",
                     "specific_force": rf"f_{{{m.dofs.index(ld.on) + 1}}}" if ld.on else "",
                     "base_acceleration": r"\ddot{x}_{0}"}[ld.kind]
            entry["load_tex"].append(rf"{where} = {num_tex(ld.amplitude, SIG)} {fn}({w} t{ph}), \quad {w} = "
                                     rf"{num_tex(ld.omega, SIG)}\ \mathrm{{rad/s}}")
        ss = a.steady.get(v.name)
        if ss is not None:
            sym = steady_state(m, num.network, num.char, v, symbolic_frequency=True) if full and not network else None
            for c in coords:
                if sym is not None:
                    rterms = _trig_terms(L, [t for t in sym.rhs if t.coordinate == c], lambda e: _n(sp.expand(e)),
                                         lambda t: L.name(t.symbol), split=n > 2)
                    entry["decoupled"].append(_lines(Qlhs(c), rterms, per_line=2 if n <= 2 else 3))
                xterms = _trig_terms(L, ss.for_coordinate(c), lambda e: _n(e, 10),
                                     lambda t: num_tex(t.omega, SIG))
                entry["solution"].append(_lines(rf"{cx(c, 0)}(t)", xterms, per_line=2))
            entry["figures"] = {"time": f"time_v{vi}", "phase": f"phase_v{vi}"}
        variants.append(entry)
    ctx["variants"] = variants
    # roots and stability
    ctx["roots"] = [{"re": md.root.real, "im": md.root.imag, "kind": md.kind, "mult": md.multiplicity,
                     "wn": md.natural_frequency, "zeta": md.damping_ratio, "tau": md.time_constant}
                    for md in a.spectrum.modes]
    ctx["classification"] = a.spectrum.classification
    # exact values: a Hurwitz minor of a 12-mass network is beyond the double range, and num_tex prints it
    ctx["criteria"] = [{**c.as_dict(), "name": c.name, "quantity": c.quantity, "threshold": c.threshold,
                        "note": c.note, "values": list(c.values)} for c in a.stability.criteria]  # notation
    ctx["indices"] = {k: list(getattr(a.stability, k)) for k in ("s", "W", "Omega", "alpha")}
    # frequency responses
    ctx["peaks"] = peaks(a)
    # reduction
    r = a.reduction
    red = {"output": r.output, "output_tex": L.name(r.output), "omega": float(r.omega), "c": float(r.c),
           "b": float(r.b), "m": float(r.m), "modulus": r.modulus, "loss": r.loss_angle_deg, "bound": r.bound,
           "holds": r.holds, "ratio": r.damping_ratio}
    if n <= 2 and full:  # the closed forms grow with the product of the terms: only when Q is printed
        cs, bs = reduction_symbolic(m)
        red["c_tex"], red["b_tex"] = L(cs), L(bs)
    else:
        red["c_tex"] = red["b_tex"] = None
    ctx["reduction"] = red
    ctx["mount"] = _mount(a) if network else None
    if m.sweep:
        from ..sweep.report import report_section

        sec = report_section(m)
        ctx["sweep"] = {k: sec[k] for k in ("summary", "designs", "axes", "command")} | {"map": sec["map"] is not None}
    else:
        ctx["sweep"] = None
    ctx["conclusions"] = conclusions(a)
    ctx["errata"] = _errata(a)
    return ctx, L


def _mount(a: Analysis) -> dict[str, Any]:
    """The dynamic-stiffness section of a network: notch, peak, loss angle; the mass-only scheme's errors."""
    import numpy as np

    from ..core.mounts import has_base_inerters, scheme_comparison, stiffness_curve

    sc = stiffness_curve(a)
    out: dict[str, Any] = {"f_lo": float(sc.f_hz[0]), "f_hi": float(sc.f_hz[-1]), "notches": list(sc.notches_hz),
                           "peaks": list(sc.peaks_hz), "loss_peak": list(sc.loss_peak) if sc.loss_peak else None,
                           "k_lo": float(sc.modulus[0]), "k_hi": float(sc.modulus[-1]), "schemes": None}
    if has_base_inerters(a.model):
        c = scheme_comparison(a)
        rel = np.abs(c.t_network - c.t_mass_only) / np.abs(c.t_mass_only)
        i = int(np.argmax(rel))
        out["schemes"] = {"k_diff": float(np.max(np.abs(c.k_network - c.k_mass_only) / c.k_mass_only)),
                          "t_diff_pct": 100 * float(rel[i]), "t_diff_at": float(c.f_hz[i]),
                          "t_net": float(c.t_network[i]), "t_mass": float(c.t_mass_only[i])}
    return out


def _light_derivation(model) -> SimpleNamespace:
    """What the report shows of the symbolic derivation when Q is too long to print: the network matrices and
    the per-mass coefficients in the symbols (no determinant, no adjugate)."""
    from ..core.derivation import assemble, coefficients, symbols_of

    net = assemble(model, symbols_of(model))
    return SimpleNamespace(network=net, coefficients=coefficients(net))


def _errata(a: Analysis) -> dict | None:
    """check-paper's findings, for the paper preset only (the printed numbers belong to its parameters)."""
    from ..core.model import preset_path
    from ..audit.paper import report_data

    if Path(a.model.source).resolve() != preset_path("paper").resolve():
        return None
    data = report_data(a, notation=True)
    for it in data["items"]:
        it["derived_str"] = f"{it['derived']:.10g}"
        it["derived_tex"] = num_tex(it["derived"], 10)
        it["printed_tex"] = _printed_tex(it["printed"])
        it["digits_str"] = f"{it['digits']:.1f}"
    return data


def _printed_tex(printed: str) -> str:
    """A number as the paper printed it (its digits kept), as maths: ``0.71e-4`` -> ``0.71 \\cdot 10^{-4}``.

    >>> print(_printed_tex("0.7146466721e-4"), _printed_tex("-2.5"))
    0.7146466721 \\cdot 10^{-4} -2.5
    """
    mant, _, exp = printed.lower().partition("e")
    if not re.fullmatch(r"[-+]?\d*\.?\d*", mant) or (exp and not re.fullmatch(r"[-+]?\d+", exp)):
        return r"\text{" + tex_escape(printed) + "}"
    return mant + (rf" \cdot 10^{{{int(exp)}}}" if exp else "")


# --------------------------------------------------------------------------- rendering

def _env(fmt: str) -> jinja2.Environment:
    common = dict(loader=jinja2.FileSystemLoader(str(templates_dir())), undefined=jinja2.StrictUndefined,
                  keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True, autoescape=False)
    if fmt == "tex":
        env = jinja2.Environment(block_start_string=r"\BLOCK{", block_end_string="}", variable_start_string=r"\VAR{",
                                 variable_end_string="}", comment_start_string=r"\#{", comment_end_string="}",
                                 line_comment_prefix="%#", **common)
        env.filters["text"] = tex_escape
        env.filters["fmla"] = notation.tex
    else:
        env = jinja2.Environment(**common)
        env.filters["text"] = md_escape
        env.filters["fmla"] = notation.md
    env.filters["num"] = lambda x, digits=6: num_tex(x, digits)
    env.filters["verdict"] = lambda ok: "holds" if ok else "fails"
    return env


def render(a: Analysis, fmt: str, *, title: str | None = None, ctx: tuple | None = None) -> str:
    """The report text in ``md`` or ``tex``."""
    c, L = ctx if ctx is not None else context(a, title=title)
    data = L.finish_all(c, fmt)
    data["unicode"] = needs_unicode_engine(a, data.get("title"))
    name = {"md": "report.md.j2", "tex": "report.tex.j2"}[fmt]
    try:
        return _env(fmt).get_template(name).render(**data)
    except jinja2.TemplateError as exc:
        where = f" (line {exc.lineno})" if getattr(exc, "lineno", None) else ""
        raise RenderError(f"template {name}{where}: {exc}") from None


def needs_unicode_engine(a: Analysis, title: str | None = None) -> bool:
    """Does the report's text go beyond Latin-1? Then LuaLaTeX with Unicode fonts (CMU: Latin, Greek,
    Cyrillic) typesets it; otherwise pdfLaTeX, five times faster to start."""
    m = a.model
    texts = [title or m.title, *m.values(), *(v.name for v in m.variants),
             *(ld.symbol for v in m.variants for ld in v.loads), Path(m.source).name]
    return any(ord(ch) > 0xFF for t in texts for ch in str(t))


def _latexmk(folder: Path, name: str = "report") -> None:
    exe = shutil.which("latexmk")
    if exe is None:
        raise RenderError("PDF asked for but latexmk is not installed (install TeX Live: latexmk, "
                          "texlive-latex-recommended, texlive-latex-extra)")
    env = {**os.environ, "SOURCE_DATE_EPOCH": "0", "FORCE_SOURCE_DATE": "1"}
    unicode = "fontspec" in (folder / f"{name}.tex").read_text(encoding="utf-8").split(r"\begin{document}")[0]
    if unicode and shutil.which("lualatex") is None:
        raise RenderError("the report's text needs LuaLaTeX (Greek, Cyrillic, ...), which is not installed "
                          "(Debian: texlive-luatex fonts-cmu)")
    cmd = [exe, "-lualatex" if unicode else "-pdf", "-interaction=nonstopmode", "-halt-on-error",
           "-no-shell-escape", f"{name}.tex"]
    res = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, env=env, timeout=600)
    if res.returncode != 0:
        log = folder / f"{name}.log"
        lines = log.read_text(errors="replace").splitlines() if log.exists() else res.stdout.splitlines()
        err = next((ln for ln in lines if ln.startswith("!")), lines[-1] if lines else "no log")
        raise RenderError(f"LaTeX failed on {name}.tex: {err.strip()}")
    for ext in ("aux", "log", "fls", "fdb_latexmk", "out"):
        (folder / f"{name}.{ext}").unlink(missing_ok=True)


def _publish(tmp: Path, out: Path, *, force: bool = False, params=None) -> None:
    """Move the finished report ``tmp`` to ``out``, in place of a previous report there: all or nothing.

    The previous report is checked again once it is moved aside (a file put in it meanwhile is never deleted),
    and the notebooks derive wrote beside it are kept unless regenerated. A Ctrl-C or SIGTERM meanwhile takes
    effect right after (between the two renames it would leave neither report in place); a failed move puts
    the previous report back.
    """
    with deferred():
        checkpoint()  # a Ctrl-C or SIGTERM whose exception was dropped (in a finaliser) still stops us here
        check_report_folder(out, force=force, params=params)
        old = out.parent / f".derive-old-{os.getpid()}-{out.name}" if out.exists() else None
        if old is not None:
            out.rename(old)
        try:
            if old is not None:
                foreign = foreign_entries(old)  # written there while the report was being built
                if foreign:
                    raise OutputError(f"{out}: refusing to replace this folder: {', '.join(foreign[:4])} appeared "
                                      "in it while the report was built")
                for f in old.iterdir():  # regular files only (checked): links were refused above
                    if f.suffix == ".ipynb" and is_derive_notebook(f) and not (tmp / f.name).exists():
                        shutil.copy2(f, tmp / f.name, follow_symlinks=False)
                if (old / "sweep").is_dir() and not (tmp / "sweep").exists():  # derive sweep's, checked above
                    shutil.copytree(old / "sweep", tmp / "sweep", symlinks=True)
            tmp.rename(out)
        except BaseException:
            if old is not None:
                old.rename(out)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def _build(a: Analysis, tmp: Path, formats: tuple[str, ...], title: str | None,
           say: Callable[[str], None], painter) -> None:
    """Write the whole report into ``tmp`` (figures by ``painter``), ready to be published."""
    from . import figures

    figfmts = tuple(dict.fromkeys((["svg"] if "md" in formats else []) + (["pdf"] if {"tex", "pdf"} & set(formats) else [])))
    t0 = time.perf_counter()
    say("drawing figures and building the report context ...")
    # drawn in another process while the context is built
    wait = figures.render_all(a, tmp / "figures", figfmts, painter=painter)
    ctx = context(a, title=title)
    say(f"context: {time.perf_counter() - t0:.2f} s")
    if "md" in formats:
        (tmp / "report.md").write_text(render(a, "md", ctx=ctx), encoding="utf-8")
    if "tex" in formats or "pdf" in formats:
        (tmp / "report.tex").write_text(render(a, "tex", ctx=ctx), encoding="utf-8")
    (tmp / "results.json").write_text(to_json(a), encoding="utf-8")
    say(f"templates and results.json: done after {time.perf_counter() - t0:.2f} s")
    wait()
    say(f"figures ({', '.join(figfmts)}): done after {time.perf_counter() - t0:.2f} s")
    if "pdf" in formats:
        t0 = time.perf_counter()
        _latexmk(tmp)
        say(f"pdf: {time.perf_counter() - t0:.2f} s")
        if "tex" not in formats:
            (tmp / "report.tex").unlink()
    (tmp / MARKER).write_text(json.dumps({"generator": f"derive {__version__}"}) + "\n", encoding="utf-8")


def write_report(a: Analysis, out: Path, formats: tuple[str, ...] = ("md", "tex", "pdf"), *, title: str | None = None,
                 force: bool = False, log: Callable[[str], None] | None = None, painter=None) -> list[Path]:
    """Write report files, ``results.json`` and ``figures/`` into ``out`` atomically; returns the files written.

    ``out`` may be new, empty or a report derive wrote (``force``: also one without the marker); anything
    else is refused before any work (see :mod:`derive.guard`).

    ``painter`` is a started :class:`derive.outputs.painter.Painter` (the CLI starts one before loading SymPy); without
    one the figures get their own, drawing while the text is built.
    """
    from .painter import Painter

    say = log or (lambda _msg: None)
    for f in formats:
        if f not in FORMATS:
            raise OutputError(f"--format: unknown format {f!r} (allowed: {', '.join(FORMATS)})")
    out = Path(out)
    params = a.model.source if Path(a.model.source).is_file() else None
    with writing(out, "the report"):
        check_report_folder(out, force=force, params=params)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".derive-", dir=out.parent))
        tmp.chmod(0o777 & ~umask())  # mkdtemp makes it private; the published folder follows the umask
        own = painter is None
        painter = Painter().start() if own else painter
        try:
            _build(a, tmp, formats, title, say, painter)
            _publish(tmp, out, force=force, params=params)
        except BaseException:
            painter.close(kill=True)  # first: nothing may draw into the folder once it is removed
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        finally:
            if own:
                painter.close()
    return sorted(p for p in out.rglob("*") if p.is_file() and p.name != MARKER)
