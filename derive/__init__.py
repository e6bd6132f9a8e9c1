"""derive: from the parameters of a vibration isolator to a complete, checked engineering analysis.

>>> import derive
>>> a = derive.analyze(derive.preset("paper"))
>>> round(float(a.numeric.char.delta[2]))
17882500
"""
from __future__ import annotations

from importlib import import_module

from .errors import DeriveError, ModelError, OutputError, ParameterError, RenderError, ResonanceError

# The public names load their module on first use: ``import derive`` (and so every command) starts without
# SymPy, which lets ``derive report`` fork its drawing process before SymPy loads (see derive.outputs.painter).
_LAZY = {"Analysis": "core.analysis", "analyze": "core.analysis", "to_json": "core.analysis",
         "Model": "core.model", "load": "core.model", "loads": "core.model", "preset": "core.model"}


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
