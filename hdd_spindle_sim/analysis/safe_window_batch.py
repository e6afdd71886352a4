"""Safe operating windows of many spindles of one structure at once: :func:`.safe_window.safe_operating_window`
for a batch of models on one speed grid, with the same lines, margin and mode nodes.

The steps and rules are those of :mod:`.safe_window` (its module notes), done over arrays of models:

- the modes at the nodes come from one batched solve (:func:`~hdd_spindle_sim.solve.modal_batch.batch_modes`);
  the excitability of eq. 1 from their left eigenvectors, clustered and root-sum-squared per
  degenerate cluster as :func:`.safe_window.bearing_excitability` does;
- the excitable branches are splined by scipy's not-a-knot ``CubicSpline`` as the single-model
  function does, all branches with the same run of finite nodes in one vector-valued spline (the
  same linear map of the node values);
- the clearance and the sign changes of ``f_line - f_mode`` on the grid are arrays over all models;
- the crossings and the window edges are the roots of the same functions in the same grid
  intervals, found by bisection of all of them together down to adjacent floating-point numbers.
  Brent's method in the single-model function stops within ``1e-9`` of the grid interval; both
  find the one root a bracket holds when the function crosses zero once inside it.

Tests check every field of the result against :func:`.safe_window.safe_operating_window`.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
import numpy.typing as npt
import scipy.interpolate
import scipy.linalg

from hdd_spindle_sim.analysis.mode_tracking import CLUSTER_RTOL
from hdd_spindle_sim.analysis.safe_window import (PAPER_LINES, Crossing, Excitability, SafeWindow, _branches,
                                                  _checked_speeds, _zero_crossing, default_max_frequency_hz,
                                                  line_rates, mode_node_speeds, safe_operating_window, true_runs,
                                                  window_from_grid)
from hdd_spindle_sim.model.bearings import waviness_directions
from hdd_spindle_sim.model.spindle import SpindleModel
from hdd_spindle_sim.solve.modal_batch import batch_modes, chain_clusters
from hdd_spindle_sim.solve.stability import is_passive
from hdd_spindle_sim.units import rad_s_to_rpm

__all__ = ["batch_excitability", "batch_safe_windows"]

BISECTIONS = 64     # halvings of a grid interval: far below one ulp of the speed


def batch_excitability(models: Sequence[SpindleModel], speeds_rad_s: npt.ArrayLike,
                       max_frequency_hz: npt.ArrayLike | None = None) -> list[list[Excitability]]:
    """Return :func:`.safe_window.bearing_excitability` (the wavy bearing's forces) of every model at every
    speed: ``out[model][speed]``. ``max_frequency_hz`` may be one value per model."""
    bm = batch_modes(models, speeds_rad_s, max_frequency_hz, left=True)
    m = np.stack([md.M for md in models])
    b = np.stack([waviness_directions(md) for md in models])                        # (S, n, 3)
    a = bm.left_force @ bm.m_inv[:, None]                                           # modal force per unit f
    gram = np.swapaxes(b, -1, -2) @ bm.m_inv @ b
    g_inv_half = np.stack([np.real(scipy.linalg.sqrtm(np.linalg.pinv(g))) for g in gram])
    along_b = np.linalg.norm(a @ (b @ g_inv_half)[:, None], axis=-1)
    total = np.sqrt(np.maximum(np.real(np.sum((a @ m[:, None]) * np.conj(a), axis=-1)), 1e-300))
    valid = bm.valid
    e = np.where(valid, along_b / total, 0.0)
    cluster = chain_clusters(bm.eigenvalues, valid, CLUSTER_RTOL)
    first = valid & (cluster != np.concatenate([np.full(cluster.shape[:-1] + (1,), -1), cluster[..., :-1]], -1))
    e_sq = np.zeros(e.shape)
    s, p, _ = np.indices(e.shape)
    np.add.at(e_sq, (s[valid], p[valid], cluster[valid]), e[valid] ** 2)
    e_cluster = np.minimum(1.0, np.sqrt(e_sq))
    freq, damping = bm.frequency_hz, bm.damping_ratio
    out = []
    for i in range(len(models)):
        row = []
        for j, speed in enumerate(bm.speed_rad_s):
            k = np.flatnonzero(first[i, j])
            row.append(Excitability(speed_rad_s=float(speed), frequency_hz=freq[i, j, k],
                                    damping_ratio=damping[i, j, k], labels=tuple(bm.labels[i, j, k]),
                                    excitability=e_cluster[i, j, :len(k)].copy()))
        out.append(row)
    return out


def _spline_coefficients(nodes: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``(n_branches, n_nodes - 1, 4)`` cubic coefficients of each branch's not-a-knot splines through its
    runs of finite node values (``safe_window._branch_interpolant``); NaN where no run is."""
    coef = np.full((f.shape[0], len(nodes) - 1, 4), np.nan)
    runs: dict[tuple[int, int], list[int]] = {}
    for b, row in enumerate(f):
        for j, e in true_runs(np.isfinite(row)):
            if e > j:
                runs.setdefault((j, e), []).append(b)
    for (j, e), rows in runs.items():
        spline = scipy.interpolate.CubicSpline(nodes[j:e + 1], f[rows, j:e + 1].T)
        coef[np.array(rows)[:, None], np.arange(j, e)[None, :]] = np.transpose(spline.c, (2, 1, 0))
    return coef


def _spline_values(nodes: np.ndarray, coef: np.ndarray, branch: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Values of the branches ``branch`` (-1: none, NaN) at speeds ``v`` (same shape); NaN outside their runs."""
    last = len(nodes) - 2
    out = None
    for side in ("right", "left"):          # a node that ends one run and starts a gap: the left piece
        piece = np.clip(np.searchsorted(nodes, v, side=side) - 1, 0, last)
        c = coef[np.maximum(branch, 0), piece]
        x = v - nodes[piece]
        val = ((c[..., 0] * x + c[..., 1]) * x + c[..., 2]) * x + c[..., 3]
        val = np.where(branch >= 0, val, np.nan)
        out = val if out is None else np.where(np.isnan(out), val, out)
    return out


def _bisect(fn: Callable[[np.ndarray], np.ndarray], a: np.ndarray, b: np.ndarray, fa: np.ndarray,
            fb: np.ndarray) -> np.ndarray:
    """Roots of ``fn`` in the brackets ``[a, b]`` (``fa``, ``fb`` of opposite sign, or one zero), all at once."""
    lo, hi, f_lo = a.copy(), b.copy(), fa.copy()
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        if not np.any((mid > lo) & (mid < hi)):
            break
        f_mid = fn(mid)
        same = np.sign(f_mid) == np.sign(f_lo)
        lo, f_lo, hi = np.where(same, mid, lo), np.where(same, f_mid, f_lo), np.where(same, hi, mid)
    root = 0.5 * (lo + hi)
    return np.where(fa == 0, a, np.where(fb == 0, b, root))


class _Branches:
    """Every model's excitable branches as rows (``sample``, ``key``), their node values and grid values."""

    def __init__(self, node_branches: list[dict], nodes: np.ndarray, speeds: np.ndarray, splined: bool):
        self.sample = np.array([s for s, nb in enumerate(node_branches) for _ in nb], dtype=np.int64)
        self.keys = [key for nb in node_branches for key in nb]
        f_nodes = np.array([f for nb in node_branches for f in nb.values()]).reshape(len(self.keys), len(nodes))
        self.nodes, self.splined = nodes, splined
        width = max((len(nb) for nb in node_branches), default=0)
        self.of_sample = np.full((len(node_branches), width), -1, dtype=np.int64)
        for s in range(len(node_branches)):
            mine = np.flatnonzero(self.sample == s)
            self.of_sample[s, :len(mine)] = mine
        if splined:
            self.coef = _spline_coefficients(nodes, f_nodes)
            rows = np.broadcast_to(np.arange(len(self.keys))[:, None], (len(self.keys), len(speeds)))
            self.grid = _spline_values(nodes, self.coef, rows, np.broadcast_to(speeds, rows.shape))
        else:
            self.grid = f_nodes

    def at(self, branch: np.ndarray, v: np.ndarray) -> np.ndarray:
        return _spline_values(self.nodes, self.coef, branch, v)


def _margin(f: np.ndarray, margin_hz: float | None, margin_fraction: float | None) -> np.ndarray:
    return np.full(f.shape, margin_hz) if margin_hz is not None else margin_fraction * f


def _crossings(br: _Branches, diff: np.ndarray, speeds: np.ndarray, rates: np.ndarray,
               names: list[str]) -> list[list[Crossing]]:
    """The crossings of every model, in the single-model function's order (branch, line, speed)."""
    rpm = np.asarray(rad_s_to_rpm(speeds))
    d = np.swapaxes(diff, 1, 2)                                                    # (branch, line, grid)
    with np.errstate(invalid="ignore"):
        change = np.isfinite(d[..., :-1]) & np.isfinite(d[..., 1:]) & (
            (d[..., :-1] == 0) | (d[..., :-1] * d[..., 1:] < 0))
    b, li, g = np.nonzero(change)
    d0, d1 = d[b, li, g], d[b, li, g + 1]
    if br.splined:
        rate = rates[br.sample[b], li]
        xs = _bisect(lambda v: rate * v - br.at(b, v), speeds[g], speeds[g + 1], d0, d1)
        x, fx = np.asarray(rad_s_to_rpm(xs)), br.at(b, xs)
    else:
        x = np.where(d1 == d0, rpm[g], rpm[g] + (rpm[g + 1] - rpm[g]) * d0 / np.where(d1 == d0, 1.0, d0 - d1))
        f0, f1 = br.grid[b, g], br.grid[b, g + 1]
        fx = f0 + (f1 - f0) * (x - rpm[g]) / (rpm[g + 1] - rpm[g])
    out: list[list[Crossing]] = [[] for _ in range(br.of_sample.shape[0])]
    for k in range(len(b)):
        out[br.sample[b[k]]].append(Crossing(speed_rpm=float(x[k]), line_name=names[li[k]],
                                             mode_label=br.keys[b[k]][0], frequency_hz=float(fx[k])))
    return out


def _edges(br: _Branches, clearance: np.ndarray, speeds: np.ndarray, rates: np.ndarray,
           margin_hz: float | None, margin_fraction: float | None) -> list[dict[int, float]]:
    """``{s0: edge_rpm}`` of every model: the root of the clearance between grid points ``s0`` and ``s0 + 1``
    wherever its sign (safe or not) changes there."""
    rpm = np.asarray(rad_s_to_rpm(speeds))
    safe = clearance >= 0
    s, g = np.nonzero(safe[:, :-1] != safe[:, 1:])
    c0, c1 = clearance[s, g], clearance[s, g + 1]
    if br.splined:
        branch = br.of_sample[s]                                                       # (n_edges, width)

        def clearance_at(v: np.ndarray) -> np.ndarray:
            f = br.at(branch, np.broadcast_to(v[:, None], branch.shape))
            gap = np.min(np.abs(rates[s][:, None, :] * v[:, None, None] - f[..., None]), axis=-1)
            return np.fmin.reduce(gap - _margin(f, margin_hz, margin_fraction), axis=-1, initial=np.inf)

        x = np.asarray(rad_s_to_rpm(_bisect(clearance_at, speeds[g], speeds[g + 1], c0, c1)))
    else:
        x = np.array([_zero_crossing(rpm[k], rpm[k + 1], a, b) for k, a, b in zip(g, c0, c1)], dtype=float)
    out: list[dict[int, float]] = [{} for _ in range(clearance.shape[0])]
    for k in range(len(s)):
        out[s[k]][int(g[k])] = float(x[k])
    return out


def batch_safe_windows(models: Sequence[SpindleModel], speeds_rad_s: npt.ArrayLike, *,
                       lines: tuple[str, ...] | None = PAPER_LINES, n_harmonics: int = 1,
                       margin_hz: float | None = None, margin_fraction: float | None = None,
                       excitability_threshold: float = 1e-6, max_frequency_hz: float | None = None,
                       mode_nodes: int | None = None) -> list[SafeWindow]:
    """:func:`.safe_window.safe_operating_window` of every model (the wavy bearing's forces), in one pass.

    Parameters and errors as :func:`.safe_window.safe_operating_window` (without ``forces``); the
    models share one structure (:func:`~hdd_spindle_sim.solve.modal_batch.batch_modes`).

    The stability rule (module notes of :mod:`.safe_window`) is left to the single-model function: a
    model whose bearings are not ball bearings (no defect lines; its window is that rule alone), or one
    on ball bearings that is not passive on the grid (above the disks' critical speed:
    :func:`~hdd_spindle_sim.solve.stability.is_passive`), is handed to
    :func:`.safe_window.safe_operating_window`. A passive model on ball bearings (margin 0) makes no mode
    grow, so the rule takes nothing out of its window; its ``stability_deficit`` is empty, as the
    single-model function leaves it.
    """
    speeds = _checked_speeds(speeds_rad_s, n_harmonics=n_harmonics, margin_hz=margin_hz,
                             margin_fraction=margin_fraction, excitability_threshold=excitability_threshold,
                             mode_nodes=mode_nodes)
    options = dict(lines=lines, n_harmonics=n_harmonics, margin_hz=margin_hz, margin_fraction=margin_fraction,
                   excitability_threshold=excitability_threshold, max_frequency_hz=max_frequency_hz,
                   mode_nodes=mode_nodes)
    ball = [i for i, md in enumerate(models) if md.config.bearings.type == "ball" and is_passive(md, speeds)]
    out: list[SafeWindow | None] = [None if i in ball else safe_operating_window(md, speeds, **options)
                                    for i, md in enumerate(models)]
    if ball:
        for i, window in zip(ball, _ball_windows([models[i] for i in ball], speeds, **options)):
            out[i] = window
    return out


def _ball_windows(models: Sequence[SpindleModel], speeds: np.ndarray, *, lines: tuple[str, ...] | None,
                  n_harmonics: int, margin_hz: float | None, margin_fraction: float | None,
                  excitability_threshold: float, max_frequency_hz: float | None,
                  mode_nodes: int | None) -> list[SafeWindow]:
    """The batched windows of :func:`batch_safe_windows` for models on ball bearings, on checked ``speeds``."""
    per_model = [line_rates(md.config.bearings, lines, n_harmonics) for md in models]
    names, rates = per_model[0][0], np.array([r for _, r in per_model])            # (S, n_lines)
    f_lines = speeds[None, :, None] * rates[:, None, :]                             # (S, n_speeds, n_lines)
    fmax = ([default_max_frequency_hz(f, margin_hz) for f in f_lines] if max_frequency_hz is None
            else max_frequency_hz)
    nodes = mode_node_speeds(speeds, mode_nodes)
    node_branches = [_branches(exc, excitability_threshold) for exc in batch_excitability(models, nodes, fmax)]
    br = _Branches(node_branches, nodes, speeds, splined=mode_nodes is not None)
    diff = f_lines[br.sample] - br.grid[..., None]                                  # (branch, grid, line)
    per_branch = np.fmin.reduce(np.abs(diff) - _margin(br.grid, margin_hz, margin_fraction)[..., None], axis=-1)
    clearance = np.full((len(models), len(speeds)), np.inf)
    np.fmin.at(clearance, br.sample, per_branch)
    crossings = _crossings(br, diff, speeds, rates, names)
    edges = _edges(br, clearance, speeds, rates, margin_hz, margin_fraction)
    return [window_from_grid(speeds, clearance[i], crossings[i], lambda s0, s1, e=edges[i]: e[s0],
                             node_branches[i], nodes, margin_hz, margin_fraction) for i in range(len(models))]
