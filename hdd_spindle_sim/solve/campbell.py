"""Campbell diagram: modal frequencies against spindle speed (ground frame)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..model.spindle import SpindleModel
from .modal import modes


@dataclass(frozen=True)
class CampbellResult:
    """Frequencies of every mode up to ``max_frequency_hz`` at each speed.

    Ragged data are stored flat: entry ``k`` is mode ``labels[k]`` at ``speed_rad_s[k]`` with
    ``frequency_hz[k]`` and ``damping_ratio[k]``.
    """

    speed_rad_s: npt.NDArray[np.float64]
    frequency_hz: npt.NDArray[np.float64]
    damping_ratio: npt.NDArray[np.float64]
    labels: tuple[str, ...]

    def branch(self, label: str) -> tuple[np.ndarray, np.ndarray]:
        """``(speed_rad_s, frequency_hz)`` of every point labelled ``label``."""
        sel = np.array([lab == label for lab in self.labels], dtype=bool)
        return self.speed_rad_s[sel], self.frequency_hz[sel]


def campbell(model: SpindleModel, speeds_rad_s: npt.ArrayLike, *, max_frequency_hz: float | None = None,
             progress=None) -> CampbellResult:
    """Modes of ``model`` at each speed in ``speeds_rad_s``; ``progress(i, n)`` is called after each speed."""
    speeds = np.atleast_1d(np.asarray(speeds_rad_s, dtype=float))
    sp, fr, dr, lab = [], [], [], []
    for i, speed in enumerate(speeds):
        m = modes(model, float(speed), max_frequency_hz=max_frequency_hz)
        sp.append(np.full(len(m), speed))
        fr.append(m.frequency_hz)
        dr.append(m.damping_ratio)
        lab.extend(m.labels)
        if progress is not None:
            progress(i + 1, len(speeds))
    return CampbellResult(speed_rad_s=np.concatenate(sp), frequency_hz=np.concatenate(fr),
                          damping_ratio=np.concatenate(dr), labels=tuple(lab))
