"""Responses to loads that are not harmonic: pulses and steps from rest, measured records, random vibration.

:mod:`.signals` reads and checks the load keys and CSV files (imported by the parameter reader);
:mod:`.shocks` solves pulses and records exactly through the matrix exponential (peaks, histories, the
shock response spectrum); :mod:`.random_vibration` integrates |H|^2 G over a PSD for RMS values. The stage
imports scipy, so :class:`derive.core.analysis.Analysis` loads it only for a file with such a variant.
"""
