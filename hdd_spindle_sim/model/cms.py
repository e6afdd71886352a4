"""Craig-Bampton component mode synthesis of one component (Yang & Chen 2002, eq. 14-20).

The component's DOFs are split into boundary ``B`` and interior ``I`` (eq. 14). The reduction basis
is the constraint modes ``Phi_C = -(K_II)^-1 K_IB`` (eq. 17-19: the interior's static response to a
unit deflection of each boundary DOF, the others held) and the first ``m`` fixed-interface normal
modes ``Phi_N`` (eq. 15), normalised to the interior mass (eq. 16):
``Phi_N^T M_II Phi_N = I``, ``Phi_N^T K_II Phi_N = diag(omega_i^2)``. Then (eq. 20)
``u = [u_B; u_I] = [[I, 0], [Phi_C, Phi_N]] [q_C; q_N]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class CraigBamptonBasis:
    """The basis of eq. 20 for one component.

    ``constraint_modes`` is ``(n_interior, n_boundary)``, ``normal_modes`` ``(n_interior, m)``,
    ``omega_sq`` the fixed-interface eigenvalues ``omega_i^2`` [rad^2/s^2], ascending.
    ``transform`` is the full ``(n_dof, n_boundary + m)`` matrix in the component's original DOF order.
    """

    boundary: npt.NDArray[np.int64]
    interior: npt.NDArray[np.int64]
    constraint_modes: FloatArray
    normal_modes: FloatArray
    omega_sq: FloatArray
    transform: FloatArray


def craig_bampton(mass: FloatArray, stiffness: FloatArray, boundary: npt.ArrayLike, n_modes: int) -> CraigBamptonBasis:
    """Build the Craig-Bampton basis (eq. 14-20) of a component with matrices ``mass``, ``stiffness``.

    Parameters
    ----------
    mass, stiffness : (n, n) ndarray
        Symmetric component matrices; ``stiffness`` restricted to the interior must be positive definite.
    boundary : array_like of int
        Indices of the boundary DOFs ``u_B``.
    n_modes : int
        Number ``m`` of fixed-interface normal modes kept.
    """
    n = mass.shape[0]
    b = np.asarray(boundary, dtype=np.int64)
    i = np.setdiff1d(np.arange(n), b)
    if not 0 <= n_modes <= len(i):
        raise ValueError(f"n_modes={n_modes}: must be between 0 and the {len(i)} interior DOFs")
    k_ii, k_ib, m_ii = stiffness[np.ix_(i, i)], stiffness[np.ix_(i, b)], mass[np.ix_(i, i)]
    phi_c = -scipy.linalg.cho_solve(scipy.linalg.cho_factor(k_ii), k_ib)
    omega_sq, phi_n = scipy.linalg.eigh(k_ii, m_ii, subset_by_index=[0, n_modes - 1]) if n_modes else (
        np.zeros(0), np.zeros((len(i), 0)))
    # eigh already returns M_II-orthonormal vectors (eq. 16); fix the sign so the largest entry is positive
    signs = np.sign(phi_n[np.argmax(np.abs(phi_n), axis=0), np.arange(phi_n.shape[1])])
    phi_n = phi_n * np.where(signs == 0, 1.0, signs)
    t = np.zeros((n, len(b) + n_modes))
    t[b, np.arange(len(b))] = 1.0
    t[np.ix_(i, np.arange(len(b)))] = phi_c
    t[np.ix_(i, len(b) + np.arange(n_modes))] = phi_n
    return CraigBamptonBasis(boundary=b, interior=i, constraint_modes=phi_c, normal_modes=phi_n,
                             omega_sq=np.asarray(omega_sq), transform=t)
