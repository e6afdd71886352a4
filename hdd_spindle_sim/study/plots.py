"""PNG plots of a study: P(safe) against speed, window-edge histograms, sensitivities, Campbell band."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..io.atomic import atomic_path

__all__ = ["plot_p_safe", "plot_window_edges", "plot_sensitivity", "plot_campbell_band", "plot_objective"]


def _figure(**kw):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, *plt.subplots(**kw)


def _save(plt, fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return path


def plot_p_safe(path: Path, p_safe: dict[str, Any], nominal_ranges: list[tuple[float, float]], title: str) -> Path:
    """P(safe) against speed; the nominal safe ranges shaded."""
    plt, fig, ax = _figure(figsize=(8, 4))
    for k, (a, b) in enumerate(nominal_ranges):
        ax.axvspan(a, b, color="tab:green", alpha=0.15, label="nominal safe window" if k == 0 else None)
    ax.plot(p_safe["speed_rpm"], p_safe["probability"], color="tab:blue", lw=1.8, label="P(safe)")
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel("P(safe)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    return _save(plt, fig, path)


def plot_window_edges(path: Path, low: np.ndarray, high: np.ndarray, nominal: tuple[float, float],
                      title: str) -> Path:
    """Histograms of the lower and upper edge of the safe range holding the target speed."""
    plt, fig, axes = _figure(ncols=2, figsize=(9, 3.6))
    for ax, x, x0, name in zip(axes, (low, high), nominal, ("lower edge", "upper edge")):
        x = np.asarray(x, dtype=float)
        f = x[np.isfinite(x)]
        if len(f):
            ax.hist(f, bins=max(5, min(50, int(math.sqrt(len(f))))), color="tab:blue", alpha=0.75)
        if math.isfinite(x0):
            ax.axvline(x0, color="k", ls="--", lw=1.2, label="nominal")
            ax.legend()
        ax.set_xlabel(f"window {name} [rpm]")
        ax.set_ylabel("samples")
        ax.set_title(f"{name}: {len(f)} of {len(x)} samples safe at the target")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    return _save(plt, fig, path)


def plot_sensitivity(path: Path, output: str, values: dict[str, float], title: str,
                     conf: dict[str, float] | None = None, total: dict[str, float] | None = None,
                     total_conf: dict[str, float] | None = None, xlabel: str = "Spearman rank correlation") -> Path:
    """Tornado chart (bars sorted by size) of one output's sensitivities; S1 and ST bars for Sobol."""
    keys = sorted(values, key=lambda k: abs(values[k]) if math.isfinite(values[k]) else 0.0)
    plt, fig, ax = _figure(figsize=(8, 0.5 * len(keys) + 1.6))
    y = np.arange(len(keys))
    h = 0.38 if total else 0.7
    ax.barh(y + (h / 2 if total else 0), [values[k] for k in keys], height=h, color="tab:blue",
            xerr=[conf[k] for k in keys] if conf else None, label="first order S1" if total else None)
    if total:
        ax.barh(y - h / 2, [total[k] for k in keys], height=h, color="tab:orange",
                xerr=[total_conf[k] for k in keys] if total_conf else None, label="total ST")
        ax.legend(loc="lower right")
    ax.set_yticks(y, keys)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel(xlabel)
    ax.set_title(f"{title}\n{output}")
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    return _save(plt, fig, path)


def plot_campbell_band(path: Path, node_rpm: np.ndarray, branches: dict[str, np.ndarray],
                       nominal: dict[str, np.ndarray], lines_fn: Callable[[np.ndarray], dict[str, np.ndarray]],
                       title: str) -> Path:
    """5-95 % band and median of each sampled excitable mode branch, nominal branches and defect lines.

    ``branches[label]`` is ``(n_samples, n_nodes)``; ``lines_fn(rpm)`` gives the nominal lines [Hz].
    """
    plt, fig, ax = _figure(figsize=(8, 5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (label, f) in enumerate(sorted(branches.items())):
        c = colors[k % len(colors)]
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")          # a node no sample has: NaN band
            lo, med, hi = np.nanquantile(f, [0.05, 0.5, 0.95], axis=0)
        ax.fill_between(node_rpm, lo, hi, color=c, alpha=0.25, lw=0)
        ax.plot(node_rpm, med, color=c, lw=1.2, label=f"{label} (median, 5-95 %)")
        if label in nominal:
            ax.plot(node_rpm, nominal[label], color=c, lw=0.8, ls=":")
    grid = np.linspace(node_rpm[0], node_rpm[-1], 50)
    for name, f in lines_fn(grid).items():
        ax.plot(grid, f, color="0.3", lw=0.9, ls="--")
        ax.annotate(name, (grid[-1], f[-1]), fontsize=7, color="0.3", ha="right", va="bottom")
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return _save(plt, fig, path)


def plot_objective(path: Path, objective: np.ndarray, name: str, title: str, maximise: bool = True) -> Path:
    """Objective of every evaluation of an optimisation, and the best so far."""
    plt, fig, ax = _figure(figsize=(8, 4))
    x = np.arange(len(objective))
    ax.plot(x, objective, ".", ms=3, color="tab:blue", label="evaluation")
    sign = 1.0 if maximise else -1.0
    finite = np.where(np.isfinite(objective), sign * np.asarray(objective, dtype=float), -np.inf)
    ax.plot(x, sign * np.maximum.accumulate(finite), color="tab:red", label="best so far")
    ax.set_xlabel("evaluation")
    ax.set_ylabel(name)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return _save(plt, fig, path)
