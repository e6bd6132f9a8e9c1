"""``derive report``: the sections of :mod:`derive.outputs.sections` laid out by strict Jinja templates in
Markdown and LaTeX (and the PDF).

Maths is LaTeX holding the Latexer's placeholders for user names, finished per format; every text is a
notation string, escaped by each template's ``fmla`` filter. Reports are built in a temporary folder and moved
into place only when complete, so a failure leaves the previous report untouched.
"""
from __future__ import annotations

import json
import shutil
import tempfile
import time
from dataclasses import asdict
from pathlib import Path
from typing import Callable

from .. import __version__
from ..core.analysis import Analysis, to_json
from ..errors import writing
from ..guard import MARKER, check_report_folder, foreign_entries, is_derive_notebook, replace_folder, umask
from . import figures, sections
from .painter import Painter
from .render import DOCUMENT_FORMATS, compile_pdf, needs_unicode, one_line, parse_formats, render_template, \
    templates_dir
from .formulas import MATRIX_BUDGET, TERM_BUDGET
from .sections import Report

__all__ = ["context", "render", "write_report", "Written", "templates_dir", "FORMATS", "MARKER", "TERM_BUDGET",
           "MATRIX_BUDGET"]

FORMATS = DOCUMENT_FORMATS
_FIGURES = "figures"


# --------------------------------------------------------------------------- the content

def context(a: Analysis, *, title: str | None = None) -> Report:
    """Everything the report shows, as data: the sections of :mod:`derive.outputs.sections`."""
    return sections.build(a, title)


# --------------------------------------------------------------------------- rendering

def render(a: Analysis, fmt: str, *, title: str | None = None, ctx: Report | None = None) -> str:
    """The report text in ``md`` or ``tex``."""
    rep = ctx if ctx is not None else context(a, title=title)
    data = rep.latexer.finish_all({k: v for k, v in asdict(rep).items() if k != "latexer"}, fmt)
    data["source"] = one_line(data["source"])  # a file name may hold a line break: never a paragraph's end
    # the engine follows the user's text (derive's own words are typeset by pdfLaTeX's inputenc)
    m = a.model
    data["unicode"] = needs_unicode(rep.title, list(m.values()), [v.name for v in m.variants],
                                    [ld.symbol for v in m.variants for ld in v.loads], rep.source)
    return render_template(f"report.{fmt}.j2", fmt, data)


def _publish(tmp: Path, out: Path, *, force: bool = False, params=None) -> list[str]:
    """Move the finished report ``tmp`` to ``out``, in place of a previous report there: all or nothing.
    Returns the names of the previous report's files that were kept (see below).

    The previous report is checked again once it is moved aside (a file put in it meanwhile is never deleted),
    and the notebooks derive wrote beside it are kept unless regenerated, as is every report file and figure
    this report does not rewrite (``--format md`` keeps the PDF and the LaTeX). A Ctrl-C or SIGTERM meanwhile takes
    effect right after (between the two renames it would leave neither report in place); a failed move puts
    the previous report back.
    """
    def carry(old: Path, tmp: Path) -> list[str]:
        for f in old.iterdir():  # regular files only (checked): links were refused above
            if f.suffix == ".ipynb" and is_derive_notebook(f) and not (tmp / f.name).exists():
                shutil.copy2(f, tmp / f.name, follow_symlinks=False)
        if (old / "sweep").is_dir() and not (tmp / "sweep").exists():  # derive sweep's, checked above
            shutil.copytree(old / "sweep", tmp / "sweep", symlinks=True)
        return _keep_unwritten(old, tmp)

    return replace_folder(tmp, out, check=lambda: check_report_folder(out, force=force, params=params),
                          foreign=foreign_entries, what="report", carry=carry)


def _keep_unwritten(old: Path, tmp: Path) -> list[str]:
    """Copy into the new report ``tmp`` the previous report's files (``old``, checked: derive's own, no links)
    that it does not rewrite: the PDF and LaTeX after ``--format md``, the figures only they use. Returns their
    names."""
    kept, uses = [], set()
    for name, figure_type in (("report.md", ".svg"), ("report.tex", ".pdf"), ("report.pdf", None)):  # a PDF holds its own
        if (old / name).is_file() and not (tmp / name).exists():
            shutil.copy2(old / name, tmp / name, follow_symlinks=False)
            kept.append(name)
            uses.add(figure_type)
    uses.discard(None)
    if uses and (old / _FIGURES).is_dir():  # the figures of the kept documents (never stale ones of a third type)
        (tmp / _FIGURES).mkdir(exist_ok=True)
        for f in sorted((old / _FIGURES).iterdir()):
            if f.is_file() and f.suffix in uses and not (tmp / _FIGURES / f.name).exists():
                shutil.copy2(f, tmp / _FIGURES / f.name, follow_symlinks=False)
                kept.append(f"{_FIGURES}/{f.name}")
    return kept


def _build(a: Analysis, tmp: Path, formats: tuple[str, ...], title: str | None,
           say: Callable[[str], None], painter) -> None:
    """Write the whole report into ``tmp`` (figures by ``painter``), ready to be published."""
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
        compile_pdf(tmp, "report")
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
    say = log or (lambda _msg: None)
    formats = parse_formats(",".join(formats))  # an unknown format is bad input (exit 2), as on the command line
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
            kept = _publish(tmp, out, force=force, params=params)
        except BaseException:
            painter.close(kill=True)  # first: nothing may draw into the folder once it is removed
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        finally:
            if own:
                painter.close()
    return Written(sorted(p for p in out.rglob("*") if p.is_file() and p.name != MARKER), kept)


class Written(list):
    """The files of a report folder after :func:`write_report` (a sorted list of paths); ``kept`` names those
    of the previous report that this one did not rewrite and that were kept (``report.pdf`` when only Markdown
    was asked for)."""

    def __init__(self, files, kept=()):
        super().__init__(files)
        self.kept = tuple(kept)
