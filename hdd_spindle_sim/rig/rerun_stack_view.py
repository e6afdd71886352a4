"""The disk stack of the rig's Rerun view in 3D, moving as the model says each impact moved it.

For each impact, the axial motion ``w = c p`` (eq. 4: hub rigid motion plus the disks' clamped modes)
on a grid of points of every disk (``RING_FRACTIONS`` x ``N_ANGLES``) is reconstructed from the
recorded force with the model at the speed of the last /spindle/state stamped at or before the onset
(by stamp, not by arrival: a bag interleaves the state and force topics in whatever order the recorder
took them, so an impact waits until a state stamped at or after its onset, or the end, has come)
(:class:`~hdd_spindle_sim.solve.time_response.ExactStepper`, the simulator's exact discretisation,
from rest ``pre`` samples before the onset) and shown magnified in ``frames_per_impact`` frames
``frame_stride`` samples apart from the onset, then at rest. The magnification is fixed by the first
impact: its peak motion becomes 0.3 of the disk pitch, rounded up to a 1-2-5 number.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from ..config import SpindleConfig
from ..io import rerun_recording as rrec
from ..io.rerun_plots import colour_map
from ..io.rerun_stack import log_stack_frames, log_stack_geometry
from ..model.spindle import SpindleModel
from ..solve.frf import hammer_point, vibrometer_point
from ..solve.time_response import ExactStepper
from .rerun_layout import LOG_PATH, STACK_PATH

RING_FRACTIONS = (0.0, 0.5, 1.0)     # radial rings of the 3D disks, from the clamp (0) to the rim (1)
N_ANGLES = 24                         # points per ring (n <= 3 nodal diameters: >= 8 per wave)
FORCE_KEPT = 4 * 8192                 # force samples kept for the reconstruction [samples]


def _nice_up(x: float) -> float:
    """Return the smallest 1-2-5 number >= x."""
    mag = 10.0 ** np.floor(np.log10(x))
    return next(m * mag for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= x * (1 - 1e-12))


class StackView:
    """Log the disk stack (static geometry, a rest frame at 0 s) and its motion after each impact.

    Parameters
    ----------
    rec : rerun.RecordingStream
    config : SpindleConfig
    model : SpindleModel
    pre : int
        Samples before an onset from which the reconstruction starts at rest.
    frames_per_impact, frame_stride : int
        3D frames per impact (0: none), ``frame_stride`` samples apart.
    time_of : callable
        Sample index -> sim time [s].
    """

    def __init__(self, rec: Any, config: SpindleConfig, model: SpindleModel, *, pre: int, frames_per_impact: int,
                 frame_stride: int, time_of: Callable[[Any], Any]) -> None:
        self.rec, self.model, self.pre, self.time_of = rec, model, pre, time_of
        self.fs = config.vibrometer.sample_rate_hz
        self.frames_per_impact, self.frame_stride = frames_per_impact, frame_stride
        self.magnification: float | None = None
        self._force_blocks: list[tuple[int, np.ndarray]] = []
        self._pending_onsets: list[int] = []
        self._force_end = 0
        self._speeds: list[tuple[float, float]] = []   # (stamp [s], speed [rad/s]) of the states still needed
        self._stepper: ExactStepper | None = None
        self._points(config)
        z = model.disk_z_m
        log_stack_geometry(rec, STACK_PATH, self.triangles, hub_radius_m=config.disk.inner_radius_m,
                           hub_z_m=(float(z.min()) - 0.004, float(z.max()) + 0.004), ldv_m=self.ldv_xyz,
                           hammer_m=self.hammer_xyz,
                           label=f"{config.stack.n_disks} disks, 3D frames at each impact")
        grey = np.full((1, len(self.vertices), 3), 200, np.uint8)
        log_stack_frames(rec, STACK_PATH, [0.0], self.vertices[None], grey, self.ldv_xyz[None])

    def _points(self, config: SpindleConfig) -> None:
        """Vertices and triangles of the disks, and ``C`` with ``w = C p`` at the vertices and the LDV spot."""
        m = self.model
        ri, ro = config.disk.inner_radius_m, config.disk.outer_radius_m
        radii = [ri + f * (ro - ri) for f in RING_FRACTIONS]
        angles = 2 * np.pi * np.arange(N_ANGLES) / N_ANGLES
        verts, rows, tris = [], [], []
        for d, z in enumerate(m.disk_z_m):
            base = len(verts)
            for r in radii:
                for a in angles:
                    verts.append((r * np.cos(a), r * np.sin(a), float(z)))
                    rows.append(m.point_vector(d, r, a)[0])
            for i in range(len(radii) - 1):
                for j in range(N_ANGLES):
                    p, q = base + i * N_ANGLES + j, base + i * N_ANGLES + (j + 1) % N_ANGLES
                    tris += [(p, q, q + N_ANGLES), (p, q + N_ANGLES, p + N_ANGLES)]
        ldv, hammer = vibrometer_point(m), hammer_point(m)
        rows.append(m.point_vector(ldv.disk_index, ldv.radius_m, ldv.angle_rad)[0])
        self.vertices = np.array(verts)
        self.triangles = np.array(tris, dtype=np.uint32)
        self.c_out = np.hstack([np.array(rows), np.zeros((len(rows), m.n_dof))])
        self.b_hammer = m.point_vector(hammer.disk_index, hammer.radius_m, hammer.angle_rad)[0][:, None]

        def at(p):
            return np.array([p.radius_m * np.cos(p.angle_rad), p.radius_m * np.sin(p.angle_rad),
                             float(m.disk_z_m[p.disk_index])])
        self.ldv_xyz, self.hammer_xyz = at(ldv), at(hammer)

    def force_block(self, first_index: int, values: np.ndarray, onsets: list[int]) -> None:
        """Take a block of force samples [N] and the impact onsets found in it; log the frames of every
        impact that is ready (module docstring)."""
        self._force_blocks.append((first_index, values))
        self._force_end = end = max(self._force_end, first_index + values.size)
        self._force_blocks = [(i, v) for i, v in self._force_blocks if i + v.size > end - FORCE_KEPT]
        self._pending_onsets += onsets
        self._impact_frames()

    def speed(self, t_s: float, speed_rad_s: float) -> None:
        """Take a /spindle/state: the speed [rad/s] stamped at sim time ``t_s`` [s]; log the impacts it makes
        ready."""
        self._speeds.append((float(t_s), float(speed_rad_s)))
        self._impact_frames()

    def close(self) -> None:
        """The end of the run: log the impacts the force covers at the last speed stamped before each."""
        self._impact_frames(final=True)

    def _speed_at(self, onset: int, final: bool) -> float | None:
        """The speed of the last state stamped at or before ``onset`` (the first state's if none is; 0 with
        none at all), once a state stamped at or after it has come or with ``final``; else None."""
        t = float(self.time_of(onset)) + 0.5 / self.fs   # half a sample: stamps and indices round apart
        if not final and not any(ts >= t - 1.0 / self.fs for ts, _ in self._speeds):
            return None
        before = [v for ts, v in self._speeds if ts <= t]
        return before[-1] if before else (self._speeds[0][1] if self._speeds else 0.0)

    def _force_samples(self, a: int, b: int) -> np.ndarray | None:
        out = np.zeros(b - a)
        have = np.zeros(b - a, dtype=bool)
        for i, v in self._force_blocks:
            lo, hi = max(a, i), min(b, i + v.size)
            if hi > lo:
                out[lo - a:hi - a] = v[lo - i:hi - i]
                have[lo - a:hi - a] = True
        return out if have.all() else None

    def _impact_frames(self, final: bool = False) -> None:
        if self.frames_per_impact == 0:
            self._pending_onsets.clear()
            self._speeds = self._speeds[-1:]
            return
        span = self.frames_per_impact * self.frame_stride
        for onset in list(self._pending_onsets):
            if onset + span > self._force_end:
                continue
            speed_rad_s = self._speed_at(onset, final)
            if speed_rad_s is None:
                continue
            self._pending_onsets.remove(onset)
            a = onset - self.pre
            u = self._force_samples(a, onset + span)
            if u is None:
                continue
            if self._stepper is None:   # dense: ~100 samples; its discretization kept per speed
                self._stepper = ExactStepper(self.model, self.b_hammer, self.fs, cache_size=4)
            stepper = self._stepper
            stepper.set_speed(speed_rad_s)
            stepper.x = np.zeros_like(stepper.x)   # each impact from rest
            stepper.u_last = u[:1].copy()
            x = stepper.step(u[1:])             # x[k - 1]: the state at sample a + k
            ks = self.pre + self.frame_stride * np.arange(self.frames_per_impact)
            w = x[ks - 1] @ self.c_out.T        # (frames, n_vertices + 1)
            self._log_frames(onset, a, ks, w)
        needed = float(self.time_of(min(self._pending_onsets, default=self._force_end))) + 0.5 / self.fs
        first = sum(ts <= needed for ts, _ in self._speeds) - 1   # the last state at or before what is needed
        self._speeds = self._speeds[max(first, 0):]

    def _log_frames(self, onset: int, a: int, ks: np.ndarray, w: np.ndarray) -> None:
        """Log the frames ``w`` (axial motion at the vertices and the LDV spot) at samples ``a + ks``, then
        one at rest."""
        peak = float(np.max(np.abs(w[:, :-1]))) or 1e-12
        if self.magnification is None:
            pitch = float(np.min(np.diff(self.model.disk_z_m))) if len(self.model.disk_z_m) > 1 else 0.003
            self.magnification = _nice_up(0.3 * pitch / peak)
            rrec.log_text(self.rec, LOG_PATH, float(self.time_of(onset)),
                          f"3D view: axial motion magnified x{self.magnification:g}")
        times = self.time_of(np.append(a + ks, a + ks[-1] + self.frame_stride))   # the last: at rest
        w = np.vstack([w, np.zeros(w.shape[1])])
        pos = np.repeat(self.vertices[None], len(w), axis=0)
        pos[:, :, 2] += self.magnification * w[:, :-1]
        colours = colour_map(w[:, :-1], -peak, peak, "coolwarm")
        colours[-1] = 200
        ldv = self.ldv_xyz + np.outer(self.magnification * w[:, -1], [0.0, 0.0, 1.0])
        log_stack_frames(self.rec, STACK_PATH, times, pos, colours, ldv)
