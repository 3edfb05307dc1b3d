"""Paired comparisons over turbulence fields: a mean, its 95 % interval and the verdict.

Two controllers run on the same fields (same seed, same wind) are compared field by field: the
difference of their gains has a mean and a Student-t 95 % interval over the fields. A controller
is "ahead" or "behind" only when that interval excludes zero; otherwise the two are "level". The
same words everywhere (JSON, tables, README) come from `verdict`.
"""
from __future__ import annotations

import math
from typing import Sequence

Z_975 = 1.959963984540054  # the normal distribution's 97.5 % point


def t_975(df: int) -> float:
    """Student's t 97.5 % point for df degrees of freedom: tabulated for df 1 to 4, the
    Cornish-Fisher expansion (Abramowitz & Stegun 26.7.5) beyond, within 3e-4 from df 5."""
    if df < 1:
        raise ValueError("t quantile: df >= 1")
    exact = {1: 12.706204736174698, 2: 4.302652729749464, 3: 3.182446305284263, 4: 2.7764451051977987}
    if df in exact:
        return exact[df]
    z = Z_975
    g1 = (z**3 + z) / 4.0
    g2 = (5 * z**5 + 16 * z**3 + 3 * z) / 96.0
    g3 = (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / 384.0
    g4 = (79 * z**9 + 776 * z**7 + 1482 * z**5 - 1920 * z**3 - 945 * z) / 92160.0
    return z + g1 / df + g2 / df**2 + g3 / df**3 + g4 / df**4


def summary(values: Sequence[float]) -> dict:
    """mean, std (n - 1), n and ci95 (the half width of the mean's 95 % interval; 0 for n = 1)."""
    v = [float(x) for x in values]
    if not v:
        raise ValueError("summary of no values")
    n = len(v)
    mean = math.fsum(v) / n
    std = math.sqrt(math.fsum((x - mean) ** 2 for x in v) / (n - 1)) if n > 1 else 0.0
    ci = t_975(n - 1) * std / math.sqrt(n) if n > 1 else 0.0
    return {"mean": mean, "std": std, "n": n, "ci95": ci}


def verdict(mean: float, ci95: float, n: int) -> str:
    """'ahead' / 'behind' when the interval [mean - ci95, mean + ci95] excludes 0, else 'level'
    (one field alone decides nothing)."""
    if n < 2 or abs(mean) <= ci95:
        return "level"
    return "ahead" if mean > 0 else "behind"


def paired(a: dict, b: dict) -> dict:
    """a - b over the keys both have (field -> value): summary and verdict. ValueError when they
    share no key."""
    keys = sorted(set(a) & set(b))
    if not keys:
        raise ValueError("paired: no common fields")
    s = summary([a[k] - b[k] for k in keys])
    return {"mean": s["mean"], "ci95": s["ci95"], "n": s["n"], "verdict": verdict(s["mean"], s["ci95"], s["n"])}
