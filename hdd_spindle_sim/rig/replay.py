"""Offline replay of a recorded spin-up test: bag -> the same per-step FRFs as the live analyzer.

:func:`analyze_bag` reads the bag's ``/hammer/force``, ``/ldv``, ``/spindle/state`` and
``/sweep/status`` with :func:`hdd_spindle_sim.io.bag.read_bag` (no ROS) and runs them, in file
order, through the very :class:`~hdd_spindle_sim.analysis.spinup.SpinupAnalyzer` the analyzer node
runs, configured from the config text the recorder stored in the bag's ``custom_data``.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import yaml

from hdd_spindle_sim.analysis.spinup import TOPICS, SpinupAnalyzer, StepFrf
from hdd_spindle_sim.errors import BagError, ConfigError

__all__ = ["analyze_bag", "bag_config", "live_frfs"]


def bag_config(bag_path: str | os.PathLike[str]) -> Any:
    """Return the :class:`~hdd_spindle_sim.config.SpindleConfig` stored in the bag's ``custom_data``."""
    from hdd_spindle_sim.config import config_from_dict, parse_yaml
    from hdd_spindle_sim.io.bag import BagWarning, bag_summary

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagWarning)
        summary = bag_summary(bag_path)
    text = summary.custom_data.get("config_text")
    if not text:
        raise BagError(f"bag path={str(bag_path)!r}: no custom_data config_text (not a hdd_spindle_sim rig bag)")
    try:
        return config_from_dict(parse_yaml(text))
    except (ConfigError, yaml.YAMLError) as err:
        raise BagError(f"bag path={str(bag_path)!r}: bad custom_data config_text: {err}") from None


def live_frfs(bag_path: str | os.PathLike[str], topic: str = "/frf") -> list[Any]:
    """Return the decoded ``Frf`` messages the live analyzer published, one per step in the order
    published (empty if none were recorded). A step published again, by an analyzer restarted in the
    run that re-analyzed it from the sample history, keeps its first message."""
    from hdd_spindle_sim.io.bag import read_bag

    first: dict[int, Any] = {}
    try:
        for _, _, msg in read_bag(bag_path, [topic]):
            first.setdefault(msg.step_index, msg)
    except BagError:
        return []
    return list(first.values())


def analyze_bag(bag_path: str | os.PathLike[str], out_dir: str | os.PathLike[str] | None = None, *,
                topics: dict[str, str] | None = None, estimator: str | None = None,
                trigger_level_n: float | None = None, plots: bool = True) -> list[StepFrf]:
    """Estimate one FRF per sweep step from a bag alone and (with ``out_dir``) write the outputs.

    Parameters
    ----------
    bag_path : path
        A rosbag2 MCAP directory written by the recorder (or by :class:`~hdd_spindle_sim.io.bag.BagWriter`).
    out_dir : path, optional
        Where ``waterfall.png``, ``campbell.png``, ``report.json`` and ``report.md`` go.
    topics : dict, optional
        Topic names by kind (``force``, ``ldv``, ``state``, ``status``); default
        :data:`~hdd_spindle_sim.analysis.spinup.TOPICS`.
    estimator : {"H1", "H2", "Hv"}, optional
        Default: the estimator of the bag's live ``/frf`` messages, else ``"H1"``.
    trigger_level_n : float, optional
        Force trigger level [N]; default that of the config.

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
    """
    from hdd_spindle_sim.io.atomic import check_output_dir
    from hdd_spindle_sim.io.bag import read_bag

    if out_dir is not None:
        check_output_dir(out_dir, "out_dir")
    topics = dict(TOPICS if topics is None else topics)
    config = bag_config(bag_path)
    if estimator is None:
        live = live_frfs(bag_path)
        estimator = str(live[0].estimator) if live else "H1"
    analyzer = SpinupAnalyzer.from_config(config, estimator=estimator, trigger_level_n=trigger_level_n)
    kind_of = {topic: kind for kind, topic in topics.items()}
    frfs: list[StepFrf] = []
    try:
        for topic, _, msg in read_bag(bag_path, list(kind_of)):
            frfs.extend(analyzer.feed(kind_of[topic], msg))
    except (AttributeError, TypeError) as err:
        raise BagError(f"bag path={str(bag_path)!r}: messages do not have the rig's fields: {err}") from None
    frfs.extend(analyzer.finish())
    faults = analyzer.stream_faults()
    n_bad = sum(faults[f"{k}_{c}"] for k in ("ldv", "force") for c in ("n_gaps", "n_duplicate_blocks"))
    if n_bad:
        from hdd_spindle_sim.io.bag import BagWarning

        warnings.warn(BagWarning(
            f"bag path={str(bag_path)!r}: /ldv {faults['ldv_n_gaps']} gaps ({faults['ldv_n_missing_samples']} samples "
            f"missing), {faults['ldv_n_duplicate_blocks']} duplicate blocks; /hammer/force {faults['force_n_gaps']} gaps "
            f"({faults['force_n_missing_samples']} samples missing), {faults['force_n_duplicate_blocks']} duplicate "
            f"blocks; {faults['n_records_lost_to_gaps']} impact records lost to gaps"), stacklevel=2)
    if not frfs:
        raise BagError(f"bag path={str(bag_path)!r}: no impact found on {topics['force']} (no FRF)")
    if out_dir is not None:
        from hdd_spindle_sim.model.spindle import assemble_spindle
        from hdd_spindle_sim.rig.report import build_report, write_plots, write_report

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        model = assemble_spindle(config)
        if plots:
            write_plots(out, config, model, frfs)
        write_report(out, build_report(config, model, frfs, exit_status="ok", stats={"stream_faults": faults},
                                       message=f"offline analysis of {bag_path}"))
    return frfs
