"""Build the report of every network of the corpus and check its typesetting (issue 18).

``python tests/corpus_check.py OUTDIR [NAME ...] [-j N]`` builds every corpus report (or the named ones) into
``OUTDIR/<name>/`` and prints a table of the problems found, then the worst examples; exit 1 when any.

API (the test imports this file):

- :func:`corpus` the corpus as ``{name: parameter file}`` (the presets ``paper``, ``hydromount`` and every
  ``tests/data/corpus/*.toml``); :data:`PAGE_LIMITS` the page budget of some of them.
- :func:`build` runs ``derive report PARAMS --out OUTDIR --format md,tex,pdf`` in a subprocess, derive told to
  keep the log of its LaTeX run (``derive/outputs/render.py``: ``compile_pdf`` removes it), which goes to
  ``_latex/``; when derive fails it builds ``md,tex`` only and runs LaTeX the way derive does
  (:func:`compile_log`, ``-outdir=_latex``), so the log shows why.
  It writes ``OUTDIR/_build.json`` (exit codes, stderr, seconds).
- :func:`check_report` the list of problems of a built report folder (empty: fine). Each problem is one
  line, ``"<check>: <file>[:<line>]: <what>"``; the checks are in :data:`CHECKS`.
- The pure checkers behind it, each on text: :func:`log_problems`, :func:`figure_problems`,
  :func:`name_problems`, :func:`dot_zero_problems`, :func:`section_problems`, and the parsers
  :func:`tex_math_spans`, :func:`md_math_spans`, :func:`tex_sections`, :func:`md_sections`.

>>> tex = r"The $\\mathrm{engine}$ and $x_{engine}$ at $62000.0$, engine."
>>> [p.split(": ", 1)[0] for p in name_problems(tex, ["engine"]) + dot_zero_problems(tex)]
['split-name', 'dot-zero']
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
CORPUS_DIR = HERE / "data" / "corpus"
#: reports with a page budget
PAGE_LIMITS = {"chain12": 16}
#: an overfull \hbox up to this much is invisible (TeX's own \hfuzz is 0.1pt)
HBOX_TOLERANCE_PT = 2.0
#: the checks, in the order of the table's columns
CHECKS = ("build", "pdf", "latex-error", "overfull-hbox", "overfull-vbox", "type3", "figure", "split-name",
          "dot-zero", "sections", "pages")
_SIGNATURE = ("build.json", "_latex")

MATH_ENVS = frozenset(f"{e}{s}" for e in ("equation", "align", "alignat", "gather", "multline", "flalign",
                                         "eqnarray", "displaymath", "math", "dmath") for s in ("", "*"))
#: groups whose content is not maths set letter by letter: upright words, text, or no typesetting at all
_WORD_GROUPS = ("mathrm", "text", "textrm", "textup", "textnormal", "textsf", "texttt", "textbf", "textit",
                "operatorname", "operatorname*", "mathsf", "mathtt", "mbox", "hbox", "emph",
                "begin", "end", "label", "ref", "eqref", "tag", "tag*", "hypertarget", "hyperlink", "url",
                "href", "includegraphics")
_WORD_GROUP_RE = re.compile(r"\\(" + "|".join(map(re.escape, sorted(_WORD_GROUPS, key=len, reverse=True)))
                            + r")\s*(?:\[[^\]]*\]\s*)?$")


def corpus() -> dict[str, Path]:
    """``{name: parameter file}``: the two presets, then the corpus files by name."""
    from derive.core.model import preset_path

    out = {"paper": Path(preset_path("paper")), "hydromount": Path(preset_path("hydromount"))}
    for p in sorted(CORPUS_DIR.glob("*.toml")):
        out[p.stem] = p
    return out


# ----------------------------------------------------------------------------------------------------- build


#: the ``derive`` command keeping its LaTeX log: the report's PDF and the log checked come from one LaTeX run,
#: derive's own (its other byproducts removed as always); the log is moved to ``_latex/report.log``
_KEEP_LOG = ("import sys\n"
             "import derive.outputs.render as r\n"
             "assert 'log' in r._BYPRODUCTS, r._BYPRODUCTS  # derive still removes the log: keep it\n"
             "r._BYPRODUCTS = tuple(x for x in r._BYPRODUCTS if x != 'log')\n"
             "from derive.cli import run\n"
             "sys.argv[0] = 'derive'\n"
             "sys.exit(run())\n")


def _latex_env() -> dict[str, str]:
    return {**os.environ, "SOURCE_DATE_EPOCH": "0", "FORCE_SOURCE_DATE": "1"}


def uses_unicode_engine(tex: str) -> bool:
    """derive's own rule: LuaLaTeX when the preamble loads fontspec, else pdfLaTeX."""
    return "fontspec" in tex.split(r"\begin{document}")[0]


def compile_log(folder: Path, *, timeout: float = 600) -> tuple[int, Path]:
    """LaTeX ``folder/report.tex`` as derive does, into ``folder/_latex/``; returns (exit code, log path)."""
    folder = Path(folder)
    tex = (folder / "report.tex").read_text(encoding="utf-8")
    out = folder / "_latex"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir()
    cmd = ["latexmk", "-lualatex" if uses_unicode_engine(tex) else "-pdf", "-interaction=nonstopmode",
           "-halt-on-error", "-no-shell-escape", f"-outdir={out.name}", "report.tex"]
    res = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, env=_latex_env(), timeout=timeout)
    return res.returncode, out / "report.log"


def _derive_here(args: list[str]) -> subprocess.CompletedProcess:
    """``derive ARGS`` in this process (:func:`derive.cli.main`, what the ``derive`` command runs after its
    signal handlers), the LaTeX log kept as :data:`_KEEP_LOG` keeps it: the same report, the same LaTeX run,
    without starting Python and importing derive again (~1 s a report); LaTeX keeps derive's own deadline."""
    import contextlib
    import io

    import derive.outputs.render as r
    from derive.cli import main

    assert "log" in r._BYPRODUCTS, r._BYPRODUCTS  # derive still removes the log: keep it
    saved, r._BYPRODUCTS = r._BYPRODUCTS, tuple(x for x in r._BYPRODUCTS if x != "log")
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(args)
    finally:
        r._BYPRODUCTS = saved
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


def build(params: str | Path, outdir: str | Path, *, timeout: float = 600, in_process: bool = False) -> dict:
    """Build the report of ``params`` into ``outdir`` (new, or one this function built: it is replaced) and
    keep the LaTeX log; returns what ``outdir/_build.json`` holds. ``in_process``: derive runs in this process
    (:func:`_derive_here`, for the tests), else as a command in a subprocess."""
    outdir = Path(outdir)
    if outdir.exists():
        if not (outdir / "_build.json").exists() and any(outdir.iterdir()):
            raise RuntimeError(f"{outdir}: not a folder built by corpus_check.build; refusing to replace it")
        shutil.rmtree(outdir)
    outdir.parent.mkdir(parents=True, exist_ok=True)
    info: dict = {"params": str(params)}
    t0 = time.perf_counter()
    cmd = [sys.executable, "-c", _KEEP_LOG, "report", str(params), "--out", str(outdir), "--format", "md,tex,pdf"]

    def derive_(cmd):
        if in_process:
            return _derive_here(cmd[3:])
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=outdir.parent)

    res = derive_(cmd)
    info.update(rc=res.returncode, stderr=res.stderr[-4000:], seconds=round(time.perf_counter() - t0, 2))
    if res.returncode == 0 and (outdir / "report.log").is_file():  # derive's own LaTeX run: its log kept
        (outdir / "_latex").mkdir()
        (outdir / "report.log").rename(outdir / "_latex" / "report.log")
        info["latex_rc"], info["latex_seconds"] = 0, "in derive's run"
    if res.returncode != 0:  # the text of the report still shows what went wrong
        shutil.rmtree(outdir, ignore_errors=True)
        res2 = derive_([*cmd[:-1], "md,tex"])
        info.update(rc_md_tex=res2.returncode, stderr_md_tex=res2.stderr[-2000:])
    outdir.mkdir(parents=True, exist_ok=True)
    if (outdir / "report.tex").exists() and not (outdir / "_latex" / "report.log").exists():
        t1 = time.perf_counter()
        try:
            info["latex_rc"], _ = compile_log(outdir, timeout=timeout)
        except subprocess.TimeoutExpired:
            info["latex_rc"] = "timeout"
        info["latex_seconds"] = round(time.perf_counter() - t1, 2)
    (outdir / "_build.json").write_text(json.dumps(info, indent=1) + "\n", encoding="utf-8")
    return info


# --------------------------------------------------------------------------------------------- TeX parsing


def strip_tex_comments(tex: str) -> str:
    """``tex`` with every comment blanked (same length, same line breaks: offsets and lines stay valid)."""
    def blank(m: re.Match) -> str:
        return m.group(1) + " " * (len(m.group(0)) - len(m.group(1)))
    return re.sub(r"((?:^|[^\\])(?:\\\\)*)%[^\n]*", blank, tex, flags=re.M)


def _find_unescaped(s: str, token: str, start: int) -> int:
    i = start
    while True:
        i = s.find(token, i)
        if i < 0:
            return -1
        k = i
        while k > 0 and s[k - 1] == "\\":
            k -= 1
        if (i - k) % 2 == 0:
            return i
        i += 1


def _dollar_span(s: str, i: int, spans: list[tuple[int, int]]) -> int:
    """The ``$..$`` or ``$$..$$`` maths opening at ``s[i]``: its span appended, the index after it returned."""
    d = 2 if s.startswith("$$", i) else 1
    e = _find_unescaped(s, "$" * d, i + d)
    e = len(s) if e < 0 else e
    spans.append((i + d, e))
    return e + d


def tex_math_spans(tex: str) -> list[tuple[int, int]]:
    """The (start, end) offsets of the maths of a LaTeX text: ``$..$``, ``$$..$$``, ``\\(..\\)``, ``\\[..\\]``
    and the display environments (equation, align, gather, multline, ..., starred or not). Comments are
    skipped; ``\\text{...}`` inside maths stays part of the span (see :func:`word_group_mask`).

    >>> t = r"a $x$ b \\[y\\] \\begin{align*}z\\end{align*} \\$ % $w$"
    >>> [t[i:j] for i, j in tex_math_spans(t)]
    ['x', 'y', 'z']
    """
    s = strip_tex_comments(tex)
    spans: list[tuple[int, int]] = []
    i, n = 0, len(s)
    while i < n:
        c = s[i]
        if c == "\\":
            m = re.match(r"\\begin\{([^}]*)\}", s[i:i + 40])
            if m:
                env = m.group(1)
                if env in MATH_ENVS:
                    a = i + m.end()
                    e = s.find(r"\end{" + env + "}", a)
                    e = n if e < 0 else e
                    spans.append((a, e))
                    i = e + len(env) + 6
                    continue
                i += m.end()
                continue
            nxt = s[i + 1:i + 2]
            if nxt in ("(", "["):
                close = s.find("\\" + (")" if nxt == "(" else "]"), i + 2)
                close = n if close < 0 else close
                spans.append((i + 2, close))
                i = close + 2
                continue
            i += 2
            continue
        if c == "$":
            i = _dollar_span(s, i, spans)
            continue
        i += 1
    return spans


def md_math_spans(md: str) -> list[tuple[int, int]]:
    """The maths of a Markdown text: fenced ```` ```math ```` blocks, ``$$..$$`` and ``$..$``; other fenced
    blocks and inline code are skipped.

    >>> t = "a $x$ `$no$` b\\n```math\\ny\\n```\\n```\\n$no$\\n```\\n\\\\$ $$z$$"
    >>> [t[i:j].strip() for i, j in md_math_spans(t)]
    ['x', 'y', 'z']
    """
    spans: list[tuple[int, int]] = []
    i, n = 0, len(md)
    while i < n:
        if md.startswith("```", i) and (i == 0 or md[i - 1] == "\n"):
            eol = md.find("\n", i)
            eol = n if eol < 0 else eol
            lang = md[i + 3:eol].strip()
            e = md.find("\n```", eol)
            e = n if e < 0 else e
            if lang == "math":
                spans.append((eol + 1, e))
            close = md.find("\n", e + 1)
            i = n if close < 0 else close + 1
            continue
        c = md[i]
        if c == "\\":
            i += 2
            continue
        if c == "`":
            run = re.match(r"`+", md[i:]).group(0)
            e = md.find(run, i + len(run))
            i = n if e < 0 else e + len(run)
            continue
        if c == "$":
            i = _dollar_span(md, i, spans)
            continue
        i += 1
    return spans


def word_group_mask(text: str, start: int, end: int) -> list[tuple[int, int]]:
    """Inside ``text[start:end]`` (maths), the offset ranges in a ``\\mathrm{..}``, ``\\text{..}`` (or a like
    group: upright words, text, or a label that is not typeset)."""
    ranges: list[tuple[int, int]] = []
    stack: list[tuple[int, bool]] = []
    i = start
    while i < end:
        c = text[i]
        if c == "\\":
            i += 2
            continue
        if c == "{":
            word = bool(_WORD_GROUP_RE.search(text[max(start, i - 40):i]))
            stack.append((i, word))
        elif c == "}" and stack:
            a, word = stack.pop()
            if word and not any(w for _, w in stack):
                ranges.append((a, i))
        i += 1
    for a, word in stack:  # an unclosed group runs to the end of the maths
        if word:
            ranges.append((a, end))
            break
    return ranges


def _line_of(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def _excerpt(text: str, pos: int, width: int = 30) -> str:
    return text[max(0, pos - width):pos + width].replace("\n", " ")


# ------------------------------------------------------------------------------------------------ checkers


def checked_words(names) -> list[str]:
    """The names whose letters must never be set as separate maths letters: plain words of 2+ letters
    (``engine``, ``fluid``, ``mu``), and the word labels of underscore names (``k_rubber``: ``rubber``;
    ``k_front_left``: ``front``, ``left``)."""
    out: list[str] = []
    for nm in names:
        parts = [nm] if "_" not in nm else nm.split("_")[1:]
        for p in parts:
            if re.fullmatch(r"[A-Za-z]{2,}", p) and p not in out:
                out.append(p)
    return out


def name_problems(text: str, names, *, file: str = "report.tex", markdown: bool = False) -> list[str]:
    """A multi-letter name split into a subscript (``e_{ngine}``) or set as a product of letters (``engine``
    in maths outside ``\\mathrm{}``/``\\text{}``): one problem per occurrence.

    >>> name_problems(r"$\\mathrm{fluid}$, fluid, $\\text{the fluid}$", ["fluid"])
    []
    >>> for p in name_problems(r"$f_{luid} + x_{fluid}$", ["fluid"]): print(p.split("   [")[0])
    split-name: report.tex:1: 'fluid' split into a subscript: f_{luid}
    split-name: report.tex:1: 'fluid' set as a product of letters (not in \\mathrm{} or \\text{})
    """
    spans = md_math_spans(text) if markdown else tex_math_spans(text)
    src = text if markdown else strip_tex_comments(text)
    out: list[str] = []
    for w in checked_words(names):
        bare = re.compile(r"(?<![A-Za-z\\])" + re.escape(w) + r"(?![A-Za-z])")
        splits = [re.compile(r"(?<![A-Za-z\\])" + re.escape(w[:k]) + r"\s*_\s*(?:\{\s*" + re.escape(w[k:])
                             + r"\s*\}|" + re.escape(w[k:]) + r"(?![A-Za-z]))") for k in range(1, len(w))]
        for a, b in spans:
            seg = src[a:b]
            for rx in splits:
                for m in rx.finditer(seg):
                    pos = a + m.start()
                    out.append(f"split-name: {file}:{_line_of(text, pos)}: '{w}' split into a subscript: "
                               f"{m.group(0)}   [{_excerpt(src, pos)}]")
            if w not in seg:
                continue
            words = word_group_mask(src, a, b)
            for m in bare.finditer(seg):
                pos = a + m.start()
                if any(x < pos < y for x, y in words):
                    continue
                out.append(f"split-name: {file}:{_line_of(text, pos)}: '{w}' set as a product of letters "
                           f"(not in \\mathrm{{}} or \\text{{}})   [{_excerpt(src, pos)}]")
    return out


_DOT_ZERO = re.compile(r"(?<![\d.])\d+\.0(?!\d)")


def dot_zero_problems(text: str, *, file: str = "report.tex", markdown: bool = False) -> list[str]:
    """A number written with a useless ``.0`` (``62000.0``, ``1.0 \\lambda``) in maths.

    >>> [p.split("   [")[0] for p in dot_zero_problems(r"$62000.0 + 1.05 + 2.0e5 + 1.00$ and 3.0 in text")]
    ['dot-zero: report.tex:1: 62000.0', 'dot-zero: report.tex:1: 2.0']
    """
    spans = md_math_spans(text) if markdown else tex_math_spans(text)
    src = text if markdown else strip_tex_comments(text)
    out = []
    for a, b in spans:
        for m in _DOT_ZERO.finditer(src, a, b):
            where = f"{file}:{_line_of(text, m.start())}"
            out.append(f"dot-zero: {where}: {m.group(0)}   [{_excerpt(src, m.start())}]")
    return out


def figure_problems(tex: str, *, file: str = "report.tex") -> list[str]:
    r"""Every ``\includegraphics`` must be inside a figure environment that has a ``\caption``.

    >>> figure_problems(r"\begin{figure}\includegraphics{a}\caption{A}\end{figure}")
    []
    >>> figure_problems(r"\begin{center}\includegraphics{b.pdf}\end{center}")
    ['figure: report.tex:1: b.pdf is not in a figure environment']
    """
    s = strip_tex_comments(tex)
    env = r"\\begin\{(figure\*?|wrapfigure|SCfigure)\}.*?\\end\{\1\}"
    figs = [(m.start(), m.end()) for m in re.finditer(env, s, flags=re.S)]
    out = []
    for m in re.finditer(r"\\includegraphics\s*(?:\[[^\]]*\])?\s*\{([^}]*)\}", s):
        where = f"figure: {file}:{_line_of(tex, m.start())}: {m.group(1)}"
        fig = next(((a, b) for a, b in figs if a < m.start() < b), None)
        if fig is None:
            out.append(f"{where} is not in a figure environment")
        elif not re.search(r"\\caption\s*(?:\[[^\]]*\])?\s*\{", s[fig[0]:fig[1]]):
            out.append(f"{where} is in a figure without \\caption")
    return out


_OVERFULL = re.compile(r"^Overfull \\([hv])box \((-?[\d.]+)pt too (wide|high)\)\s*(.*)$")


def overfull_boxes(log: str) -> list[dict]:
    """Every overfull box of a LaTeX log: ``{"box": "h"|"v", "pt": float, "where": str, "lines": (a, b)|None,
    "content": str}``."""
    out = []
    lines = log.splitlines()
    for k, ln in enumerate(lines):
        m = _OVERFULL.match(ln)
        if not m:
            continue
        where = m.group(4)
        rng = re.search(r"lines (\d+)--(\d+)", where) or re.search(r"line (\d+)", where)
        span = (int(rng.group(1)), int(rng.group(rng.lastindex))) if rng else None
        content = lines[k + 1].strip() if k + 1 < len(lines) else ""
        shipped = re.findall(r"\[(\d+)(?=[\s\]<{]|$)", "\n".join(lines[:k]))
        out.append({"box": m.group(1), "pt": float(m.group(2)), "where": where, "lines": span,
                    "content": content, "page": int(shipped[-1]) + 1 if shipped else 1})
    return out


def log_problems(log: str, tex: str | None = None, *, file: str = "report.log") -> list[str]:
    r"""Errors (lines starting with ``!``), overfull \hbox wider than 2pt, any overfull \vbox.

    >>> log = ("! Undefined control sequence.\nl.12 \\foo\nOverfull \\hbox (12.3pt too wide) in paragraph at "
    ...        "lines 2--3\n[]a\nOverfull \\hbox (0.5pt too wide) detected at line 9\n")
    >>> for p in log_problems(log, "x\nlong line\n"): print(p.replace("   [", "\n   ["))
    latex-error: report.log: ! Undefined control sequence. (l.12 \foo)
    overfull-hbox: report.log: 12.3pt too wide in paragraph at lines 2--3 (page 1)
       [report.tex: l.2: long line]
    """
    out = []
    lines = log.splitlines()
    for k, ln in enumerate(lines):
        if ln.startswith("!"):
            ctx = next((x.strip() for x in lines[k + 1:k + 12] if re.match(r"l\.\d+", x)), "")
            out.append(f"latex-error: {file}: {ln.strip()}" + (f" ({ctx})" if ctx else ""))
    src = tex.splitlines() if tex is not None else []
    for box in overfull_boxes(log):
        if box["box"] == "h" and box["pt"] <= HBOX_TOLERANCE_PT:
            continue
        text = _source_text(src, box["lines"]) if box["lines"] and src else ""
        kind = "overfull-hbox" if box["box"] == "h" else "overfull-vbox"
        unit = "wide" if box["box"] == "h" else "high"
        out.append(f"{kind}: {file}: {box['pt']:g}pt too {unit} {box['where']} (page {box['page']})"
                   + (f"   [report.tex: {text}]" if text else "")
                   + (f"   [box: {box['content'][:80]}]" if len(box["content"]) > 4 else ""))
    return out


def _source_text(src: list[str], lines: tuple[int, int], limit: int = 140) -> str:
    """The source lines of a box; for a display "detected at" its closing line, the line before that."""
    a, b = lines
    a = max(1, min(a, len(src)))
    while a > 1 and a == b and re.fullmatch(r"\s*(\\end\{[^}]*\}|\\\]|\$\$)?\s*", src[a - 1]):
        a -= 1
        b = a
    text = " ".join(x.strip() for x in src[a - 1:min(b, a + 2)]).strip()
    return f"l.{a}: " + (text if len(text) <= limit else text[:limit - 3] + "...")


def type3_fonts(pdf: Path) -> list[str]:
    """The names of the Type 3 fonts of a PDF (``pdffonts``)."""
    res = subprocess.run(["pdffonts", str(pdf)], capture_output=True, text=True)
    rows = res.stdout.splitlines()[2:]
    return [r.split()[0] for r in rows if "Type 3" in r]


def page_count(pdf: Path) -> int | None:
    res = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True)
    m = re.search(r"^Pages:\s+(\d+)", res.stdout, flags=re.M)
    return int(m.group(1)) if m else None


def _brace_arg(s: str, i: int) -> str:
    """The balanced ``{...}`` argument starting at ``s[i] == '{'``."""
    depth, k = 0, i
    while k < len(s):
        if s[k] == "\\":
            k += 2
            continue
        if s[k] == "{":
            depth += 1
        elif s[k] == "}":
            depth -= 1
            if depth == 0:
                return s[i + 1:k]
        k += 1
    return s[i + 1:]


def _normalise_title(t: str) -> str:
    t = re.sub(r"^\s*\d+(?:\.\d+)*\.?\s+", "", t)  # the Markdown's numbering
    t = re.sub(r"\\texorpdfstring\{((?:[^{}]|\{[^{}]*\})*)\}\{(?:[^{}]|\{[^{}]*\})*\}", r"\1", t)
    t = re.sub(r"\\(textbf|textit|emph|texttt|textrm)\{([^{}]*)\}", r"\2", t)
    t = t.replace("\\textquoteright{}", "'").replace("\\textquoteright", "'").replace("’", "'")
    t = t.replace("---", "—").replace("--", "–").replace("~", " ")
    t = re.sub(r"\\([_&%#$*{}])", r"\1", t)
    t = re.sub(r"\s+", " ", t).strip().strip("*").strip()
    return t.casefold()


def tex_sections(tex: str, level: str = "section") -> list[str]:
    r"""The titles of ``\section{..}`` (or ``\subsection``), starred or not, normalised."""
    s = strip_tex_comments(tex)
    return [_normalise_title(_brace_arg(s, m.end() - 1))
            for m in re.finditer(r"\\" + level + r"\*?\s*(?:\[[^\]]*\])?\s*\{", s)]


def md_sections(md: str, level: int = 2) -> list[str]:
    """The titles of the Markdown headings of ``level`` (``##``), outside code blocks, normalised."""
    out, fence = [], False
    for ln in md.splitlines():
        if ln.startswith("```"):
            fence = not fence
            continue
        m = re.match("#" * level + r"\s+(.*?)\s*#*\s*$", ln)
        if not fence and m and not ln.startswith("#" * (level + 1)):  # Markdown's escapes: \[ is [
            out.append(_normalise_title(re.sub(r"\\([\\`*_{}\[\]()#+\-.!|<>~])", r"\1", m.group(1))))
    return out


def section_problems(md: str, tex: str) -> list[str]:
    r"""The Markdown's ``##`` and the LaTeX's ``\section`` titles, in order (and ``###`` / ``\subsection``).

    >>> section_problems("## 1. Model\n## 2. Roots\n", r"\section{Model}\section{Roots}")
    []
    >>> section_problems("## 1. Model\n### Extra\n", r"\section{Model}\section{Extra}")[0][:60]
    'sections: report.md/report.tex: section 2: Markdown has none'
    """
    out = []
    for what, a, b in (("section", md_sections(md, 2), tex_sections(tex, "section")),
                       ("subsection", md_sections(md, 3), tex_sections(tex, "subsection"))):
        if a == b:
            continue
        for k in range(max(len(a), len(b))):
            x = a[k] if k < len(a) else None
            y = b[k] if k < len(b) else None
            if x != y:
                mdx, texy = ("none" if v is None else repr(v) for v in (x, y))
                out.append(f"sections: report.md/report.tex: {what} {k + 1}: Markdown has {mdx}, "
                           f"LaTeX has {texy} (Markdown: {len(a)} {what}s, LaTeX: {len(b)})")
                break
    return out


# ------------------------------------------------------------------------------------------------ a report


def model_names(folder: Path, params: str | Path | None = None) -> list[str]:
    """Masses, nodes, elements and load symbols, from ``results.json`` (else the parameter file)."""
    folder = Path(folder)
    res = folder / "results.json"
    if res.exists():
        m = json.loads(res.read_text(encoding="utf-8"))["model"]
        masses = list(m["masses"])
        nodes = list(m.get("nodes", []))
        elements = [e["name"] for e in m["elements"]]
        variants = m.get("variants", [])
    elif params and Path(params).is_file():
        m = tomllib.loads(Path(params).read_text(encoding="utf-8"))
        masses, nodes = list(m.get("masses", {})), list(m.get("nodes", []))
        elements = [e["name"] for e in m.get("elements", [])]
        variants = m.get("variants", [])
    else:
        return []
    symbols = [ld["symbol"] for v in variants for ld in v.get("loads", []) if ld.get("symbol")]
    return list(dict.fromkeys([*masses, *nodes, *elements, *symbols]))


def check_report(folder: str | Path, *, max_pages: int | None = None) -> list[str]:
    """Every problem of the report built in ``folder`` (by :func:`build`, or by ``derive report`` alone: then
    LaTeX is run again here for the log). Empty: fine."""
    folder = Path(folder)
    out: list[str] = []
    info = {}
    if (folder / "_build.json").exists():
        info = json.loads((folder / "_build.json").read_text(encoding="utf-8"))
        if info.get("rc") != 0:
            err = [ln for ln in info.get("stderr", "").splitlines() if ln.strip()]
            out.append(f"build: {info.get('params')}: derive report exited {info.get('rc')}: "
                       f"{err[-1] if err else 'no message'}")
    pdf = folder / "report.pdf"
    if not pdf.exists():
        out.append(f"pdf: {folder.name}/report.pdf: missing")
    tex_path, md_path = folder / "report.tex", folder / "report.md"
    tex = tex_path.read_text(encoding="utf-8") if tex_path.exists() else None
    md = md_path.read_text(encoding="utf-8") if md_path.exists() else None
    if tex is None:
        out.append(f"pdf: {folder.name}/report.tex: missing (nothing to check)")
    log_path = folder / "_latex" / "report.log"
    if tex is not None and not log_path.exists():
        compile_log(folder)
    if log_path.exists():
        out += log_problems(log_path.read_text(encoding="utf-8", errors="replace"), tex, file="report.log")
    elif tex is not None:
        out.append("latex-error: report.log: LaTeX wrote no log")
    pdfs = ([pdf] if pdf.exists() else []) + sorted((folder / "figures").glob("*.pdf"))
    for p in pdfs:
        t3 = type3_fonts(p)
        if t3:
            out.append(f"type3: {p.relative_to(folder)}: {len(t3)} Type 3 font(s): {', '.join(t3[:4])}")
    names = model_names(folder, info.get("params"))
    if tex is not None:
        out += figure_problems(tex)
        out += name_problems(tex, names)
        out += dot_zero_problems(tex)
    if md is not None:
        out += name_problems(md, names, file="report.md", markdown=True)
        out += dot_zero_problems(md, file="report.md", markdown=True)
    if md is not None and tex is not None:
        out += section_problems(md, tex)
    if pdf.exists():
        pages = page_count(pdf)
        if max_pages is not None and (pages is None or pages > max_pages):
            out.append(f"pages: report.pdf: {pages} pages, more than {max_pages}")
    return out


# --------------------------------------------------------------------------------------------------- table


def _category(p: str) -> str:
    return p.split(":", 1)[0]


def summarize(name: str, folder: Path, problems: list[str]) -> dict:
    folder = Path(folder)
    info = json.loads((folder / "_build.json").read_text()) if (folder / "_build.json").exists() else {}
    counts = {c: 0 for c in CHECKS}
    for p in problems:
        counts[_category(p)] = counts.get(_category(p), 0) + 1
    t3 = sum(int(re.search(r": (\d+) Type 3", p).group(1)) for p in problems if _category(p) == "type3")
    boxes = []
    if (folder / "_latex" / "report.log").exists():
        boxes = [b for b in overfull_boxes((folder / "_latex" / "report.log").read_text(errors="replace"))
                 if b["box"] == "h"]
    pdf = folder / "report.pdf"
    return {"name": name, "rc": info.get("rc"), "seconds": info.get("seconds"),
            "pages": page_count(pdf) if pdf.exists() else None, "counts": counts, "type3_fonts": t3,
            "widest_hbox": max((b["pt"] for b in boxes), default=0.0)}


def print_table(rows: list[dict], problems: dict[str, list[str]], examples: int = 3) -> None:
    short = {"build": "rc", "pdf": "pdf", "latex-error": "!", "overfull-hbox": "hbox>2pt",
             "overfull-vbox": "vbox", "type3": "T3 files", "figure": "fig", "split-name": "names",
             "dot-zero": ".0", "sections": "sect", "pages": "pages>"}
    head = ["report", "s", "pages", *[short[c] for c in CHECKS], "widest", "T3 fonts"]
    table = []
    for r in rows:
        c = r["counts"]
        table.append([r["name"], f"{r['seconds']}", str(r["pages"]),
                      *[str(r["rc"]) if k == "build" else str(c.get(k, 0)) for k in CHECKS],
                      f"{r['widest_hbox']:g}pt", str(r["type3_fonts"])])
    widths = [max(len(x) for x in col) for col in zip(head, *table)]
    print("  ".join(h.ljust(w) for h, w in zip(head, widths)))
    for row in table:
        print("  ".join(x.ljust(w) for x, w in zip(row, widths)))
    print()
    for name, ps in problems.items():
        if not ps:
            continue
        print(f"== {name}: {len(ps)} problem(s)")
        by: dict[str, list[str]] = {}
        for p in ps:
            by.setdefault(_category(p), []).append(p)
        for cat, items in by.items():
            if cat == "overfull-hbox":
                items = sorted(items, key=lambda p: -float(re.search(r": ([\d.]+)pt", p).group(1)))
            for p in items[:examples]:
                print("   " + (p if len(p) <= 220 else p[:217] + "..."))
            if len(items) > examples:
                print(f"   ... {len(items) - examples} more {cat}")


def main(argv: list[str] | None = None) -> int:
    import argparse
    from concurrent.futures import ThreadPoolExecutor

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("outdir", type=Path)
    ap.add_argument("names", nargs="*", help="corpus reports to build (default: all)")
    ap.add_argument("-j", "--jobs", type=int, default=1, help="reports built at once (default 1)")
    ap.add_argument("--no-build", action="store_true", help="check the reports already in OUTDIR")
    args = ap.parse_args(argv)
    items = corpus()
    names = args.names or list(items)
    unknown = [n for n in names if n not in items]
    if unknown:
        ap.error(f"unknown corpus report(s): {', '.join(unknown)} (known: {', '.join(items)})")

    def one(name: str):
        folder = args.outdir / name
        if not args.no_build:
            build(items[name], folder)
        ps = check_report(folder, max_pages=PAGE_LIMITS.get(name))
        return name, folder, ps

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(one, names))
    problems = {n: ps for n, _, ps in results}
    print_table([summarize(n, f, ps) for n, f, ps in results], problems)
    return 1 if any(problems.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
