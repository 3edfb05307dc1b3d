"""Angle wrapping in degrees: the Python twin of common/include/wakesteer/angles.h, the same
operations in the same order (so the trainer's observation and the controller's give the same bits).

    wrap180_deg(x)  in [-180, 180): a difference of two directions (180 maps to -180)
    wrap360_deg(x)  in [0, 360):    a compass direction (-0 maps to +0)

Both start from fmod(x, 360), exact in IEEE-754, and add or subtract 360 once: wrap180 is exact for
every finite x, so an angle already in range comes back bit for bit; wrap360 rounds only for x in
(-180, 0) mod 360, and where x = -tiny rounds to 360 it returns 0. NaN and +-inf give NaN.
Scalars give a float, arrays an array (float64) of the same shape."""
from __future__ import annotations

import math

import numpy as np


def wrap180_deg(x):
    """x wrapped to [-180, 180) (degrees)."""
    if np.ndim(x) == 0:  # a scalar: math.fmod is C's fmod, without numpy's per-call cost
        x = float(x)
        if not math.isfinite(x):
            return math.nan
        r = math.fmod(x, 360.0)
        return r - 360.0 if r >= 180.0 else (r + 360.0 if r < -180.0 else r)
    with np.errstate(invalid="ignore"):  # fmod(inf) is NaN, as C's
        r = np.fmod(np.asarray(x, dtype=np.float64), 360.0)
        return np.where(r >= 180.0, r - 360.0, np.where(r < -180.0, r + 360.0, r))


def wrap360_deg(x):
    """x wrapped to [0, 360) (degrees)."""
    if np.ndim(x) == 0:
        x = float(x)
        if not math.isfinite(x):
            return math.nan
        r = math.fmod(x, 360.0)
        if r < 0.0:
            r += 360.0
            if r >= 360.0:  # -tiny + 360 rounds to 360
                r = 0.0
        return r + 0.0  # -0 + 0 is +0
    with np.errstate(invalid="ignore"):
        r = np.fmod(np.asarray(x, dtype=np.float64), 360.0)
        r = np.where(r < 0.0, r + 360.0, r)
        return np.where(r >= 360.0, 0.0, r) + 0.0
