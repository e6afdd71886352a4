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


def _vander(x: np.ndarray, degree: int) -> np.ndarray:
    """Columns ``x^0 .. x^degree``."""
    return np.vander(x, degree + 1, increasing=True)


def _monic_roots(low: np.ndarray) -> np.ndarray:
    """Roots of ``x^m + sum_j low[j] x^j``: ``np.roots`` of its coefficients; for ``m = 1`` the one root
    ``np.roots`` finds (the element of its 1 x 1 companion matrix, ``-low[0] / 1``) without the eigensolver."""
    p = np.concatenate([[1.0], low[::-1]])
    if len(low) == 1 and np.isfinite(p[1]) and p[1] != 0:
        return -p[1:] / p[0]
    return np.roots(p)


def _solve_ls(a: np.ndarray, b: np.ndarray, weight: np.ndarray) -> np.ndarray:
    aw = a * weight[:, None]
    scale = np.sqrt(np.add.reduce((aw.conj() * aw).real, axis=0))   # np.linalg.norm(aw, axis=0), without its overhead
    scale[scale == 0] = 1.0
    sol, *_ = np.linalg.lstsq(aw / scale, b * weight, rcond=None)
    return sol / scale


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
    if int(n_modes) != n_modes or not 1 <= n_modes <= 8:
        raise ConfigError(f"n_modes={n_modes!r}: must be an integer in [1, 8]")
    lo, hi = (float(v) for v in band_hz)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo < hi):
        raise ConfigError(f"band_hz={band_hz!r}: must be (f_lo, f_hi) with 0 <= f_lo < f_hi")
    f = np.asarray(frequency_hz, dtype=float)
    h_all = np.asarray(H, dtype=complex).reshape(-1)
    if h_all.shape != f.shape:
        raise ConfigError(f"H.shape={np.shape(H)}: must be (n_freq,)=({len(f)},)")
    sel = (f >= lo) & (f <= hi) & np.isfinite(h_all)
    n_lines = int(np.count_nonzero(sel))
    if n_lines < 2 * n_modes + 3:
        raise ConfigError(f"band_hz=({lo:g}, {hi:g}): holds {n_lines} lines; need >= {2 * n_modes + 3} "
                          f"for n_modes={n_modes}")
    w = TWO_PI * f[sel]
    h = h_all[sel]
    wt = np.ones(n_lines) if weights is None else np.asarray(weights, dtype=float).reshape(-1)[sel]
    wc, wh = 0.5 * (w[0] + w[-1]), 0.5 * (w[-1] - w[0])
    x = (w - wc) / wh
    m = int(n_modes)
    vn = _vander(x, m + 1)                      # N: degree m + 1
    vd = np.ascontiguousarray(vn[:, :m])        # D: monic degree m -> unknown low coefficients (x^0 .. x^(m-1))
    d_prev = np.ones(n_lines, dtype=complex)
    d_coef = np.zeros(m, dtype=complex)
    # N(x) - H (x^m + sum d_j x^j) = 0  ->  [vn, -H vd] [n; d] = H x^m; only the weights change per pass
    a = np.hstack([vn, -h[:, None] * vd])
    x_m = x**m
    rhs = h * x_m
    for _ in range(max(1, int(n_iterations))):
        sol = _solve_ls(a, rhs, wt / np.abs(d_prev))
        new = sol[m + 2:]
        d_prev = x_m + vd @ new
        if (np.abs(new - d_coef) <= 1e-12 + 1e-10 * np.abs(d_coef)).all():   # np.allclose, without its overhead
            d_coef = new
            break
        d_coef = new
    roots_x = _monic_roots(d_coef)
    lam = 1j * (wc + wh * roots_x)
    keep = (lam.real < 0) & (lam.imag >= w[0]) & (lam.imag <= w[-1])
    lam = lam[keep]
    lam = lam[np.argsort(lam.imag)]
    # residues, a and b with the poles fixed
    basis = np.column_stack([1.0 / (1j * w[:, None] - lam[None, :]), np.ones(n_lines), w / wh])
    coef = _solve_ls(basis, h, wt)
    fit = basis @ coef
    err = float(np.sqrt(np.mean(np.abs(h - fit) ** 2) / np.mean(np.abs(h) ** 2)))
    residues = coef[: len(lam)]
    if exponential_tau_s is not None and len(lam):
        lam = np.asarray(exponential_window_pole_correction(lam, exponential_tau_s), dtype=complex)
    return ModalFit(pole_rad_s=lam, frequency_hz=lam.imag / TWO_PI, damping_ratio=-lam.real / np.abs(lam),
                    residue_m_per_n_s=residues, band_hz=(lo, hi), relative_rms_error=err)
