"""The rig's subcommands: ``run`` (the whole ROS 2 rig), ``view`` (the Rerun view of a bag) and ``play``
(a bag onto its ROS topics)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import starter_ended_on_error


def cmd_run(args: argparse.Namespace) -> int:
    from ..rig.node_processes import NodeStarter

    # the fork starter first (spawned by the package's main before these imports, else now): its imports
    # (rclpy, the nodes, the model) run beside the launcher's own and the config's checks, on the other
    # core; run_rig gives it the run, or ends it if the run is refused
    starter, args.early_starter = getattr(args, "early_starter", None), None
    if starter is None and args.nodes == "fork":
        starter = NodeStarter.spawn()
    with starter_ended_on_error(starter):
        from ..rig.launcher import run_rig
    result = run_rig(args.config, args.out, overrides=list(args.set or []), progress=not args.no_progress,
                     ros_domain_id=args.ros_domain_id, respawn=("analyzer",) if args.respawn_analyzer else (),
                     start_nodes=args.nodes, starter=starter)
    _print_run_summary(result.out_dir, result.report)
    return 0


def _print_run_summary(out_dir, report: dict) -> None:
    stats = report.get("stats", {})
    window = report.get("safe_window") or {}
    ranges = ", ".join(f"{a:.0f}-{b:.0f} rpm" for a, b in window.get("safe_ranges_rpm", [])) or "none"
    print(f"{report['config_name']}: {report['n_steps']} of {report['n_steps_planned']} steps, "
          f"{stats.get('sim_time_s', 0.0):.1f} s simulated in {stats.get('wall_s', 0.0):.1f} s "
          f"(real-time factor {stats.get('real_time_factor', 0.0):.1f}, sweep phase "
          f"{stats.get('sweep_real_time_factor', 0.0):.1f})")
    print(f"safe operating window (model, {window.get('margin', '')}): {ranges}")
    for row in (report.get("stability") or {}).get("unstable_steps", []):   # fluid-dynamic bearings
        print(f"unstable: step_index {row['step_index']} ({row['speed_rpm']:.0f} rpm, "
              f"{'run' if row['run'] else 'not run'}): {row['mode_label']} grows at {row['frequency_hz']:.1f} Hz")
    if report.get("message"):
        print(report["message"])
    for name in ("bag", "rig.rrd", "waterfall.png", "campbell.png", "modes.png", "report.md", "report.json"):
        if (Path(out_dir) / name).exists():   # modes.png: only with frf.modal_fit
            print(f"  {out_dir}/{name}")


def cmd_view(args: argparse.Namespace) -> int:
    from ..rig.rerun_export import bag_to_rrd

    options = {k: v for k, v in (("detail_s", args.detail_s), ("envelope_s", args.envelope_s),
                                 ("frames_per_impact", args.frames_per_impact)) if v is not None}
    bar = None

    def progress(fraction: float) -> None:   # the bar appears once the bag reads (no bar before an error)
        nonlocal bar
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=100, unit="%", desc="rig.rrd", mininterval=0.1 if sys.stderr.isatty() else 10.0)
        bar.n = round(100 * fraction)
        bar.update(0)

    try:
        try:   # rclpy's decoder where ROS is installed (12x faster), else the schema-driven one
            from ..nodes._bag_decode import ros_messages as decoder
        except ImportError:
            decoder = None
        path = bag_to_rrd(args.bag, args.rrd_out, progress=progress if args.progress else None, decoder=decoder,
                          **options)
    finally:
        if bar is not None:
            bar.close()
    print(f"{args.bag}: Rerun view in {path} (open it with: rerun {path})")
    return 0


def cmd_play(args: argparse.Namespace) -> int:
    from ..nodes.player import play

    play(args.bag, rate=args.rate, topics=args.topics, loop=args.loop, topic_pairs=args.topic,
         clock_hz=args.clock_hz, ack_topics=args.ack_topic)
    return 0
