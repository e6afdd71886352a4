"""Frozen configuration of a spindle rig, and the one YAML loader that builds it.

Every value of Yang & Chen (2002), Table 1, is a default here, cited on its field. What the paper
leaves open (disk pitch, stack position, disk damping, waviness amplitude Q, ...) is a named field
whose docstring says so. Fields are SI; the YAML names of the few fields that users think of in
other units carry the unit (``contact_angle_deg``, ``start_speed_rpm``, ``sample_rate_hz``) and are
converted here, through :mod:`hdd_spindle_sim.units`, and nowhere else.

Errors are :class:`~hdd_spindle_sim.errors.ConfigError` with one line naming the YAML key, the value
and what is allowed, e.g. ``bearings.contact_angle_deg=95.0: must be > 0 and < 90``.

A config file may define named **variants** (``variants: {NAME: {SECTION.FIELD: VALUE, ...}}``);
``variant: NAME`` in the file or ``--set variant=NAME`` applies one over the file's values, and every
other ``--set`` applies over the variant (the example configs' ``as_measured``: the paper's one 0.1 s
record per step).

Reference: J.P. Yang, S.X. Chen, Vibration predictions and verifications of disk drive spindle system
with ball bearings, Computers & Structures 80 (2002) 1409-1418.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import numbers
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from . import units
from .errors import ConfigError

class _Yaml12Loader(yaml.SafeLoader):
    """SafeLoader that reads ``6.7e10`` and ``1e-6`` as floats (YAML 1.2), not strings as YAML 1.1 does."""


_Yaml12Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?|\.[0-9_]+(?:[eE][-+]?[0-9]+)?"
               r"|[0-9][0-9_]*[eE][-+]?[0-9]+|\.inf|\.Inf|\.INF|\.nan|\.NaN|\.NAN)$"),
    list("-+0123456789."))


def parse_yaml(text: str):
    """Parse YAML text with YAML 1.2 float rules (the one parser of config files and ``--set`` values)."""
    return yaml.load(text, Loader=_Yaml12Loader)


_DEG = math.pi / 180.0
_RPM = 1.0 / units.RPM_PER_RAD_S
_HZ = 1.0  # sample rates are Hz (1/s) already: the name carries the unit, no conversion


def _param(default: Any = dataclasses.MISSING, *, gt: float | None = None, ge: float | None = None,
           lt: float | None = None, le: float | None = None, yaml_key: str | None = None,
           scale: float = 1.0, choices: tuple[str, ...] | None = None) -> Any:
    """A config field with its allowed range (in SI) and, if it differs, its YAML key and unit scale.

    ``scale`` converts the YAML value to SI: ``si = yaml_value * scale``.
    """
    meta = dict(gt=gt, ge=ge, lt=lt, le=le, yaml_key=yaml_key, scale=scale, choices=choices)
    return field(default=default, metadata=meta)


def _yaml_key(f: dataclasses.Field) -> str:
    return f.metadata.get("yaml_key") or f.name


def _allowed(f: dataclasses.Field) -> str:
    m, s = f.metadata, f.metadata.get("scale", 1.0)
    if m.get("choices"):
        return "must be one of " + ", ".join(repr(c) for c in m["choices"])
    parts = []
    for key, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if m.get(key) is not None:
            parts.append(f"{op} {m[key] / s:g}")
    return "must be " + " and ".join(parts) if parts else "must be a number"


def _finite_real(value: Any) -> bool:
    """True for a finite int or float (not a bool); False also for an int too large for a float."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _shown(key: Any) -> str:
    """A YAML key as the one-line error shows it: as written, or quoted if it has a newline or the like."""
    return key if isinstance(key, str) and key.isprintable() else repr(key)


def _check_field(section: str, f: dataclasses.Field, value: Any) -> None:
    """Raise ConfigError if ``value`` (SI) violates the field's type or range."""
    m = f.metadata
    if not m:
        return
    s = m.get("scale", 1.0)
    where = f"{section}.{_yaml_key(f)}"
    if m.get("choices"):
        if value not in m["choices"]:
            raise ConfigError(f"{where}={value!r}: {_allowed(f)}")
        return
    if isinstance(f.default, bool) or f.type in ("bool", bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{where}={value!r}: must be true or false")
        return
    if value is None and f.default is None:
        return
    if not _finite_real(value):
        shown = repr(value / s if isinstance(value, float) else value)
        if isinstance(value, int) and not isinstance(value, bool):   # too large for a float
            shown = f"{shown[:12]}...({len(shown)} digits)"
        raise ConfigError(f"{where}={shown}: must be a finite number ({_allowed(f)})")
    if isinstance(f.default, int) and not isinstance(f.default, bool) and not float(value).is_integer():
        raise ConfigError(f"{where}={value!r}: must be a whole number ({_allowed(f)})")
    ok = ((m["gt"] is None or value > m["gt"]) and (m["ge"] is None or value >= m["ge"])
          and (m["lt"] is None or value < m["lt"]) and (m["le"] is None or value <= m["le"]))
    if not ok:
        raise ConfigError(f"{where}={value / s:g}: {_allowed(f)}")


class _Checked:
    """Mixin: check every field's range after construction (``SECTION`` names the YAML section)."""

    SECTION = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _check_field(self.SECTION, f, getattr(self, f.name))
        self._check_relations()

    def _check_relations(self) -> None:
        """Cross-field checks; overridden where a section has them."""


@dataclass(frozen=True)
class DiskConfig(_Checked):
    """One flexible annular disk (all disks of the stack are identical), Table 1.

    The paper prints E and rho in odd units (``kg/mm^2``, ``kg/mm^3``); the values below are the
    physical SI ones. The paper's disk mass 13.53 g does not follow from this geometry: the model
    uses the mass the finite elements integrate from rho, h, Ri and Ro (13.03 g), because mass and
    stiffness must come from one consistent plate for the frequencies to be right.
    """

    SECTION = "disk"
    inner_radius_m: float = _param(0.017, gt=0.0)           # Table 1: Ri = 17.0 mm (clamped on the hub)
    outer_radius_m: float = _param(0.047, gt=0.0)           # Table 1: Ro = 47.0 mm (free)
    thickness_m: float = _param(0.0008, gt=0.0)             # Table 1: T = 0.8 mm
    youngs_modulus_pa: float = _param(6.7e10, gt=0.0)       # Table 1: E = 67 GPa (aluminium)
    density_kg_m3: float = _param(2700.0, gt=0.0)           # Table 1: rho = 2700 kg/m^3
    poisson_ratio: float = _param(0.3, gt=-1.0, lt=0.5)     # Table 1: nu = 0.3
    modal_damping_ratio: float = _param(0.005, ge=0.0, lt=1.0)  # not in the paper: disk modal damping
    max_nodal_diameters: int = _param(3, ge=0, le=12)       # paper Sec. 6.1: families (0,0)..(0,3), 7 coordinates
    n_nodal_circles: int = _param(1, ge=1, le=4)            # radial modes kept per family (paper: 1)
    n_elements: int = _param(24, ge=2, le=400)              # radial finite elements (mesh density)

    def _check_relations(self) -> None:
        if self.outer_radius_m <= self.inner_radius_m:
            raise ConfigError(f"disk.outer_radius_m={self.outer_radius_m:g}: must be > "
                              f"disk.inner_radius_m={self.inner_radius_m:g}")
        if self.thickness_m >= self.outer_radius_m - self.inner_radius_m:
            raise ConfigError(f"disk.thickness_m={self.thickness_m:g}: must be < the annulus width "
                              f"{self.outer_radius_m - self.inner_radius_m:g} for a thin (Kirchhoff) plate")


@dataclass(frozen=True)
class StackConfig(_Checked):
    """The disk stack on the hub. Positions are axial, measured up from the bearing-span midpoint.

    Disks are indexed upward: 0 is the lowest disk, ``n_disks - 1`` the top disk, which the LDV
    sees and the hammer strikes (``disk_index`` of LdvBlock, ForceBlock and Frf).

    The paper gives the number of disks (Example 1: 4, Example 2: 3) but not their pitch or where the
    stack sits between the bearings: both are parameters here.
    """

    SECTION = "stack"
    n_disks: int = _param(4, ge=1, le=12)                   # paper Example 1: 4 disks, Example 2: 3
    pitch_m: float = _param(0.003, gt=0.0)                  # not in the paper: disk centre-to-centre spacing
    center_offset_m: float = _param(0.0, ge=-0.05, le=0.05)  # not in the paper: stack centre above span midpoint


@dataclass(frozen=True)
class HubConfig(_Checked):
    """Rigid rotating hub, Table 1; its centre of mass position is not in the paper."""

    SECTION = "hub"
    mass_kg: float = _param(0.0229, gt=0.0)                      # Table 1: Mh = 2.29e-2 kg
    diametral_inertia_kg_m2: float = _param(2.38e-6, gt=0.0)     # Table 1: Ixh = 2.38 kg mm^2
    polar_inertia_kg_m2: float = _param(3.30e-6, gt=0.0)         # Table 1: Ioh = 3.30 kg mm^2
    cm_offset_m: float = _param(0.0, ge=-0.05, le=0.05)          # not in the paper: hub CM above span midpoint


@dataclass(frozen=True)
class StatorConfig(_Checked):
    """Stator and shaft, Table 1. They are bolted to the base plate, which is fixed to ground (paper
    Fig. 5), so they do not move and enter no equation; they are kept for the record."""

    SECTION = "stator"
    mass_kg: float = _param(0.0097, gt=0.0)                      # Table 1: Ms = 9.70e-3 kg
    diametral_inertia_kg_m2: float = _param(1.95e-6, gt=0.0)     # Table 1: Ixs = 1.95 kg mm^2
    polar_inertia_kg_m2: float = _param(3.72e-6, gt=0.0)         # Table 1: Ios = 3.72 kg mm^2


@dataclass(frozen=True)
class BearingConfig(_Checked):
    """The two identical ball bearings between hub and shaft, Table 1. Outer race turns with the hub."""

    SECTION = "bearings"
    radial_stiffness_n_m: float = _param(3.0e7, gt=0.0)     # Table 1: kx = ky = 3.0e4 N/mm
    axial_stiffness_n_m: float = _param(2.5e7, gt=0.0)      # Table 1: kz = 2.5e4 N/mm
    radial_damping_n_s_m: float = _param(10.0, ge=0.0)      # Table 1: cx = cy = 0.01 N s/mm
    axial_damping_n_s_m: float = _param(20.0, ge=0.0)       # Table 1: cz = 0.02 N s/mm
    span_m: float = _param(0.01766, gt=0.0)                 # Table 1: S = 17.66 mm
    ball_diameter_m: float = _param(0.001584, gt=0.0)       # Table 1: db = 1.584 mm
    pitch_diameter_m: float = _param(0.0089, gt=0.0)        # Table 1: D = 8.9 mm
    contact_angle_rad: float = _param(23.65 * _DEG, gt=0.0, lt=90.0 * _DEG,
                                      yaml_key="contact_angle_deg", scale=_DEG)  # Table 1: 23.65 deg
    n_balls: int = _param(10, ge=3, le=64)                  # Table 1: Z = 10

    def _check_relations(self) -> None:
        if self.ball_diameter_m >= self.pitch_diameter_m:
            raise ConfigError(f"bearings.ball_diameter_m={self.ball_diameter_m:g}: must be < "
                              f"bearings.pitch_diameter_m={self.pitch_diameter_m:g}")


WAVINESS_LINES = ("outer_backward", "outer_forward", "ball_backward", "ball_forward", "inner")


@dataclass(frozen=True)
class WavinessConfig(_Checked):
    """Ball-bearing waviness excitation, eq. 29-30 (F_b = m r_o''). The paper gives no value of Q,
    nor of m, nor says which bearing is wavy: all three are parameters here."""

    SECTION = "waviness"
    enabled: bool = _param(False)
    amplitude_m: float = _param(5.0e-8, ge=0.0, le=1e-4)     # not in the paper: waviness amplitude Q
    effective_mass_kg: float | None = _param(None, gt=0.0)    # not in the paper: m of eq. 30 (None: rotor mass)
    bearing: str = _param("upper", choices=("upper", "lower", "both"))  # not in the paper: the wavy bearing
    lines: tuple[str, ...] = field(default=WAVINESS_LINES[:4])  # paper Sec. 6.2: the four lines
    n_harmonics: int = _param(1, ge=1, le=10)
    # the safe operating window (paper Sec. 6.2): a line closer to a bearing-excitable mode than this
    # fraction of the mode frequency counts as an interaction (the paper gives no margin)
    window_margin_fraction: float = _param(0.02, ge=0.0, le=0.5)

    def _check_relations(self) -> None:
        if not isinstance(self.lines, tuple) or not self.lines:
            raise ConfigError(f"waviness.lines={self.lines!r}: must be a non-empty list of "
                              + ", ".join(WAVINESS_LINES))
        for line in self.lines:
            if line not in WAVINESS_LINES:
                raise ConfigError(f"waviness.lines contains {line!r}: must be one of " + ", ".join(WAVINESS_LINES))


@dataclass(frozen=True)
class HammerConfig(_Checked):
    """Impact hammer on the top disk's outer rim (paper Sec. 6.1: F_z = 0.1 N "within a short time").

    The top disk is disk index ``n_disks - 1`` (the highest). Pulse shape is a half sine.
    """

    SECTION = "hammer"
    peak_force_n: float = _param(0.1, gt=0.0, le=1e4)       # paper Sec. 6.1: F_z = 0.1 N
    duration_s: float = _param(2.5e-4, gt=0.0, le=0.1)      # not in the paper: contact time (half sine)
    radius_m: float | None = _param(None, gt=0.0)            # None: the disk's outer radius
    angle_rad: float = _param(0.0, ge=-2 * math.pi, le=2 * math.pi, yaml_key="angle_deg", scale=_DEG)


@dataclass(frozen=True)
class VibrometerConfig(_Checked):
    """Virtual laser Doppler vibrometer: axial motion of the top disk at a ground-fixed spot."""

    SECTION = "vibrometer"
    sample_rate_hz: float = _param(16384.0, gt=0.0, le=1e6)
    radius_m: float | None = _param(None, gt=0.0)            # None: the disk's outer radius (rim)
    angle_rad: float = _param(0.0, ge=-2 * math.pi, le=2 * math.pi, yaml_key="angle_deg", scale=_DEG)
    noise_floor_m: float = _param(1.0e-11, ge=0.0)          # rms displacement noise per sample
    block_size: int = _param(1024, ge=16, le=1 << 20)       # samples per published block


HIT_MARGIN_S = 0.005   # sim time between one impact's record end and the next impact's pre-trigger


@dataclass(frozen=True)
class SweepConfig(_Checked):
    """Spin-up test: speed steps, settling, impacts per step and record length (paper Sec. 6)."""

    SECTION = "sweep"
    start_speed_rad_s: float = _param(0.0, ge=0.0, yaml_key="start_speed_rpm", scale=_RPM)
    stop_speed_rad_s: float = _param(11700 * _RPM, ge=0.0, yaml_key="stop_speed_rpm", scale=_RPM)
    step_speed_rad_s: float = _param(100 * _RPM, gt=0.0, yaml_key="step_speed_rpm", scale=_RPM)
    max_speed_rad_s: float = _param(15000 * _RPM, gt=0.0, yaml_key="max_speed_rpm", scale=_RPM)
    ramp_rate_rad_s2: float = _param(5000 * _RPM, gt=0.0, yaml_key="ramp_rate_rpm_per_s", scale=_RPM)
    settle_time_s: float = _param(0.02, ge=0.0, le=60.0)
    impacts_per_step: int = _param(1, ge=1, le=100)
    record_length_s: float = _param(0.1, gt=0.0, le=60.0)   # paper Sec. 6.1: 0 to 0.1 s per FRF
    pre_trigger_s: float = _param(0.002, ge=0.0, le=1.0)
    # the spindle already runs at start_speed_rpm when the run begins (spun up before the test, as a
    # drive is before its measurement); false: at rest, and the first step simulates the spin-up
    start_at_speed: bool = _param(False)

    def _check_relations(self) -> None:
        if self.stop_speed_rad_s < self.start_speed_rad_s:
            raise ConfigError(f"sweep.stop_speed_rpm={units.rad_s_to_rpm(self.stop_speed_rad_s):g}: must be >= "
                              f"sweep.start_speed_rpm={units.rad_s_to_rpm(self.start_speed_rad_s):g}")
        if self.stop_speed_rad_s > self.max_speed_rad_s:
            raise ConfigError(f"sweep.stop_speed_rpm={units.rad_s_to_rpm(self.stop_speed_rad_s):g}: must be <= "
                              f"sweep.max_speed_rpm={units.rad_s_to_rpm(self.max_speed_rad_s):g}")
        if self.pre_trigger_s >= self.record_length_s:
            raise ConfigError(f"sweep.pre_trigger_s={self.pre_trigger_s:g}: must be < "
                              f"sweep.record_length_s={self.record_length_s:g}")

    @property
    def hit_period_s(self) -> float:
        """Sim time between the impacts of a step sent as one series: a record, its pre-trigger and
        ``HIT_MARGIN_S``, so that no record holds the next impact."""
        return self.record_length_s + self.pre_trigger_s + HIT_MARGIN_S

    def speeds_rad_s(self) -> "list[float]":
        """The speed steps start, start + step, ..., stop (stop included when it lands on the grid)."""
        n = int(math.floor((self.stop_speed_rad_s - self.start_speed_rad_s) / self.step_speed_rad_s + 1e-9))
        return [self.start_speed_rad_s + i * self.step_speed_rad_s for i in range(n + 1)]


FRF_WINDOWS = ("rectangular", "force_exponential")


# the FRF estimators (analysis/frf_estimate.py implements them; its ESTIMATORS is this tuple)
FRF_ESTIMATORS = ("H1", "H2", "Hv")

@dataclass(frozen=True)
class FrfConfig(_Checked):
    """How each sweep step's FRF is estimated from its impact records, and the per-step modal fit.

    The record length, the pre-trigger and the number of hits averaged per step are in ``sweep``
    (``record_length_s``, ``pre_trigger_s``, ``impacts_per_step``): the sweep fires its hits by them
    and the analysis cuts its records by them. The paper's as-measured setting (Sec. 6.1: one hit,
    0.1 s) is the config variant ``as_measured`` of the example configs (``--set variant=as_measured``).
    """

    SECTION = "frf"
    estimator: str = _param("H1", choices=FRF_ESTIMATORS)   # H1 (noise on the response), H2, Hv (total LS)
    # Hv only: response- over force-noise spectrum [(m/N)^2] (Hv -> H1 as it grows, -> H2 as it shrinks)
    hv_noise_ratio: float = _param(1.0, gt=0.0)
    # rectangular: records as cut; force_exponential: a force window on the force channel and the
    # same exponential window on force and response (its added damping is removed exactly by the modal fit)
    window: str = _param("rectangular", choices=FRF_WINDOWS)
    exponential_end_value: float = _param(0.01, gt=0.0, lt=1.0)   # the exponential window's value at the record end
    force_window_s: float | None = _param(None, gt=0.0)   # force window length [s]; None: hammer contact + 1 ms
    modal_fit: bool = _param(True)                          # identify every visible mode's pole per step
    # a model mode is visible when its peak receptance is at least this fraction of the largest one
    visible_mode_threshold: float = _param(0.01, gt=0.0, le=1.0)


@dataclass(frozen=True)
class SpindleConfig:
    """A whole spindle rig: the model (disk, stack, hub, bearings) and the test (hammer, LDV, sweep)."""

    name: str = "spindle"
    disk: DiskConfig = field(default_factory=DiskConfig)
    stack: StackConfig = field(default_factory=StackConfig)
    hub: HubConfig = field(default_factory=HubConfig)
    stator: StatorConfig = field(default_factory=StatorConfig)
    bearings: BearingConfig = field(default_factory=BearingConfig)
    waviness: WavinessConfig = field(default_factory=WavinessConfig)
    hammer: HammerConfig = field(default_factory=HammerConfig)
    vibrometer: VibrometerConfig = field(default_factory=VibrometerConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)
    frf: FrfConfig = field(default_factory=FrfConfig)
    seed: int = 0

    def replace(self, **sections: Any) -> "SpindleConfig":
        """Return a copy with whole sections replaced (``cfg.replace(disk=...)``)."""
        return dataclasses.replace(self, **sections)

    def with_frf_settings(self, **values: Any) -> "SpindleConfig":
        """Return a copy with FRF settings replaced: the keys of :data:`FRF_SETTINGS` (SI values).

        Used where the analysis is configured apart from the config file (the analyzer's parameters,
        ``analyze`` options); a bad value raises the section's one-line ConfigError.
        """
        by_section: dict[str, dict[str, Any]] = {}
        for key, value in values.items():
            if key not in FRF_SETTINGS:
                raise ConfigError(f"{key}: not an FRF setting; allowed: " + ", ".join(FRF_SETTINGS))
            by_section.setdefault(FRF_SETTINGS[key], {})[key] = value
        return dataclasses.replace(self, **{name: dataclasses.replace(getattr(self, name), **kw)
                                            for name, kw in by_section.items()})


#: Every setting of the FRF estimation, by the config section that holds it.
FRF_SETTINGS = {"record_length_s": "sweep", "pre_trigger_s": "sweep", "impacts_per_step": "sweep",
                "estimator": "frf", "hv_noise_ratio": "frf", "window": "frf", "exponential_end_value": "frf",
                "force_window_s": "frf", "modal_fit": "frf", "visible_mode_threshold": "frf"}


_SECTION_CLASSES = {
    "disk": DiskConfig, "stack": StackConfig, "hub": HubConfig, "stator": StatorConfig,
    "bearings": BearingConfig, "waviness": WavinessConfig, "hammer": HammerConfig,
    "vibrometer": VibrometerConfig, "sweep": SweepConfig, "frf": FrfConfig,
}


def _section_from_yaml(name: str, values: Any) -> Any:
    cls = _SECTION_CLASSES[name]
    if values is None:
        values = {}
    if not isinstance(values, Mapping):
        raise ConfigError(f"{name}={values!r}: must be a mapping of keys to values")
    by_key = {_yaml_key(f): f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        f = by_key.get(key)
        if f is None:
            raise ConfigError(f"{name}.{_shown(key)}: unknown key; allowed: " + ", ".join(sorted(by_key)))
        if isinstance(f.default, tuple):
            if isinstance(value, str):
                value = [value]
            if not isinstance(value, (list, tuple)):
                raise ConfigError(f"{name}.{key}={value!r}: must be a list")
            kwargs[f.name] = tuple(value)
            continue
        scale = f.metadata.get("scale", 1.0)
        if scale != 1.0 and _finite_real(value):
            value = value * scale
        if isinstance(f.default, int) and not isinstance(f.default, bool) and isinstance(value, float) \
                and value.is_integer():
            value = int(value)
        kwargs[f.name] = value
    return cls(**kwargs)


def config_from_dict(data: Mapping[str, Any]) -> SpindleConfig:
    """Build a :class:`SpindleConfig` from YAML-shaped data (units in the key names); reject unknown keys."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"config={type(data).__name__}: the top level must be a mapping of sections")
    data = _apply_variant(copy.deepcopy(dict(data)))
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key == "name":
            if not isinstance(value, str):
                raise ConfigError(f"name={value!r}: must be a text (quote it in YAML: name: \"...\")")
            kwargs["name"] = value
        elif key == "seed":
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ConfigError(f"seed={value!r}: must be a whole number >= 0")
            kwargs["seed"] = value
        elif key in _SECTION_CLASSES:
            kwargs[key] = _section_from_yaml(key, value)
        else:
            raise ConfigError(f"{_shown(key)}: unknown section; allowed: "
                              + ", ".join(["name", "seed", "variant", "variants", *_SECTION_CLASSES]))
    return SpindleConfig(**kwargs)


def config_to_dict(config: SpindleConfig) -> dict[str, Any]:
    """Return the YAML-shaped form of ``config`` (the inverse of :func:`config_from_dict`)."""
    out: dict[str, Any] = {"name": config.name, "seed": config.seed}
    for name in _SECTION_CLASSES:
        section = getattr(config, name)
        values = {}
        for f in dataclasses.fields(section):
            v = getattr(section, f.name)
            scale = f.metadata.get("scale", 1.0)
            if isinstance(v, tuple):
                v = list(v)
            elif scale != 1.0 and v is not None:
                v = v / scale
            values[_yaml_key(f)] = v
        out[name] = values
    return out


def real_valued_keys(config: SpindleConfig) -> dict[str, float | None]:
    """``{"SECTION.KEY": value}`` of every real-valued field of ``config``, in YAML units (the keys of ``--set``).

    Whole numbers, flags, choices and lists are left out; a field that may be ``None`` (e.g.
    ``hammer.radius_m``) is in, with its value ``None`` when unset.
    """
    out: dict[str, float | None] = {}
    for name in _SECTION_CLASSES:
        section = getattr(config, name)
        for f in dataclasses.fields(section):
            if f.metadata.get("choices") or not isinstance(f.default, (float, type(None))) or not f.metadata:
                continue
            value = getattr(section, f.name)
            out[f"{name}.{_yaml_key(f)}"] = None if value is None else float(value) / f.metadata.get("scale", 1.0)
    return out


def field_bounds(key: str) -> tuple[float, float, bool, bool]:
    """Allowed range of the numeric config field ``SECTION.KEY`` in its YAML unit (as ``--set`` takes it).

    Returns ``(low, high, low_inclusive, high_inclusive)``, ``-inf``/``inf`` where a side is open.
    Only the field's own range; cross-field relations are checked when a config is built.

    Raises
    ------
    ConfigError
        ``key`` is not ``SECTION.FIELD`` or names no numeric field.
    """
    section, _, name = key.partition(".")
    cls = _SECTION_CLASSES.get(section)
    if cls is None or not name:
        raise ConfigError(f"{key}: must be SECTION.FIELD with SECTION one of " + ", ".join(_SECTION_CLASSES))
    by_key = {_yaml_key(f): f for f in dataclasses.fields(cls)}
    f = by_key.get(name)
    if f is None:
        raise ConfigError(f"{_shown(key)}: unknown key; allowed: " + ", ".join(sorted(by_key)))
    if f.metadata.get("choices") or isinstance(f.default, (bool, tuple)) or not f.metadata:
        raise ConfigError(f"{key}: not a numeric field")
    m, scale = f.metadata, f.metadata.get("scale", 1.0)
    low, low_inc = (m["gt"] / scale, False) if m["gt"] is not None else (
        (m["ge"] / scale, True) if m["ge"] is not None else (-math.inf, False))
    high, high_inc = (m["lt"] / scale, False) if m["lt"] is not None else (
        (m["le"] / scale, True) if m["le"] is not None else (math.inf, False))
    return low, high, low_inc, high_inc


MAX_SPEEDS = 100000   # speeds of a START:STOP:STEP range: beyond this a run takes minutes


def parse_rpm(text: str, where: str = "--rpm") -> float:
    """A speed [rev/min] >= 0 from text (CLI option or study file), one-line ConfigError otherwise."""
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{where}={text!r}: must be a number of rev/min >= 0") from None
    if not math.isfinite(value) or value < 0:
        raise ConfigError(f"{where}={text!r}: must be a number of rev/min >= 0")
    return value


def parse_rpm_range(text: str, where: str = "--rpm") -> "np.ndarray":
    """Speeds ``START:STOP:STEP`` [rev/min], stop included when on the grid; one-line ConfigError otherwise."""
    import numpy as np

    parts = text.split(":")
    if len(parts) != 3:
        raise ConfigError(f"{where}={text!r}: must be START:STOP:STEP in rev/min, e.g. 0:11700:100")
    start, stop, step = (parse_rpm(p, where) for p in parts)
    if step <= 0 or stop < start:
        raise ConfigError(f"{where}={text!r}: must have STEP > 0 and STOP >= START")
    n_steps = (stop - start) / step   # inf when STOP/STEP overflows a float
    if not n_steps < MAX_SPEEDS:
        shown = f"{n_steps + 1:.3g}" if math.isfinite(n_steps) else "too many"
        raise ConfigError(f"{where}={text!r}: gives {shown} speeds; at most {MAX_SPEEDS} are allowed")
    n = int(math.floor(n_steps + 1e-9)) + 1
    return start + step * np.arange(n)


def _parse_override(text: str) -> tuple[list[str], Any]:
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: must be KEY=VALUE, e.g. bearings.radial_stiffness_n_m=2e7")
    key, raw = text.split("=", 1)
    path = key.strip().split(".")
    try:
        value = parse_yaml(raw)
    except yaml.YAMLError:
        value = raw
    return path, value


def _set_key(data: dict[str, Any], path: list[str], value: Any, where: str) -> None:
    """Set ``SECTION.FIELD`` (or ``name``, ``seed``, ``variant``) of YAML-shaped data; ``where`` names the source."""
    if len(path) == 1 and path[0] in ("name", "seed", "variant"):
        data[path[0]] = value
        return
    if len(path) != 2 or path[0] not in _SECTION_CLASSES:
        raise ConfigError(f"{where}: KEY must be SECTION.FIELD with SECTION one of " + ", ".join(_SECTION_CLASSES))
    section = data.get(path[0])
    if section is None:
        section = data[path[0]] = {}
    if not isinstance(section, dict):
        raise ConfigError(f"{path[0]}={section!r}: must be a mapping of keys to values ({where} sets a key in it)")
    section[path[1]] = value


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Apply ``KEY=VALUE`` overrides (``stack.n_disks=3``) to YAML-shaped data, in place, and return it."""
    for text in overrides:
        path, value = _parse_override(text)
        _set_key(data, path, value, f"--set {text!r}")
    return data


def _apply_variant(data: dict[str, Any]) -> dict[str, Any]:
    """Remove ``variants`` and ``variant`` from YAML-shaped data and apply the chosen variant, in place.

    ``variants`` maps a variant name to ``{SECTION.FIELD: VALUE}`` entries; ``variant`` (in the file or
    ``--set variant=NAME``) chooses one, whose entries then override the file's values.
    """
    variants = data.pop("variants", None) or {}
    name = data.pop("variant", None)
    if not isinstance(variants, Mapping) or not all(isinstance(v, Mapping) for v in variants.values()):
        raise ConfigError(f"variants={variants!r}: must map variant names to mappings of SECTION.FIELD: VALUE")
    if name is None or name == "":
        return data
    if not isinstance(name, str) or name not in variants:
        allowed = ", ".join(repr(str(k)) for k in variants) if variants else "none (this config defines no variants)"
        raise ConfigError(f"variant={name!r}: must be one of {allowed}")
    for key, value in variants[name].items():
        _set_key(data, str(key).split("."), value, f"variants.{name}.{key}")
    return data


def read_yaml_file(path: str | Path, what: str) -> Any:
    """Parse a YAML file (YAML 1.2 floats); ConfigError naming ``what`` and the path if it cannot be read."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{what} {str(p)!r}: not found") from None
    except OSError as exc:
        raise ConfigError(f"{what} {str(p)!r}: cannot be read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what} {str(p)!r}: not a text file (byte {exc.start} is not UTF-8); "
                          f"must be a YAML file") from None
    try:
        return parse_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{what} {str(p)!r}: not valid YAML{where}") from None


def load_config(path: str | Path | None = None, overrides: list[str] | None = None) -> SpindleConfig:
    """Load a YAML config file (or the defaults when ``path`` is None) and apply ``--set`` overrides."""
    return config_from_dict(load_config_data(path, overrides))


def load_config_data(path: str | Path | None = None, overrides: list[str] | None = None) -> dict[str, Any]:
    """The YAML-shaped data of a config file (``{}`` for None) with ``--set`` overrides applied, unchecked."""
    data: dict[str, Any] = {}
    if path is not None:
        loaded = read_yaml_file(path, "config file")
        if loaded is None:
            raise ConfigError(f"config file {str(path)!r}: is empty; must be a YAML mapping of sections "
                              f"(e.g. 'name: my_spindle'; every field left out takes its default)")
        if not isinstance(loaded, dict):
            raise ConfigError(f"config file {str(path)!r}: the top level must be a mapping of sections")
        data = loaded
    overrides = list(overrides or [])
    chosen = [text for text in overrides if _parse_override(text)[0] == ["variant"]]
    apply_overrides(data, chosen)      # the variant first, then every other --set over it
    _apply_variant(data)
    return apply_overrides(data, [text for text in overrides if text not in chosen])
