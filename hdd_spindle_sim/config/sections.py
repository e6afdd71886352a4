"""The sections of a spindle rig's config (Yang & Chen 2002, Table 1), and the whole config.

Every value of Yang & Chen (2002), Table 1, is a default here, cited on its field. What the paper
leaves open (disk pitch, stack position, disk damping, waviness amplitude Q, ...) is a named field
whose docstring says so. Fields are SI; the YAML names of the few fields that users think of in
other units carry the unit (``contact_angle_deg``, ``start_speed_rpm``, ``sample_rate_hz``) and are
converted through their field's scale (:mod:`hdd_spindle_sim.config.fields`).

:class:`SpindleConfig` is the registry of the sections: its fields name them, in the order the
YAML form lists them (:data:`SECTION_CLASSES`).

Reference: J.P. Yang, S.X. Chen, Vibration predictions and verifications of disk drive spindle system
with ball bearings, Computers & Structures 80 (2002) 1409-1418.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from .. import units
from ..errors import ConfigError
from .fields import _DEG, _RPM, _Checked, _numbers, _param, _subsection, check_nesting
from .fluid_bearing import BEARING_TYPES, BALL_ONLY_KEYS, FluidBearingConfig
from .frf_settings import check_record, setting_field
from .runout import DiskRunoutConfig, HubRunoutConfig, ProbeConfig, UnbalanceConfig, check_probe_on_hub
from .disk_flutter import DiskFlutterConfig, check_disk_flutter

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
    """The bearings between hub and shaft: two identical ball bearings (Table 1; the outer race turns
    with the hub) or, with ``type: fdb``, two fluid-dynamic journals and a thrust bearing whose
    coefficients depend on speed (``fdb``, :mod:`.fluid_bearing`). Either way the journals sit at
    ``z = -/+ span_m / 2``; the ball keys are unused under ``fdb`` (and ``fdb`` under ``ball``).
    """

    SECTION = "bearings"
    type: str = _param("ball", choices=BEARING_TYPES)      # ball: the paper's; fdb: fluid-dynamic journals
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
    fdb: FluidBearingConfig = _subsection(FluidBearingConfig)   # type: fdb only

    def _check_relations(self) -> None:
        if self.ball_diameter_m >= self.pitch_diameter_m:
            raise ConfigError(f"bearings.ball_diameter_m={self.ball_diameter_m:g}: must be < "
                              f"bearings.pitch_diameter_m={self.pitch_diameter_m:g}")
        if self.type == "fdb":
            self.fdb.check_complete()

    @property
    def min_log_decrement(self) -> float:
        """The safe window's stability margin: ``fdb.min_log_decrement`` with fluid-dynamic bearings, 0 (only
        growing modes are unsafe, and ball bearings never make one grow) with ball bearings."""
        return self.fdb.min_log_decrement if self.type == "fdb" else 0.0

    def unused_keys(self) -> tuple[str, ...]:
        """The keys of this section that the chosen bearing ``type`` does not use (``--set`` of one warns)."""
        return BALL_ONLY_KEYS if self.type == "fdb" else ("fdb",)


WAVINESS_LINES = ("outer_backward", "outer_forward", "ball_backward", "ball_forward", "inner")
WAVINESS_PHASES = ("zero", "random")


@dataclass(frozen=True)
class WavinessAmplitudesConfig(_Checked):
    """Waviness amplitudes ``Q`` [m] per line, one per harmonic ``k = 1..waviness.n_harmonics``
    (eq. 29-30). An empty list (the default) gives that line ``waviness.amplitude_m`` at every harmonic."""

    SECTION = "waviness.amplitudes_m"
    outer_backward: tuple[float, ...] = _numbers(ge=0.0, le=1e-4)
    outer_forward: tuple[float, ...] = _numbers(ge=0.0, le=1e-4)
    ball_backward: tuple[float, ...] = _numbers(ge=0.0, le=1e-4)
    ball_forward: tuple[float, ...] = _numbers(ge=0.0, le=1e-4)
    inner: tuple[float, ...] = _numbers(ge=0.0, le=1e-4)


@dataclass(frozen=True)
class WavinessConfig(_Checked):
    """Ball-bearing waviness excitation, eq. 29-30 (F_b = m r_o''). The paper gives no value of Q,
    nor of m, nor says which bearing is wavy: all three are parameters here. ``amplitudes_m`` sets
    ``Q`` per line and harmonic; ``phases: random`` starts each line at a phase drawn uniformly in
    ``[0, 2 pi)`` from ``seed`` (``zero``: every line starts at phase 0)."""

    SECTION = "waviness"
    enabled: bool = _param(False)
    amplitude_m: float = _param(5.0e-8, ge=0.0, le=1e-4)     # not in the paper: waviness amplitude Q
    amplitudes_m: WavinessAmplitudesConfig = _subsection(WavinessAmplitudesConfig)  # Q per line and harmonic
    phases: str = _param("zero", choices=WAVINESS_PHASES)   # not in the paper: the lines' start phases
    seed: int = _param(0, ge=0, le=2**32 - 1)                # the random start phases' seed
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
        for name in WAVINESS_LINES:
            given = getattr(self.amplitudes_m, name)
            if not given:
                continue
            where = f"waviness.amplitudes_m.{name}={list(given)!r}"
            if name not in self.lines:
                raise ConfigError(f"{where}: the line is not in waviness.lines ({', '.join(self.lines)})")
            if len(given) != self.n_harmonics:
                raise ConfigError(f"{where}: must have waviness.n_harmonics={self.n_harmonics} amplitudes "
                                  f"(one per harmonic), not {len(given)}")

    def line_amplitude_m(self, name: str, harmonic: int) -> float:
        """``Q`` [m] of the line ``name`` (one of :data:`WAVINESS_LINES`) at its ``harmonic`` (1-based)."""
        given = getattr(self.amplitudes_m, name)
        return given[harmonic - 1] if given else self.amplitude_m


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


SWEEP_MODES = ("impact", "runout")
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
    # the FRF settings the sweep fires its hits by (defined in frf_settings.FrfSettings)
    impacts_per_step: int = setting_field("impacts_per_step")
    record_length_s: float = setting_field("record_length_s")   # paper Sec. 6.1: 0 to 0.1 s per FRF
    pre_trigger_s: float = setting_field("pre_trigger_s")
    # the spindle already runs at start_speed_rpm when the run begins (spun up before the test, as a
    # drive is before its measurement); false: at rest, and the first step simulates the spin-up
    start_at_speed: bool = _param(False)
    # impact: hammer hits and FRFs per step; runout: no hammer, whole revolutions recorded against the
    # index and resampled to samples_per_revolution (docs/runout.md)
    mode: str = _param("impact", choices=SWEEP_MODES)
    runout_revolutions: int = _param(32, ge=2, le=100000)
    samples_per_revolution: int = _param(256, ge=8, le=1 << 16)

    def _check_relations(self) -> None:
        if self.stop_speed_rad_s < self.start_speed_rad_s:
            raise ConfigError(f"sweep.stop_speed_rpm={units.rad_s_to_rpm(self.stop_speed_rad_s):g}: must be >= "
                              f"sweep.start_speed_rpm={units.rad_s_to_rpm(self.start_speed_rad_s):g}")
        if self.stop_speed_rad_s > self.max_speed_rad_s:
            raise ConfigError(f"sweep.stop_speed_rpm={units.rad_s_to_rpm(self.stop_speed_rad_s):g}: must be <= "
                              f"sweep.max_speed_rpm={units.rad_s_to_rpm(self.max_speed_rad_s):g}")
        check_record(self.pre_trigger_s, self.record_length_s)

    @property
    def hit_period_s(self) -> float:
        """Sim time between the impacts of a step sent as one series: a record, its pre-trigger and
        ``HIT_MARGIN_S``, so that no record holds the next impact."""
        return self.record_length_s + self.pre_trigger_s + HIT_MARGIN_S

    def speeds_rad_s(self) -> "list[float]":
        """The speed steps start, start + step, ..., stop (stop included when it lands on the grid)."""
        n = int(math.floor((self.stop_speed_rad_s - self.start_speed_rad_s) / self.step_speed_rad_s + 1e-9))
        return [self.start_speed_rad_s + i * self.step_speed_rad_s for i in range(n + 1)]


@dataclass(frozen=True)
class FrfConfig(_Checked):
    """How each sweep step's FRF is estimated from its impact records, and the per-step modal fit.

    The record length, the pre-trigger and the number of hits averaged per step are in ``sweep``
    (``record_length_s``, ``pre_trigger_s``, ``impacts_per_step``): the sweep fires its hits by them
    and the analysis cuts its records by them. All of them together are one value,
    :class:`~hdd_spindle_sim.config.frf_settings.FrfSettings` (``FrfSettings.of_config``). The paper's
    as-measured setting (Sec. 6.1: one hit, 0.1 s) is the config variant ``as_measured`` of the
    example configs (``--set variant=as_measured``).
    """

    SECTION = "frf"
    # every field an FRF setting, defined (range, choices, unit, meaning) in frf_settings.FrfSettings
    estimator: str = setting_field("estimator")
    hv_noise_ratio: float = setting_field("hv_noise_ratio")
    window: str = setting_field("window")
    exponential_end_value: float = setting_field("exponential_end_value")
    force_window_s: float | None = setting_field("force_window_s")   # None: automatic
    modal_fit: bool = setting_field("modal_fit")
    visible_mode_threshold: float = setting_field("visible_mode_threshold")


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
    unbalance: UnbalanceConfig = field(default_factory=UnbalanceConfig)
    disk_runout: DiskRunoutConfig = field(default_factory=DiskRunoutConfig)
    hub_runout: HubRunoutConfig = field(default_factory=HubRunoutConfig)
    probe: ProbeConfig = field(default_factory=ProbeConfig)
    disk_flutter: DiskFlutterConfig = field(default_factory=DiskFlutterConfig)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.bearings.type == "fdb" and self.waviness.enabled:
            raise ConfigError("waviness.enabled=true: waviness is a ball-bearing defect; must be false with "
                              "bearings.type=fdb")
        check_probe_on_hub(self)
        check_disk_flutter(self)

    def replace(self, **sections: Any) -> "SpindleConfig":
        """Return a copy with whole sections replaced (``cfg.replace(disk=...)``)."""
        return dataclasses.replace(self, **sections)


def section_classes(config_class: type) -> dict[str, type]:
    """Return ``{section name: section class}`` of a whole-config dataclass, in its field order.

    Every field but ``name`` and ``seed`` is a section; its class's ``SECTION`` must be the field's
    name (the YAML key the section's error lines name), else TypeError.
    """
    out = {}
    for f in dataclasses.fields(config_class):
        if f.name in ("name", "seed"):
            continue
        cls = f.default_factory
        if cls.SECTION != f.name:
            raise TypeError(f"{config_class.__name__}.{f.name}: its class {cls.__name__} has SECTION={cls.SECTION!r}")
        check_nesting(cls)
        out[f.name] = cls
    return out


#: The config sections by YAML name, in the order of :class:`SpindleConfig`'s fields.
SECTION_CLASSES = section_classes(SpindleConfig)
