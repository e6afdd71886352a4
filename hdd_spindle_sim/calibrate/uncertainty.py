"""Standard errors, misfit and whiteness of a calibration: a sandwich covariance over resonance bands.

Why not ``s^2 (J^T J)^-1``: that formula holds for ``m`` independent residuals of one variance.
Here they are not independent: the FRF lines of a band are one measurement of one resonance (the
exponential window correlates neighbouring lines, and a model resonance a little off leaves one
pattern over all of them); an identified pole is computed from the same lines as its band's FRF
residuals, so the pole and FRF groups count the same data twice; and a model that lacks something
(model-form error) leaves residuals that change smoothly with speed along each mode's track. The
``m - n`` degrees of freedom then count thousands of observations where far fewer independent ones
exist, and the standard errors come out far too small (on a 94-step bag, a relative error of 2.5e-6
on the disk density where the estimate was 3e-4 off).

:func:`robust_covariance` is the sandwich (heteroskedasticity- and autocorrelation-consistent)
estimator [1]_, [2]_ in its cluster-jackknife form (CV3) [5]_::

    cov = (G - 1) / G  sum_{b,b'} k_bb' delta_b delta_b'^T,
    delta_b = (J^T J - J_b^T J_b)^-1 g_b,   g_b = J_b^T r_b,

(``delta_b`` the change of the estimate when cluster ``b`` is left out, to first order; with
``J^T J`` in place of ``J^T J - J_b^T J_b`` this is the plain sandwich
``(J^T J)^-1 (sum k g g^T) (J^T J)^-1``, which comes out too small when a few clusters carry most of
what is known of a parameter, as a few resonance bands do of a bearing stiffness),

``J``, ``r`` the scaled Jacobian and residual at the solution, with one *cluster* ``b`` per
resonance band: its FRF lines and the poles identified from them. Noise in different bands is
independent (other frequency lines, or other hammer records at another speed), so clusters of
different mode tracks are taken as uncorrelated. Along one mode track (the bands with the same
mode labels, over speed) the Bartlett kernel ``k = max(0, 1 - |i - i'| / (L + 1))`` of the
speed-index distance keeps the correlation over speed that model-form error brings [3]_; the
bandwidth ``L`` is Andrews' AR(1) plug-in ``1.1447 (alpha T)^(1/3)``,
``alpha = 4 rho^2 / ((1 - rho)^2 (1 + rho)^2)`` [4]_, with ``rho`` the lag-1 autocorrelation of
:func:`score_whiteness` and ``T`` the longest track. The 95 % interval uses Student's t with
``G / (L + 1) - 1`` degrees of freedom (at least 1; ``G`` bands), as for cluster-robust errors
with few clusters [5]_.

:func:`score_whiteness` tests the clusters' scores for correlation over speed: with ``u_b`` the
scores whitened by their sample covariance (``sum_b u_b u_b^T = G I``), the lag-1 autocorrelation
along the tracks is ``rho = sum_pairs u_b . u_b' / (n G)`` over the pairs of neighbouring speeds of
one track; independent scores give ``rho ~ N(0, P / (n G^2))`` for ``P`` pairs (``z`` below), and
the one-sided p-value of positive correlation is that of a permutation test (the scores shuffled
over the bands ``N_PERMUTATIONS`` times, seeded), exact for exchangeable scores however heavy
their tails (a few bands carry most of what is known of a stiffness) [10]_. A score is the
residual projected on what the parameters change, so this is the correlation that biases the
estimates and the plain standard errors.

:func:`frf_misfit` compares the FRF residual with the noise the measurement's coherence implies:
an ``n_d``-average H1 estimate is the least-squares regression of the response spectra on the
force spectra, whose variance is ``var H = |H|^2 (1 - gamma^2) / (gamma^2 (n_d - 1))`` (complex;
half of it in each of the real and imaginary parts) [6]_, [7]_. Output noise (the vibrometer's)
makes ``|H|^2 (1 - gamma^2) / gamma^2`` the noise spectrum over the force spectrum, smooth in
frequency, so it is pooled over each band's lines (their median, over the median of the estimate's
law ``chi2_{2(n_d - 1)} / (2 (n_d - 1))``: robust to a bearing tone leaking past its masked lines);
the normalised residual
``(H_model - H_measured) / sqrt(var H / 2)`` (real and imaginary parts) has unit variance when the
model holds, and its mean square over the lines, over ``2 n_lines - n`` degrees of freedom, is the
reduced chi-square. One average (coherence identically 1) gives no noise reference.

The sandwich sees how much the bands disagree about the parameters; a misfit that all bands share
(a measurement chain that biases every resonance alike) leaves the scores, which sum to zero at the
solution, no spread to show. With a noise reference, the standard errors are therefore also
widened by the Birge ratio ``sqrt(chi2_red)`` when it exceeds 1 (:func:`widened`) [8]_, [9]_, and
the result carries a one-line model-form warning when the reduced chi-square exceeds
``MISFIT_CHI2_LIMIT``, or when the scores are correlated over speed both significantly (p-value
below ``WHITENESS_P_LIMIT``) and strongly (lag-1 at least ``WHITENESS_LAG1_LIMIT``: a variance of
their sum ``(1 + rho) / (1 - rho)``, 3 or more times what independent speeds give). A weak
correlation is common even when the spindle model is right (the simulated rig's own deviations from
the analytic receptance, about 1e-4 of it, change slowly with speed) and the kernel's bandwidth
already takes it into the standard errors.

References
----------
.. [1] H. White, "Maximum likelihood estimation of misspecified models", *Econometrica* 50 (1982) 1-25.
.. [2] J. C. Driscoll, A. C. Kraay, "Consistent covariance matrix estimation with spatially dependent
   panel data", *Rev. Econ. Stat.* 80 (1998) 549-560.
.. [3] W. K. Newey, K. D. West, "A simple, positive semi-definite, heteroskedasticity and
   autocorrelation consistent covariance matrix", *Econometrica* 55 (1987) 703-708.
.. [4] D. W. K. Andrews, "Heteroskedasticity and autocorrelation consistent covariance matrix
   estimation", *Econometrica* 59 (1991) 817-858 (eq. 6.4, the Bartlett kernel's AR(1) plug-in).
.. [5] J. G. MacKinnon, M. Ø. Nielsen, M. D. Webb, "Cluster-robust inference: a guide to empirical
   practice", *J. Econometrics* 232 (2023) 272-299 (sec. 3.3: CV3, the cluster jackknife; t(G - 1)).
.. [6] J. S. Bendat, A. G. Piersol, *Random Data: Analysis and Measurement Procedures*, 4th ed.,
   Wiley, 2010 (sec. 9.2: random error of frequency response estimates).
.. [7] R. Pintelon, J. Schoukens, *System Identification: A Frequency Domain Approach*, 2nd ed.,
   Wiley-IEEE Press, 2012 (sec. 2.4: the sample variance of an averaged FRF).
.. [8] R. T. Birge, "The calculation of errors by the method of least squares", *Phys. Rev.* 40
   (1932) 207-227.
.. [9] Particle Data Group, *Review of Particle Physics*, Introduction, sec. 5.2 (the scale factor
   ``S = sqrt(chi2 / (N - 1))`` applied to the error of an average of inconsistent measurements).
.. [10] P. Good, *Permutation, Parametric, and Bootstrap Tests of Hypotheses*, 3rd ed., Springer,
   2005 (ch. 3: the permutation test and its exactness under exchangeability).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.stats

__all__ = ["Whiteness", "FrfMisfit", "misfit_summary", "widened", "robust_covariance", "score_whiteness",
           "andrews_bandwidth", "frf_misfit", "band_scores", "neighbour_pairs", "MISFIT_CHI2_LIMIT",
           "WHITENESS_P_LIMIT", "WHITENESS_LAG1_LIMIT", "N_PERMUTATIONS"]

MISFIT_CHI2_LIMIT = 2.0   # reduced chi-square above which the model is said to lack something
WHITENESS_P_LIMIT = 0.01   # and a p-value of the scores' correlation over speed below this one
WHITENESS_LAG1_LIMIT = 0.5   # with a lag-1 autocorrelation of at least this, likewise
N_PERMUTATIONS = 999


@dataclass(frozen=True)
class Whiteness:
    """Lag-1 autocorrelation of the band scores over speed, its z score and one-sided p-value."""

    lag1: float
    z: float
    p_value: float
    n_pairs: int

    def as_dict(self) -> dict:
        """JSON-ready: a value that is not finite (fewer than 2 pairs) is None."""
        def finite(v: float) -> float | None:
            return float(v) if np.isfinite(v) else None
        return {"lag1_autocorrelation": finite(self.lag1), "z": finite(self.z), "p_value": finite(self.p_value),
                "n_pairs": self.n_pairs}


@dataclass(frozen=True)
class FrfMisfit:
    """The FRF residual against the coherence's noise: reduced chi-square and per-speed rms."""

    reduced_chi_square: float
    n_lines: int
    speed_index: np.ndarray
    rms_by_speed: np.ndarray


def band_scores(jac: np.ndarray, r: np.ndarray, row_band: np.ndarray, n_bands: int) -> np.ndarray:
    """``(n_bands, n)``: each band's score ``g_b = J_b^T r_b``."""
    g = np.zeros((n_bands, jac.shape[1]))
    np.add.at(g, row_band, jac * r[:, None])
    return g


def neighbour_pairs(track: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """``(P, 2)`` band indices of neighbouring speeds along each track (consecutive in speed)."""
    pairs = []
    for t in np.unique(track):
        members = np.flatnonzero(track == t)
        members = members[np.argsort(speed[members], kind="stable")]
        pairs += list(zip(members[:-1], members[1:]))
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def score_whiteness(scores: np.ndarray, track: np.ndarray, speed: np.ndarray) -> Whiteness:
    """Whiteness over speed of the band scores (module notes); NaN with fewer than 2 pairs."""
    g, n = scores.shape
    pairs = neighbour_pairs(track, speed)
    s = scores.T @ scores / max(g, 1)
    w, v = np.linalg.eigh(s)
    keep = w > 1e-12 * max(w.max(), 1e-300)
    if len(pairs) < 2 or not np.any(keep):
        return Whiteness(float("nan"), float("nan"), float("nan"), len(pairs))
    u = scores @ (v[:, keep] / np.sqrt(w[keep]))
    k = int(keep.sum())
    rho = float(np.sum(u[pairs[:, 0]] * u[pairs[:, 1]]) / (k * g))
    z = rho * g * np.sqrt(k / len(pairs))
    rng = np.random.default_rng(0)
    null = np.empty(N_PERMUTATIONS)
    for j in range(N_PERMUTATIONS):
        perm = u[rng.permutation(g)]
        null[j] = np.sum(perm[pairs[:, 0]] * perm[pairs[:, 1]]) / (k * g)
    return Whiteness(rho, float(z), float((1 + np.sum(null >= rho)) / (1 + N_PERMUTATIONS)), len(pairs))


def andrews_bandwidth(rho: float, t: int) -> int:
    """Bartlett-kernel bandwidth ``L`` of Andrews' AR(1) plug-in (module notes), in ``[0, t - 1]``."""
    if t < 2 or not np.isfinite(rho):
        return 0
    rho = float(np.clip(rho, 0.0, 0.97))
    alpha = 4.0 * rho ** 2 / ((1.0 - rho) ** 2 * (1.0 + rho) ** 2)
    return int(min(t - 1, np.floor(1.1447 * (alpha * t) ** (1.0 / 3.0))))


def robust_covariance(jac: np.ndarray, r: np.ndarray, row_band: np.ndarray, track: np.ndarray, speed: np.ndarray,
                      bread: np.ndarray) -> tuple[np.ndarray, Whiteness, int, int]:
    """``(cov, whiteness, bandwidth L, t degrees of freedom)`` of the sandwich (module notes).

    ``bread`` is ``(J^T J)^-1`` of the free columns of ``jac``; ``row_band`` the band of each row,
    ``track`` and ``speed`` (a speed index) of each band.
    """
    n_bands = len(track)
    scores = band_scores(jac, r, row_band, n_bands)
    white = score_whiteness(scores, track, speed)
    lengths = np.bincount(np.unique(track, return_inverse=True)[1]) if n_bands else np.zeros(1, dtype=int)
    lag = andrews_bandwidth(white.lag1, int(lengths.max()))
    same = track[:, None] == track[None, :]
    kernel = np.where(same, np.clip(1.0 - np.abs(speed[:, None] - speed[None, :]) / (lag + 1.0), 0.0, None), 0.0)
    shifts = _leave_one_out_shifts(jac, row_band, scores, bread)
    cov = (n_bands - 1.0) / n_bands * shifts.T @ kernel @ shifts if n_bands > 1 else bread @ scores.T @ scores @ bread
    dof = max(1, int(n_bands / (lag + 1.0)) - 1)
    return 0.5 * (cov + cov.T), white, lag, dof


def _leave_one_out_shifts(jac: np.ndarray, row_band: np.ndarray, scores: np.ndarray, bread: np.ndarray) -> np.ndarray:
    """``(G, n)``: each band's ``delta_b = (J^T J - J_b^T J_b)^-1 g_b``, the Gauss-Newton step the fit takes
    when band ``b`` is left out (``(J^T J)^-1 g_b`` where leaving it out leaves the rest singular)."""
    jtj = jac.T @ jac
    per_band = np.zeros((len(scores),) + jtj.shape)
    np.add.at(per_band, row_band, jac[:, :, None] * jac[:, None, :])
    out = scores @ bread
    for b, part in enumerate(per_band):
        rest = jtj - part
        try:
            if np.linalg.cond(rest) < 1e12:
                out[b] = np.linalg.solve(rest, scores[b])
        except np.linalg.LinAlgError:
            pass
    return out


def frf_misfit(delta_h: np.ndarray, line_band: np.ndarray, band_speed: np.ndarray, h_measured: np.ndarray,
               coherence: np.ndarray, n_averages: np.ndarray | None, n_parameters: int) -> FrfMisfit | None:
    """Reduced chi-square of the FRF lines against the coherence's noise (module notes); None without a reference.

    ``delta_h``, ``h_measured``, ``coherence``: per FRF line of the fit; ``line_band`` the band of
    each line, ``band_speed`` the speed index of each band, ``n_averages`` the averages of each
    speed's FRF (None: unknown).
    """
    if n_averages is None or delta_h.size == 0:
        return None
    n_d = np.asarray(n_averages, dtype=float)[band_speed[line_band]]
    gamma2 = np.clip(coherence, 1e-12, 1.0)
    ok = n_d >= 2
    if not np.any(ok):
        return None
    per_line = np.where(ok, np.abs(h_measured) ** 2 * (1.0 - gamma2) / (gamma2 * np.maximum(n_d - 1.0, 1.0)), 0.0)
    # pooled: the median over the band's lines over the median of the estimate's chi2 law (robust to a
    # bearing tone's leakage past its masked lines)
    dof = 2.0 * (n_d - 1.0)
    per_line = per_line / np.where(ok, scipy.stats.chi2.median(np.maximum(dof, 1.0)) / np.maximum(dof, 1.0), 1.0)
    pooled = np.zeros(len(band_speed))
    for b in np.unique(line_band):
        pooled[b] = np.median(per_line[line_band == b])
    var = pooled[line_band]
    ok &= var > 0
    z2 = np.abs(delta_h[ok]) ** 2 / (var[ok] / 2.0)   # the real and the imaginary part's squares together
    speeds = band_speed[line_band][ok]
    index = np.unique(speeds)
    rms = np.array([np.sqrt(np.mean(z2[speeds == i]) / 2.0) for i in index])
    dof = max(2 * int(ok.sum()) - n_parameters, 1)
    return FrfMisfit(float(np.sum(z2) / dof), int(ok.sum()), index, rms)


def misfit_summary(residual, fit, n_averages: np.ndarray | None) -> dict:
    """The misfit of a fit: reduced chi-square and normalised residuals, whiteness, and a one-line warning.

    ``residual`` the :class:`~.residuals.CalibrationResidual` the fit ``fit``
    (:class:`~.fit.FitResult`) was made on; ``n_averages`` per waterfall row (None: unknown).
    """
    from hdd_spindle_sim.units import reported_rpm

    wf = residual.waterfall
    out: dict = {"noise_reference": None, "reduced_chi_square": None, "n_lines": 0, "normalised_residual_rms": None,
                 "by_speed": None}
    if "frf" in residual.kinds:
        raw = residual.raw(fit.x)["frf"]
        speed, line, weight = residual.frf_lines()
        half = len(raw) // 2
        with np.errstate(divide="ignore", invalid="ignore"):
            delta = np.where(weight > 0, (raw[:half] + 1j * raw[half:]) / weight, np.nan)
        n_free = sum(e.identifiable for e in fit.estimates)
        m = frf_misfit(delta, residual.line_band, residual.band_speed, wf.H[speed, line], wf.coherence[speed, line],
                       n_averages, n_free)
        if m is not None:
            out.update(noise_reference="the coherence of each speed's averaged FRF records (var H = |H|^2 "
                       "(1 - coherence) / (coherence (n - 1)), pooled over each band)",
                       reduced_chi_square=m.reduced_chi_square, n_lines=m.n_lines,
                       normalised_residual_rms=float(np.sqrt(m.reduced_chi_square)),
                       by_speed={"speed_rpm": [reported_rpm(v) for v in wf.speed_rad_s[m.speed_index]],
                                 "normalised_residual_rms": [float(v) for v in m.rms_by_speed]})
    white = fit.whiteness
    out["whiteness"] = dict(white.as_dict(), of="the band scores (residual projected on the parameters' "
                            "sensitivities), neighbouring speeds of each mode track") if white else None
    out["covariance"] = {"kind": "sandwich over resonance bands, Bartlett kernel along each mode track",
                         "n_clusters": int(len(residual.band_speed)), "bandwidth_speeds": int(fit.bandwidth),
                         "t_dof": int(fit.t_dof), "t_95": fit.t95}
    chi2 = out["reduced_chi_square"]
    out["scale_factor"] = float(np.sqrt(chi2)) if chi2 is not None and chi2 > 1.0 else 1.0
    reasons = []
    if chi2 is not None and chi2 > MISFIT_CHI2_LIMIT:
        reasons.append(f"reduced chi-square {chi2:.3g} against the coherence's noise (> {MISFIT_CHI2_LIMIT:g})")
    if (white is not None and np.isfinite(white.p_value) and white.p_value < WHITENESS_P_LIMIT
            and white.lag1 >= WHITENESS_LAG1_LIMIT):
        reasons.append(f"residual scores correlated over speed (lag-1 {white.lag1:.2f}, p {white.p_value:.1g})")
    out["model_form_error"] = bool(reasons)
    out["warning"] = ("model-form error: " + "; ".join(reasons) + ": the model lacks something the measurement "
                      "holds, so the estimates carry a bias the intervals may not cover") if reasons else None
    return out


def widened(fit, factor: float):
    """``fit`` (:class:`~.fit.FitResult`) with every standard error and 95 % interval widened ``factor`` times."""
    if factor == 1.0:
        return fit
    out = []
    for e in fit.estimates:
        if e.standard_error is not None:
            se = e.standard_error * factor
            e = dataclasses.replace(e, standard_error=se,
                                    interval_95=(e.fitted - fit.t95 * se, e.fitted + fit.t95 * se))
        out.append(e)
    return dataclasses.replace(fit, estimates=tuple(out))
