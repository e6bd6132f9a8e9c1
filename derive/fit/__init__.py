"""``derive fit``: a network's values from a measured dynamic stiffness K*(omega), with their uncertainties.

:mod:`.data` reads and checks the measurement, :mod:`.solve` compiles derive's symbolic K* and its exact
derivatives and runs the least squares, :mod:`.result` checks the request and gathers the result as plain data
(:class:`FitResult`), ``fit.json`` and ``fitted.toml``; the report is :mod:`derive.outputs.fit_report`.
"""
from __future__ import annotations

from .data import DataError, Measurement, parse_csv, read_csv
from .result import FitResult, Parameter, check_free, fit, fitted_toml, to_json

__all__ = ["fit", "FitResult", "Parameter", "Measurement", "DataError", "read_csv", "parse_csv", "check_free",
           "to_json", "fitted_toml"]
