"""Results that cost a cold process a large share of its time, kept on disk between runs: pure functions of
derive's own code and data and of a key (a model's full text), such as the paper check's errata and a report's
design map.

An entry is named by a digest of every file of the installed ``derive`` package (source and data), the Python,
NumPy and SymPy versions, the kind and the key: any change to any of them is a new entry, so a cached value is
the one the computation would return now. Entries live in ``$DERIVE_CACHE`` (``0`` or ``off``: no cache), else
``$XDG_CACHE_HOME/derive``, else ``~/.cache/derive``, a private folder (read only when it is the user's own and
not writable by others); a folder that cannot be written is no error: the value is computed, as without a cache.
At most :data:`KEEP` entries of a kind are kept, the oldest removed.
"""
from __future__ import annotations

import hashlib
import os
import pickle
import stat
import sys
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import numpy as np
import sympy as sp

__all__ = ["cached", "lookup", "store", "folder", "KEEP"]

KEEP = 32  # entries of one kind
_PACKAGE = Path(__file__).resolve().parents[1]


@lru_cache(maxsize=1)
def _code() -> bytes:
    """The digest of derive's files (their paths and bytes) and of the versions the results depend on."""
    h = hashlib.sha256(f"{sys.version}|{np.__version__}|{sp.__version__}".encode())
    for root, dirs, files in os.walk(_PACKAGE):  # os.walk: a tenth of Path.rglob's time here
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(f for f in files if f.endswith((".py", ".toml", ".j2", ".json"))):
            f = os.path.join(root, name)
            with open(f, "rb") as fh:
                h.update(os.path.relpath(f, _PACKAGE).encode() + b"\0" + fh.read() + b"\0")
    return h.digest()


def folder() -> Path | None:
    """The cache folder, or None when caching is off."""
    env = os.environ.get("DERIVE_CACHE")
    if env is not None and env.strip().lower() in ("0", "off", "no", "false", ""):
        return None
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "derive"


def _trusted(d: Path) -> bool:
    try:
        st = d.lstat()
    except OSError:
        return False
    return stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid() and not st.st_mode & 0o022


def cached(kind: str, key: str, compute: Callable[[], Any]) -> Any:
    """``compute()``, or the value it returned for ``kind`` and ``key`` in an earlier run of the same code."""
    hit = lookup(kind, key)
    if hit is not MISSING:
        return hit
    value = compute()
    store(kind, key, value)
    return value


#: what :func:`lookup` returns for an entry that is not there (None may be a cached value)
MISSING = object()


def _name(kind: str, key: str) -> str:
    digest = hashlib.sha256(_code() + kind.encode() + b"\0" + key.encode()).hexdigest()[:40]
    return f"{kind}-{digest}.pickle"


def lookup(kind: str, key: str) -> Any:
    """The value kept for ``kind`` and ``key`` by this code, or :data:`MISSING` (none, caching off, damaged)."""
    d = folder()
    if d is None or not _trusted(d):
        return MISSING
    try:
        return pickle.loads((d / _name(kind, key)).read_bytes())
    except Exception:  # not there, or damaged: computed again and replaced
        return MISSING


def store(kind: str, key: str, value: Any) -> None:
    """Keep ``value`` for ``kind`` and ``key`` (whole or not at all); a folder that cannot be written is no
    error."""
    d = folder()
    if d is None:
        return
    name = _name(kind, key)
    try:
        d.mkdir(mode=0o700, parents=True, exist_ok=True)
        if not _trusted(d):
            return
        fd, tmp = tempfile.mkstemp(dir=d, prefix=f".{kind}-", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))
            os.replace(tmp, d / name)  # whole or not at all, whoever else writes the same entry
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        old = sorted((p for p in d.glob(f"{kind}-*.pickle")), key=lambda p: p.stat().st_mtime, reverse=True)
        for p in old[KEEP:]:
            p.unlink(missing_ok=True)
    except OSError:
        pass
