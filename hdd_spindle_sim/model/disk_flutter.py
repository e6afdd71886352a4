"""Disk flutter: a band-limited stationary Gaussian pressure on each disk, an NRRO source (docs/runout.md).

**The force.** Each loaded disk ``d`` carries a resultant axial force ``F_d(t)`` with the one-sided PSD
``S`` [N^2/Hz] (``disk_flutter.psd_n2_per_hz``) from ``f_low`` to ``f_high`` and none outside. It is
synthesised as a random-phase multisine on the grid ``f_l = l df`` of a period of ``N`` samples
(``df = fs / N``, :func:`period_samples`: at least :data:`MIN_PERIOD_S`)::

    F_d[k] = sum_{l in L_d} a cos(2 pi l k / N + theta_dl),   a = sqrt(2 S (f_high - f_low) / n_d)

The grid lines with ``f_low <= f_l <= f_high`` (not 0, not Nyquist) are dealt out in turn to the
``D`` loaded disks: ``L_d`` holds every ``D``-th line, ``n_d`` of them, so the disks share no line
(their forces are orthogonal over a period, not only uncorrelated on average) and each has lines
``D df`` apart (``D/16`` Hz at 16384 Hz), far finer than any resonance. Each line carries
``a^2 / 2 = S (f_high - f_low) / n_d ~ S D df``, so the PSD seen at any resolution coarser than
``D df`` is ``S`` in the band, to within one line in ``n_d``, and ``var F_d = S (f_high - f_low)``
exactly (Parseval over a period). The phases ``theta_dl`` are uniform in ``[0, 2 pi)``, drawn by
``numpy.random.default_rng([seed, d])``: a seed repeats its samples. With many lines the sum is
Gaussian (central limit theorem: thousands of independent terms of equal size). The samples are a function of the absolute
sample index ``k`` only (one period computed by an inverse FFT, read at ``k mod N``), so a rig gets
the same samples whatever its block size. The force is fixed to the ground-frame clock, not to the
rotor angle, so it is not synchronous with the rotation; only lines that happen to fall on a
harmonic of the spin (one in ``f_spin / df``) repeat every revolution.

**The load shape.** The pressure is uniform over an annular sector fixed in the ground frame:
radii ``r_i`` (``disk_flutter.inner_radius_m``, default the clamp radius) to the rim ``R_o``, width
``Delta`` (``sector_deg``) about the ground angle ``theta_c`` (``angle_deg``). By virtual work its
generalised force per unit resultant force is ``b = (1/A) int_sector c(r, theta)^T r dr dtheta``
with ``c`` the axial point row (:meth:`~hdd_spindle_sim.model.spindle.SpindleModel.point_vector`,
which includes the hub's rigid motion) and ``A = Delta (R_o^2 - r_i^2) / 2``
(:func:`flutter_directions`). The whole face (360 deg) drives only the axisymmetric ``n = 0`` modes
and the hub's axial motion; a sector also drives every nodal-diameter pair and, through its
off-centre resultant, the hub's rocking (so the radial probe sees it too). Positive ``F`` acts
along ``+z`` (up).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..config import SpindleConfig

FloatArray = npt.NDArray[np.float64]

#: The multisine's period is at least this long [s] (a power of two samples): longer than any record
#: the rig cuts, so a record never sees the force repeat.
MIN_PERIOD_S = 16.0
_GAUSS_R = 3          # Gauss points per radial element: exact for the Hermite cubic times r (degree 4)


def period_samples(sample_rate_hz: float) -> int:
    """``N``: the multisine's period in samples, the smallest power of two of at least :data:`MIN_PERIOD_S`."""
    return 1 << max(1, math.ceil(math.log2(MIN_PERIOD_S * sample_rate_hz)))


def band_lines(sample_rate_hz: float, f_low_hz: float, f_high_hz: float) -> npt.NDArray[np.int64]:
    """The grid lines ``l`` (``f_l = l fs / N``) in ``[f_low, f_high]``, without DC and Nyquist."""
    n = period_samples(sample_rate_hz)
    df = sample_rate_hz / n
    lo = max(1, math.ceil(f_low_hz / df - 1e-9))
    hi = min(n // 2 - 1, math.floor(f_high_hz / df + 1e-9))
    return np.arange(lo, hi + 1, dtype=np.int64)


def disk_generator(seed: int, disk_index: int) -> np.random.Generator:
    """The generator of disk ``disk_index``'s phases: independent per disk, repeatable per seed."""
    return np.random.default_rng([int(seed), int(disk_index)])


class FlutterForce:
    """The flutter forces ``(n, n_loaded)`` [N] of the loaded disks at absolute sample indices (module docstring).

    Parameters
    ----------
    psd_n2_per_hz, f_low_hz, f_high_hz : float
        One-sided PSD of each disk's resultant force and its band.
    sample_rate_hz : float
    seed : int
    disk_indices : sequence of int
        The loaded disks (each its own phases, from ``[seed, disk index]``).
    """

    def __init__(self, psd_n2_per_hz: float, f_low_hz: float, f_high_hz: float, sample_rate_hz: float,
                 seed: int, disk_indices) -> None:
        self.n_period = period_samples(sample_rate_hz)
        self.disk_indices = tuple(int(d) for d in disk_indices)
        lines = band_lines(sample_rate_hz, f_low_hz, f_high_hz)
        if len(lines) == 0:
            raise ValueError(f"no line of the {sample_rate_hz / self.n_period:g} Hz grid in "
                             f"[{f_low_hz:g}, {f_high_hz:g}] Hz")
        self.line_spacing_hz = sample_rate_hz / self.n_period
        n_disks = len(self.disk_indices)
        if len(lines) < n_disks:
            raise ValueError(f"{len(lines)} lines in [{f_low_hz:g}, {f_high_hz:g}] Hz: fewer than the {n_disks} disks")
        #: each disk's lines (every n_disks-th, module docstring) and its amplitude per line [N]
        self.disk_lines = [lines[j::n_disks] for j in range(n_disks)]
        self.amplitudes_n = [math.sqrt(2.0 * psd_n2_per_hz * (f_high_hz - f_low_hz) / len(own))
                             for own in self.disk_lines]
        spectrum = np.zeros((n_disks, self.n_period // 2 + 1), dtype=complex)
        for j, d in enumerate(self.disk_indices):
            theta = disk_generator(seed, d).uniform(0.0, 2.0 * math.pi, len(self.disk_lines[j]))
            spectrum[j, self.disk_lines[j]] = (self.n_period / 2.0) * self.amplitudes_n[j] * np.exp(1j * theta)
        self._table = np.ascontiguousarray(np.fft.irfft(spectrum, n=self.n_period, axis=1).T)   # (N, n_loaded)

    @classmethod
    def from_config(cls, config: SpindleConfig) -> "FlutterForce":
        fl = config.disk_flutter
        return cls(fl.psd_n2_per_hz, fl.f_low_hz, fl.f_high_hz, config.vibrometer.sample_rate_hz, fl.seed,
                   fl.disk_indices(config.stack.n_disks))

    def samples(self, index: npt.ArrayLike) -> FloatArray:
        """The forces ``(n, n_loaded)`` [N] at absolute sample indices ``index`` (any integers)."""
        return self._table[np.mod(np.asarray(index, dtype=np.int64), self.n_period)]


def sector_area_m2(config: SpindleConfig) -> float:
    """``A = Delta (R_o^2 - r_i^2) / 2`` of the loaded sector [m^2]."""
    fl, d = config.disk_flutter, config.disk
    r_in = fl.inner_radius_m or d.inner_radius_m
    return math.radians(fl.sector_deg) * (d.outer_radius_m**2 - r_in**2) / 2.0


def _radial_rule(nodes_m: FloatArray, r_in: float) -> tuple[FloatArray, FloatArray]:
    """Gauss points and weights of ``int_{r_in}^{R_o} g(r) r dr`` on the elements (split at ``r_in``)."""
    edges = np.unique(np.concatenate([[r_in], nodes_m[nodes_m > r_in]]))
    x, w = np.polynomial.legendre.leggauss(_GAUSS_R)
    mid, half = (edges[1:] + edges[:-1]) / 2.0, (edges[1:] - edges[:-1]) / 2.0
    r = (mid[:, None] + half[:, None] * x[None, :]).ravel()
    return r, (half[:, None] * w[None, :]).ravel() * r


def _angle_rule(sector_rad: float, centre_rad: float, n_max: int) -> tuple[FloatArray, FloatArray]:
    """Points and weights of ``int g(theta) dtheta`` over the sector, exact for a trigonometric
    polynomial ``g`` of degree ``n_max``: ``g`` is its Dirichlet interpolant on ``m = 2 n_max + 1``
    uniform points ``phi_j``, ``g(theta) = sum_j g(phi_j) D(theta - phi_j)`` with
    ``D(x) = (1 + 2 sum_{k=1..n_max} cos(k x)) / m``, whose integral over the sector is closed form."""
    m = 2 * n_max + 1
    phi = centre_rad + 2.0 * math.pi * np.arange(m) / m
    lo, hi = centre_rad - sector_rad / 2.0, centre_rad + sector_rad / 2.0
    k = np.arange(1, n_max + 1)[:, None]
    weights = (sector_rad + np.sum(2.0 / k * (np.sin(k * (hi - phi)) - np.sin(k * (lo - phi))), axis=0)) / m
    return phi, weights


def flutter_directions(model) -> FloatArray:
    """Generalised force directions ``(n_dof, n_loaded)`` of a unit resultant force on each loaded disk,
    spread as a uniform pressure over the sector (module docstring)."""
    cfg = model.config
    fl = cfg.disk_flutter
    r, w_r = _radial_rule(np.asarray(model.disk.nodes_m, dtype=float), fl.inner_radius_m or cfg.disk.inner_radius_m)
    n_max = max(block.n for block in model.disk.harmonics)
    theta, w_t = _angle_rule(math.radians(fl.sector_deg), fl.angle_rad, n_max)
    area = sector_area_m2(cfg)
    out = np.zeros((model.n_dof, len(fl.disk_indices(cfg.stack.n_disks))))
    for j, d in enumerate(fl.disk_indices(cfg.stack.n_disks)):
        for ri, wr in zip(r, w_r):
            for ti, wt in zip(theta, w_t):
                out[:, j] += (wr * wt / area) * model.point_vector(d, float(ri), float(ti))[0]
    return out


def flutter_psd_n2_per_hz(config: SpindleConfig, frequency_hz: npt.ArrayLike) -> FloatArray:
    """The one-sided PSD [N^2/Hz] of each loaded disk's force at ``frequency_hz``: ``S`` in the band, else 0."""
    fl = config.disk_flutter
    f = np.asarray(frequency_hz, dtype=float)
    return np.where((f >= fl.f_low_hz) & (f <= fl.f_high_hz), fl.psd_n2_per_hz, 0.0)
