"""Distributions of a study's parameters, as inverse CDFs of a uniform number in (0, 1).

Every design (Monte Carlo, Sobol/Saltelli, grid, optimisation) draws points in the unit hypercube
and maps each coordinate through the parameter's inverse CDF (``ppf``), so all methods share one
definition of each distribution. A study file names them::

    {dist: normal, mean: M, std: S}
    {dist: truncated_normal, mean: M, std: S, low: A, high: B}
    {dist: uniform, low: A, high: B}
    {dist: lognormal, mean: M, std: S}          # mean and std of the value itself (not of its log)
    {dist: triangular, low: A, mode: C, high: B}

A distribution whose support reaches outside the config field's physical range (a normal
stiffness can be negative) is either refused sample by sample or truncated exactly to that range
(``out_of_range: truncate``): ``x = F^-1(F(lo) + u (F(hi) - F(lo)))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import scipy.stats

from ..errors import ConfigError

__all__ = ["Distribution", "parse_distribution", "DISTRIBUTIONS"]

DISTRIBUTIONS = {
    "normal": ("mean", "std"),
    "truncated_normal": ("mean", "std", "low", "high"),
    "uniform": ("low", "high"),
    "lognormal": ("mean", "std"),
    "triangular": ("low", "mode", "high"),
}

U_EPS = 1e-12  # unit-cube coordinates are clipped to [U_EPS, 1 - U_EPS]: ppf(0) of a normal is -inf


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution: ``kind`` and its numbers (the study file's), frozen scipy law."""

    kind: str
    params: tuple[tuple[str, float], ...]

    @property
    def law(self):
        p = dict(self.params)
        if self.kind == "normal":
            return scipy.stats.norm(p["mean"], p["std"])
        if self.kind == "truncated_normal":
            return scipy.stats.truncnorm((p["low"] - p["mean"]) / p["std"], (p["high"] - p["mean"]) / p["std"],
                                         loc=p["mean"], scale=p["std"])
        if self.kind == "uniform":
            return scipy.stats.uniform(p["low"], p["high"] - p["low"])
        if self.kind == "lognormal":
            s2 = math.log1p((p["std"] / p["mean"]) ** 2)
            return scipy.stats.lognorm(math.sqrt(s2), scale=p["mean"] * math.exp(-s2 / 2))
        c = (p["mode"] - p["low"]) / (p["high"] - p["low"])
        return scipy.stats.triang(c, loc=p["low"], scale=p["high"] - p["low"])

    def ppf(self, u: np.ndarray, bounds: tuple[float, float] | None = None) -> np.ndarray:
        """Values at unit-cube coordinates ``u``; with ``bounds`` the law truncated to ``[lo, hi]``."""
        u = np.clip(np.asarray(u, dtype=float), U_EPS, 1.0 - U_EPS)
        law = self.law
        if bounds is None:
            return law.ppf(u)
        f_lo, f_hi = law.cdf(bounds[0]), law.cdf(bounds[1])
        return np.clip(law.ppf(f_lo + u * (f_hi - f_lo)), bounds[0], bounds[1])

    def mass_in(self, low: float, high: float) -> float:
        """Probability of ``[low, high]`` under the law."""
        law = self.law
        return float(law.cdf(high) - law.cdf(low))

    def describe(self) -> str:
        return f"{self.kind}(" + ", ".join(f"{k}={v:g}" for k, v in self.params) + ")"


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where}={value!r}: must be a finite number")
    return float(value)


def parse_distribution(where: str, spec: Mapping[str, Any]) -> Distribution:
    """Check a study file's ``{dist: ..., ...}`` mapping (``where`` names it in errors)."""
    kind = spec.get("dist")
    if kind not in DISTRIBUTIONS:
        raise ConfigError(f"{where}.dist={kind!r}: must be one of " + ", ".join(DISTRIBUTIONS))
    need = DISTRIBUTIONS[kind]
    extra = sorted(set(spec) - set(need) - {"dist", "out_of_range"})
    if extra:
        raise ConfigError(f"{where}.{extra[0]}: unknown key for dist {kind}; allowed: " + ", ".join(need))
    for key in need:
        if key not in spec:
            raise ConfigError(f"{where}.{key}: missing (dist {kind} needs " + ", ".join(need) + ")")
    p = {key: _number(f"{where}.{key}", spec[key]) for key in need}
    if "std" in p and p["std"] <= 0:
        raise ConfigError(f"{where}.std={p['std']:g}: must be > 0")
    if "low" in p and "high" in p and not p["low"] < p["high"]:
        raise ConfigError(f"{where}.high={p['high']:g}: must be > {where}.low={p['low']:g}")
    if kind == "triangular" and not p["low"] <= p["mode"] <= p["high"]:
        raise ConfigError(f"{where}.mode={p['mode']:g}: must be in [{p['low']:g}, {p['high']:g}]")
    if kind == "lognormal" and p["mean"] <= 0:
        raise ConfigError(f"{where}.mean={p['mean']:g}: must be > 0 for a lognormal")
    if kind == "truncated_normal" and (p["low"] > p["mean"] + 8 * p["std"] or p["high"] < p["mean"] - 8 * p["std"]):
        raise ConfigError(f"{where}: low..high lies more than 8 std from the mean (no mass)")
    return Distribution(kind=kind, params=tuple((k, p[k]) for k in need))
