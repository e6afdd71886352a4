"""FRF export: Universal File Format dataset 58 (via pyuff) and CSV.

UFF 58 ("function at nodal DOF") is what modal-analysis packages read. Each FRF is written as:

* record 6: function type 4 (frequency response function), or 6 (coherence) for the coherence;
  response node/direction (the vibrometer spot, ``+Z`` = 3: axial) and reference node/direction
  (the hammer point, ``+Z`` = 3); response entity ``"LDV"``, reference entity ``"HAMMER"``;
* record 7: complex single precision ordinate (type 5), even abscissa spacing;
* record 8: abscissa specific data type 18 (frequency), units label ``Hz``;
* record 9/10: ordinate numerator 8 (displacement, ``m``; 11 velocity ``m/s``, 12 acceleration
  ``m/s^2``) over the denominator 13 (excitation force, ``N``), length/force unit exponents 1 and 1:
  the ordinate is in m/N (SI, no scaling);
* R7 F6 / record 11: the z-axis value is the spindle speed [rpm] (units label ``rpm``), so a
  spin-up waterfall is one file with one dataset per speed.

A runout sweep's spectra (:func:`write_runout_uff`, docs/runout.md), per step and sensor, are
datasets of function type 12 (spectrum) with the same records 8 and 11, the ordinate 8
(displacement, ``m``, zero-to-peak) over no denominator (0), the sensor's DOF as response
(:data:`SENSOR_DOFS`: the LDV node 1 ``+Z``, the probes node 2 ``+X`` / ``+Y``, entity the sensor's
name) and no reference (``NONE``, node 0): the NRRO amplitude spectrum (real) at ``m f_spin / R`` and
the RRO orders (complex ``A_k e^{i psi_k}``, the phase of a cosine from the index) at ``k f_spin``.
Record 7 holds the abscissa's start and spacing as E13.5, 6 significant digits: the frequencies read
back within 1e-5 of theirs (a fraction of a line's spacing), the ordinates to 13 digits (ASCII).
pyuff's writer refuses function type 12, so these are written as type 0 and the type set after.

CSV has one row per frequency line and the header
``frequency_hz,real,imag,magnitude,phase_deg,coherence`` (``real``/``imag``/``magnitude`` in the
FRF's unit, m/N for a receptance).

pyuff is imported only when a UFF function is called (``pip install pyuff``).
Reference for the format: the I-DEAS Universal File Format, dataset 58 (Structural Dynamics Research
Corporation; as documented by pyuff, ``pyuff.datasets.dataset_58``).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
import numpy.typing as npt

from hdd_spindle_sim.analysis.runout import UNEXPLAINED
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.io.atomic import atomic_path

__all__ = ["UffFunction", "write_frf_uff", "write_waterfall_uff", "write_runout_uff", "read_uff_functions",
           "write_frf_csv", "write_runout_csv", "write_nrro_spectrum_csv", "SENSOR_DOFS", "FUNCTION_TYPE_SPECTRUM",
           "read_frf_csv", "CSV_COLUMNS", "csv_columns", "FUNCTION_TYPE_FRF", "FUNCTION_TYPE_COHERENCE", "DIRECTION_Z"]

FUNCTION_TYPE_FRF = 4
FUNCTION_TYPE_COHERENCE = 6
FUNCTION_TYPE_SPECTRUM = 12
DIRECTION_X, DIRECTION_Y, DIRECTION_Z = 1, 2, 3
#: A runout sensor's UFF DOF (node, direction): the LDV spot (node 1, as an FRF's response) axially,
#: the radial probe pair on the hub (node 2) along x and y.
SENSOR_DOFS = {"ldv_axial": (1, DIRECTION_Z), "probe_x": (2, DIRECTION_X), "probe_y": (2, DIRECTION_Y)}
_CSV_UNITS = {"displacement": "m_per_n", "velocity": "m_per_s_per_n", "acceleration": "m_per_s2_per_n"}


def csv_columns(frf_quantity: str = "displacement") -> tuple[str, ...]:
    """CSV header of an FRF of ``frf_quantity`` (the unit is in every column name)."""
    unit = _CSV_UNITS[frf_quantity]
    return ("frequency_hz", f"real_{unit}", f"imag_{unit}", f"magnitude_{unit}", "phase_deg", "coherence")


CSV_COLUMNS = csv_columns("displacement")
_SPEC_FREQUENCY, _SPEC_FORCE, _SPEC_UNKNOWN, _SPEC_DISPLACEMENT = 18, 13, 0, 8
_NUMERATOR = {"displacement": (_SPEC_DISPLACEMENT, "m"), "velocity": (11, "m/s"), "acceleration": (12, "m/s^2")}


@dataclass(frozen=True, eq=False)
class UffFunction:
    """One UFF 58 function read back: what :func:`read_uff_functions` returns."""

    function_type: int
    frequency_hz: np.ndarray
    values: np.ndarray
    response_node: int
    response_direction: int
    reference_node: int
    reference_direction: int
    speed_rpm: float
    ordinate_unit: str
    abscissa_unit: str
    description: str


def _pyuff():
    try:
        import pyuff
    except ImportError as exc:  # pragma: no cover - exercised only without pyuff
        raise ImportError("UFF export needs pyuff: pip install pyuff") from exc
    return pyuff


def _check_frf(frequency_hz: npt.ArrayLike, H: npt.ArrayLike, coherence: npt.ArrayLike | None):
    f = np.asarray(frequency_hz, dtype=float)
    h = np.asarray(H, dtype=complex).reshape(-1)
    if f.ndim != 1 or f.size < 2:
        raise ConfigError(f"frequency_hz.shape={f.shape}: must be (n_freq,) with n_freq >= 2")
    if h.shape != f.shape:
        raise ConfigError(f"H.shape={np.shape(H)}: must hold n_freq={f.size} values")
    c = None
    if coherence is not None:
        c = np.asarray(coherence, dtype=float).reshape(-1)
        if c.shape != f.shape:
            raise ConfigError(f"coherence.shape={np.shape(coherence)}: must hold n_freq={f.size} values")
    return f, h, c


def _common_fields(f, *, speed_rpm, description, default_description, binary, response, reference) -> dict:
    """The fields every dataset of this module shares: IDs, the DOFs ``response``/``reference``
    (``(entity, node, direction)``), the evenly spaced frequency abscissa [Hz] and the speed [rpm] as z."""
    (rsp_ent, rsp_node, rsp_dir), (ref_ent, ref_node, ref_dir) = response, reference
    return dict(binary=int(bool(binary)), id1=description[:80] or default_description,
                id2=f"speed_rpm={speed_rpm:g}" if speed_rpm is not None else "speed_rpm=nan",
                id3="hdd_spindle_sim", id4="NONE", id5="NONE",
                rsp_ent_name=rsp_ent, rsp_node=int(rsp_node), rsp_dir=int(rsp_dir),
                ref_ent_name=ref_ent, ref_node=int(ref_node), ref_dir=int(ref_dir),
                abscissa_spacing=1, abscissa_spec_data_type=_SPEC_FREQUENCY, abscissa_len_unit_exp=0,
                abscissa_force_unit_exp=0, abscissa_temp_unit_exp=0, abscissa_axis_units_lab="Hz",
                z_axis_value=float(speed_rpm) if speed_rpm is not None else 0.0,
                z_axis_spec_data_type=_SPEC_UNKNOWN, z_axis_axis_units_lab="rpm", x=f)


def _datasets(f, h, c, *, speed_rpm, response_node, response_direction, reference_node, reference_direction,
              frf_quantity, description, binary):
    pyuff = _pyuff()
    if frf_quantity not in _NUMERATOR:
        raise ConfigError(f"frf_quantity={frf_quantity!r}: must be one of {', '.join(map(repr, _NUMERATOR))}")
    num_type, num_unit = _NUMERATOR[frf_quantity]
    common = _common_fields(f, speed_rpm=speed_rpm, description=description, default_description="hdd_spindle_sim FRF",
                            binary=binary, response=("LDV", response_node, response_direction),
                            reference=("HAMMER", reference_node, reference_direction))
    out = [pyuff.prepare_58(func_type=FUNCTION_TYPE_FRF, data=h,
                            ordinate_spec_data_type=num_type, ordinate_len_unit_exp=1, ordinate_force_unit_exp=0,
                            ordinate_temp_unit_exp=0, ordinate_axis_units_lab=num_unit,
                            orddenom_spec_data_type=_SPEC_FORCE, orddenom_len_unit_exp=0,
                            orddenom_force_unit_exp=1, orddenom_temp_unit_exp=0, orddenom_axis_units_lab="N",
                            **common)]
    if c is not None:
        out.append(pyuff.prepare_58(func_type=FUNCTION_TYPE_COHERENCE, data=c.astype(float),
                                    ordinate_spec_data_type=_SPEC_UNKNOWN, ordinate_axis_units_lab="-",
                                    orddenom_spec_data_type=_SPEC_UNKNOWN, **common))
    return out


def _write_sets(path: str | Path, sets: list[dict]) -> Path:
    pyuff = _pyuff()
    with atomic_path(path, create=False) as tmp:  # pyuff creates the file itself
        pyuff.UFF(str(tmp)).write_sets(sets, mode="add")
    return Path(path)


def write_frf_uff(path: str | Path, frequency_hz: npt.ArrayLike, H: npt.ArrayLike, *,
                  coherence: npt.ArrayLike | None = None, speed_rpm: float | None = None,
                  response_node: int = 1, response_direction: int = DIRECTION_Z, reference_node: int = 1,
                  reference_direction: int = DIRECTION_Z, frf_quantity: str = "displacement",
                  description: str = "", binary: bool = False) -> Path:
    """Write one FRF (and its coherence) as UFF 58 datasets (module notes for the fields).

    Parameters
    ----------
    path : str or Path
        Written atomically (a temporary file renamed into place).
    frequency_hz : (n_freq,) array_like [Hz]
        Evenly spaced.
    H : (n_freq,) complex array_like [m/N]
        FRF; for ``frf_quantity="velocity"`` / ``"acceleration"`` in m/(N s) / m/(N s^2).
    coherence : (n_freq,) array_like, optional
        Written as a second dataset of function type 6.
    speed_rpm : float, optional
        Spindle speed, stored as the z-axis value and in ID line 2.
    response_node, response_direction, reference_node, reference_direction : int, optional
        UFF DOF identification; directions are +-1..+-6 (``3`` = +Z, the axial direction of the
        hammer and the vibrometer). Defaults: node 1 for both (a driving-point FRF).
    frf_quantity : {"displacement", "velocity", "acceleration"}
    description : str, optional
        ID line 1 (80 characters at most are kept).
    binary : bool, optional
        Binary instead of ASCII UFF 58 (``58b``).

    Returns
    -------
    Path
    """
    f, h, c = _check_frf(frequency_hz, H, coherence)
    if not np.allclose(np.diff(f), f[1] - f[0], rtol=1e-9, atol=0.0):
        raise ConfigError("frequency_hz: must be evenly spaced for UFF 58 (abscissa spacing 1)")
    return _write_sets(path, _datasets(f, h, c, speed_rpm=speed_rpm, response_node=response_node,
                                       response_direction=response_direction, reference_node=reference_node,
                                       reference_direction=reference_direction, frf_quantity=frf_quantity,
                                       description=description, binary=binary))


def write_waterfall_uff(path: str | Path, waterfall, *, with_coherence: bool = True, **kwargs) -> Path:
    """Write every row of a :class:`~hdd_spindle_sim.analysis.waterfall.Waterfall` as UFF 58 datasets.

    One FRF dataset (plus one coherence dataset with ``with_coherence``) per speed, with the speed
    [rpm] as z-axis value; ``kwargs`` as in :func:`write_frf_uff` (except ``speed_rpm``/``coherence``).
    """
    from hdd_spindle_sim.units import rad_s_to_rpm

    f = np.asarray(waterfall.frequency_hz, dtype=float)
    sets: list[dict] = []
    for speed, h, c in zip(waterfall.speed_rad_s, waterfall.H, waterfall.coherence):
        f, h, c = _check_frf(f, h, c if with_coherence else None)
        sets += _datasets(f, h, c, speed_rpm=float(rad_s_to_rpm(speed)),
                          response_node=kwargs.get("response_node", 1),
                          response_direction=kwargs.get("response_direction", DIRECTION_Z),
                          reference_node=kwargs.get("reference_node", 1),
                          reference_direction=kwargs.get("reference_direction", DIRECTION_Z),
                          frf_quantity=kwargs.get("frf_quantity", "displacement"),
                          description=kwargs.get("description", ""), binary=kwargs.get("binary", False))
    return _write_sets(path, sets)


def _spectrum_dataset(f, values, *, sensor: str, speed_rpm: float, description: str) -> dict:
    """One runout spectrum (module notes), ordinate displacement [m] over no denominator, written as
    function type 0 (pyuff's writer refuses 12; :func:`_set_spectrum_type` makes it 12 after)."""
    if sensor not in SENSOR_DOFS:
        raise ConfigError(f"sensor={sensor!r}: must be one of {', '.join(SENSOR_DOFS)}")
    node, direction = SENSOR_DOFS[sensor]
    common = _common_fields(np.asarray(f, dtype=float), speed_rpm=speed_rpm, description=description,
                            default_description="hdd_spindle_sim runout", binary=False,
                            response=(sensor, node, direction), reference=("NONE", 0, 0))
    return _pyuff().prepare_58(func_type=0, data=values, ordinate_spec_data_type=_SPEC_DISPLACEMENT,
                               ordinate_len_unit_exp=1, ordinate_force_unit_exp=0, ordinate_temp_unit_exp=0,
                               ordinate_axis_units_lab="m", orddenom_spec_data_type=_SPEC_UNKNOWN, **common)


def _set_spectrum_type(path: Path) -> None:
    """Set record 6 field 1 (I5, the function type) of every dataset 58 of the ASCII file ``path`` to 12.

    A dataset opens with the lines ``-1`` and ``58`` (I6, the latter padded with the blank binary-header
    fields; ASCII data lines are E-format numbers, never ``58``), then records 1-5 (the five ID lines),
    so record 6 is the 6th line after the ``58``.
    """
    lines = path.read_text().split("\n")
    for i in range(1, len(lines) - 6):
        if lines[i].rstrip() == "    58" and lines[i - 1] == "    -1":
            record6 = lines[i + 6]
            lines[i + 6] = f"{FUNCTION_TYPE_SPECTRUM:5d}" + record6[5:]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines))


def write_runout_uff(path: str | Path, steps: Sequence) -> Path:
    """Write a runout sweep's spectra as ASCII UFF 58 datasets of function type 12 (module notes), per
    step (in step order) and sensor: the NRRO amplitude spectrum (real, at ``m f_spin / R``; none for a
    result without one, read from an older bag) and the RRO orders (complex ``A_k e^{i psi_k}`` at
    ``k f_spin``).

    ``steps`` are :class:`~hdd_spindle_sim.analysis.runout_steps.StepRunout`; ID line 1 says which
    dataset it is (``NRRO spectrum`` or ``RRO orders``, the sensor and the step index).
    """
    from hdd_spindle_sim.units import TWO_PI, rpm_to_rad_s

    sets: list[dict] = []
    for step in sorted(steps, key=lambda s: s.step_index):
        for r in step.results:
            where = f"{r.sensor} step {step.step_index}"
            if len(r.nrro_spectrum_m) >= 2:
                sets.append(_spectrum_dataset(r.nrro_spectrum_frequency_hz, np.asarray(r.nrro_spectrum_m, dtype=float),
                                              sensor=r.sensor, speed_rpm=r.speed_rpm, description=f"NRRO spectrum {where}"))
            if len(r.orders) >= 2:
                spin_hz = float(rpm_to_rad_s(r.speed_rpm)) / TWO_PI
                c = np.array([o.amplitude_m * np.exp(1j * np.radians(o.phase_deg)) for o in r.orders])
                sets.append(_spectrum_dataset(spin_hz * np.array([o.order for o in r.orders], dtype=float), c,
                                              sensor=r.sensor, speed_rpm=r.speed_rpm, description=f"RRO orders {where}"))
    if not sets:
        raise ConfigError("steps: hold no runout spectrum to write (no step, or no orders and no NRRO spectrum)")
    with atomic_path(path, create=False) as tmp:   # never a half-typed file in place
        _write_sets(tmp, sets)
        _set_spectrum_type(Path(tmp))
    return Path(path)


def write_nrro_spectrum_csv(path: str | Path, step) -> Path:
    """Write one runout step's NRRO amplitude spectra as CSV: ``frequency_hz``, then ``<sensor>_nrro_m`` per
    sensor (the sensors share the step's grid ``m f_spin / R``), 17 significant digits (``repr``)."""
    results = [r for r in step.results if len(r.nrro_spectrum_m)]
    if not results:
        raise ConfigError(f"step_index={step.step_index}: has no NRRO spectrum to write (read from an older bag)")
    f = results[0].nrro_spectrum_frequency_hz
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["frequency_hz", *(f"{r.sensor}_nrro_m" for r in results)])
        for row in zip(f, *(r.nrro_spectrum_m for r in results)):
            w.writerow([repr(float(v)) for v in row])
    return Path(path)


def read_uff_functions(path: str | Path) -> list[UffFunction]:
    """Read every UFF 58 dataset of ``path`` back (via pyuff)."""
    pyuff = _pyuff()
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"path={str(path)!r}: no such file")
    sets = pyuff.UFF(str(path)).read_sets()
    if isinstance(sets, dict):
        sets = [sets]
    out = []
    for s in sets:
        if int(s.get("type", 0)) != 58:
            continue
        out.append(UffFunction(
            function_type=int(s["func_type"]), frequency_hz=np.asarray(s["x"], dtype=float),
            values=np.asarray(s["data"]), response_node=int(s["rsp_node"]), response_direction=int(s["rsp_dir"]),
            reference_node=int(s["ref_node"]), reference_direction=int(s["ref_dir"]),
            speed_rpm=float(s.get("z_axis_value", np.nan)),
            ordinate_unit=str(s.get("ordinate_axis_units_lab", "")).strip(),
            abscissa_unit=str(s.get("abscissa_axis_units_lab", "")).strip(),
            description=str(s.get("id1", "")).strip()))
    return out


def write_frf_csv(path: str | Path, frequency_hz: npt.ArrayLike, H: npt.ArrayLike, *,
                  coherence: npt.ArrayLike | None = None, frf_quantity: str = "displacement") -> Path:
    """Write one FRF as CSV with the columns :func:`csv_columns` (coherence NaN when not given).

    Values are written with 17 significant digits (``repr`` of a float64), so a reader gets the
    same numbers back.
    """
    if frf_quantity not in _CSV_UNITS:
        raise ConfigError(f"frf_quantity={frf_quantity!r}: must be one of {', '.join(_CSV_UNITS)}")
    f, h, c = _check_frf(frequency_hz, H, coherence)
    if c is None:
        c = np.full(f.shape, np.nan)
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(csv_columns(frf_quantity))
        rows: Iterable = zip(f, h.real, h.imag, np.abs(h), np.degrees(np.angle(h)), c)
        for row in rows:
            w.writerow([repr(float(v)) for v in row])
    return Path(path)


def read_frf_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """Read an FRF written by :func:`write_frf_csv`: ``(frequency_hz, H, coherence, frf_quantity)``.

    Raises
    ------
    ConfigError
        Missing file, a header that is not one of :func:`csv_columns`, or a value that is not a number
        (one line naming the file, the row and what is allowed).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"path={str(path)!r}: no such file")
    headers = {csv_columns(q): q for q in _CSV_UNITS}
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    quantity = headers.get(tuple(rows[0])) if rows else None
    if quantity is None:
        raise ConfigError(f"csv {str(path)!r}: header {rows[0] if rows else []!r} must be "
                          f"{','.join(CSV_COLUMNS)} (or the velocity/acceleration form)")
    try:
        data = np.array([[float(v) for v in row] for row in rows[1:]], dtype=float).reshape(-1, len(CSV_COLUMNS))
    except ValueError:
        raise ConfigError(f"csv {str(path)!r}: every row must hold {len(CSV_COLUMNS)} numbers") from None
    if data.shape[0] < 2:
        raise ConfigError(f"csv {str(path)!r}: holds {data.shape[0]} frequency lines; need >= 2")
    return data[:, 0], data[:, 1] + 1j * data[:, 2], data[:, 5], quantity


RUNOUT_CSV_SCALARS = ("speed_rpm", "sensor", "rro_peak_to_peak_m", "rro_peak_to_peak_without_1x_m", "nrro_3sigma_m",
                      "nrro_peak_to_peak_m")


def write_runout_csv(path: str | Path, rows: Sequence[dict]) -> Path:
    """Write a runout sweep's results (the report's ``runout`` rows) as CSV, one line per step and
    sensor: :data:`RUNOUT_CSV_SCALARS`, then ``order_K_amplitude_m`` and ``order_K_phase_deg`` per RRO
    order, then ``NAME_frequency_hz`` and ``NAME_amplitude_m`` per bearing line (empty on a harmonic),
    then ``unexplained_K_frequency_hz`` and ``unexplained_K_amplitude_m`` per unexplained peak (K from 1,
    in the row's order). Numbers with 17 significant digits (``repr``), so a reader gets the same values back."""
    n_orders = max((len(r["orders"]) for r in rows), default=0)
    named = [[ln for ln in r["nrro_lines"] if ln["name"] != UNEXPLAINED] for r in rows]
    peaks = [[ln for ln in r["nrro_lines"] if ln["name"] == UNEXPLAINED] for r in rows]
    names = list(dict.fromkeys(ln["name"] for lines in named for ln in lines))
    n_peaks = max(map(len, peaks), default=0)
    header = [*RUNOUT_CSV_SCALARS, *(f"order_{k}_{q}" for k in range(1, n_orders + 1)
                                     for q in ("amplitude_m", "phase_deg")),
              *(f"{n}_{q}" for n in names for q in ("frequency_hz", "amplitude_m")),
              *(f"{UNEXPLAINED}_{k}_{q}" for k in range(1, n_peaks + 1) for q in ("frequency_hz", "amplitude_m"))]
    num = lambda v: "" if v is None else (str(v) if isinstance(v, (str, int)) else repr(float(v)))  # noqa: E731
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r, row_named, row_peaks in zip(rows, named, peaks):
            orders = {o["order"]: o for o in r["orders"]}
            lines = {ln["name"]: ln for ln in row_named}
            values = [r[k] for k in RUNOUT_CSV_SCALARS]
            for k in range(1, n_orders + 1):
                o = orders.get(k)
                values += [None, None] if o is None else [o["amplitude_m"], o["phase_deg"]]
            for n in names:
                ln = lines.get(n)
                values += [None, None] if ln is None else [ln["frequency_hz"], ln["amplitude_m"]]
            for k in range(n_peaks):
                values += [None, None] if k >= len(row_peaks) else [row_peaks[k]["frequency_hz"],
                                                                      row_peaks[k]["amplitude_m"]]
            w.writerow([num(v) for v in values])
    return Path(path)
