"""The virtual spin-up rig without ROS: motor speed ramp, impact hammer, bearing waviness and a laser
Doppler vibrometer on the spindle model, advanced block by block.

The spindle state is advanced by :class:`~hdd_spindle_sim.solve.time_response.ExactStepper` with four
inputs: the hammer's axial force at its ground-fixed point, and the wavy bearing's ``F_x, F_y, F_z``
(eq. 29-31). While a hammer pulse is in contact the state is stepped on a grid ``HAMMER_SUBSTEPS``
times finer than the sample rate with the exact half-sine, so the spindle feels the continuous pulse;
the force channel reports it as an anti-aliased gauge would (:mod:`.hammer`). An impact commanded now
makes contact ``LEAD_SAMPLES`` samples later (the analyzer's pre-trigger sees the filter's ringing). The motor ramps the speed at a constant rate towards the commanded target; the speed is
held constant over sub-blocks of ``speed_update_samples`` samples (quantised to ``speed_quantum_rad_s``
so the discretisations are reused), and the waviness phases are integrated sample by sample so the
lines sweep continuously with the speed. The waviness force is held linearly between samples, which
scales a line at frequency f by about 1 - (pi f / fs)^2 / 3 (0.4 % at 650 Hz and 16 kHz): immaterial
for an excitation whose amplitude Q the paper leaves open. At a constant speed and away from a hammer
contact that held waviness input is a sum of sinusoids, and the stepper solves it in closed form
(:meth:`~hdd_spindle_sim.solve.time_response.ExactStepper.step_sinusoids`, the same samples as the recursion).

The vibrometer reports the axial displacement ``w = c p`` of the disk at its ground-fixed spot and the
material velocity ``c p' + Omega c_theta p`` (what a Doppler shift measures on a moving surface),
plus white noise of rms ``noise_floor_m`` (displacement) and ``noise_floor_m * 2 pi * 1 kHz``
(velocity). The hammer force is reported without noise (a force gauge is far above its noise floor).
All randomness comes from one ``numpy.random.Generator`` seeded by ``config.seed``, but for the disk
flutter's force (``disk_flutter``, seeded by its own ``seed``, a function of the sample index), whose
response is stepped apart and added (:mod:`.flutter_channel`).

Ball bearings make no mode grow below the disks' critical speed
(:func:`~hdd_spindle_sim.solve.stability.critical_speed_rad_s`); a ball-bearing simulator refuses a speed
at or above it (a sweep planned there at construction, a command there when given), in one line.
Unstable speeds (fluid-dynamic bearings): the exact
discretisation of a system with an eigenvalue in the right half plane grows without bound, as
``exp(Re(lambda) t)``. A real whirl stays inside the journal clearance, held there by the film's
nonlinearity, which the linear model lacks. So at a speed where a mode grows the block is stepped in
pieces that grow at most :data:`GROWTH_PER_PIECE` times each. After each piece, a state whose hub
displacement at a journal (or axially) exceeds :data:`WHIRL_LIMIT_M` is scaled back to that amplitude:
a limit cycle at the clearance. Every sample stays finite. ``n_limited_pieces`` counts those rescalings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg

from ..config import SpindleConfig
from ..errors import ConfigError
from ..model.bearings import (waviness_components, waviness_directions, waviness_lines, waviness_phasors,
                              waviness_start_phases)
from ..model.coordinates import Z, lateral_rows
from ..model.spindle import SpindleModel, assemble_spindle
from ..solve.frf import hammer_point, vibrometer_point
from ..solve.stability import critical_speed_rad_s
from ..solve.time_response import ExactStepper, half_sine
from .hammer import LEAD_SAMPLES, band_limited_kernel
from .flutter_channel import FlutterChannel, flutter_enabled
from .runout_channels import RunoutChannels, runout_enabled
from ..units import TWO_PI, rad_s_to_rpm

FloatArray = npt.NDArray[np.float64]
VELOCITY_NOISE_REFERENCE_RAD_S = TWO_PI * 1000.0
HAMMER_SUBSTEPS = 16
#: The hub displacement at a journal (or axially) at which a growing whirl is held [m]: a typical
#: FDB journal's radial clearance, inside which the film's nonlinearity bounds a real whirl.
WHIRL_LIMIT_M = 2e-6
#: The most a growing mode may grow over one piece of a block before the state is looked at.
GROWTH_PER_PIECE = 10.0


@dataclass(frozen=True)
class SimBlock:
    """One block of rig samples. ``first_sample_index`` counts samples since the start of the run."""

    first_sample_index: int
    t0_s: float
    sample_rate_hz: float
    displacement_m: FloatArray
    velocity_m_s: FloatArray
    force_n: FloatArray
    speed_rad_s: FloatArray        # per sample
    spin_angle_rad: float          # at the end of the block
    n_impacts_started: int
    probe_m: FloatArray | None = None          # (n, 2) radial probe x, y; None without a runout test
    rotor_angle_rad: FloatArray | None = None  # (n,) rotor angle of each sample in [0, 2 pi); None likewise

    @property
    def n_samples(self) -> int:
        return len(self.displacement_m)


class SpindleSimulator:
    """The rig's physics, stepped in blocks (see module docstring).

    Parameters
    ----------
    config : SpindleConfig
    model : SpindleModel, optional
        A prebuilt model of ``config`` (built when omitted).
    speed_update_samples : int
        Samples over which the speed is held constant during a ramp.
    speed_quantum_rad_s : float
        Resolution of the speeds used for the discretisation (cache key).
    """

    def __init__(self, config: SpindleConfig, *, model: SpindleModel | None = None,
                 speed_update_samples: int = 32, speed_quantum_rad_s: float = 0.05) -> None:
        self.config = config
        self.model = assemble_spindle(config) if model is None else model
        m = self.model
        hp, vp = hammer_point(m), vibrometer_point(m)
        self._c_hammer, _ = m.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)
        self._c_ldv, self._c_ldv_theta = m.point_vector(vp.disk_index, vp.radius_m, vp.angle_rad)
        # the runout test's loads and probe rows (rig/runout_channels.py), only when configured
        self.runout = RunoutChannels(m) if runout_enabled(config) else None
        directions = np.column_stack([self._c_hammer, waviness_directions(m)]
                                     + ([] if self.runout is None else [self.runout.directions]))
        self._n_inputs = directions.shape[1]
        self.sample_rate_hz = config.vibrometer.sample_rate_hz
        self.dt = 1.0 / self.sample_rate_hz
        nd = m.n_dof
        outputs = np.zeros((3 if self.runout is None else 5, 2 * nd))   # c p, c p', c_theta p [, probes x, y]
        outputs[0, :nd], outputs[1, nd:], outputs[2, :nd] = self._c_ldv, self._c_ldv, self._c_ldv_theta
        if self.runout is not None:
            outputs[3:, :nd] = self.runout.probe_rows
        self._stepper = ExactStepper(m, directions, self.sample_rate_hz, output_matrix=outputs)
        # disk flutter (rig/flutter_channel.py): its own stepper, superposed, only when configured
        self.flutter = FlutterChannel(m, outputs, self.sample_rate_hz) if flutter_enabled(config) else None
        self._rng = np.random.default_rng(config.seed)
        self._update = speed_update_samples
        self._quantum = speed_quantum_rad_s
        self.sample_index = 0
        # at rest, or already at the sweep's start speed (config.sweep.start_at_speed)
        self.speed_rad_s = config.sweep.start_speed_rad_s if config.sweep.start_at_speed else 0.0
        self.target_speed_rad_s = self.speed_rad_s
        self.ramp_rate_rad_s2 = config.sweep.ramp_rate_rad_s2
        self.spin_angle_rad = 0.0
        self.waviness_on = config.waviness.enabled
        # line frequencies (eq. 22-28) scale with speed, eq. 30 amplitudes with speed^2: keep them at 1 rad/s
        self._unit_lines = waviness_lines(self.model, 1.0)
        self._unit_frequencies_hz = np.array([line.frequency_hz for line in self._unit_lines[0]])
        self._unit_phasors = waviness_phasors(*self._unit_lines, config.bearings.contact_angle_rad)
        self._line_phases = waviness_start_phases(config.waviness, len(self._unit_lines[0]))
        self._impacts: list[tuple[int, float, float]] = []   # (start sample, peak N, duration s)
        self.n_impacts_started = 0
        self._growth: dict[float, float] = {}   # largest Re(lambda) [1/s] per speed (fluid bearings only)
        self._hub_rows = np.vstack([*lateral_rows(float(m.bearing_z_m[0]), nd), *lateral_rows(float(m.bearing_z_m[1]), nd),
                                    np.eye(nd)[Z]]) if m.fluid is not None else None
        self.n_limited_pieces = 0
        self._passive_up_to_rad_s = 0.0   # ball bearings: speeds verified below the critical speed
        self._check_passive(max(config.sweep.speeds_rad_s(), default=0.0), "sweep.stop_speed_rpm")

    @property
    def time_s(self) -> float:
        """Simulated time of the next sample."""
        return self.sample_index * self.dt

    @property
    def settled(self) -> bool:
        """Whether the motor has reached the commanded speed."""
        return self.speed_rad_s == self.target_speed_rad_s

    def command_speed(self, target_speed_rad_s: float, ramp_rate_rad_s2: float | None = None) -> None:
        """Ramp towards ``target_speed_rad_s`` at ``ramp_rate_rad_s2`` (the configured rate by default)."""
        limit = self.config.sweep.max_speed_rad_s
        if not (math.isfinite(target_speed_rad_s) and 0.0 <= target_speed_rad_s <= limit):
            raise ConfigError(f"target_speed_rpm={rad_s_to_rpm(target_speed_rad_s):g}: must be >= 0 and <= "
                              f"sweep.max_speed_rpm={rad_s_to_rpm(limit):g}")
        self._check_passive(float(target_speed_rad_s), "target_speed_rpm")
        if ramp_rate_rad_s2 is not None:
            if not (math.isfinite(ramp_rate_rad_s2) and ramp_rate_rad_s2 > 0.0):
                raise ConfigError(f"ramp_rate_rpm_per_s={rad_s_to_rpm(ramp_rate_rad_s2):g}: must be > 0")
            self.ramp_rate_rad_s2 = ramp_rate_rad_s2
        self.target_speed_rad_s = float(target_speed_rad_s)

    def _check_passive(self, speed_rad_s: float, field: str) -> None:
        """:func:`refuse_above_critical_speed`, skipped below a speed already verified."""
        if self.model.fluid is None and speed_rad_s > self._passive_up_to_rad_s:
            refuse_above_critical_speed(self.model, speed_rad_s, field)
            self._passive_up_to_rad_s = speed_rad_s

    def trigger_impact(self, peak_force_n: float | None = None, duration_s: float | None = None) -> int:
        """Schedule a half-sine hammer impact (contact ``LEAD_SAMPLES`` samples from now); return its id."""
        peak = self.config.hammer.peak_force_n if peak_force_n is None else peak_force_n
        duration = self.config.hammer.duration_s if duration_s is None else duration_s
        if not (math.isfinite(peak) and 0.0 < peak <= 1e4):
            raise ConfigError(f"peak_force_n={peak:g}: must be > 0 and <= 10000")
        if not (math.isfinite(duration) and 2.0 * self.dt <= duration <= 0.1):
            raise ConfigError(f"duration_s={duration:g}: must be >= 2 samples ({2 * self.dt:g} s) and <= 0.1")
        self._impacts.append((self.sample_index + LEAD_SAMPLES, peak, duration))
        self.n_impacts_started += 1
        return self.n_impacts_started

    def _gauge_force(self, index: npt.NDArray[np.int64]) -> FloatArray:
        """The force channel: each impact as its anti-aliased samples (module docstring of .hammer)."""
        force = np.zeros(len(index))
        for start, peak, duration in self._impacts:
            kernel = band_limited_kernel(duration, self.sample_rate_hz)
            offset = index - (start - LEAD_SAMPLES)
            inside = (offset >= 0) & (offset < len(kernel))
            force[inside] += peak * kernel[offset[inside]]
        return force

    def _contact_samples(self, index: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
        """Samples whose step from the previous sample overlaps a hammer contact."""
        fine = np.zeros(len(index), dtype=bool)
        for start, _, duration in self._impacts:
            end = start + duration * self.sample_rate_hz
            fine |= (index > start) & (index - 1 < end)
        return fine

    def _contact_force(self, t_s: FloatArray) -> FloatArray:
        """The continuous hammer force [N] the disk feels at times ``t_s``."""
        force = np.zeros(len(t_s))
        for start, peak, duration in self._impacts:
            force += peak * half_sine(t_s - start * self.dt, duration)
        return force

    def _forget_finished_impacts(self) -> None:
        horizon = self.sample_index - LEAD_SAMPLES - 1
        self._impacts = [imp for imp in self._impacts
                         if imp[0] + len(band_limited_kernel(imp[2], self.sample_rate_hz)) > horizon]

    def _speed_profile(self, n: int) -> FloatArray:
        """Per-sample speed over the next ``n`` samples: a constant-rate ramp held over sub-blocks."""
        w = self.speed_rad_s
        if w == self.target_speed_rad_s:
            return np.full(n, w)
        speeds = np.empty(n)
        for k0 in range(0, n, self._update):
            k1 = min(n, k0 + self._update)
            step = self.ramp_rate_rad_s2 * (k1 - k0) * self.dt
            delta = self.target_speed_rad_s - w
            w = self.target_speed_rad_s if abs(delta) <= step else w + math.copysign(step, delta)
            speeds[k0:k1] = w
        return speeds

    def _line_rates(self, speeds: FloatArray) -> FloatArray:
        """Phase advance per sample [rad] of each waviness line at each speed, ``(n, n_lines)`` (eq. 22-28)."""
        return TWO_PI * np.outer(speeds, self._unit_frequencies_hz) * self.dt

    def _line_phasors(self, speed: float, phases: FloatArray) -> npt.NDArray[np.complex128]:
        """Input phasors ``(n_lines, 4)`` (hammer channel 0) of the lines at ``phases``, at a constant ``speed``."""
        # eq. 30 amplitudes scale with the speed squared: the components are linear in them
        comps = self._unit_phasors * speed ** 2
        out = np.zeros((len(comps), self._n_inputs), dtype=complex)
        out[:, 1:4] = comps * np.exp(1j * phases)[:, None]
        return out

    def _waviness_phases(self, speeds: FloatArray) -> tuple[FloatArray | None, FloatArray]:
        """Line phases ``(n, n_lines)`` of a block's samples (None without waviness), integrated sample by
        sample and carried to the next block, and the squared speed held over each sub-block (eq. 30
        amplitudes scale with it)."""
        n = len(speeds)
        held_sq = np.repeat(speeds[::self._update] ** 2, self._update)[:n]
        if not self.waviness_on:
            return None, held_sq
        phase_steps = self._line_rates(speeds)
        phases = self._line_phases + np.cumsum(phase_steps, axis=0) - phase_steps
        self._line_phases = np.mod(phases[-1] + phase_steps[-1], TWO_PI)
        return phases, held_sq

    def _waviness_forces(self, phases: FloatArray | None, held_sq: FloatArray) -> FloatArray:
        """Per-sample bearing forces ``(n, 3)`` [N] at line ``phases`` (zero without waviness), only for
        the samples stepped by the recursion (the closed form takes the phasors instead)."""
        if phases is None:
            return np.zeros((len(held_sq), 3))
        lines, amp_unit = self._unit_lines
        forces = waviness_components(lines, amp_unit, phases, self.config.bearings.contact_angle_rad)
        return forces * held_sq[:, None]

    def _step_lines(self, n: int, speed: float, phases: FloatArray | None, phi0: float = 0.0) -> FloatArray:
        """Step ``n`` samples at a constant ``speed`` without contact, where the waviness input is a sum of
        sinusoids starting at line ``phases`` (and the runout loads one line from the rotor angle ``phi0``
        of the first sample): the stepper's closed form (no per-sample recursion)."""
        phasors, rates = np.zeros((0, self._n_inputs)), np.zeros(0)
        if phases is not None:
            phasors, rates = self._line_phasors(speed, phases), self._line_rates(np.array([speed]))[0]
        if self.runout is not None:
            line = np.zeros((1, self._n_inputs), dtype=complex)
            line[0, 4:] = self.runout.phasors(speed, phi0)
            phasors, rates = np.vstack([phasors, line]), np.append(rates, speed * self.dt)
        return self._stepper.step_sinusoids(n, phasors, rates)

    def _quantised(self, speeds: FloatArray) -> FloatArray:
        """``speeds`` rounded to the discretisations' resolution ``speed_quantum_rad_s`` (their cache key)."""
        return np.round(speeds / self._quantum) * self._quantum

    def _runs(self, speeds: FloatArray, fine: np.ndarray) -> list[tuple[int, int, float, bool]]:
        """Split a block into runs ``(k0, k1, held speed, contact)`` of one held speed and one stepping kind."""
        held = np.repeat(self._quantised(speeds[::self._update]), self._update)[:len(speeds)]   # over each sub-block
        edges = np.flatnonzero((np.diff(held) != 0) | (np.diff(fine.astype(np.int8)) != 0)) + 1
        bounds = np.concatenate([[0], edges, [len(speeds)]])
        return [(int(a), int(b), float(held[a]), bool(fine[a])) for a, b in zip(bounds[:-1], bounds[1:])]

    def _step_run(self, k0: int, k1: int, index: npt.NDArray[np.int64], wav: FloatArray, contact: bool) -> FloatArray:
        """Step samples ``k0..k1`` (bearing forces ``wav`` over them): sample-rate FOH, or sub-sample
        steps with the exact pulse during contact."""
        if not contact:
            return self._stepper.step(np.column_stack([np.zeros(k1 - k0), wav]))
        m = HAMMER_SUBSTEPS
        frac = np.arange(1, (k1 - k0) * m + 1) / m
        t_fine = (index[k0] - 1 + frac) * self.dt
        w_grid = np.vstack([self._stepper.u_last[1:], wav])
        w_fine = np.column_stack([np.interp(frac, np.arange(k1 - k0 + 1), w_grid[:, c]) for c in range(wav.shape[1])])
        return self._stepper.step(np.column_stack([self._contact_force(t_fine), w_fine]), substeps=m)

    def growth_rate(self, speed_rad_s: float) -> float:
        """The largest ``Re(lambda)`` [1/s] of the state matrix at ``speed_rad_s`` (> 0: a mode grows)."""
        key = float(speed_rad_s)
        if key not in self._growth:
            self._growth[key] = float(np.max(np.real(scipy.linalg.eigvals(self.model.state_space(key)[0]))))
        return self._growth[key]

    def advance(self, n_samples: int | None = None) -> SimBlock:
        """Simulate the next ``n_samples`` samples (one LDV block by default) and return them; at a speed
        where a mode grows, in pieces with the whirl held at :data:`WHIRL_LIMIT_M` (module docstring)."""
        n = self.config.vibrometer.block_size if n_samples is None else int(n_samples)
        if self._hub_rows is None or n == 0:
            return self._advance(n)
        rate = max(self.growth_rate(self.speed_rad_s), self.growth_rate(self.target_speed_rad_s))  # ramp ends
        if rate <= 0.0:
            return self._advance(n)
        piece = max(1, int(math.log(GROWTH_PER_PIECE) / (rate * self.dt)))
        parts = []
        while sum(p.n_samples for p in parts) < n:
            parts.append(self._advance(min(piece, n - sum(p.n_samples for p in parts))))
            self._hold_whirl()
        return join_blocks(parts)

    def _hold_whirl(self) -> None:
        """Scale the state back to :data:`WHIRL_LIMIT_M` of hub displacement when it is beyond."""
        steppers = [self._stepper] + ([] if self.flutter is None else [self.flutter.stepper])
        x = sum(s.x for s in steppers)   # the flutter's response is superposed on the rest
        u = self._hub_rows @ x[: self.model.n_dof]
        amplitude = max(float(np.hypot(u[0], u[1])), float(np.hypot(u[2], u[3])), float(abs(u[4])))
        if amplitude > WHIRL_LIMIT_M:
            for s in steppers:
                s.x = s.x * (WHIRL_LIMIT_M / amplitude)
            self.n_limited_pieces += 1

    def _advance(self, n: int) -> SimBlock:
        """:meth:`advance` without the whirl limit."""
        first, t0 = self.sample_index, self.time_s
        index = first + np.arange(n)
        speeds = self._speed_profile(n)
        fine = self._contact_samples(index)
        out = np.empty((n, 3 if self.runout is None else 5))
        # rotor angle of each sample: the speed of sample k acts over the step into it
        phi = None if self.runout is None else self.spin_angle_rad + np.cumsum(speeds) * self.dt
        if n and not fine.any() and np.all(speeds == speeds[0]):   # the common block: one speed, no hammer
            phases = self._line_phases if self.waviness_on else None
            if phases is not None:
                self._line_phases = np.mod(phases + n * self._line_rates(speeds[:1])[0], TWO_PI)
            self._stepper.set_speed(float(self._quantised(speeds[:1])[0]))
            out[:] = self._step_lines(n, float(speeds[0]), phases, 0.0 if phi is None else float(phi[0]))
        else:
            phases, held_sq = self._waviness_phases(speeds)
            rotating = None if phi is None else self.runout.loads(phi, speeds, self._acceleration(speeds))
            for k0, k1, speed, contact in self._runs(speeds, fine):
                self._stepper.set_speed(speed)
                if not contact and k1 - k0 >= self._stepper.CLOSED_FORM_MIN_SAMPLES and np.all(speeds[k0:k1] == speeds[k0]):
                    out[k0:k1] = self._step_lines(k1 - k0, float(speeds[k0]), None if phases is None else phases[k0],
                                                  0.0 if phi is None else float(phi[k0]))
                else:
                    wav = self._waviness_forces(None if phases is None else phases[k0:k1], held_sq[k0:k1])
                    if rotating is not None:
                        wav = np.hstack([wav, rotating[k0:k1]])
                    out[k0:k1] = self._step_run(k0, k1, index, wav, contact)
        if self.flutter is not None:   # the flutter's response, at the same held speeds
            for k0, k1, speed, _ in self._runs(speeds, fine):
                out[k0:k1] += self.flutter.step(index[k0:k1], speed)
        disp = out[:, 0]
        vel = out[:, 1] + speeds * out[:, 2]
        probe = None
        if self.runout is not None:
            kinematic, kinematic_rate = self.runout.kinematic(phi, speeds)
            disp, vel, probe = disp + kinematic[:, 0], vel + kinematic_rate, out[:, 3:] + kinematic[:, 1:]
        noise = self.config.vibrometer.noise_floor_m
        if noise > 0.0:
            disp = disp + self._rng.normal(0.0, noise, n)
            vel = vel + self._rng.normal(0.0, noise * VELOCITY_NOISE_REFERENCE_RAD_S, n)
        if probe is not None and self.config.probe.noise_floor_m > 0.0:   # drawn after the LDV's
            probe = probe + self._rng.normal(0.0, self.config.probe.noise_floor_m, (n, 2))
        force = self._gauge_force(index)
        self.spin_angle_rad = float(np.mod(self.spin_angle_rad + np.sum(speeds) * self.dt, TWO_PI))
        self.speed_rad_s = float(speeds[-1]) if n else self.speed_rad_s
        self.sample_index += n
        self._forget_finished_impacts()
        return SimBlock(first_sample_index=first, t0_s=t0, sample_rate_hz=self.sample_rate_hz,
                        displacement_m=disp, velocity_m_s=vel, force_n=force, speed_rad_s=speeds,
                        spin_angle_rad=self.spin_angle_rad, n_impacts_started=self.n_impacts_started,
                        probe_m=probe, rotor_angle_rad=None if phi is None else np.mod(phi, TWO_PI))

    def _acceleration(self, speeds: FloatArray) -> FloatArray:
        """The motor's ``Omega'`` per sample for the runout loads: the ramp rate towards the target while
        the speed is off it (the held speed is the sampled ramp), else zero."""
        off = self.target_speed_rad_s - speeds
        return np.where(off != 0.0, np.copysign(self.ramp_rate_rad_s2, off), 0.0)


def join_blocks(parts: list[SimBlock]) -> SimBlock:
    """One block of consecutive blocks ``parts`` (a block advanced in pieces, e.g. up to a command)."""
    if len(parts) == 1:
        return parts[0]
    first, last = parts[0], parts[-1]
    return SimBlock(first_sample_index=first.first_sample_index, t0_s=first.t0_s, sample_rate_hz=first.sample_rate_hz,
                    displacement_m=np.concatenate([p.displacement_m for p in parts]),
                    velocity_m_s=np.concatenate([p.velocity_m_s for p in parts]),
                    force_n=np.concatenate([p.force_n for p in parts]),
                    speed_rad_s=np.concatenate([p.speed_rad_s for p in parts]),
                    spin_angle_rad=last.spin_angle_rad, n_impacts_started=last.n_impacts_started,
                    probe_m=None if first.probe_m is None else np.concatenate([p.probe_m for p in parts]),
                    rotor_angle_rad=None if first.rotor_angle_rad is None
                    else np.concatenate([p.rotor_angle_rad for p in parts]))

def impact_record(config: SpindleConfig, speed_rad_s: float, record_s: float, *,
                  model: SpindleModel | None = None) -> SimBlock:
    """One hammer impact on a fresh rig already at ``speed_rad_s``: ``record_s`` of samples from the command
    (the contact comes ``LEAD_SAMPLES`` later). The building block of offline waterfalls."""
    sim = SpindleSimulator(config, model=model)
    sim.command_speed(float(speed_rad_s), ramp_rate_rad_s2=1e12)
    sim.advance(32)
    sim.trigger_impact()
    return sim.advance(int(round(record_s * sim.sample_rate_hz)))


def refuse_above_critical_speed(model: SpindleModel, speed_rad_s: float, field: str) -> None:
    """ConfigError naming ``field`` when ``model`` has ball bearings and ``speed_rad_s`` is at or above
    the disks' critical speed (module docstring), where ``K(Omega)`` is no longer positive definite: there
    the linear model grows without bound and no limit cycle holds it. One Cholesky factorisation (positive
    definite at a speed means at every lower one: solve/stability.is_passive); the critical speed itself
    is computed only for the message."""
    if model.fluid is not None:
        return
    try:
        np.linalg.cholesky(model.K0 + speed_rad_s**2 * model.K2)
    except np.linalg.LinAlgError:
        limit = rad_s_to_rpm(critical_speed_rad_s(model))
        raise ConfigError(f"{field}={rad_s_to_rpm(speed_rad_s):g}: must be below the disks' critical speed, "
                          f"{limit:.0f} rpm with ball bearings (above it a backward wave grows without bound)") from None
