"""The core stages: parameter files (model), the derivation (matrices, Q, adjugate; trees, exact), the
tests on Q (stability, spectrum, verdicts), the solutions (steady state, general solution), frequency
responses and the impedance reduction, mounts, and everything together as plain data (analysis, curves).

Nothing here draws or writes a report; numbers never wait for symbols.
"""
