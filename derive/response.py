"""Frequency responses (the paper's amplitude-frequency characteristics), vectorised over frequency.

Each receptance is the ratio of two real polynomials evaluated at ``s = i w``: ``X_i = sum_j adj(Z)_ij G_j / Q``.
Both are split into even and odd parts, ``p(i w) = E(w^2) + i w O(w^2)``, so a frequency costs a few real
multiply-adds per polynomial and one complex division shared by all outputs.

Load channels: a unit force on each mass (receptance in m/N) and a unit base acceleration (m per m/s^2).
Transmitted force is the force the mount puts on the base; transmissibility is |F_T / F| for a force channel
and the motion transmissibility |X_i / X_0| for the base channel.
"""
from __future__ import annotations


import numpy as np
import sympy as sp

from .curves import Channel, FrequencyResponse
from .derivation import Characteristic, Network

__all__ = ["Channel", "FrequencyResponse", "frequency_response", "polynomial_table"]


def polynomial_table(char: Characteristic, net: Network, names: tuple[str, ...]
                     ) -> tuple[list[Channel], np.ndarray, np.ndarray]:
    """Float coefficients (lowest power first) of every numerator over Q, and of Q itself.

    Shape (channel, N + 1, degree + 1): rows 0..N-1 are the coordinates, row N the force on the base.
    The base channel is per unit base *displacement* here (``frequency_response`` rescales by -1/w^2).
    """
    n = net.n
    lam = sp.Symbol("lambda")
    Q = char.Q(lam)
    z0 = [net.c0[i] + lam * net.b0[i] for i in range(n)]
    chans, rows = [], []
    for j in range(n):
        x = [char.adj_entry(i, j, lam) / net.M[j, j] for i in range(n)]
        chans.append(Channel("force", names[j]))
        rows.append(x + [sum((z0[i] * x[i] for i in range(n)), sp.S.Zero)])
    x = [sum((char.adj_entry(i, j, lam) * z0[j] / net.M[j, j] for j in range(n)), sp.S.Zero) for i in range(n)]
    ft = sum((z0[i] * x[i] for i in range(n)), sp.S.Zero) - sum(z0, sp.S.Zero) * Q
    chans.append(Channel("base_acceleration", None))
    rows.append(x + [ft])
    polys = [[list(reversed(sp.Poly(sp.expand(e), lam).all_coeffs())) for e in r] for r in rows]
    deg = max(len(c) for r in polys for c in r)
    num = np.zeros((len(rows), n + 1, deg))
    for a, r in enumerate(polys):
        for i, cs in enumerate(r):
            num[a, i, : len(cs)] = [float(v) for v in cs]
    return chans, num, np.array([float(v) for v in char.delta])


def _parts_matrix(coeffs: np.ndarray) -> np.ndarray:
    """Real matrix R with [Re p(i w); Im p(i w)] = R @ [1, w, w^2, ...] for every polynomial row of ``coeffs``.

    i^k cycles 1, i, -1, -i: even powers go to the real part with sign (-1)^(k/2), odd ones to the imaginary.
    """
    flat = coeffs.reshape(-1, coeffs.shape[-1])
    k = np.arange(flat.shape[1])
    sign = np.where((k // 2) % 2 == 0, 1.0, -1.0)
    re = np.where(k % 2 == 0, flat * sign, 0.0)
    im = np.where(k % 2 == 1, flat * sign, 0.0)
    return np.vstack([re, im])


_CHUNK = 1 << 13  # frequencies per block: the temporaries stay in cache


def frequency_response(char: Characteristic, net: Network, names: tuple[str, ...], omega: np.ndarray
                       ) -> FrequencyResponse:
    """Receptances, transmitted base force and motion transmissibility on the grid ``omega`` (rad/s).

    Per block of frequencies one real matrix product gives the real and imaginary parts of every numerator
    at once (BLAS), then a single complex multiply by 1/Q(i w).
    """
    w_all = np.ascontiguousarray(omega, dtype=float)
    chans, num, den = polynomial_table(char, net, names)
    shape = num.shape[:-1]
    rows = int(np.prod(shape))
    deg = max(num.shape[-1], den.size)
    numpad = np.zeros(shape + (deg,))
    numpad[..., : num.shape[-1]] = num
    R = _parts_matrix(np.vstack([numpad.reshape(rows, deg), np.pad(den, (0, deg - den.size))[None]]))
    out = np.empty((rows, w_all.size), dtype=complex)
    n = net.n
    base_rows = slice(n * (n + 1), rows)  # the base channel: rescaled to unit acceleration, x0 = -a/w^2
    motion = np.empty((n, w_all.size), dtype=complex)
    V = np.empty((deg, min(_CHUNK, w_all.size)))
    for lo in range(0, w_all.size, _CHUNK):
        w = w_all[lo: lo + _CHUNK]
        m = w.size
        Vb = V[:, :m]
        Vb[0] = 1.0
        for k in range(1, deg):
            np.multiply(Vb[k - 1], w, out=Vb[k])
        P = R @ Vb  # (2 * (rows + 1), m): real parts, then imaginary parts
        inv_q = 1.0 / (P[rows] + 1j * P[2 * rows + 1])
        blk = out[:, lo: lo + m]
        blk.real = P[:rows]
        blk.imag = P[rows + 1: 2 * rows + 1]
        blk *= inv_q
        motion[:, lo: lo + m] = blk[base_rows.start: base_rows.start + n]
        blk[base_rows] *= -1.0 / (w * w)
    out = out.reshape(shape + (w_all.size,))
    return FrequencyResponse(w_all, tuple(names), tuple(chans), out[:, :n], out[:, n], motion)
