"""The ``disk_flutter`` section: airflow-driven disk flutter, a band-limited random pressure on each disk.

The load on each loaded disk is a uniform pressure ``p(t)`` over an annular sector fixed in the
ground frame (the air does not turn with the disk as a rigid body; a shroud opening or the arm's
wake sits still): radii ``inner_radius_m`` (default: the clamp radius) to the rim, ``sector_deg``
wide (360: the whole face), centred at the ground angle ``angle_deg``. ``psd_n2_per_hz`` is the
one-sided PSD ``S_F`` [N^2/Hz] of the resultant transverse force ``F = p A`` on each disk (``A`` the
sector's area; the pressure's PSD is ``S_F / A^2`` [Pa^2/Hz]), flat from ``f_low_hz`` to
``f_high_hz`` and zero outside, so ``var F = S_F (f_high - f_low)``. Each disk's force is an
independent seeded Gaussian process (``seed``), not synchronous with the rotation: NRRO.
``disks`` lists the loaded disks (``0`` = lowest; empty: all). Off while ``psd_n2_per_hz`` is 0,
the default (docs/runout.md, "Disk flutter").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from .fields import _DEG, _Checked, _numbers, _param

MAX_FLUTTER_DISKS = 64
MIN_BAND_HZ = 10.0    # a band holds at least 160 lines of the force's grid (model/disk_flutter.py)


@dataclass(frozen=True)
class DiskFlutterConfig(_Checked):
    """Band-limited random axial pressure on each disk (module docstring); off while the PSD is 0."""

    SECTION = "disk_flutter"
    psd_n2_per_hz: float = _param(0.0, ge=0.0, le=1.0)      # one-sided PSD of each disk's resultant force
    f_low_hz: float = _param(200.0, ge=0.0, le=1e6)
    f_high_hz: float = _param(4000.0, gt=0.0, le=1e6)
    seed: int = _param(0, ge=0, le=2**32 - 1)
    disks: tuple[float, ...] = _numbers(ge=0, le=MAX_FLUTTER_DISKS - 1)   # empty: every disk
    sector_deg: float = _param(360.0, gt=0.0, le=360.0)
    angle_rad: float = _param(0.0, ge=-2 * math.pi, le=2 * math.pi, yaml_key="angle_deg", scale=_DEG)
    inner_radius_m: float | None = _param(None, gt=0.0)     # None: the disk's inner (clamp) radius

    def _check_relations(self) -> None:
        if self.f_low_hz >= self.f_high_hz - MIN_BAND_HZ:
            raise ConfigError(f"disk_flutter.f_low_hz={self.f_low_hz:g}: must be < disk_flutter.f_high_hz="
                              f"{self.f_high_hz:g} by at least {MIN_BAND_HZ:g} Hz")
        for item in self.disks:
            if not float(item).is_integer():
                raise ConfigError(f"disk_flutter.disks={list(self.disks)!r}: must be whole disk indices")
        if len(set(self.disks)) != len(self.disks):
            raise ConfigError(f"disk_flutter.disks={[int(d) for d in self.disks]!r}: must not repeat a disk")

    @property
    def enabled(self) -> bool:
        return self.psd_n2_per_hz > 0.0

    def disk_indices(self, n_disks: int) -> tuple[int, ...]:
        """The loaded disks' indices (``0`` = lowest), all ``n_disks`` when ``disks`` is empty."""
        return tuple(int(d) for d in self.disks) if self.disks else tuple(range(n_disks))


def check_disk_flutter(config: Any) -> None:
    """Raise ConfigError unless an enabled ``disk_flutter`` fits the rig: its band below the LDV's
    Nyquist frequency, its disks on the stack, its inner radius on the disk."""
    fl = config.disk_flutter
    if not fl.enabled:
        return
    nyquist = config.vibrometer.sample_rate_hz / 2.0
    if fl.f_high_hz > nyquist:
        raise ConfigError(f"disk_flutter.f_high_hz={fl.f_high_hz:g}: must be <= {nyquist:g} (the Nyquist frequency "
                          f"of vibrometer.sample_rate_hz={config.vibrometer.sample_rate_hz:g})")
    n = config.stack.n_disks
    for d in fl.disk_indices(n):
        if d >= n:
            raise ConfigError(f"disk_flutter.disks={[int(x) for x in fl.disks]!r}: disk {d} is not on the stack; "
                              f"must be disk indices 0 to {n - 1} (0 = lowest)")
    ri, ro = config.disk.inner_radius_m, config.disk.outer_radius_m
    if fl.inner_radius_m is not None and not ri <= fl.inner_radius_m < ro:
        raise ConfigError(f"disk_flutter.inner_radius_m={fl.inner_radius_m:g}: must be >= {ri:g} and < {ro:g} "
                          f"(on the disk, from its clamp to its rim)")
