"""Modal parameters (poles, residues) from an estimated FRF: a local rational-fraction fit per band.

Method
------
In a band ``[f_lo, f_hi]`` around one or a few peaks the receptance is modelled as ``m`` modes
with positive frequency plus a straight-line residual, which collects the conjugate poles and the
modes outside the band::

    H(w) ~= sum_k r_k / (i w - lambda_k) + a + b w                              (1)

Written in the local variable ``x = (w - w_c) / w_h`` (band centre ``w_c``, half width ``w_h``),
(1) is a rational function ``N(x) / D(x)`` with complex coefficients, ``D`` monic of degree ``m``
and ``N`` of degree ``m + 1``. The coefficients are found by the Sanathanan-Koerner iteration [1]_:
each pass solves the *linear* least-squares problem

    min  sum_j | N(x_j) - H_j D(x_j) |^2 / |D_prev(x_j)|^2

(the first pass with ``D_prev = 1``, Levy's method [2]_), which converges to the output-error fit
``min sum |H_j - N/D|^2`` as ``D`` settles. The poles ``lambda_k = i (w_c + w_h x_k)`` follow from
the roots ``x_k`` of ``D`` (stable poles have ``Im x_k > 0``), then the residues, ``a`` and ``b``
from (1) by linear least squares with the poles fixed. This is a single-input single-output,
band-limited form of the rational-fraction polynomial method of Richardson & Formenti [3]_.

:func:`fit_bands` fits several bands of one FRF at once: each pass solves the bands' problems as
one stack (zero-padded to the largest; a band's fit does not depend on the others), the
least-squares answers through the SVD, as ``np.linalg.lstsq`` gives them; :func:`fit_poles` is
the one-band case.

If the estimate used an exponential window of time constant ``tau`` (on force and response alike),
its poles are those of the true system shifted by ``-1/tau``, exactly; they are moved back,
``lambda = lambda_w + 1/tau`` (:func:`~hdd_spindle_sim.analysis.windows.exponential_window_pole_correction`).

A pole's damped frequency is ``Im(lambda) / 2 pi`` [Hz] (what a model eigenvalue gives in
:class:`~hdd_spindle_sim.solve.modal.Modes`), its damping ratio ``-Re(lambda) / |lambda|``.

References
----------
.. [1] C. K. Sanathanan, J. Koerner, "Transfer function synthesis as a ratio of two complex
   polynomials", IEEE Trans. Automatic Control 8 (1963) 56-58.
.. [2] E. C. Levy, "Complex-curve fitting", IRE Trans. Automatic Control AC-4 (1959) 37-43.
.. [3] M. H. Richardson, D. L. Formenti, "Parameter estimation from frequency response
   measurements using rational fraction polynomials", Proc. 1st IMAC (1982) 167-181.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hdd_spindle_sim.analysis.windows import exponential_window_pole_correction
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.units import TWO_PI

__all__ = ["ModalFit", "fit_poles"]


@dataclass(frozen=True, eq=False)
class ModalFit:
    """Poles and residues identified in one band, ascending in frequency.

    Attributes
    ----------
    pole_rad_s : (n,) complex ndarray [rad/s]
        ``lambda_k = -zeta w_n + i w_d`` (window-corrected if a window was given).
    frequency_hz : (n,) ndarray [Hz]
        Damped frequency ``Im(lambda) / 2 pi``.
    damping_ratio : (n,) ndarray [-]
        ``-Re(lambda) / |lambda|``.
    residue_m_per_n_s : (n,) complex ndarray [m/(N s)]
        ``r_k`` of eq. (1) (of the windowed FRF when a window was given).
    band_hz : tuple of float
        The band fitted [Hz].
    relative_rms_error : float
        ``rms(H - H_fit) / rms(H)`` over the band.
    """

    pole_rad_s: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    residue_m_per_n_s: np.ndarray
    band_hz: tuple[float, float]
    relative_rms_error: float

    def __len__(self) -> int:
        return len(self.pole_rad_s)


_MAX_MODES = 8


def _check_band(band_hz, n_modes) -> tuple[float, float]:
    if int(n_modes) != n_modes or not 1 <= n_modes <= _MAX_MODES:
        raise ConfigError(f"n_modes={n_modes!r}: must be an integer in [1, {_MAX_MODES}]")
    lo, hi = (float(v) for v in band_hz)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo < hi):
        raise ConfigError(f"band_hz={band_hz!r}: must be (f_lo, f_hi) with 0 <= f_lo < f_hi")
    return lo, hi


def _solve_ls(a: np.ndarray, b: np.ndarray, weight: np.ndarray, n_rows: np.ndarray,
              pad: np.ndarray) -> np.ndarray:
    """Weighted linear least squares ``min |diag(weight) (a x - b)|`` for a stack of problems.

    ``a`` ``(g, L, C)``, ``b`` and ``weight`` ``(g, L)``; problem ``k`` has ``n_rows[k]`` lines, the
    rest zero-padded (weight 0), and its unknowns where ``pad[k]`` (``(g, C)`` bool) is set are
    padding too (columns of zeros in ``a``). Columns are scaled to unit norm; the answer is the
    minimum-norm one through the SVD with ``np.linalg.lstsq``'s cutoff (singular values below
    ``eps max(rows, unknowns)`` times the largest count as zero): a padded unknown comes out 0, and
    a problem gets the answer ``lstsq`` gives it alone, to round-off.
    """
    aw = a * weight[..., None]
    scale = np.sqrt(np.einsum("glc,glc->gc", aw.conj(), aw).real)
    scale[scale == 0] = 1.0
    u, s, vh = np.linalg.svd(aw / scale[:, None, :], full_matrices=False)
    n_unknowns = pad.shape[1] - np.count_nonzero(pad, axis=1)
    cutoff = np.finfo(float).eps * np.maximum(n_rows, n_unknowns)[:, None] * s[:, :1]
    s_inv = np.divide(1.0, s, out=np.zeros_like(s), where=s > cutoff)
    ub = np.einsum("glc,gl->gc", u.conj(), b * weight)
    return np.einsum("gcd,gc->gd", vh.conj(), s_inv * ub) / scale


def _powers(x: np.ndarray, degree: int) -> np.ndarray:
    """``(g, L, degree + 1)``: ``x^0 .. x^degree`` of every line."""
    out = np.empty(x.shape + (degree + 1,), dtype=x.dtype)
    out[..., 0] = 1.0
    if degree:
        out[..., 1:] = x[..., None]
        np.multiply.accumulate(out[..., 1:], axis=-1, out=out[..., 1:])
    return out


def _monic_roots(low: np.ndarray) -> np.ndarray:
    """Roots of ``x^m + sum_j low[j] x^j`` (``np.roots``; none when a coefficient is not finite)."""
    if not np.all(np.isfinite(low)):
        return np.zeros(0, dtype=complex)
    if len(low) == 1:
        return -low.astype(complex)
    return np.roots(np.concatenate([[1.0], low[::-1]]))


def fit_poles(frequency_hz: npt.ArrayLike, H: npt.ArrayLike, *, band_hz: tuple[float, float], n_modes: int = 1,
              n_iterations: int = 20, weights: npt.ArrayLike | None = None,
              exponential_tau_s: float | None = None) -> ModalFit:
    """Fit ``n_modes`` poles to the FRF ``H`` in ``band_hz`` (module notes, eq. 1).

    Parameters
    ----------
    frequency_hz : (n_freq,) array_like [Hz]
    H : (n_freq,) complex array_like [m/N]
        One FRF, e.g. ``estimate.H[0, 0]``.
    band_hz : (float, float)
        ``(f_lo, f_hi)`` [Hz]; needs at least ``2 n_modes + 3`` lines.
    n_modes : int, optional
        Number of positive-frequency poles in the band.
    n_iterations : int, optional
        Sanathanan-Koerner passes (the first is Levy's linear fit).
    weights : (n_freq,) array_like, optional
        Per-line weights, e.g. the coherence; default 1.
    exponential_tau_s : float, optional
        Time constant of an exponential window applied to the records [s]; undone on the poles.

    Returns
    -------
    ModalFit
        Only stable poles (``Re lambda < 0``) inside the band are kept.

    Raises
    ------
    ConfigError
        Bad band or mode count, too few lines in the band.
    """
    got = fit_bands(frequency_hz, H, [band_hz], [n_modes], n_iterations=n_iterations, weights=weights,
                    exponential_tau_s=exponential_tau_s)[0]
    if isinstance(got, ConfigError):
        raise got
    return got


def fit_bands(frequency_hz: npt.ArrayLike, H: npt.ArrayLike, bands_hz: list[tuple[float, float]],
              n_modes: list[int], *, n_iterations: int = 20, weights: npt.ArrayLike | None = None,
              exponential_tau_s: float | None = None) -> list[ModalFit | ConfigError]:
    """:func:`fit_poles` in several bands of one FRF at once (``n_modes[k]`` poles in ``bands_hz[k]``).

    The bands' least-squares problems are solved as one stack per Sanathanan-Koerner pass, each band
    iterating until its own denominator settles, so a band's fit does not depend on the others. Per
    band: its :class:`ModalFit`, or the :class:`~hdd_spindle_sim.errors.ConfigError` :func:`fit_poles`
    raises for it (too few lines, a pole the window correction refuses).
    """
    f = np.asarray(frequency_hz, dtype=float)
    h_all = np.asarray(H, dtype=complex).reshape(-1)
    if h_all.shape != f.shape:
        raise ConfigError(f"H.shape={np.shape(H)}: must be (n_freq,)=({len(f)},)")
    if len(bands_hz) != len(n_modes):
        raise ConfigError(f"n_modes: {len(n_modes)} counts for {len(bands_hz)} bands")
    wt_all = None if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    finite = np.isfinite(h_all)
    out: list[ModalFit | ConfigError | None] = [None] * len(bands_hz)
    lines = []
    for k, (band, m) in enumerate(zip(bands_hz, n_modes)):
        try:
            lo, hi = _check_band(band, m)
        except ConfigError as err:
            out[k] = err
            continue
        sel = np.flatnonzero((f >= lo) & (f <= hi) & finite)
        if sel.size < 2 * m + 3:
            out[k] = ConfigError(f"band_hz=({lo:g}, {hi:g}): holds {sel.size} lines; need >= {2 * m + 3} "
                                 f"for n_modes={m}")
            continue
        lines.append((k, (lo, hi), int(m), sel))
    if lines:
        fits = _fit_stack(f, h_all, wt_all, lines, n_iterations, exponential_tau_s)
        for (k, *_), fit in zip(lines, fits):
            out[k] = fit
    return out


def _fit_stack(f, h_all, wt_all, lines, n_iterations, tau) -> list[ModalFit | ConfigError]:
    """The fits of :func:`fit_bands`: ``lines`` holds ``(index, band, n_modes, line indices)`` per band."""
    g, n_max = len(lines), max(len(s) for *_, s in lines)
    m = np.array([mk for _, _, mk, _ in lines])
    n_lines = np.array([len(s) for *_, s in lines])
    m_max = int(m.max())
    w, h, wt = np.zeros((g, n_max)), np.zeros((g, n_max), dtype=complex), np.zeros((g, n_max))
    for k, (_, _, _, sel) in enumerate(lines):
        w[k, : sel.size] = TWO_PI * f[sel]
        h[k, : sel.size] = h_all[sel]
        wt[k, : sel.size] = 1.0 if wt_all is None else wt_all[sel]
    valid = np.arange(n_max) < n_lines[:, None]
    w_lo, w_hi = w[:, 0], w[np.arange(g), n_lines - 1]
    wc, wh = 0.5 * (w_lo + w_hi), 0.5 * (w_hi - w_lo)
    x = np.where(valid, (w - wc[:, None]) / wh[:, None], 0.0)
    # N(x) - H (x^m + sum d_j x^j) = 0  ->  [vn, -H vd] [n; d] = H x^m, a band's columns past its own
    # degrees zero (its N has degree m + 1, its D is monic of degree m); only the weights change per pass
    xp = _powers(x, m_max + 1)
    deg = np.arange(m_max + 2)
    vn = np.where(deg <= m[:, None, None] + 1, xp, 0.0)
    vd = np.where(deg[:m_max] < m[:, None, None], xp[..., :m_max], 0.0)
    a = np.concatenate([vn, -h[..., None] * vd], axis=-1)
    x_m = xp[np.arange(g)[:, None], np.arange(n_max)[None, :], m[:, None]]
    rhs = h * x_m
    pad = np.concatenate([deg[None, :] > m[:, None] + 1, deg[None, :m_max] >= m[:, None]], axis=1)
    d_prev = np.ones((g, n_max), dtype=complex)
    d_coef = np.zeros((g, m_max), dtype=complex)
    todo = np.arange(g)
    for _ in range(max(1, int(n_iterations))):
        weight = np.divide(wt[todo], np.abs(d_prev[todo]), out=np.zeros((todo.size, n_max)), where=valid[todo])
        new = _solve_ls(a[todo], rhs[todo], weight, n_lines[todo], pad[todo])[:, m_max + 2:]
        d_prev[todo] = x_m[todo] + np.einsum("glj,gj->gl", vd[todo], new)
        settled = np.all(np.abs(new - d_coef[todo]) <= 1e-12 + 1e-10 * np.abs(d_coef[todo]), axis=1)
        d_coef[todo] = new
        todo = todo[~settled]
        if not todo.size:
            break
    lam_of = []
    for k in range(g):
        lam = 1j * (wc[k] + wh[k] * _monic_roots(d_coef[k, : m[k]]))
        lam = lam[(lam.real < 0) & (lam.imag >= w_lo[k]) & (lam.imag <= w_hi[k])]
        lam_of.append(lam[np.argsort(lam.imag)])
    # residues, a and b with the poles fixed
    basis = np.zeros((g, n_max, m_max + 2), dtype=complex)
    for k, lam in enumerate(lam_of):
        basis[k, :, : lam.size] = 1.0 / (1j * w[k, :, None] - lam[None, :])
        basis[k, :, m_max] = 1.0
        basis[k, :, m_max + 1] = w[k] / wh[k]
    basis[~valid] = 0.0
    n_lam = np.array([lam.size for lam in lam_of])
    pad = np.concatenate([np.arange(m_max)[None, :] >= n_lam[:, None], np.zeros((g, 2), dtype=bool)], axis=1)
    coef = _solve_ls(basis, h, wt, n_lines, pad)
    resid = np.where(valid, h - np.einsum("glc,gc->gl", basis, coef), 0.0)
    err = np.sqrt(np.sum(np.abs(resid) ** 2, axis=1) / np.sum(np.abs(h) ** 2, axis=1))
    fits: list[ModalFit | ConfigError] = []
    for k, (lam, (_, band, _, _)) in enumerate(zip(lam_of, lines)):
        if tau is not None and len(lam):
            try:
                lam = np.asarray(exponential_window_pole_correction(lam, tau), dtype=complex)
            except ConfigError as e:
                fits.append(e)
                continue
        fits.append(ModalFit(pole_rad_s=lam, frequency_hz=lam.imag / TWO_PI, damping_ratio=-lam.real / np.abs(lam),
                             residue_m_per_n_s=coef[k, : len(lam)], band_hz=band, relative_rms_error=float(err[k])))
    return fits
