"""``derive fit``'s folder: ``fitted.toml``, ``fit.json``, ``fit.md`` / ``fit.tex`` / ``fit.pdf`` and ``figures/``.

The folder follows the report's rules (:mod:`derive.guard`) with its own file names and marker
(``.derive-fit``): new, empty, or a fit derive wrote (replaced); ``force`` also takes a folder of these names
that lost its marker; a folder holding anything else is never replaced. Everything is built in a temporary
folder beside it and moved into place when complete. The figures are drawn here (matplotlib, derive's style
of :mod:`.plots`): measured against fitted |K*| and loss angle on a log frequency axis, the residuals, and with
amplitudes each free value against the amplitude.

>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp()); _ = (d / "fit.json").write_text("{}"); _ = (d / "notes.txt").write_text("")
>>> fit_foreign_entries(d)
['notes.txt']
"""
from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..core.formatting import latex_name, tex_escape
from ..errors import OutputError, RenderError, STORAGE, writing
from ..fit.result import FitResult, curves, fitted_toml, to_json
from ..fit.solve import CORRELATION_LIMIT, INADEQUATE_RATIO, REL_STDERR_LIMIT, RESIDUAL_FLOOR, SYMBOLIC_COORDINATES
from ..guard import _existing_folder, replace_folder, umask
from .plots import Label, _fit, _finish, _lean, _mpl, _save, _top_height, _top_legend, _xlabel, _ylabel
from .render import compile_pdf, needs_unicode, render_template

__all__ = ["write_fit", "fit_context", "fit_foreign_entries", "check_fit_folder", "FIT_MARKER", "FIT_FILES",
           "FORMATS"]

FORMATS = ("md", "tex", "pdf")
FIT_MARKER = ".derive-fit"
FIT_FILES = frozenset({FIT_MARKER, "fitted.toml", "fit.json", "fit.md", "fit.tex", "fit.pdf"})
_FIGURE_SUFFIXES = frozenset({".svg", ".pdf"})


def fit_foreign_entries(folder: Path) -> list[str]:
    """What a fit folder holds that ``derive fit`` did not write (links are foreign, never followed)."""
    out = []
    with os.scandir(folder) as it:
        entries = sorted(it, key=lambda e: e.name)
    for e in entries:
        if e.is_symlink():
            out.append(e.name + " (a link)")
        elif e.is_dir(follow_symlinks=False):
            if e.name != "figures":
                out.append(e.name + "/")
                continue
            with os.scandir(e.path) as it:
                for f in sorted(it, key=lambda f: f.name):
                    if f.is_symlink() or not f.is_file(follow_symlinks=False) \
                            or Path(f.name).suffix not in _FIGURE_SUFFIXES:
                        out.append(f"figures/{f.name}" + (" (a link)" if f.is_symlink() else ""))
        elif not (e.is_file(follow_symlinks=False) and e.name in FIT_FILES):
            out.append(e.name)
    return out


def check_fit_folder(out: Path, *, force: bool = False, params=None) -> None:
    """Raise :class:`OutputError` unless ``derive fit`` may write to ``out`` (the module's rules)."""
    out = Path(out)
    if not _existing_folder(out, params, "refusing to replace this folder"):
        return
    foreign = fit_foreign_entries(out)
    if foreign:
        shown = ", ".join(foreign[:4]) + (f" and {len(foreign) - 4} more" if len(foreign) > 4 else "")
        raise OutputError(f"{out}: refusing to replace this folder: it holds {shown}, which derive fit did not "
                          "write (--force replaces only its own outputs); move them or choose another --out")
    if not force and any(out.iterdir()) and not (out / FIT_MARKER).is_file():
        raise OutputError(f"{out}: holds derive fit's file names but no {FIT_MARKER} marker (not a fit derive "
                          "wrote?); use --force to replace it")


# --------------------------------------------------------------------------- content

def _texname(name: str) -> str:
    t = latex_name(name)
    return f"${t}$" if t else tex_escape(name)


def _pct(x: float | None) -> str:
    return "--" if x is None or not math.isfinite(x) else f"{100 * x:.3g}"


def _summary(r: FitResult) -> dict[str, Any]:
    return {
        "n_points": r.data.n_points, "rms_pct": _pct(r.rms_residual), "scatter_pct": _pct(r.scatter),
        "ratio": None if r.misfit_ratio is None else f"{r.misfit_ratio:.2g}", "warnings": list(r.warnings),
        "table": [{"name": p.name, "tex": _texname(p.name), "unit": p.unit, "start": p.start, "value": p.value,
                    "stderr": p.stderr, "rel_pct": _pct(p.relative_stderr), "lo": p.ci95[0], "hi": p.ci95[1]}
                   for p in r.parameters],
    }


def fit_context(r: FitResult, *, params: str, data: str, command: str) -> dict[str, Any]:
    """What the templates show: user text raw (each template escapes it), names in LaTeX where they are maths."""
    names = r.free
    return {
        "title": r.model.title, "params": params, "data": data, "command": command,
        "output": r.model.impedance.output, "output_tex": _texname(r.model.impedance.output),
        "free_tex": [_texname(n) for n in names], "free": list(names),
        "correlation": [{"name": a, "tex": _texname(a), "row": [f"{r.correlation[i, j]:+.3f}" for j in range(len(names))]}
                        for i, a in enumerate(names)],
        "symbolic": len(r.model.dofs) <= SYMBOLIC_COORDINATES,
        "starts": r.starts, "agreeing": r.agreeing,
        "rel_limit": f"{REL_STDERR_LIMIT:.0%}".replace("%", ""), "corr_limit": f"{CORRELATION_LIMIT:g}",
        "ratio_limit": f"{INADEQUATE_RATIO:g}", "floor_pct": _pct(RESIDUAL_FLOOR),
        "columns": list(r.data.columns), "f_lo": float(r.data.f_hz.min()), "f_hi": float(r.data.f_hz.max()),
        **_summary(r),
        "amplitudes": [{"amplitude": a, **_summary(g)} for a, g in r.by_amplitude],
    }


# --------------------------------------------------------------------------- figures

def _stiffness_figure(r: FitResult, plt):
    c = curves(r)
    f = r.data.f_hz
    labels = [Label("measured"), Label("fitted"), Label("start (the file's values)")]
    lh = _top_height(labels)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.2, 4.6 + lh), sharex=True)
    h = [ax1.loglog(f, np.abs(r.data.k), "o", color="k", ms=3.2, mfc="none", mew=0.8)[0],
         ax1.loglog(c.f_hz, np.abs(c.fitted), color="C0", lw=1.3)[0],
         ax1.loglog(c.f_hz, np.abs(c.start), color="0.55", lw=0.9, ls=":")[0]]
    ax2.semilogx(f, np.degrees(np.angle(r.data.k)), "o", color="k", ms=3.2, mfc="none", mew=0.8)
    ax2.semilogx(c.f_hz, np.degrees(np.angle(c.fitted)), color="C0", lw=1.3)
    ax2.semilogx(c.f_hz, np.degrees(np.angle(c.start)), color="0.55", lw=0.9, ls=":")
    _ylabel(ax1, Label(r"$|K^{*}|$ (N/m)", True))
    _ylabel(ax2, "loss angle (deg)")
    _xlabel(ax2, "frequency (Hz)")
    _top_legend(ax1, labels, h)
    for ax in (ax1, ax2):
        _lean(ax)
    _fit(fig, top=0.18 + lh)
    return fig


def _residual_figure(r: FitResult, plt):
    f = r.data.f_hz
    labels = [Label(r"$\mathrm{Re}$", True), Label(r"$\mathrm{Im}$", True)]
    if r.scatter:
        labels.append(Label("the data's own scatter, two standard deviations"))
    lh = _top_height(labels)
    fig, ax = plt.subplots(1, 1, figsize=(6.2, 2.6 + lh))
    h = [ax.semilogx(f, 100 * r.residual.real, "o", color="C0", ms=3.2)[0],
         ax.semilogx(f, 100 * r.residual.imag, "s", color="C3", ms=3.0, mfc="none", mew=0.8)[0]]
    ax.axhline(0.0, color="0.4", lw=0.7)
    if r.scatter:
        h.append(ax.axhspan(-200 * r.scatter, 200 * r.scatter, color="0.88", zorder=0))
    _ylabel(ax, Label(r"$(K_{\mathrm{fit}} - K_{\mathrm{meas}}) / |K_{\mathrm{meas}}|$ (%)", True))
    _xlabel(ax, "frequency (Hz)")
    _top_legend(ax, labels, h)
    _lean(ax)
    _fit(fig, top=0.18 + lh)
    return fig


def _amplitude_figure(r: FitResult, plt):
    n = len(r.free)
    fig, axes = plt.subplots(n, 1, figsize=(6.2, 0.9 + 1.7 * n), sharex=True, squeeze=False)
    amps = np.array([a for a, _ in r.by_amplitude])
    for i, name in enumerate(r.free):
        ax = axes[i, 0]
        ps = [g.parameters[i] for _, g in r.by_amplitude]
        v = np.array([p.value for p in ps])
        lo = np.array([p.ci95[0] if p.ci95[0] is not None else np.nan for p in ps])
        hi = np.array([p.ci95[1] if p.ci95[1] is not None else np.nan for p in ps])
        ax.errorbar(amps, v, yerr=[v - lo, hi - v], fmt="o", color="C0", ms=3.5, capsize=2.5, lw=0.9)
        ax.set_xscale("log")
        t = latex_name(name)
        _ylabel(ax, Label(f"${t}$ ({ps[0].unit})", True) if t else Label(f"{name} ({ps[0].unit})"))
        _lean(ax)
    _xlabel(axes[-1, 0], "amplitude (m)")
    _fit(fig, top=0.25)
    return fig


def _draw(r: FitResult, folder: Path, suffixes: tuple[str, ...]) -> dict[str, str]:
    plt = _mpl()
    made = {}
    kinds = [("stiffness", _stiffness_figure), ("residuals", _residual_figure)]
    if r.by_amplitude:
        kinds.append(("amplitude", _amplitude_figure))
    for name, draw in kinds:
        try:
            fig = draw(r, plt)
            _finish(fig)
            _save(fig, folder, name, suffixes)
        except OSError as exc:
            if exc.errno in STORAGE:
                raise
            raise RenderError(f"figure {name}: {type(exc).__name__}: {exc}") from None
        except (ValueError, OverflowError, RuntimeError) as exc:
            raise RenderError(f"figure {name}: {type(exc).__name__}: {exc}") from None
        finally:
            plt.close("all")
        made[name] = name
    return made


# --------------------------------------------------------------------------- the folder

def _publish(tmp: Path, out: Path, *, force: bool, params) -> None:
    """Move the finished folder ``tmp`` to ``out``, in place of a previous fit there: all or nothing."""
    replace_folder(tmp, out, check=lambda: check_fit_folder(out, force=force, params=params),
                   foreign=fit_foreign_entries, what="fit")


def write_fit(r: FitResult, out: Path, formats: tuple[str, ...] = FORMATS, *, params: str, data: str,
              command: str, force: bool = False) -> list[Path]:
    """Write ``fitted.toml``, ``fit.json`` and the report in ``formats`` into ``out``; returns the files written.

    ``params`` and ``data`` are the names the documents cite, ``command`` the command line ``fitted.toml``'s
    comment quotes."""
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise OutputError(f"--format: unknown format {bad[0]!r} (allowed: {', '.join(FORMATS)})")
    out = Path(out)
    pfile = r.start.source if Path(r.start.source).is_file() else None
    texts = [f for f in ("md", "tex") if f in formats or (f == "tex" and "pdf" in formats)]
    suffixes = tuple(dict.fromkeys({"md": "svg", "tex": "pdf"}[f] for f in texts))
    with writing(out, "the fit"):
        check_fit_folder(out, force=force, params=pfile)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".derive-", dir=out.parent))
        tmp.chmod(0o777 & ~umask())
        try:
            (tmp / "fitted.toml").write_text(fitted_toml(r, params=params, data=data, command=command),
                                             encoding="utf-8")
            (tmp / "fit.json").write_text(to_json(r, params=params, data=data), encoding="utf-8")
            if texts:
                (tmp / "figures").mkdir()
                _draw(r, tmp / "figures", suffixes)
                ctx = fit_context(r, params=params, data=data, command=command)
                ctx["unicode"] = needs_unicode(ctx)
                for fmt in texts:
                    (tmp / f"fit.{fmt}").write_text(render_template(f"fit.{fmt}.j2", fmt, ctx), encoding="utf-8")
            if "pdf" in formats:
                compile_pdf(tmp, "fit")
                if "tex" not in formats:
                    (tmp / "fit.tex").unlink()
            (tmp / FIT_MARKER).write_text(json.dumps({"generator": f"derive {__version__}"}) + "\n",
                                          encoding="utf-8")
            _publish(tmp, out, force=force, params=pfile)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    return sorted(p for p in out.rglob("*") if p.is_file() and p.name != FIT_MARKER)
