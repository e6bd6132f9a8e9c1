"""derive: from the parameters of a vibration isolator to a complete, checked engineering analysis.

>>> import derive
>>> a = derive.analyze(derive.preset("paper"))
>>> round(float(a.numeric.char.delta[2]))
17882500
"""
from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from .analysis import Analysis, analyze, to_json
from .errors import DeriveError, ModelError, OutputError, ParameterError, RenderError, ResonanceError
from .model import Model, load, loads, preset

try:
    __version__ = version("derive")
except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
    __version__ = "0+unknown"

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
