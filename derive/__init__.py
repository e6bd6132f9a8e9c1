"""derive: from the parameters of a vibration isolator to a complete, checked engineering analysis.

>>> import derive
>>> a = derive.analyze(derive.preset("paper"))
>>> round(float(a.numeric.char.delta[2]))
17882500
"""
from __future__ import annotations

import importlib.abc
import importlib.util
import sys
from importlib import import_module

from .errors import DeriveError, ModelError, OutputError, ParameterError, RenderError, ResonanceError

# The public names load their module on first use: ``import derive`` (and so every command) starts without
# SymPy, which lets ``derive report`` fork its drawing process before SymPy loads (see derive.outputs.painter).
_LAZY = {"Analysis": "core.analysis", "analyze": "core.analysis", "to_json": "core.analysis",
         "Model": "core.model", "load": "core.model", "loads": "core.model", "preset": "core.model"}

# The stages' modules before they were grouped into subpackages: ``derive.model`` is ``derive.core.model``
# (the same module object), so that notebooks and scripts written against earlier versions keep working.
_MOVED = {**{m: "core" for m in ("model", "derivation", "exact", "trees", "stability", "spectrum", "verdicts",
                                 "solution", "response", "impedance", "mounts", "curves", "analysis", "formatting",
                                 "notation")},
          **{m: "outputs" for m in ("plots", "painter", "figures", "report", "summary", "notebook")},
          "paper": "audit"}


class _Moved(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def find_spec(self, fullname, path=None, target=None):
        head, _, name = fullname.partition(".")
        if head == __name__ and name in _MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        _, _, name = spec.name.partition(".")
        return import_module(f"{__name__}.{_MOVED[name]}.{name}")

    def exec_module(self, module) -> None:  # already executed under its own name
        pass


if not any(isinstance(f, _Moved) for f in sys.meta_path):
    sys.meta_path.append(_Moved())


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version  # ~30 ms: only when asked

    try:
        return version("derive")
    except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "0+unknown"


def __getattr__(name: str):
    if name == "__version__":
        globals()[name] = value = _version()
        return value
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'derive' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY) | {"__version__"})


__all__ = [
    "Analysis",
    "DeriveError",
    "Model",
    "ModelError",
    "OutputError",
    "ParameterError",
    "RenderError",
    "ResonanceError",
    "analyze",
    "load",
    "loads",
    "preset",
    "to_json",
    "__version__",
]
