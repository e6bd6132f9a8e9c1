"""What derive may replace: only what it wrote itself.

A report folder is replaced when it is empty, or when everything in it is one of derive's outputs
(:data:`REPORT_FILES`, ``figures/`` holding figure files, notebooks derive wrote) and it carries derive's
marker; ``--force`` drops the need for the marker, nothing else. Never replaced, with or without ``--force``:
a folder holding anything else, a symbolic link (derive follows none, neither to keep nor to delete), the
root, the home or working folder or a folder above them, a folder holding the parameter file. A notebook
``--out`` must end in ``.ipynb`` and may replace only a notebook derive wrote. A sweep folder (``derive sweep
--out``) follows the same rules with its own marker, ``sweep.json`` (the run's description, written before
anything else): new, empty, or a sweep derive wrote (then resumed); ``--force`` also takes a folder of the
sweep's file names without the marker.

>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> (d / "thesis.tex").write_text("mine")
4
>>> foreign_entries(d)
['thesis.tex']
"""
from __future__ import annotations

import json
import os
import shutil
import stat
from pathlib import Path
from typing import Callable

from .errors import OutputError
from .stopping import checkpoint, deferred

__all__ = ["MARKER", "REPORT_FILES", "foreign_entries", "is_derive_notebook", "check_report_folder",
           "check_notebook_file", "umask", "check_sweep_folder", "sweep_foreign_entries", "is_sweep_manifest",
           "SWEEP_MARKER", "SWEEP_FILES"]

MARKER = ".derive-report"
SWEEP_DIR = "sweep"
REPORT_FILES = frozenset({MARKER, "report.md", "report.tex", "report.pdf", "results.json"})
FIGURES = "figures"
FIGURE_SUFFIXES = frozenset({".svg", ".pdf", ".png"})
_NOTEBOOK_BYTES = 64 * 2**20  # larger than any notebook derive writes: not opened to be read


def _json_file(path: Path, limit: int):
    """The JSON in ``path`` when it is a regular file (not a link) of at most ``limit`` bytes, else None."""
    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_size > limit:
            return None
        with open(path, "rb") as fh:
            return json.loads(fh.read())
    except (OSError, ValueError):
        return None


def is_derive_notebook(path: Path) -> bool:
    """``path`` is a regular file (not a link) holding a notebook whose metadata says derive wrote it."""
    nb = _json_file(path, _NOTEBOOK_BYTES)
    meta = nb.get("metadata") if isinstance(nb, dict) else None
    return isinstance(meta, dict) and isinstance(meta.get("derive"), dict) and "version" in meta["derive"]


def _entries(folder) -> list[os.DirEntry]:
    """A folder's entries by name (read whole, so that nothing stays open while they are judged)."""
    with os.scandir(folder) as it:
        return sorted(it, key=lambda e: e.name)


def foreign_entries(folder: Path) -> list[str]:
    """What ``folder`` holds that derive did not write (relative names, folders with a trailing ``/``).

    Links are foreign whatever they point to: they are never followed.
    """
    out = []
    for e in _entries(folder):
        if e.is_symlink():
            out.append(e.name + " (a link)")
        elif e.is_dir(follow_symlinks=False):
            if e.name == SWEEP_DIR:  # derive sweep's folder inside a report (kept when the report is replaced)
                out += [f"{SWEEP_DIR}/{x}" for x in sweep_foreign_entries(Path(e.path))]
                continue
            if e.name != FIGURES:
                out.append(e.name + "/")
                continue
            for f in _entries(e.path):  # the figures folder: figure files only
                if f.is_symlink():
                    out.append(f"{FIGURES}/{f.name} (a link)")
                elif not (f.is_file(follow_symlinks=False) and Path(f.name).suffix in FIGURE_SUFFIXES):
                    out.append(f"{FIGURES}/{f.name}" + ("/" if f.is_dir(follow_symlinks=False) else ""))
        elif not e.is_file(follow_symlinks=False):
            out.append(e.name + " (not a regular file)")
        elif e.name in REPORT_FILES:
            continue
        elif not (e.name.endswith(".ipynb") and is_derive_notebook(Path(e.path))):
            out.append(e.name)
    return out


def _listing(names: list[str], most: int = 4) -> str:
    shown = ", ".join(names[:most])
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")


def _protected(out: Path, params: str | os.PathLike | None) -> str | None:
    """Why ``out`` must never be replaced, or None."""
    real = Path(os.path.realpath(out))
    if real == real.parent:
        return "it is the root folder"
    guarded = [("the working folder", Path.cwd)]
    guarded.append(("the home folder", Path.home))
    for what, where in guarded:
        try:
            p = Path(os.path.realpath(where()))
        except (OSError, RuntimeError, KeyError):  # no home folder known
            continue
        if real == p:
            return f"it is {what}"
        if real in p.parents:
            return f"it holds {what} ({p})"
    if params is not None and Path(params).exists():
        p = Path(os.path.realpath(params))
        if real in p.parents:
            return f"it holds the parameter file {Path(params).name}"
    return None


def _existing_folder(out: Path, params, refusal: str) -> bool:
    """Whether ``out`` exists (as a real folder that may be written: else OutputError); False if it does not."""
    if out.is_symlink():
        raise OutputError(f"{out}: is a symbolic link; derive follows no links: give the folder it points to "
                          f"({os.path.realpath(out)})")
    if not out.exists():
        return False
    if not out.is_dir():
        raise OutputError(f"{out}: exists and is not a folder")
    why = _protected(out, params)
    if why:
        raise OutputError(f"{out}: {refusal}: {why}")
    return True


def check_report_folder(out: Path, *, force: bool = False, params: str | os.PathLike | None = None) -> None:
    """Raise :class:`OutputError` unless a report may be written to ``out`` (see the module's rules)."""
    out = Path(out)
    if not _existing_folder(out, params, "refusing to replace this folder"):
        return
    foreign = foreign_entries(out)
    if foreign:
        raise OutputError(f"{out}: refusing to replace this folder: it holds {_listing(foreign)}, which derive did "
                          "not write (--force replaces only derive's own outputs); move them or choose another --out")
    if not force and any(out.iterdir()) and not (out / MARKER).is_file():
        raise OutputError(f"{out}: holds derive's file names but no {MARKER} marker (not a report derive wrote?); "
                          "use --force to replace it")


def check_notebook_file(out: Path, *, params: str | os.PathLike | None = None) -> None:
    """Raise :class:`OutputError` unless a notebook may be written to ``out``."""
    out = Path(out)
    if out.suffix != ".ipynb":
        raise OutputError(f"{out}: a notebook file must end in .ipynb")
    if out.is_symlink():
        raise OutputError(f"{out}: is a symbolic link; derive follows no links: give the file it points to")
    if out.exists() or out.is_symlink():
        if not out.is_file():
            raise OutputError(f"{out}: exists and is not a file")
        if not is_derive_notebook(out):
            raise OutputError(f"{out}: refusing to replace this file: it is not a notebook derive wrote")
    if params is not None and Path(params).exists() and os.path.realpath(params) == os.path.realpath(out):
        raise OutputError(f"{out}: refusing to replace the parameter file")


def umask() -> int:
    """The process's umask (read by setting it and putting it back)."""
    mask = os.umask(0o22)
    os.umask(mask)
    return mask


SWEEP_MARKER = "sweep.json"
#: ``.sweep.json.tmp``: the marker being written when a run was stopped
SWEEP_FILES = frozenset({SWEEP_MARKER, f".{SWEEP_MARKER}.tmp", "sweep.md", "sweep.tex", "sweep.pdf", "best.toml"})
SWEEP_PARTS = "designs.parquet"
_MANIFEST_BYTES = 16 * 2**20  # larger than any sweep.json derive writes (the model is in it)
_MANIFEST_KEYS = frozenset({"axes", "method", "tolerances", "model"})


def is_sweep_manifest(path: Path) -> bool:
    """``path`` is a regular file (not a link) holding the description ``derive sweep`` writes first into its
    folder (``sweep.json``: the run's axes, method, tolerances and model): the sweep's marker."""
    desc = _json_file(path, _MANIFEST_BYTES)
    return isinstance(desc, dict) and _MANIFEST_KEYS <= desc.keys() and isinstance(desc["model"], dict)


def sweep_foreign_entries(folder: Path) -> list[str]:
    """What a sweep folder holds that ``derive sweep`` did not write (links are foreign)."""
    out = []
    for e in _entries(folder):
        if e.is_symlink():
            out.append(e.name + " (a link)")
        elif e.is_dir(follow_symlinks=False):
            if e.name not in (SWEEP_PARTS, FIGURES):
                out.append(e.name + "/")
                continue
            ok = (lambda n: n.startswith("part-") and n.endswith((".parquet", ".parquet.tmp"))) \
                if e.name == SWEEP_PARTS else (lambda n: Path(n).suffix in FIGURE_SUFFIXES)
            out += [f"{e.name}/{f.name}" for f in _entries(e.path)
                    if f.is_symlink() or not f.is_file(follow_symlinks=False) or not ok(f.name)]
        elif not (e.is_file(follow_symlinks=False) and e.name in SWEEP_FILES):
            out.append(e.name)
    return out


def check_sweep_folder(out: Path, *, force: bool = False, params: str | os.PathLike | None = None) -> bool:
    """Raise :class:`OutputError` unless ``derive sweep --out`` may write to ``out``, by the report's rules: it
    may be new or empty, or a sweep derive wrote (its ``sweep.json`` marker: resumed or, for another run,
    refused by the run itself); ``force`` also takes a folder of derive sweep's file names that lost its
    marker. Never a folder holding anything else. Returns whether the folder holds a marked sweep."""
    out = Path(out)
    if not _existing_folder(out, params, "refusing to write a sweep here"):
        return False
    foreign = sweep_foreign_entries(out)
    if foreign:
        raise OutputError(f"{out}: refusing to write a sweep here: it holds {_listing(foreign)}, which derive "
                          "sweep did not write (--force replaces only its own outputs); move them or choose "
                          "another --out")
    marked = is_sweep_manifest(out / SWEEP_MARKER)
    if not force and not marked and any(out.iterdir()):
        raise OutputError(f"{out}: holds derive sweep's file names but no {SWEEP_MARKER} of a sweep (not a sweep "
                          "derive wrote?); use --force to replace it")
    return marked


def replace_folder(tmp: Path, out: Path, *, check: Callable[[], None], foreign: Callable[[Path], list[str]],
                   what: str, carry: Callable[[Path, Path], list[str]] | None = None) -> list[str]:
    """Move the finished folder ``tmp`` to ``out``, in place of a previous one there: all or nothing.

    ``check()`` decides once more that ``out`` may be replaced; the previous folder, once moved aside, is checked
    again with ``foreign`` (a file put in it meanwhile is never deleted) and ``carry(old, tmp)`` may copy what is
    kept of it into the new one (returns the names kept). A Ctrl-C or SIGTERM meanwhile takes effect right after
    (between the two renames it would leave neither folder in place); a failed move puts the previous one back.
    """
    kept: list[str] = []
    with deferred():
        checkpoint()  # a Ctrl-C or SIGTERM whose exception was dropped (in a finaliser) still stops us here
        check()
        old = out.parent / f".derive-old-{os.getpid()}-{out.name}" if out.exists() else None
        if old is not None:
            out.rename(old)
        try:
            if old is not None:
                bad = foreign(old)
                if bad:
                    raise OutputError(f"{out}: refusing to replace this folder: {', '.join(bad[:4])} appeared "
                                      f"in it while the {what} was built")
                if carry is not None:
                    kept = carry(old, tmp)
            tmp.rename(out)
        except BaseException:
            if old is not None:
                old.rename(out)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    return kept
