"""Offline replay of a recorded spin-up test: bag -> the same per-step FRFs as the live analyzer.

:func:`analyze_bag` reads the bag's ``/hammer/force``, ``/ldv``, ``/spindle/state`` and
``/sweep/status`` with :func:`hdd_spindle_sim.io.bag.read_bag` (no ROS) and runs them, in file
order, through the very :class:`~hdd_spindle_sim.analysis.spinup.SpinupAnalyzer` the analyzer node
runs, configured from the config text the recorder stored in the bag's ``custom_data``. A runout
sweep's bag (``sweep.mode: runout``) is run through the analyzer's
:class:`~hdd_spindle_sim.analysis.runout_steps.RunoutStepAnalyzer` the same way (``/ldv``,
``/probe/radial``, ``/sweep/status``): the runout per step equals the live ``/runout`` bit for bit.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any, Mapping

import yaml

from hdd_spindle_sim.analysis.spinup import TOPICS, SpinupAnalyzer, StepFrf
from hdd_spindle_sim.config import FrfSettings
from hdd_spindle_sim.errors import BagError, ConfigError
from hdd_spindle_sim.io.msg_codec import SETTINGS_TOPIC, decode_frf_settings, decode_step_modes, frf_settings_of_frf

RUNOUT_UFF = "runout_spectra.uff"   # analyze_bag's UFF 58 of a runout sweep's spectra (runout_uff)
RUNOUT_SPECTRA_CSV = "runout_spectra"   # analyze_bag's folder of per-step NRRO spectrum CSVs (runout_csv)


def nrro_spectrum_csv_name(step: Any) -> str:
    """The CSV file name of a runout step's NRRO spectra: ``step_IIII_RPMrpm.csv``."""
    from hdd_spindle_sim.units import reported_rpm

    return f"step_{step.step_index:04d}_{reported_rpm(step.speed_rad_s):.0f}rpm.csv"

__all__ = ["RUNOUT_SPECTRA_CSV", "RUNOUT_UFF", "analyze_bag", "nrro_spectrum_csv_name", "analyze_runout_bag", "bag_config", "live_frfs", "live_results", "live_runout",
           "live_step_modes", "recorded_frf_settings"]


def bag_config(bag_path: str | os.PathLike[str]) -> Any:
    """Return the :class:`~hdd_spindle_sim.config.SpindleConfig` stored in the bag's ``custom_data``."""
    from hdd_spindle_sim.config import config_from_dict, parse_yaml
    from hdd_spindle_sim.io.bag import bag_custom_data

    text = bag_custom_data(bag_path).get("config_text")
    if not text:
        raise BagError(f"bag path={str(bag_path)!r}: no custom_data config_text (not a hdd_spindle_sim rig bag)")
    try:
        return config_from_dict(parse_yaml(text))
    except (ConfigError, yaml.YAMLError) as err:
        raise BagError(f"bag path={str(bag_path)!r}: bad custom_data config_text: {err}") from None


def _first_per_step(bag_path: str | os.PathLike[str], topics: dict[str, bool], *,
                    closed: bool = False) -> dict[str, list[Any]]:
    """The decoded messages of each topic, the first per ``step_index`` (the first of all where the
    messages have none), in the order published, in one pass over the bag. ``topics`` maps each topic
    to whether it may be missing (else BagError); ``closed``: the recorder closed the bag (read_bag)."""
    from hdd_spindle_sim.io.bag import BagWarning, bag_summary, read_bag

    first: dict[str, dict[int, Any]] = {t: {} for t in topics}
    for topic, _, msg in read_bag(bag_path, list(topics), missing_ok=True, closed=closed):
        first[topic].setdefault(getattr(msg, "step_index", 0), msg)
    required = [t for t, missing_ok in topics.items() if not missing_ok and not first[t]]
    if required:   # no message: is the topic there at all? (a rig bag always has /frf)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BagWarning)
            present = set(bag_summary(bag_path).topics)
        absent = [t for t in required if t not in present]
        if absent:
            raise BagError(f"bag path={str(bag_path)!r}: none of topics={absent} present (has {sorted(present)})")
    return {t: list(v.values()) for t, v in first.items()}


def live_frfs(bag_path: str | os.PathLike[str], topic: str = "/frf", *, missing_ok: bool = False) -> list[Any]:
    """Return the decoded ``Frf`` messages the live analyzer published, one per step in the order
    published (empty if the topic holds none). A step published again, by an analyzer restarted in
    the run that re-analyzed it from the sample history, keeps its first message.

    Raises
    ------
    BagError
        The bag is missing or corrupt, or has no ``topic`` at all (a rig bag always has it; with
        ``missing_ok``, e.g. for another rig's bag, that gives an empty list).
    """
    return _first_per_step(bag_path, {topic: missing_ok})[topic]


def live_step_modes(bag_path: str | os.PathLike[str], topic: str = "/frf/modes") -> list[Any]:
    """The live analyzer's per-step modal identification (``StepModes`` messages as
    :class:`~hdd_spindle_sim.analysis.step_modes.StepModes`), first per step; empty if the bag has none
    (a run with ``frf.modal_fit`` off, or a bag from before it)."""
    return [decode_step_modes(m) for m in _first_per_step(bag_path, {topic: True})[topic]]


def live_results(bag_path: str | os.PathLike[str], frf_topic: str = "/frf",
                 modes_topic: str = "/frf/modes", *, closed: bool = False) -> tuple[list[Any], list[Any]]:
    """:func:`live_frfs` and :func:`live_step_modes` of a rig bag from one pass over it; ``closed``: its
    recorder closed it, so only these topics' messages are read, through the files' indexes (read_bag)."""
    got = _first_per_step(bag_path, {frf_topic: False, modes_topic: True}, closed=closed)
    return got[frf_topic], [decode_step_modes(m) for m in got[modes_topic]]


def live_runout(bag_path: str | os.PathLike[str], topic: str = "/runout") -> list[Any]:
    """The live analyzer's runout per step (:class:`~hdd_spindle_sim.analysis.runout_steps.StepRunout`,
    in step order) from the bag's ``Runout`` messages, the first per step and sensor; empty if none."""
    from hdd_spindle_sim.analysis.runout_steps import SENSORS, StepRunout
    from hdd_spindle_sim.io.bag import read_bag
    from hdd_spindle_sim.io.msg_codec import decode_runout
    from hdd_spindle_sim.analysis.spinup import stamp_ns

    by_step: dict[int, dict[str, Any]] = {}
    meta: dict[int, tuple[float, float]] = {}
    for _, _, msg in read_bag(bag_path, [topic], missing_ok=True):
        step, result = decode_runout(msg)
        by_step.setdefault(step, {}).setdefault(result.sensor, result)
        meta.setdefault(step, (float(msg.speed_rad_s), stamp_ns(msg) / 1e9))
    return [StepRunout(step, *meta[step], tuple(got[s] for s in SENSORS if s in got))
            for step, got in sorted(by_step.items())]


def analyze_runout_bag(bag_path: str | os.PathLike[str], config: Any) -> list[Any]:
    """The runout per step of a runout sweep's bag, offline (module docstring), in the order the live
    analyzer emitted them."""
    from hdd_spindle_sim.analysis.runout_steps import RUNOUT_TOPICS, RunoutStepAnalyzer
    from hdd_spindle_sim.io.bag import read_bag

    analyzer = RunoutStepAnalyzer(config)
    kind_of = {topic: kind for kind, topic in RUNOUT_TOPICS.items()}
    steps: list[Any] = []
    try:
        for topic, _, msg in read_bag(bag_path, list(kind_of)):
            steps.extend(analyzer.feed(kind_of[topic], msg))
    except (AttributeError, TypeError) as err:
        raise BagError(f"bag path={str(bag_path)!r}: messages do not have the rig's fields: {err}") from None
    return steps + analyzer.finish()


def recorded_frf_settings(bag_path: str | os.PathLike[str], config: Any) -> FrfSettings:
    """Return the FRF settings the live analyzer used, as the bag holds them: its ``/frf/settings``
    message; in a bag from before that topic, those its first ``/frf`` carries
    (:func:`~hdd_spindle_sim.io.msg_codec.frf_settings_of_frf`) over the settings of ``config`` (the
    bag's), which are also those of a bag without either."""
    got = _first_per_step(bag_path, {SETTINGS_TOPIC: True, "/frf": True})
    topic = SETTINGS_TOPIC if got[SETTINGS_TOPIC] else "/frf"
    try:
        if got[SETTINGS_TOPIC]:
            return decode_frf_settings(got[SETTINGS_TOPIC][0])
        base = FrfSettings.of_config(config)
        return frf_settings_of_frf(got["/frf"][0], base) if got["/frf"] else base
    except ConfigError as err:
        raise BagError(f"bag path={str(bag_path)!r}: {topic} holds FRF settings the analysis refuses: {err}") from None


def step_modes_of(config: Any, model: Any, frfs: list[StepFrf]) -> list[Any]:
    """The per-step modal identification of ``frfs`` as the live analyzer does it (``frf.modal_fit``)."""
    from hdd_spindle_sim.analysis.step_modes import identify_step_modes

    if not config.frf.modal_fit:
        return []
    return [identify_step_modes(model, s.step_index, s.speed_rad_s, s.estimate,
                                visible_threshold=config.frf.visible_mode_threshold) for s in frfs]


def analyze_bag(bag_path: str | os.PathLike[str], out_dir: str | os.PathLike[str] | None = None, *,
                topics: dict[str, str] | None = None, trigger_level_n: float | None = None, plots: bool = True,
                settings: Mapping[str, Any] | None = None, runout_uff: bool = False,
                runout_csv: bool = False) -> list[StepFrf]:
    """Estimate one FRF per sweep step from a bag alone and (with ``out_dir``) write the outputs.

    The FRF settings are, in order of precedence: ``settings``, those the live analyzer used (the
    bag's ``/frf/settings``, :func:`recorded_frf_settings`), the bag's config. With the live settings
    the FRFs equal the live ones bit for bit.

    Parameters
    ----------
    bag_path : path
        A rosbag2 MCAP directory written by the recorder (or by :class:`~hdd_spindle_sim.io.bag.BagWriter`).
    out_dir : path, optional
        Where ``waterfall.png``, ``campbell.png``, ``coherence.png``, ``report.json`` and ``report.md`` go.
    topics : dict, optional
        Topic names by kind (``force``, ``ldv``, ``state``, ``status``); default
        :data:`~hdd_spindle_sim.analysis.spinup.TOPICS`.
    trigger_level_n : float, optional
        Force trigger level [N]; default that of the config.
    settings : mapping, optional
        FRF settings by name, in wire form (:meth:`~hdd_spindle_sim.config.FrfSettings.from_wire`).
    runout_uff : bool, optional
        A runout sweep's NRRO spectra and RRO orders per step and sensor as UFF 58 into ``out_dir``
        (:data:`RUNOUT_UFF`, :func:`~hdd_spindle_sim.io.export.write_runout_uff`).
    runout_csv : bool, optional
        A runout sweep's NRRO spectra as one CSV per step into ``out_dir`` / :data:`RUNOUT_SPECTRA_CSV`
        (:func:`nrro_spectrum_csv_name`, :func:`~hdd_spindle_sim.io.export.write_nrro_spectrum_csv`).

    Returns
    -------
    list of StepFrf
        In the order the live analyzer emitted them.

    Raises
    ------
    BagError
        Missing, corrupt or foreign bag (one line).
    OutputError
        ``out_dir`` cannot be written (checked before the bag is read).
    ConfigError
        A bad setting (one line).
    """
    from hdd_spindle_sim.io.atomic import check_output_dir
    from hdd_spindle_sim.io.bag import BagWarning, read_bag

    if out_dir is not None:
        check_output_dir(out_dir, "out_dir")
    topics = dict(TOPICS if topics is None else topics)
    config = bag_config(bag_path)
    config = FrfSettings.from_wire(settings or {}, base=recorded_frf_settings(bag_path, config)).applied_to(config)
    analyzer = SpinupAnalyzer.from_config(config, trigger_level_n=trigger_level_n)
    kind_of = {topic: kind for kind, topic in topics.items()}
    frfs: list[StepFrf] = []
    try:
        for topic, _, msg in read_bag(bag_path, list(kind_of)):
            frfs.extend(analyzer.feed(kind_of[topic], msg))
    except (AttributeError, TypeError) as err:
        raise BagError(f"bag path={str(bag_path)!r}: messages do not have the rig's fields: {err}") from None
    frfs.extend(analyzer.finish())
    runout = analyze_runout_bag(bag_path, config) if config.sweep.mode == "runout" else None
    faults = analyzer.stream_faults()
    n_bad = sum(faults[f"{k}_{c}"] for k in ("ldv", "force") for c in ("n_gaps", "n_duplicate_blocks"))
    if n_bad:
        warnings.warn(BagWarning(
            f"bag path={str(bag_path)!r}: /ldv {faults['ldv_n_gaps']} gaps ({faults['ldv_n_missing_samples']} samples "
            f"missing), {faults['ldv_n_duplicate_blocks']} duplicate blocks; /hammer/force {faults['force_n_gaps']} gaps "
            f"({faults['force_n_missing_samples']} samples missing), {faults['force_n_duplicate_blocks']} duplicate "
            f"blocks; {faults['n_records_lost_to_gaps']} impact records lost to gaps"), stacklevel=2)
    if not frfs and runout is None:
        raise BagError(f"bag path={str(bag_path)!r}: no impact found on {topics['force']} (no FRF)")
    if out_dir is not None:
        from hdd_spindle_sim.model.spindle import assemble_spindle
        from hdd_spindle_sim.rig.report import build_report, run_status, write_plots, write_report
        from hdd_spindle_sim.rig.runout_report import write_runout_plots

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        model = assemble_spindle(config)
        step_modes = step_modes_of(config, model, frfs)
        if plots and frfs:
            write_plots(out, config, model, frfs, step_modes=step_modes)
        if plots and runout:
            write_runout_plots(out, config, runout)
        if runout_uff and runout:
            from hdd_spindle_sim.io.export import write_runout_uff

            write_runout_uff(out / RUNOUT_UFF, runout)
        if runout_csv and runout:
            from hdd_spindle_sim.io.export import write_nrro_spectrum_csv

            for step in runout:
                if any(len(r.nrro_spectrum_m) for r in step.results):
                    write_nrro_spectrum_csv(out / RUNOUT_SPECTRA_CSV / nrro_spectrum_csv_name(step), step)
        status, reason = run_status(config, frfs, model) if runout is None else \
            run_status(config, runout, model, what="runout")
        message = f"offline analysis of {bag_path}" + (f"; {reason}" if reason else "")
        write_report(out, build_report(config, model, frfs, exit_status=status, stats={"stream_faults": faults},
                                       message=message, step_modes=step_modes, runout=runout))
    return frfs
