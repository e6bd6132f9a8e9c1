"""Rendering for every document derive writes: the strict Jinja environments of the templates, the LaTeX
engine chosen for the text, and the compilation to PDF.

One environment per target format. Both are strict (an undefined name is an error, never an empty string)
and escape nothing by themselves: user text goes through the ``text`` filter (Markdown or LaTeX escaping),
derive's own notation through ``fmla``, numbers through ``num``. The LaTeX templates use the delimiters
``\\VAR{...}``, ``\\BLOCK{...}`` and ``\\#{...}`` (and ``%#`` line comments), which never clash with TeX.

Text beyond Latin-1 (Greek, Cyrillic) is typeset by LuaLaTeX with the Computer Modern Unicode fonts, the
rest by pdfLaTeX (five times faster to start): a template writes :func:`font_preamble` of
:func:`needs_unicode`, and :func:`compile_pdf` picks the engine from the preamble it finds.

>>> render_template("sweep.md.j2", "md", {}) # doctest: +IGNORE_EXCEPTION_DETAIL
Traceback (most recent call last):
derive.errors.RenderError: template sweep.md.j2 (line 1): 'title' is undefined
>>> environment("md").filters["text"]("[x](javascript:y)")
'\\\\[x\\\\](javascript:y)'
>>> needs_unicode("Hydraulic mount", "b_1"), needs_unicode("Гидроопора")
(False, True)
"""
from __future__ import annotations

import errno
import hashlib
import math
import os
import re
import shutil
import signal
import subprocess
import time
import unicodedata
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, Iterable

import jinja2

from ..core import notation
from ..core.cache import MISSING, lookup, store
from ..core.formatting import md_escape, num_tex, tex_escape
from ..errors import ParameterError, RenderError

__all__ = ["FORMATS", "templates_dir", "environment", "render_template", "needs_unicode", "font_preamble",
           "compile_pdf", "breakable", "LATEX_TIMEOUT", "DOCUMENT_FORMATS", "parse_formats", "one_line"]

FORMATS = ("md", "tex")
#: what ``--format`` may ask for, in ``derive report`` and ``derive sweep`` alike
DOCUMENT_FORMATS = ("md", "tex", "pdf")
#: seconds LaTeX may take for one document (latexmk's runs together) before it is stopped
LATEX_TIMEOUT = 600
#: what LaTeX leaves beside a document; removed after a run, failed or not
_BYPRODUCTS = ("aux", "log", "fls", "fdb_latexmk", "out", "toc", "xdv")

_FONTS = {
    True: "% beyond Latin-1 (Greek, Cyrillic): LuaLaTeX with Computer Modern Unicode, the look of the pdfLaTeX "
          "text\n\\usepackage{fontspec}\n\\setmainfont{CMU Serif}\n\\setsansfont{CMU Sans Serif}\n"
          "\\setmonofont{CMU Typewriter Text}",
    False: "\\usepackage[T1]{fontenc}\n\\usepackage[utf8]{inputenc}\n\\usepackage{lmodern}",
}


def templates_dir() -> Path:
    """The templates: installed as ``derive.templates``, or ``templates/`` beside the package in a checkout."""
    here = Path(__file__).resolve().parent.parent  # the derive package
    for cand in (here / "templates", here.parent / "templates"):
        if (cand / "report.md.j2").is_file():
            return cand
    try:
        p = Path(str(resources.files("derive.templates")))
        if (p / "report.md.j2").is_file():
            return p
    except (ModuleNotFoundError, TypeError):
        pass
    raise RenderError("cannot find the report templates (report.md.j2); reinstall derive")


def parse_formats(text: str | None) -> tuple[str, ...]:
    """The formats of a ``--format`` value (``"md,pdf"``), checked: the one parser of every command. ``None``
    (not given): Markdown and LaTeX, and the PDF when latexmk is installed. An unknown format is bad input
    (:class:`ParameterError`, exit 2).

    >>> parse_formats("md, pdf")
    ('md', 'pdf')
    >>> parse_formats("md,html")
    Traceback (most recent call last):
    derive.errors.ParameterError: --format: unknown format 'html' (allowed: md, tex, pdf)
    """
    if text is None:
        return DOCUMENT_FORMATS if shutil.which("latexmk") else ("md", "tex")
    formats = tuple(dict.fromkeys(f.strip() for f in str(text).split(",") if f.strip()))
    bad = [f for f in formats if f not in DOCUMENT_FORMATS]
    if bad:
        raise ParameterError("--format", "", f"unknown format {bad[0]!r} (allowed: {', '.join(DOCUMENT_FORMATS)})")
    return formats


def one_line(text) -> str:
    """``text`` with line breaks and other invisible characters written as ``\\uXXXX``: user text (a file name
    may hold a newline) never ends a paragraph, a table row or a heading of a document.

    >>> one_line("my\\n\\nmount.toml")
    'my\\\\u000a\\\\u000amount.toml'
    """
    return "".join(f"\\u{ord(c):04x}" if unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp") else c
                   for c in str(text))


def _num_or_dash(x, digits: int = 6) -> str:
    """A number as :func:`num_tex`, or ``--`` when it is missing or not finite (a sweep's NaN metric)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "--"
    return num_tex(x, digits)


@lru_cache(maxsize=None)
def environment(fmt: str) -> jinja2.Environment:
    """The strict Jinja environment of ``fmt`` (``md`` or ``tex``), shared: do not change it.

    Filters: ``text`` (user text, escaped for the format), ``fmla`` (derive's notation: words with $maths$),
    ``num`` (a number as LaTeX maths, :func:`derive.core.formatting.num_tex`), ``num_or_dash`` (the same, ``--``
    for a missing or non-finite value), ``verdict`` (holds / fails), ``code`` (text inside a Markdown code span:
    no backtick), ``alt`` (an image's alternative text), ``breakable`` (escaped LaTeX text that may break after
    a slash, an underscore or a dot). Global: ``font_preamble(unicode)``.
    """
    if fmt not in FORMATS:
        raise RenderError(f"unknown template format {fmt!r} (allowed: {', '.join(FORMATS)})")
    common: dict[str, Any] = dict(loader=jinja2.FileSystemLoader(str(templates_dir())),
                                  undefined=jinja2.StrictUndefined, keep_trailing_newline=True, trim_blocks=True,
                                  lstrip_blocks=True, autoescape=False)
    if fmt == "tex":
        env = jinja2.Environment(block_start_string=r"\BLOCK{", block_end_string="}", variable_start_string=r"\VAR{",
                                 variable_end_string="}", comment_start_string=r"\#{", comment_end_string="}",
                                 line_comment_prefix="%#", **common)
        env.filters["text"] = lambda t: tex_escape(one_line(t))
        env.filters["fmla"] = notation.tex
    else:
        env = jinja2.Environment(**common)
        env.filters["text"] = lambda t: md_escape(one_line(t))
        env.filters["fmla"] = notation.md
    env.filters["num"] = lambda x, digits=6: num_tex(x, digits)
    env.filters["num_or_dash"] = _num_or_dash
    env.filters["verdict"] = lambda ok: "holds" if ok else "fails"
    env.filters["breakable"] = breakable
    env.filters["code"] = lambda t: str(t).replace("`", "'")  # inside a code span or fence
    env.filters["alt"] = lambda t: md_escape(notation.plain(t))  # an image's alternative text
    env.globals["font_preamble"] = font_preamble
    return env


def breakable(escaped: str) -> str:
    """Escaped LaTeX text (a file name, a TOML line) that may break after a slash, an underscore or a dot."""
    return (escaped.replace("/", "/\\allowbreak{}").replace("\\_", "\\_\\allowbreak{}")
            .replace(".", ".\\allowbreak{}"))


def render_template(name: str, fmt: str, data: dict[str, Any]) -> str:
    """The template ``name`` (e.g. ``sweep.tex.j2``) rendered in ``fmt`` with ``data``; a template error is a
    :class:`RenderError` naming the template and the line."""
    try:
        return environment(fmt).get_template(name).render(**data)
    except jinja2.TemplateError as exc:
        where = f" (line {exc.lineno})" if getattr(exc, "lineno", None) else ""
        raise RenderError(f"template {name}{where}: {exc}") from None


def needs_unicode(*texts: Any) -> bool:
    """Does any of ``texts`` (strings, or lists, tuples and dicts of them, walked) go beyond Latin-1? Then
    LuaLaTeX with Unicode fonts (CMU: Latin, Greek, Cyrillic) must typeset the document."""
    return any(ord(ch) > 0xFF for t in _strings(texts) for ch in t)


def _strings(obj) -> Iterable[str]:
    if isinstance(obj, str):
        yield obj
    elif isinstance(obj, dict):
        for k, v in obj.items():
            yield from _strings(k)
            yield from _strings(v)
    elif isinstance(obj, (list, tuple, set, frozenset)):
        for v in obj:
            yield from _strings(v)


def font_preamble(unicode: bool) -> str:
    """The preamble lines that choose the fonts: fontspec and CMU for LuaLaTeX, or T1, inputenc and Latin
    Modern for pdfLaTeX (:func:`compile_pdf` takes fontspec as the sign of LuaLaTeX)."""
    return _FONTS[bool(unicode)]


def compile_pdf(folder: Path, name: str, *, timeout: float = LATEX_TIMEOUT) -> Path:
    """``folder/name.tex`` compiled to ``folder/name.pdf`` by pdfLaTeX (LuaLaTeX when the preamble loads
    fontspec), run as latexmk runs it (the same bytes, a draft first run; none when an earlier run of the same
    document kept its cross-references in derive's cache), without shell escape, reading and writing only
    inside ``folder`` (and TeX's own files), dates fixed (the same bytes on every run). A failure is a
    :class:`RenderError` with the log's first ``!`` line, or, when the disk is full, an ``OSError`` ENOSPC (an
    output error, exit 5, through :func:`derive.errors.writing`); a run past ``timeout`` seconds is stopped (with its
    TeX processes). LaTeX's byproducts (aux, log, ...) are removed either way, and the PDF after a failure."""
    folder = Path(folder)
    if shutil.which("latexmk") is None:  # the documented requirement (TeX Live's tools), checked as before
        raise RenderError("PDF asked for but latexmk is not installed (install TeX Live: latexmk, "
                          "texlive-latex-recommended, texlive-latex-extra)")
    source = folder / f"{name}.tex"
    unicode = "fontspec" in source.read_text(encoding="utf-8").split(r"\begin{document}")[0]
    if unicode and shutil.which("lualatex") is None:
        raise RenderError(f"the text of {name}.tex needs LuaLaTeX (Greek, Cyrillic, ...), which is not installed "
                          "(Debian: texlive-luatex fonts-cmu)")
    # dates fixed (the same bytes on every run); TeX reads and writes nothing outside the folder but its own
    # files (kpathsea's paranoid mode: no absolute paths, no .., no dot files), whatever a document asks
    env = {**os.environ, "SOURCE_DATE_EPOCH": "0", "FORCE_SOURCE_DATE": "1", "openin_any": "p", "openout_any": "p"}
    engine = shutil.which("lualatex" if unicode else "pdflatex")
    if engine is None:
        raise RenderError(f"PDF asked for but {'lualatex' if unicode else 'pdflatex'} is not installed (install TeX "
                          "Live: texlive-latex-recommended, texlive-latex-extra)")
    # the engine run as latexmk runs it, until its cross-reference files (aux, out, toc) and the log stop asking
    # for another run; the first run in draft mode (no PDF written, no figure embedded: it only writes those
    # files), a third less work than latexmk's two full runs, the same bytes
    # A run of the same document (its text, its figures, the same engine and derive) settled on cross-reference
    # files that an earlier run kept (derive.core.cache): with them the first run is the last (it reads
    # them, writes them unchanged and asks for no other run: the very run that made the earlier PDF)
    cmd = [engine, "-interaction=nonstopmode", "-halt-on-error", "-no-shell-escape", f"{name}.tex"]
    deadline = time.monotonic() + timeout
    done = False
    key = _inputs_key(folder, name, engine)
    seeded = lookup("latex-refs", key)
    seeded = seeded if isinstance(seeded, tuple) and len(seeded) == len(_REFS) else MISSING
    try:
        if seeded is not MISSING:
            _put_cross_refs(folder, name, seeded)
        state = _cross_refs(folder, name)
        for run in range(_MAX_RUNS):
            draft = run == 0 and seeded is MISSING
            out = _engine_run(cmd[:1] + (["-draftmode"] if draft else []) + cmd[1:], folder, env, deadline,
                              timeout, name)
            now = _cross_refs(folder, name)
            if not draft and now == state and not _RERUN.search(out):
                break
            state = now
        else:
            raise RenderError(f"LaTeX did not settle on {name}.tex in {_MAX_RUNS} runs (cross-references keep "
                              "changing)")
        done = True
        if now != seeded:
            store("latex-refs", key, now)
    finally:
        for ext in _BYPRODUCTS if done else (*_BYPRODUCTS, "pdf"):  # no PDF but a whole one
            (folder / f"{name}.{ext}").unlink(missing_ok=True)
    return folder / f"{name}.pdf"


#: runs of the engine at most (latexmk's default), the first in draft mode
_MAX_RUNS = 5
#: what LaTeX and its packages log when the document needs another run (latexmk's own test, and its words)
_RERUN = re.compile(r"(Rerun to get|Rerun LaTeX|Label\(s\) may have changed|Please rerun LaTeX|"
                    r"Table widths have changed)")


#: the files a LaTeX run reads back in the next one
_REFS = ("aux", "out", "toc", "lof", "lot")


def _cross_refs(folder: Path, name: str) -> tuple:
    """The files a LaTeX run reads back in the next one, as they are now."""
    out = []
    for ext in _REFS:
        f = folder / f"{name}.{ext}"
        out.append(f.read_bytes() if f.is_file() else None)
    return tuple(out)


def _put_cross_refs(folder: Path, name: str, refs: tuple) -> None:
    """Write the cross-reference files ``refs`` (as :func:`_cross_refs` returns them) into ``folder``."""
    for ext, data in zip(_REFS, refs):
        if data is not None:
            (folder / f"{name}.{ext}").write_bytes(data)


#: what a document may include beside it (its figures, TeX sources): the files :func:`_inputs_key` digests
_INCLUDABLE = ("pdf", "png", "jpg", "jpeg", "eps", "tex", "sty", "cls", "bbl", "bib", "ltx")


def _inputs_key(folder: Path, name: str, engine: str) -> str:
    """Everything a LaTeX run of ``folder/name.tex`` reads that can change its cross-references, as a digest:
    the document, every file beside it that it may include (figures, TeX sources), the engine's file."""
    h = hashlib.sha256()
    st = os.stat(engine)
    h.update(f"{os.path.realpath(engine)}|{st.st_size}|{st.st_mtime_ns}\0".encode())
    h.update((folder / f"{name}.tex").read_bytes() + b"\0")
    for root, dirs, files in os.walk(folder):
        dirs.sort()
        for f in sorted(files):
            path = Path(root, f)
            rel = path.relative_to(folder).as_posix()
            if path.suffix.lower()[1:] not in _INCLUDABLE or (path.parent == folder and path.stem == name):
                continue  # not for \includegraphics or \input; the document itself, its (earlier) PDF
            h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _engine_run(cmd: list[str], folder: Path, env: dict, deadline: float, timeout: float, name: str) -> str:
    """One run of the TeX engine in ``folder``; its terminal output. A failure raises (see :func:`compile_pdf`)."""
    # its own process group: a timeout or a stop ends the TeX run and whatever it started
    proc = subprocess.Popen(cmd, cwd=folder, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, errors="replace", env=env, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=max(0.0, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        _end(proc)
        raise RenderError(f"LaTeX took more than {timeout:g} s on {name}.tex and was stopped") from None
    except BaseException:  # Ctrl-C, SIGTERM: no TeX process outlives derive
        _end(proc)
        raise
    if proc.returncode != 0:
        log = folder / f"{name}.log"
        lines = log.read_text(errors="replace").splitlines() if log.exists() else out.splitlines()
        if _disk_full(folder, lines + out.splitlines()):  # the disk, not the document: an output error (exit 5)
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        err = next((ln for ln in lines if ln.startswith("!")), lines[-1] if lines else "no log")
        raise RenderError(f"LaTeX failed on {name}.tex: {err.strip()}")
    return out


#: what TeX and latexmk say when the disk refuses a write (TeX names no errno)
_FULL = ("No space left on device", "fwrite() failed", "fflush() failed", "I can't write on file",
         "Disk quota exceeded")
#: free bytes below which a failed LaTeX run is taken as the disk's doing: a run truncated by a full disk fails in
#: many ways (a cut .aux read back as "Unicode character", a PDF cut short), and it writes a few MB
_LOW_SPACE = 2**20


def _disk_full(folder: Path, lines: list[str]) -> bool:
    """Did a failed LaTeX run in ``folder`` fail because the disk is full (its messages, or hardly any space)?"""
    if any(w in ln for ln in lines for w in _FULL):
        return True
    try:
        st = os.statvfs(folder)
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < _LOW_SPACE


def _end(proc: subprocess.Popen) -> None:
    """Stop a LaTeX run and every process of its group."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()
