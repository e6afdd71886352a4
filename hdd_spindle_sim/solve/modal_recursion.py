"""The exact first-order-hold recursion of ``x' = A x + B u`` in the eigenbasis of ``A``: one first-order
filter per mode.

With ``A V = V Lambda`` and ``x = V z``, the first-order-hold discretisation (``u`` linear between samples
``h`` apart; Franklin, Powell & Workman, Digital Control of Dynamic Systems, 3rd ed., Sec. 6.3.2)
decouples into one scalar recursion per mode,

    ``z_k = e^(lambda h) z_(k-1) + h (phi_1 - phi_2)(lambda h) b u_(k-1) + h phi_2(lambda h) b u_k``,

with ``b`` the mode's row of ``V^-1 B``, ``phi_1(s) = (e^s - 1) / s`` and ``phi_2(s) = (e^s - 1 - s) / s^2``
(the integrals of ``e^(lambda (h - t))`` against the two hat functions of the hold). A real ``A`` has its
complex eigenvalues in conjugate pairs whose coordinates are conjugate for a real state, so one of each
pair is kept, with weight 2: ``x = Re(sum_m w_m v_m z_m)``.

The recursion runs in compiled loops, all modes at once (:func:`filter_modes`: a scaled running sum,
``numpy.cumsum``). Where the drive is zero (before and after an impact) the modes decay freely,
``z_(k0 + j) = e^(j lambda h) z_k0``, and the outputs ``y = Re(C V z)`` of that stretch come in closed form
from a table of the free response over a block of steps (:func:`decay_table`), one matrix product for
the whole stretch.

Independent subsystems (:func:`decoupled_blocks`; for the spindle, the hub's axial motion with the n = 0
modes, its rocking with the n = 1 modes, each disk's n >= 2 pair) are diagonalised one by one, so their
eigenvectors are exactly zero elsewhere, and a subsystem at rest that is not driven (the other disks'
n >= 2 modes after an impact on the top disk) is left out of the work.

Diagonalising is as accurate as ``V`` is well conditioned. :func:`modal_basis` measures ``V``'s condition
number with its rows equilibrated (the state's displacement and velocity parts differ by the modal
frequencies, a scaling that costs no accuracy) and returns None when ``A`` is defective or nearly so
(a critically damped mode); callers then step the dense recursion. Exactly repeated eigenvalues with a
full set of eigenvectors (the balanced modes of identical disks) diagonalise well.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]

# Round-off of the modal path grows with the condition number: 1e5 keeps it below ~1e-12 of the response
# (the spindle models have 185-370; a critically damped mode, a defective A, 5e8: see docs/design.md)
MAX_CONDITION = 1e5
_SERIES_RADIUS = 0.5     # |lambda h| below which phi_1, phi_2 come from their Taylor series (no cancellation)
_SERIES_TERMS = 20       # 0.5^20 / 20! ~ 4e-25
_SERIES_1 = np.array([1.0 / math.factorial(k + 1) for k in range(_SERIES_TERMS)])
_SERIES_2 = np.array([1.0 / math.factorial(k + 2) for k in range(_SERIES_TERMS)])
DECAY_BLOCK = 32         # steps per row of the free-decay table (decay_table)
_SHORT_SPAN = 32         # fewer steps: the plain recursion, one vector update per step
_SCALED_RANGE = 100.0    # largest growth exponent of e^(-i exponent) inside one chunk of the scaled sum
_MAX_CHUNK = 1024


@dataclass(frozen=True)
class ModalBasis:
    """Eigenvalues and weighted eigenvectors of a real ``A``, one of each conjugate pair.

    ``x = Re(vectors @ z)`` and ``z = inverse @ x`` for a real state ``x``.

    Attributes
    ----------
    eigenvalues : (n_modes,) complex ndarray
        ``lambda`` with ``Im >= 0`` [1/s].
    vectors : (n_state, n_modes) complex ndarray
        Right eigenvectors times their weight (2 for a conjugate pair, 1 for a real eigenvalue).
    inverse : (n_modes, n_state) complex ndarray
        The matching rows of ``V^-1``.
    condition : float
        1-norm condition number of ``V`` with equilibrated rows and unit columns.

    ``V`` and ``V^-1`` are exactly zero between independent subsystems (:func:`decoupled_blocks`), so a
    subsystem at rest and not driven has exactly zero modal coordinates.
    """

    eigenvalues: ComplexArray
    vectors: ComplexArray
    inverse: ComplexArray
    condition: float

    def state(self, z: ComplexArray, modes: npt.NDArray[np.int64] | slice = slice(None)) -> FloatArray:
        """The real state ``x = Re(V z)`` of modal coordinates ``z`` of the ``modes`` (last axis), the others zero."""
        return np.real(z @ self.vectors[:, modes].T)


def decoupled_blocks(a: FloatArray) -> list[npt.NDArray[np.int64]]:
    """The state indices of the independent subsystems of ``x' = A x``: the connected components of ``A``'s
    nonzero pattern. For the spindle (eq. 21): the hub's axial motion with the n = 0 modes, its rocking with
    the n = 1 modes, and each disk's n >= 2 cos/sin pair (at rest, without gyroscopic coupling, the rocking
    planes and the cos and sin modes separate too). Kept per pattern (read-only arrays): every speed of a
    spinning model has the same one."""
    pattern = (a != 0.0) | (a.T != 0.0)
    return list(_pattern_blocks(pattern.tobytes(), len(a)))


@functools.lru_cache(maxsize=8)
def _pattern_blocks(pattern_bytes: bytes, n: int) -> tuple[npt.NDArray[np.int64], ...]:
    """:func:`decoupled_blocks` of the symmetric nonzero pattern ``pattern_bytes`` (``n x n`` booleans)."""
    pattern = np.frombuffer(pattern_bytes, dtype=bool).reshape(n, n)
    reach = (pattern | np.eye(n, dtype=bool)).astype(float)
    while True:                      # transitive closure by squaring: log2(n) products at most
        wider = (reach @ reach > 0.0).astype(float)
        if np.array_equal(wider, reach):
            break
        reach = wider
    label = np.argmax(reach, axis=1)          # the lowest state index of each state's block
    blocks = tuple(np.flatnonzero(label == k) for k in np.unique(label))
    for idx in blocks:
        idx.setflags(write=False)
    return blocks


def modal_basis(a: FloatArray, *, max_condition: float = MAX_CONDITION) -> ModalBasis | None:
    """Diagonalise the real matrix ``a``, block by block (:func:`decoupled_blocks`); None when its
    eigenvectors are too ill-conditioned for that.

    Parameters
    ----------
    a : (n, n) ndarray
    max_condition : float
        Largest accepted condition number of the row-equilibrated eigenvector matrix.
    """
    n = len(a)
    lam = np.empty(n, dtype=complex)
    v_eq, v_inv = np.zeros((n, n), dtype=complex), np.zeros((n, n), dtype=complex)
    rows = np.empty(n)
    blocks = decoupled_blocks(a)
    sizes = np.array([len(idx) for idx in blocks])
    first_col = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    for size in np.unique(sizes):          # blocks of one size in one stacked call
        which = np.flatnonzero(sizes == size)
        idx = np.array([blocks[k] for k in which])                       # (n_blocks, size)
        cols = first_col[which][:, None] + np.arange(size)[None, :]
        lam_b, v_b = np.linalg.eig(a[idx[:, :, None], idx[:, None, :]])
        rows_b = np.linalg.norm(v_b, axis=2)
        if not np.all(np.isfinite(lam_b)) or not np.all(rows_b > 0.0):
            return None
        v_b = v_b / rows_b[:, :, None]
        v_b /= np.linalg.norm(v_b, axis=1)[:, None, :]
        try:
            inv_b = np.linalg.inv(v_b)
        except np.linalg.LinAlgError:
            return None
        lam[cols], rows[idx] = lam_b, rows_b
        v_eq[idx[:, :, None], cols[:, None, :]] = v_b
        v_inv[cols[:, :, None], idx[:, None, :]] = inv_b
    condition = float(np.linalg.norm(v_eq, 1) * np.linalg.norm(v_inv, 1))
    if not condition <= max_condition:
        return None
    keep = lam.imag >= 0.0          # LAPACK returns real eigenvalues with Im exactly 0 and exact conjugate pairs
    weight = np.where(lam[keep].imag > 0.0, 2.0, 1.0)
    return ModalBasis(eigenvalues=lam[keep], vectors=v_eq[:, keep] * rows[:, None] * weight,
                      inverse=v_inv[keep] / rows[None, :], condition=condition)


def foh_gains(eigenvalues: ComplexArray, dt: float) -> tuple[ComplexArray, ComplexArray, ComplexArray]:
    """``(e^(lambda h), h (phi_1 - phi_2)(lambda h), h phi_2(lambda h))`` per mode for the step ``h = dt``:
    the multipliers of ``z_(k-1)``, ``b u_(k-1)`` and ``b u_k`` (module docstring)."""
    s = np.asarray(eigenvalues, dtype=complex) * dt
    phi1, phi2 = np.empty_like(s), np.empty_like(s)
    small = np.abs(s) < _SERIES_RADIUS
    big = s[~small]
    e = np.exp(big)
    phi1[~small] = (e - 1.0) / big
    phi2[~small] = (e - 1.0 - big) / big**2
    # phi_1 = sum s^k / (k+1)!, phi_2 = sum s^k / (k+2)!
    s_powers = np.cumprod(np.column_stack([np.ones(small.sum()), np.repeat(s[small, None], _SERIES_TERMS - 1, 1)]), 1)
    phi1[small] = s_powers @ _SERIES_1
    phi2[small] = s_powers @ _SERIES_2
    return np.exp(s), dt * (phi1 - phi2), dt * phi2


def _power_factors(exponent: ComplexArray, n: int) -> tuple[ComplexArray, ComplexArray]:
    """``(P[r], P[B q])`` for ``r < B = min(64, n)`` and the ``q`` of ``k = 0..n-1``: the factors of :func:`powers`."""
    block = max(1, min(64, n))
    fine = np.exp(np.arange(block)[:, None] * exponent[None, :])
    coarse = np.exp(block * np.arange(-(-n // block))[:, None] * exponent[None, :])
    return fine, coarse


def powers(exponent: ComplexArray, n: int) -> ComplexArray:
    """``P[k] = exp(k exponent)`` for ``k = 0..n-1``: ``(n, len(exponent))``, built as
    ``P[64 q + r] = P[64 q] P[r]`` (2 x 64 exponentials per column instead of ``n``; none beyond ``n``)."""
    exponent = np.asarray(exponent)
    fine, coarse = _power_factors(exponent, n)
    return (coarse[:, None, :] * fine[None, :, :]).reshape(-1, len(exponent))[:n]


def decay_table(exponent: ComplexArray, cv: ComplexArray) -> FloatArray:
    """The free response of the outputs over ``B = DECAY_BLOCK`` steps, for :func:`modal_outputs`:
    ``T`` of shape ``(2 n_modes, B n_out)``, with ``cv`` the outputs' modal matrix ``C V`` (``(n_out, n_modes)``),
    such that ``y_(B q + r) = Re(cv e^((B q + r) exponent) z)`` is row ``q``, columns ``r n_out .. (r + 1) n_out``
    of ``(e^(B q exponent) z).view(float) @ T``."""
    n_out, n_modes = cv.shape
    step = np.exp(np.arange(DECAY_BLOCK)[None, :] * exponent[:, None])      # (n_modes, B)
    s_re, s_im = step.real[:, :, None], step.imag[:, :, None]
    c_re, c_im = cv.real.T[:, None, :], cv.imag.T[:, None, :]
    table = np.empty((n_modes, 2, DECAY_BLOCK, n_out))     # rows: Re and -Im of step * cv, per mode
    np.multiply(s_re, c_re, out=table[:, 0])
    table[:, 0] -= s_im * c_im
    np.multiply(s_re, c_im, out=table[:, 1])
    table[:, 1] += s_im * c_re
    table[:, 1] *= -1.0
    return table.reshape(2 * n_modes, DECAY_BLOCK * n_out)


def _free_outputs(exponent: ComplexArray, z_first: ComplexArray, table: FloatArray, out: FloatArray,
                  n: int) -> None:
    """``out[j] = Re(cv e^(j exponent) z_first)`` for ``j = 0..n-1``, with ``table = decay_table(exponent, cv)``;
    ``out`` (C-contiguous) has room for ``n`` rounded up to whole blocks (the extra rows are overwritten)."""
    if n <= 0:
        return
    n_blocks = -(-n // DECAY_BLOCK)
    if not np.any(z_first):
        out[:n] = 0.0
        return
    coarse = powers(DECAY_BLOCK * exponent, n_blocks) * z_first
    np.matmul(coarse.view(float), table, out=out[:DECAY_BLOCK * n_blocks].reshape(n_blocks, table.shape[1]))


def sum_of_exponentials(exponent: ComplexArray, amplitudes: ComplexArray, n: int) -> FloatArray:
    """``y_k = Re(sum_c amplitudes[c] e^(k exponent[c]))`` for ``k = 0..n-1``: ``(n, n_out)`` from ``amplitudes``
    of shape ``(len(exponent), n_out)``, a block of ``DECAY_BLOCK`` steps at a time (:func:`decay_table`,
    one real product for all blocks)."""
    y = np.empty((n + DECAY_BLOCK, amplitudes.shape[1]))
    _free_outputs(exponent, np.ones(len(exponent), dtype=complex), decay_table(exponent, amplitudes.T), y, n)
    return y[:n]


def scaled_chunk(exponent: ComplexArray) -> int:
    """The chunk ``L`` of :func:`filter_modes`: ``e^(L |Re exponent|)`` stays below ``e^100`` (no overflow), at most 1024."""
    decay = float(np.max(np.abs(exponent.real)))
    return int(min(_MAX_CHUNK, max(1.0, _SCALED_RANGE / decay))) if decay > 0.0 else _MAX_CHUNK


def scaled_sum_tables(exponent: ComplexArray, n_steps: int | None = None) -> tuple[ComplexArray, ComplexArray]:
    """``(e^(j exponent), e^(-j exponent))`` for ``j = 1..L``, ``L`` the :func:`scaled_chunk` (no more than
    ``n_steps`` when given: a drive of ``n_steps`` is one chunk of that length, the same numbers)."""
    length = scaled_chunk(exponent) if n_steps is None else min(scaled_chunk(exponent), max(1, n_steps))
    return powers(exponent, length + 1)[1:], powers(-exponent, length + 1)[1:]


def filter_modes(exponent: ComplexArray, drive: ComplexArray, z0: ComplexArray,
                 tables: Callable[[int], tuple[ComplexArray, ComplexArray]] | None = None) -> ComplexArray:
    """``z_k = e^exponent z_(k-1) + drive[k - 1]`` for ``k = 1..len(drive)`` from ``z0``: ``(len(drive), n_modes)``.

    All modes at once, as a scaled running sum: over a chunk of ``L`` steps from ``z_c``,
    ``z_(c+j) = e^(j exponent) (z_c + sum_(i=1..j) e^(-i exponent) d_(c+i))``, one cumulative sum per chunk
    (``tables(n)`` gives :func:`scaled_sum_tables` of ``exponent`` for ``n`` steps, e.g. from a cache). The round-off stays that
    of the plain recursion, a few ulps of the response per step; a few steps take the plain recursion.
    """
    n = len(drive)
    out = np.empty_like(drive)
    if n < _SHORT_SPAN:
        z, lam_d = z0, np.exp(exponent)
        for k in range(n):
            z = lam_d * z + drive[k]
            out[k] = z
        return out
    up, down = scaled_sum_tables(exponent, n) if tables is None else tables(n)
    chunk = len(up)
    z = z0
    for c0 in range(0, n, chunk):
        m = min(chunk, n - c0)
        scaled = drive[c0:c0 + m] * down[:m]
        np.cumsum(scaled, axis=0, out=scaled)
        scaled += z
        np.multiply(scaled, up[:m], out=out[c0:c0 + m])
        z = out[c0 + m - 1]
    return out


def modal_outputs(exponent: ComplexArray, z0: ComplexArray, n: int, drive: ComplexArray, start: int,
                  cv: ComplexArray, table: FloatArray, stride: int = 1,
                  tables: Callable[[int], tuple[ComplexArray, ComplexArray]] | None = None
                  ) -> tuple[FloatArray, ComplexArray]:
    """Outputs ``y_k = Re(cv z_k)`` at ``k = 0, stride, 2 stride, .., n`` of the modal recursion
    ``z_k = e^exponent z_(k-1) + d_k`` from ``z0``, and ``z_n``.

    ``d_k = drive[k - 1 - start]`` for ``start < k <= start + len(drive)`` and zero elsewhere: there the
    recursion runs (:func:`filter_modes`; ``tables`` see there); before and after, the modes decay freely
    and the outputs come in closed form from ``table = decay_table(stride * exponent, cv)``.
    """
    n_rows = n // stride + 1
    y = np.empty((n_rows + DECAY_BLOCK, len(cv)))   # room for whole blocks of the free decay
    end = start + len(drive)
    head = start // stride + 1                  # rows with k <= start
    _free_outputs(stride * exponent, z0, table, y, head)
    z_start = np.exp(start * exponent) * z0
    z_span = filter_modes(exponent, drive, z_start, tables)
    first = -(start + 1) % stride               # the first k > start on the output grid, less start + 1
    rows = np.ascontiguousarray(z_span[first::stride])
    y[head:head + len(rows)] = rows.view(float) @ table[:, :len(cv)]
    z_end = z_span[-1] if len(drive) else z_start
    tail = -(-(end + 1) // stride)              # the first row with k > end
    _free_outputs(stride * exponent, np.exp((tail * stride - end) * exponent) * z_end, table, y[tail:],
                  n_rows - tail)
    return y[:n_rows], np.exp((n - end) * exponent) * z_end


def active_span(u: FloatArray, u_before: FloatArray) -> tuple[int, int]:
    """``(start, end)``: the steps ``start..end-1`` whose hold interval (from the previous sample, the
    first from ``u_before``) has a non-zero input; ``(0, 0)`` when there is none."""
    nonzero = np.any(u != 0.0, axis=1)
    step = nonzero.copy()
    step[0] |= bool(np.any(u_before != 0.0))
    step[1:] |= nonzero[:-1]
    idx = np.flatnonzero(step)
    return (int(idx[0]), int(idx[-1]) + 1) if len(idx) else (0, 0)
