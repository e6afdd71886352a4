"""One sample of a study: config overrides in, plain named numbers out. Knows nothing of Dask.

:func:`evaluate_sample` applies the sample's parameter values to the base config through the
``--set`` machinery (:func:`~hdd_spindle_sim.config.apply_overrides`), assembles the spindle and
computes the study's outputs, each a column whose name carries the quantity, its unit, the speed
and the mode label:

- ``frequency_hz@7200rpm:(0,1) unbalanced backward``, ``damping_ratio@7200rpm:...`` for
  ``modes_at_rpm`` (a second mode of one label gets `` #2``);
- for ``safe_window`` (:func:`~hdd_spindle_sim.analysis.safe_window.safe_operating_window`, the
  config's lines, harmonics and margin): ``safe@6000rpm`` (1 safe, 0 not) at each grid speed;
  ``window_low_rpm``, ``window_high_rpm``, ``window_width_rpm`` of the safe range that holds the
  target speed (NaN when the target is not safe) and ``safe_margin_rpm``, the distance from the
  target to the nearer edge (0 when it is not safe); ``widest_width_rpm`` and ``n_safe_ranges``;
  ``mode_frequency_hz@6000rpm:LABEL`` of each bearing-excitable branch at the mode nodes (the
  Campbell band of the report).

``model: ishigami`` evaluates ``y = sin x1 + 7 sin^2 x2 + 0.1 x3^4 sin x1`` instead (Ishigami &
Homma 1990), the analytic reference for the sampling and Sobol pipeline.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections import Counter
from dataclasses import dataclass, replace
from typing import Any, Mapping, Sequence

import numpy as np

from ..config import SpindleConfig, apply_overrides, config_from_dict, config_to_dict
from ..errors import ConfigError
from ..units import rad_s_to_rpm, rpm_to_rad_s
from .spec import StudySpec, WindowSpec

__all__ = ["Evaluator", "make_evaluator", "evaluate_sample", "evaluate_batch", "sample_config", "ishigami"]

ISHIGAMI_A, ISHIGAMI_B = 7.0, 0.1
_DISKS: dict[Any, Any] = {}          # per process: one assembled disk per geometry and mesh


@dataclass(frozen=True)
class Evaluator:
    """What one sample needs: the base config data, the varied keys and the outputs (module docstring).

    ``columns`` fixes the output columns (from the nominal sample), so that every sample has the same
    ones: a mode a sample does not have is NaN, one only it has is dropped.
    """

    model: str
    keys: tuple[str, ...]
    base_data: Mapping[str, Any]
    modes_at_rpm: tuple[float, ...] = ()
    max_frequency_hz: float = 2500.0
    window: WindowSpec | None = None
    columns: tuple[str, ...] = ()
    disk_reference: tuple[float, ...] = ()       # the base config's E, rho, h, damping (see _disk)


def ishigami(x1: float, x2: float, x3: float) -> float:
    """The Ishigami function with a = 7, b = 0.1."""
    return math.sin(x1) + ISHIGAMI_A * math.sin(x2) ** 2 + ISHIGAMI_B * x3**4 * math.sin(x1)


def _yaml_number(v: float) -> str:
    v = float(v)
    return repr(int(v)) if v.is_integer() and abs(v) < 2**53 else repr(v)


def sample_config(base_data: Mapping[str, Any], keys: Sequence[str], values: Sequence[float]) -> SpindleConfig:
    """The base config with ``key=value`` applied as ``--set`` would (ConfigError if out of range)."""
    data = copy.deepcopy(dict(base_data))
    apply_overrides(data, [f"{k}={_yaml_number(v)}" for k, v in zip(keys, values)])
    return config_from_dict(data)


def nominal_values(spec: StudySpec) -> list[float]:
    """The base config's value of each varied key (0 for the Ishigami inputs)."""
    if spec.model == "ishigami":
        return [0.0] * len(spec.keys)
    data = config_to_dict(config_from_dict(spec.base_data))
    return [float(data[k.split(".")[0]][k.split(".")[1]]) for k in spec.keys]


SCALED_DISK_FIELDS = ("youngs_modulus_pa", "density_kg_m3", "thickness_m", "modal_damping_ratio")


def _disk(cfg: SpindleConfig, reference: tuple[float, ...]):
    """The assembled disk of ``cfg``, rescaled exactly (:func:`~hdd_spindle_sim.model.disk.rescale_disk`)
    from the disk of the same geometry with the ``reference`` (base config) E, rho, h and damping.

    The reference does not depend on which samples a worker saw before, so the result is the same
    to the last bit whatever the worker count or order; a geometry the reference values do not fit
    is assembled from scratch.
    """
    from ..model.disk import assemble_disk, rescale_disk

    key = tuple((f.name, getattr(cfg.disk, f.name)) for f in dataclasses.fields(cfg.disk)
                if f.name not in SCALED_DISK_FIELDS)
    if key not in _DISKS:
        if len(_DISKS) >= 8:
            _DISKS.pop(next(iter(_DISKS)))
        try:
            base = dataclasses.replace(cfg.disk, **dict(zip(SCALED_DISK_FIELDS, reference)))
        except ConfigError:
            base = None
        _DISKS[key] = None if base is None else assemble_disk(base)
    ref = _DISKS[key]
    if ref is None:
        return assemble_disk(cfg.disk)
    return ref if ref.config == cfg.disk else rescale_disk(ref, cfg.disk)


def _spindle_outputs(ev: Evaluator, cfg: SpindleConfig) -> dict[str, float]:
    from ..analysis.safe_window import safe_operating_window
    from ..model.spindle import assemble_spindle
    from ..solve.modal import modes

    model = assemble_spindle(cfg, disk=_disk(cfg, ev.disk_reference))
    out: dict[str, float] = {}
    for rpm in ev.modes_at_rpm:
        md = modes(model, float(rpm_to_rad_s(rpm)), max_frequency_hz=ev.max_frequency_hz)
        seen: Counter = Counter()
        for f, z, lab in zip(md.frequency_hz, md.damping_ratio, md.labels):
            seen[lab] += 1
            name = lab if seen[lab] == 1 else f"{lab} #{seen[lab]}"
            out[f"frequency_hz@{rpm:g}rpm:{name}"] = float(f)
            out[f"damping_ratio@{rpm:g}rpm:{name}"] = float(z)
    if ev.window is not None:
        speeds = np.asarray(ev.window.speeds_rpm, dtype=float)
        w = safe_operating_window(model, rpm_to_rad_s(speeds), lines=cfg.waviness.lines,
                                  n_harmonics=cfg.waviness.n_harmonics,
                                  margin_fraction=cfg.waviness.window_margin_fraction,
                                  mode_nodes=ev.window.mode_nodes)
        for rpm, c in zip(speeds, w.clearance_hz):
            out[f"safe@{rpm:g}rpm"] = float(c >= 0)
        widest = w.widest_range_rpm()
        out["widest_low_rpm"], out["widest_high_rpm"] = widest if widest else (math.nan, math.nan)
        out["widest_width_rpm"] = widest[1] - widest[0] if widest else 0.0
        out["n_safe_ranges"] = float(len(w.safe_ranges_rpm))
        target = ev.window.target_rpm
        holding = [r for r in w.safe_ranges_rpm if target is not None and r[0] <= target <= r[1]]
        lo, hi = holding[0] if holding else (math.nan, math.nan)
        out["window_low_rpm"], out["window_high_rpm"] = lo, hi
        out["window_width_rpm"] = hi - lo if holding else 0.0
        out["safe_margin_rpm"] = min(target - lo, hi - target) if holding else 0.0
        for name, f in w.branch_frequency_hz.items():
            for rpm, fk in zip(np.asarray(rad_s_to_rpm(w.node_speed_rad_s)), f):
                out[f"mode_frequency_hz@{rpm:.6g}rpm:{name}"] = float(fk)
    return out


def raw_outputs(ev: Evaluator, values: Sequence[float]) -> dict[str, float]:
    """Every output of one sample, before the columns are fixed."""
    if ev.model == "ishigami":
        return {"y": ishigami(*[float(v) for v in values])}
    return _spindle_outputs(ev, sample_config(ev.base_data, ev.keys, values))


def evaluate_sample(ev: Evaluator, values: Sequence[float]) -> dict[str, float]:
    """Outputs of one sample in ``ev.columns`` (NaN for a mode this sample does not have)."""
    raw = raw_outputs(ev, values)
    return {c: raw.get(c, math.nan) for c in ev.columns}


def evaluate_batch(ev: Evaluator, first: int, rows: np.ndarray) -> dict[str, np.ndarray]:
    """Samples ``first, first + 1, ...`` with parameter rows ``rows`` ``(n, n_keys)``: one table as columns."""
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    table: dict[str, np.ndarray] = {"sample": np.arange(first, first + len(rows), dtype=np.int64)}
    for j, key in enumerate(ev.keys):
        table[key] = rows[:, j].copy()
    results = [evaluate_sample(ev, r) for r in rows]
    for c in ev.columns:
        table[c] = np.array([r[c] for r in results], dtype=float)
    return table


def make_evaluator(spec: StudySpec) -> tuple[Evaluator, dict[str, float]]:
    """The study's evaluator with its columns fixed by the nominal sample, and the nominal outputs.

    Without ``safe_window.target_rpm`` the target is the middle of the nominal widest safe range.
    """
    disk_reference = ()
    if spec.model == "spindle":
        disk = config_from_dict(spec.base_data).disk
        disk_reference = tuple(float(getattr(disk, name)) for name in SCALED_DISK_FIELDS)
    ev = Evaluator(model=spec.model, keys=spec.keys, base_data=spec.base_data, modes_at_rpm=spec.modes_at_rpm,
                   max_frequency_hz=spec.max_frequency_hz, window=spec.window, disk_reference=disk_reference)
    nominal = nominal_values(spec)
    raw = raw_outputs(ev, nominal)
    if ev.window is not None and ev.window.target_rpm is None:
        lo, hi = raw["widest_low_rpm"], raw["widest_high_rpm"]
        target = 0.5 * (lo + hi) if math.isfinite(lo) else ev.window.speeds_rpm[0]
        ev = replace(ev, window=replace(ev.window, target_rpm=float(target)))
        raw = raw_outputs(ev, nominal)
    ev = replace(ev, columns=tuple(raw))
    return ev, raw
