"""Time response of the spindle: exact discretisation of the LTI system, and implicit BDF (paper Sec. 5).

The state is ``x = [p; p']`` with ``x' = A(Omega) x + B u(t)``, ``B = [0; M^-1 B_f]``, where the
columns of ``B_f`` are generalised force directions (a hammer point's ``c^T``, or the identity for a
full generalised force history such as ``F_b`` of eq. 31) and ``u`` their sampled amplitudes.

- :class:`ExactStepper` treats ``u`` as piecewise linear between samples (first-order hold) and
  advances with the exact discretisation ``x_{k+1} = Phi x_k + Gamma_a u_k + Gamma_b u_{k+1}``,
  ``Phi = e^(A dt)``, which is exact for that input at constant speed. It runs that recursion in the
  eigenbasis of ``A``, one first-order filter per mode (:mod:`.modal_recursion`), and as the dense
  matrix recursion where ``A`` cannot be diagonalised accurately. The speed may change between blocks
  (the discretisation is cached per speed); the spin acceleration term ``Omega' `` is neglected.
- :func:`simulate_bdf` integrates the same ODE with scipy's variable-order BDF (the stiff family the
  paper used, Gear's method), with the speed as any function of time. It is the cross-check.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Callable

import numpy as np
import numpy.typing as npt
import scipy.linalg

from ..model.spindle import SpindleModel
from .modal_recursion import (ModalBasis, active_span, decay_table, foh_gains, modal_basis, modal_outputs,
                              scaled_chunk, scaled_sum_tables, sum_of_exponentials)

FloatArray = npt.NDArray[np.float64]


def half_sine(t_s: npt.ArrayLike, duration_s: float) -> FloatArray:
    """Unit half-sine ``sin(pi t / T)`` on ``[0, T]``, zero elsewhere (the hammer pulse shape)."""
    t = np.asarray(t_s, dtype=float)
    inside = (t >= 0.0) & (t <= duration_s)
    return np.where(inside, np.sin(np.pi * np.clip(t, 0.0, duration_s) / duration_s), 0.0)


def half_sine_pulse(peak_force_n: float, duration_s: float, sample_rate_hz: float, n_samples: int,
                    start_s: float = 0.0) -> FloatArray:
    """Sampled half-sine hammer force ``F sin(pi (t - t0) / T)`` on ``[t0, t0 + T]``, zero elsewhere [N]."""
    return peak_force_n * half_sine(np.arange(n_samples) / sample_rate_hz - start_s, duration_s)


def foh_discretization(a: FloatArray, b: FloatArray, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(Phi, Gamma_a, Gamma_b)`` of ``x' = A x + B u`` with ``u`` linear between samples ``dt`` apart.

    From the exponential of ``[[A dt, B dt, 0], [0, 0, I], [0, 0, 0]] = [[Phi, G1, G2], [0, I, I], [0, 0, I]]``,
    ``x_{k+1} = Phi x_k + (G1 - G2) u_k + G2 u_{k+1}`` (Franklin, Powell & Workman, Digital Control of
    Dynamic Systems, 3rd ed., Sec. 6.3.2).
    """
    n, m = b.shape
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n] = a * dt
    big[:n, n:n + m] = b * dt
    big[n:n + m, n + m:] = np.eye(m)
    e = scipy.linalg.expm(big)
    phi, g1, g2 = e[:n, :n], e[:n, n:n + m], e[:n, n + m:]
    return phi, g1 - g2, g2


def input_matrix(model: SpindleModel, force_directions: FloatArray) -> FloatArray:
    """``B = [0; M^-1 B_f]`` for generalised force directions ``B_f`` of shape ``(n_dof, n_in)``."""
    n = model.n_dof
    return np.vstack([np.zeros((n, force_directions.shape[1])), np.linalg.solve(model.M, force_directions)])


class ExactStepper:
    """Advance the spindle state sample by sample, exactly for piecewise-linear inputs (first-order hold).

    The recursion ``x_k = Phi x_(k-1) + Gamma_a u_(k-1) + Gamma_b u_k`` runs in the eigenbasis of ``A``,
    one first-order filter per mode (:mod:`.modal_recursion`). It runs as the dense matrix recursion where
    ``A``'s eigenvectors are too ill-conditioned for that (a defective or nearly defective ``A``), and for
    fewer than ``DIAGONALISE_MIN_STEPS`` steps at a speed not diagonalised yet (a ramp's short holds).

    Parameters
    ----------
    model : SpindleModel
    force_directions : (n_dof, n_in) ndarray
        Generalised force directions ``B_f``; the input samples given to :meth:`step` are their amplitudes.
    sample_rate_hz : float
    x0 : (2 n_dof,) ndarray, optional
        Initial state ``[p; p']``, zero by default.
    output_matrix : (n_out, 2 n_dof) ndarray, optional
        If given, :meth:`step` returns the outputs ``y = C x`` instead of the states (and only those are
        formed), and :meth:`step_sinusoids` can be used.
    cache_size : int
        Entries kept of the dwelling speeds' tables (eigenbasis, modal gains per sub-step count, free-decay
        tables: 3-5 per speed), least recently used out first; the dense discretisations and the scaled
        running-sum tables have small LRUs of their own (``DENSE_CACHE_SIZE``, ``SCALED_CACHE_SIZE``).

    Attributes
    ----------
    x : (2 n_dof,) ndarray
        The state at the last sample stepped to.
    u_last : (n_in,) ndarray
        The input at that sample: the start of the next first-order-hold interval (zero initially;
        set it when the record starts with a non-zero input).
    """

    CLOSED_FORM_MIN_SAMPLES = 64   # from this many samples on, a sum of sinusoids is cheaper in closed form
    DIAGONALISE_MIN_STEPS = 64     # fewer steps at a speed not diagonalised yet: dense (an expm costs less than an eig)
    # dense discretisations (a ramp: a new speed every few dozen samples, seldom seen again) in an LRU of
    # their own, so they neither fill the cache of the speeds that dwell (bases, modal gains) nor hold
    # ``cache_size`` of them (Example 1: 39 kB each, 10 MB at 256); recomputing one is exact (the same expm)
    DENSE_CACHE_SIZE = 8
    # the scaled running-sum tables of filter_modes (a hammer contact's sub-steps, 1-3 per dwelling speed,
    # 0.56-0.69 MB each in Examples 1-2) in an LRU of their own likewise: in the shared cache they were
    # most of its bytes (about 0.8 MB per dwelling speed, 45 MB when full); recomputing one is exact
    SCALED_CACHE_SIZE = 4

    def __init__(self, model: SpindleModel, force_directions: FloatArray, sample_rate_hz: float, *,
                 x0: FloatArray | None = None, output_matrix: FloatArray | None = None,
                 cache_size: int = 64) -> None:
        self.model = model
        self.dt = 1.0 / sample_rate_hz
        self._b = input_matrix(model, np.asarray(force_directions, dtype=float))
        self.x = np.zeros(2 * model.n_dof) if x0 is None else np.array(x0, dtype=float)
        self.u_last = np.zeros(self._b.shape[1])
        self._c = None if output_matrix is None else np.atleast_2d(np.asarray(output_matrix, dtype=float))
        self._cache: OrderedDict[tuple, object] = OrderedDict()
        self._cache_size = cache_size
        self._dense_cache: OrderedDict[tuple, object] = OrderedDict()
        self._scaled_cache: OrderedDict[tuple, object] = OrderedDict()
        self.speed_rad_s = 0.0

    def set_speed(self, speed_rad_s: float) -> None:
        """Use spin speed ``speed_rad_s`` from the next sample on."""
        self.speed_rad_s = float(speed_rad_s)

    def _cached(self, key: tuple, build):
        cache, size = {"dense": (self._dense_cache, self.DENSE_CACHE_SIZE),
                       "scaled": (self._scaled_cache, self.SCALED_CACHE_SIZE)}.get(key[0], (self._cache, self._cache_size))
        if key in cache:
            cache.move_to_end(key)
            return cache[key]
        entry = build()
        cache[key] = entry
        if len(cache) > size:
            cache.popitem(last=False)
        return entry

    def _discretization(self, substeps: int = 1) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self._cached(("dense", self.speed_rad_s, substeps), lambda: foh_discretization(
            self.model.state_space(self.speed_rad_s)[0], self._b, self.dt / substeps))

    def _basis(self) -> ModalBasis | None:
        """The eigenbasis of ``A`` at the current speed (None: ill-conditioned, step densely)."""
        return self._cached(("basis", self.speed_rad_s),
                            lambda: modal_basis(self.model.state_space(self.speed_rad_s)[0]))

    def _modal(self, basis: ModalBasis, substeps: int = 1):
        """``(lambda h, g_a, g_b, C V, G)`` at the current speed for the step ``h = dt / substeps``: the modal
        recursion ``z_k = e^(lambda h) z_(k-1) + g_a u_(k-1) + g_b u_k``, the outputs ``y = Re(C V z)`` (the
        states without an output matrix) and the drive as one real product, ``([u_(k-1), u_k] @ G).view(complex)``."""
        def build():
            h = self.dt / substeps
            _, gain_a, gain_b = foh_gains(basis.eigenvalues, h)
            b_modal = basis.inverse @ self._b
            g_a, g_b = gain_a[:, None] * b_modal, gain_b[:, None] * b_modal
            cv = basis.vectors if self._c is None else self._c @ basis.vectors
            return (basis.eigenvalues * h, g_a, g_b, cv,
                    np.vstack([np.ascontiguousarray(g.T).view(float) for g in (g_a, g_b)]))
        return self._cached(("modal", self.speed_rad_s, substeps), build)

    def step(self, u: FloatArray, substeps: int = 1) -> FloatArray:
        """Advance by ``len(u) // substeps`` samples; return the states (or outputs) at those samples.

        ``u[k]`` is the input at the k-th new (sub-)sample; the input at the current state (the previous
        sample) is remembered from the last call. With ``substeps = M`` the inputs are given on a grid
        ``M`` times finer than the sample rate (for a short, sharp force such as a hammer pulse, whose
        shape a first-order hold at the sample rate would blur) and only every M-th state is returned.
        """
        return self.trajectory(u, substeps)[1:]

    def trajectory(self, u: FloatArray, substeps: int = 1) -> FloatArray:
        """As :meth:`step`, with the current state (or output) as the first row: ``len(u) // substeps + 1`` rows."""
        u = np.asarray(u, dtype=float).reshape(len(u), -1)
        if len(u) % substeps:
            raise ValueError(f"len(u)={len(u)}: must be a multiple of substeps={substeps}")
        if not len(u):
            return self.x[None, :] if self._c is None else (self._c @ self.x)[None, :]
        fresh = ("basis", self.speed_rad_s) not in self._cache
        basis = None if fresh and len(u) < self.DIAGONALISE_MIN_STEPS else self._basis()
        out = self._step_dense(u, substeps) if basis is None else self._step_modal(basis, u, substeps)
        self.u_last = u[-1].copy()
        return out

    def _step_dense(self, u: FloatArray, substeps: int) -> FloatArray:
        phi, g_a, g_b = self._discretization(substeps)
        u_prev = np.vstack([self.u_last[None, :], u[:-1]])
        drive = u_prev @ g_a.T + u @ g_b.T
        out = np.empty((len(u) // substeps + 1, len(self.x)))
        x = out[0] = self.x
        phi_t = np.ascontiguousarray(phi.T)
        for k in range(len(u)):
            x = x @ phi_t + drive[k]
            if (k + 1) % substeps == 0:
                out[(k + 1) // substeps] = x
        self.x = x
        return out if self._c is None else out @ self._c.T

    def _step_modal(self, basis: ModalBasis, u: FloatArray, substeps: int) -> FloatArray:
        exponent, _, _, cv, g_real = self._modal(basis, substeps)
        start, end = active_span(u, self.u_last)
        if end:
            u_prev = u[start - 1:end - 1] if start else np.vstack([self.u_last[None, :], u[:end - 1]])
            drive = (np.hstack([u_prev, u[start:end]]) @ g_real).view(complex)
        else:
            drive = np.empty((0, len(exponent)), dtype=complex)
        z0 = basis.inverse @ self.x
        # only the modes that are moving or driven: the others (an independent subsystem at rest) stay zero
        moving = np.flatnonzero((z0 != 0.0) | np.any(drive != 0.0, axis=0))
        key = moving.tobytes()
        table = self._cached(("decay", self.speed_rad_s, key),
                             lambda: decay_table(basis.eigenvalues[moving] * self.dt, cv[:, moving]))
        tables = lambda n_steps: self._scaled_tables(exponent[moving], (substeps, key), n_steps)  # noqa: E731
        y, z_moving = modal_outputs(exponent[moving], z0[moving], len(u), drive[:, moving], start, cv[:, moving],
                                    table, substeps, tables)
        self.x = basis.state(z_moving[None, :], moving)[0]
        return y

    def _scaled_tables(self, exponent: npt.NDArray[np.complex128], key: tuple, n_steps: int):
        """:func:`.modal_recursion.scaled_sum_tables` of ``exponent`` at the current speed for a drive of ``n_steps``
        (``key``: the sub-step count and the moving modes), kept as long as the longest drive asked for: a
        contact's drive is a few dozen sub-steps, the full chunk 1024."""
        cache_key = ("scaled", self.speed_rad_s, *key)
        entry = self._cached(cache_key, lambda: scaled_sum_tables(exponent, n_steps))
        if len(entry[0]) < n_steps and len(entry[0]) < scaled_chunk(exponent):
            entry = self._scaled_cache[cache_key] = scaled_sum_tables(exponent, n_steps)
        return entry

    def step_sinusoids(self, n: int, phasors: npt.NDArray[np.complex128], rates_rad: FloatArray) -> FloatArray:
        """Advance by ``n`` samples of the input ``u_k = Re(sum_l phasors[l] exp(1j rates_rad[l] k))``
        (``k = 0`` the next sample, ``phasors`` of shape ``(n_lines, n_in)``); return the outputs.

        The same first-order-hold recursion as :meth:`step`, solved in closed form per mode instead of
        stepped: after the first sample (whose interval starts at ``u_last``), the forced part of
        ``z_k = lambda z_(k-1) + g_a u_(k-1) + g_b u_k`` for ``u_k = c exp(1j r k)`` is ``S exp(1j r k)``
        with ``S = (g_a + g_b exp(1j r)) c / (exp(1j r) - lambda)``, so
        ``z_k = lambda^k (z_0 - sum S) + sum S exp(1j r k)``: a few products per sample, no recursion.
        Needs ``output_matrix``.
        """
        if self._c is None:
            raise ValueError("step_sinusoids needs the output_matrix")
        phasors = np.asarray(phasors, dtype=complex).reshape(-1, len(self.u_last))
        rates = np.asarray(rates_rad, dtype=float).reshape(-1)
        if n <= 0:
            return np.empty((0, len(self._c)))
        basis = self._basis()
        if basis is None:   # no eigenbasis: the samples of the sinusoids, stepped densely
            return self.step(np.real(np.exp(1j * np.outer(np.arange(n), rates)) @ phasors))
        exponent, g_a, g_b, cv, _ = self._modal(basis)
        lam_d = np.exp(exponent)
        z0 = lam_d * (basis.inverse @ self.x) + g_a @ self.u_last + g_b @ np.real(phasors.sum(axis=0))
        c = np.vstack([phasors, np.conj(phasors)]) / 2.0          # u real: both rotating parts of each line
        r = np.concatenate([rates, -rates])
        e = np.exp(1j * r)
        forced = (g_a @ c.T + (g_b @ c.T) * e) / (e[None, :] - lam_d[:, None])   # S, (n_modes, 2 n_lines)
        free = z0 - forced.sum(axis=1)
        # y_k = Re(sum_m cv_m free_m lambda_m^k + sum_l W_l e^(i r_l k)), W = Y+ + conj(Y-) (the output is
        # real): in blocks of DECAY_BLOCK steps, one real product per block (sum_of_exponentials)
        out_forced = cv @ forced
        w = out_forced[:, :len(rates)] + np.conj(out_forced[:, len(rates):])
        free_out = free[:, None] * cv.T
        # modes whose outputs are exactly zero (C V = 0: a subsystem the outputs do not see; or at rest) are left
        # out of the product: the sums lose only exact zeros
        used = np.flatnonzero(np.any(free_out != 0.0, axis=1))
        amplitudes = np.vstack([free_out[used], w.T])
        y = sum_of_exponentials(np.concatenate([exponent[used], 1j * rates]), amplitudes, n)
        last = np.exp(1j * (n - 1) * r)
        self.x = basis.state(np.exp((n - 1) * exponent) * free + forced @ last)
        self.u_last = np.real(c.T @ last)
        return y


@dataclass(frozen=True)
class TimeResponse:
    """States at the sample times: ``displacement`` and ``velocity`` are ``(n_samples, n_dof)``."""

    time_s: FloatArray
    displacement: FloatArray
    velocity: FloatArray


def _split(model: SpindleModel, t: FloatArray, states: FloatArray) -> TimeResponse:
    n = model.n_dof
    return TimeResponse(time_s=t, displacement=states[:, :n], velocity=states[:, n:])


def simulate_exact(model: SpindleModel, speed_rad_s: float, force_directions: FloatArray, u: FloatArray,
                   sample_rate_hz: float, *, x0: FloatArray | None = None) -> TimeResponse:
    """Response to the input samples ``u`` (``(n_samples, n_in)``, ``u[0]`` at ``t = 0``) by exact discretisation."""
    u = np.asarray(u, dtype=float).reshape(len(u), -1)
    stepper = ExactStepper(model, force_directions, sample_rate_hz, x0=x0)
    stepper.set_speed(speed_rad_s)
    stepper.u_last = u[0].copy()
    return _split(model, np.arange(len(u)) / sample_rate_hz, stepper.trajectory(u[1:]))


def simulate_bdf(model: SpindleModel, speed_rad_s: float | Callable[[float], float], force_directions: FloatArray,
                 u: FloatArray, sample_rate_hz: float, *, x0: FloatArray | None = None, rtol: float = 1e-10,
                 atol: float | None = None) -> TimeResponse:
    """Response to piecewise-linear input samples ``u`` by implicit variable-order BDF (paper Sec. 5).

    ``speed_rad_s`` may be a function of time [s] (a spin-up); ``atol`` defaults to ``rtol`` times the
    static deflection scale of the input, so it stays meaningful for nanometre responses.
    """
    u = np.asarray(u, dtype=float).reshape(len(u), -1)
    t = np.arange(len(u)) / sample_rate_hz
    b = input_matrix(model, np.asarray(force_directions, dtype=float))
    n = model.n_dof
    speed = speed_rad_s if callable(speed_rad_s) else (lambda _t, s=float(speed_rad_s): s)
    m_inv = np.linalg.inv(model.M)
    constant = not callable(speed_rad_s)
    a_const = model.state_space(float(speed_rad_s))[0] if constant else None

    def a_of(time: float) -> FloatArray:
        if constant:
            return a_const
        w = speed(time)
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -m_inv @ model.K(w)
        a[n:, n:] = -m_inv @ (model.G(w) + model.damping(w))
        return a

    def rhs(time: float, x: FloatArray) -> FloatArray:
        u_t = np.array([np.interp(time, t, col) for col in u.T])
        return a_of(time) @ x + b @ u_t

    if atol is None:
        static = np.abs(np.linalg.solve(model.K(speed(0.0)), np.asarray(force_directions) @ np.abs(u).max(axis=0)))
        atol = rtol * max(float(static.max()), 1e-30)
    x_init = np.zeros(2 * n) if x0 is None else np.asarray(x0, dtype=float)
    import scipy.integrate  # only the BDF path needs it (keeps the rig nodes quick to start)

    sol = scipy.integrate.solve_ivp(rhs, (t[0], t[-1]), x_init, method="BDF", t_eval=t, rtol=rtol, atol=atol,
                                    jac=lambda time, x: a_of(time), max_step=1.0 / sample_rate_hz)
    if not sol.success:
        raise RuntimeError(f"BDF integration failed: {sol.message}")
    return _split(model, t, sol.y.T)
