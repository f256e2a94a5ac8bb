"""Frequency-domain figures of a closed loop of :mod:`pathbench.analysis.linear`: the open
loop broken at the steering command, its exact discrete frequency response, and the gain,
phase and delay margins read from it (crossings interpolated; for a loop with integral
action also the gain *decrease* it tolerates)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from pathbench.analysis.linear import Loop


def open_loop(loop: Loop) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C)`` of ``L = −C P``, the loop broken at the steering command (its direct
    term is 0: the plant has none)."""
    Ap, Bp, Cp = loop.P
    Ac, Bc, Cc, Dc = loop.C
    nz, nc = Ap.shape[0], Ac.shape[0]
    A = np.zeros((nz + nc, nz + nc))
    A[:nz, :nz] = Ap
    A[nz:, :nz] = Bc @ Cp
    A[nz:, nz:] = Ac
    B = np.r_[Bp, np.zeros((nc, 1))]
    C = -np.c_[Dc @ Cp, Cc]
    return A, B, C


def response_of(loop: Loop) -> Any:
    """``f(w) = L(e^{jωT})`` at angular frequencies ``w`` [rad/s] (an array). The loop is
    reduced to Hessenberg form once, ``A = Q H Qᴴ``, so each frequency costs one solve of
    a Hessenberg system."""
    from scipy.linalg import hessenberg

    A, B, C = open_loop(loop)
    H, Q = hessenberg(A, calc_q=True)
    Bq, Cq = Q.T @ B, C @ Q
    eye = np.eye(A.shape[0])

    def f(w: np.ndarray) -> np.ndarray:
        z = np.exp(1j * np.asarray(w, float) * loop.T)
        x = np.linalg.solve(
            z[:, None, None] * eye[None] - H[None], np.broadcast_to(Bq, (len(z), *Bq.shape))
        )
        return (Cq[None] @ x)[:, 0, 0]

    return f


def frequency_response(loop: Loop, w: np.ndarray) -> np.ndarray:
    """``L(e^{jωT})`` at the angular frequencies ``w`` [rad/s]."""
    return response_of(loop)(w)


def margins(loop: Loop, n: int = 300) -> dict[str, float]:
    """Gain margin [-] (the factor of gain increase the loop tolerates), ``gain_margin_low``
    (for a conditionally stable loop, e.g. with integral action, the factor of gain
    *decrease* it tolerates; NaN if none), phase margin [deg], delay margin [s] and
    gain-crossover frequency [rad/s] of ``L = −C P`` (negative-feedback convention), from its
    frequency response on ``n`` log-spaced frequencies up to Nyquist, each crossing then
    located by bisection on the exact response. With several crossings the smallest margin
    is reported; no crossing gives ``inf``. The delay margin is the extra transport delay
    that closes the phase margin, ``PM / ω_c``.

    (python-control's ``stability_margins`` was tried: 0.29 s per loop through its spline
    fall-back, and its polynomial method missed the crossover of an MPC loop; the loops here
    are small, so the exact discrete response is cheap.)
    """
    w = np.logspace(-2, math.log10(math.pi / loop.T), n)  # Nyquist included
    resp = response_of(loop)
    h = resp(w)
    mag = np.abs(h)
    ph = np.unwrap(np.angle(h))

    def refine(lo: float, hi: float, f: Any) -> float:
        # two rounds of 33 points in one call each, then linear interpolation
        for _ in range(2):
            ws = np.geomspace(lo, hi, 33)
            fs = f(ws)
            j = int(np.nonzero(np.diff(np.sign(fs)))[0][0]) if np.any(np.diff(np.sign(fs))) else 0
            lo, hi = ws[j], ws[j + 1]
        fa, fb = f(np.array([lo, hi]))
        return float(lo + (hi - lo) * fa / (fa - fb)) if fa != fb else float(lo)

    def at(wi: float) -> complex:
        return complex(resp(np.array([wi]))[0])

    gm = pm = dm = wc = math.inf
    for i in np.nonzero(np.diff(np.sign(mag - 1.0)))[0]:  # gain crossovers
        wi = refine(w[i], w[i + 1], lambda x: np.abs(resp(x)) - 1.0)
        # the phase there, on the unwrapped branch of the grid
        phi = math.atan2(at(wi).imag, at(wi).real)
        phi += 2 * math.pi * round((ph[i] - phi) / (2 * math.pi))
        pmi = (math.degrees(phi) + 180.0) % 360.0
        pmi = pmi - 360.0 if pmi > 180.0 else pmi
        if pmi < pm:
            pm, wc = pmi, wi
            dm = math.radians(pmi) / wi if pmi > 0 else 0.0
    low = math.nan

    def cross(mi: float) -> None:
        nonlocal gm, low
        if 0 < mi < 1:
            gm = min(gm, 1.0 / mi)
        elif mi > 1:  # a conditionally stable loop: it also tolerates less gain only so far
            low = 1.0 / mi if math.isnan(low) else max(low, 1.0 / mi)

    k = np.floor((ph + math.pi) / (2 * math.pi))  # phase crossovers of −180° (mod 360°)
    for i in np.nonzero(np.diff(k))[0]:
        # Im(L) changes sign where the phase passes ±180°: bisect on it
        wi = refine(w[i], w[i + 1], lambda x: resp(x).imag)
        cross(abs(at(wi)))
    # a real loop's phase at Nyquist is a multiple of 180°: a −180° there is a crossing
    end = (ph[-1] + math.pi) % (2 * math.pi)
    if min(end, 2 * math.pi - end) < 1e-6 and mag[-1] > 0:
        cross(float(mag[-1]))
    return {
        "gain_margin": float(gm),
        "gain_margin_low": float(low),
        "phase_margin_deg": float(pm),
        "delay_margin": float(dm),
        "crossover": float(wc),
    }
