"""The post-run jobs beside the report (rig/launcher.post_run): the ``.rrd`` export in a process of its
own and the report's model work on a thread.

Both start once the nodes have stopped, not beside them: on two cores these jobs slowed the rig by as
much as they saved (BENCHMARKS.md, the rig's timing design). The model work sends the export the model
part of its view (Campbell branches, safe window), so that it is computed once.
"""

from __future__ import annotations

import subprocess
import threading
from pathlib import Path
from typing import Any

from ..errors import SpindleSimError
from ..model.spindle import assemble_spindle


def start_rrd_export(out: Path, *, closed: bool = False) -> subprocess.Popen | None:
    """Start building ``out/rig.rrd`` from ``out/bag`` in a process of its own (it runs beside the
    report's model work and plots: two cores, two jobs); None if there is no bag. ``closed``: the
    recorder closed the bag (rerun_export.start_export). The model part of its view (Campbell branches,
    safe window) comes from the launcher's model work on its stdin (:class:`ModelWork`): computed once."""
    if not (out / "bag").is_dir():
        return None
    from .rerun_export import start_export

    log = open(out / "logs" / "rerun_export.log", "w", encoding="utf-8")
    try:
        return start_export(out / "bag", out / "rig.rrd", stdout=log, closed=closed, model_plots_stdin=True)
    finally:
        log.close()


def finish_rrd_export(proc: subprocess.Popen | None, out: Path, *, kill: bool = False) -> None:
    """Wait for the .rrd export (or stop it); its failure is one warning line, and no rig.rrd."""
    import warnings

    if proc is None:
        return
    if proc.stdin is not None and not proc.stdin.closed:   # the model work did not get to send its plots
        try:
            proc.stdin.close()
        except OSError:
            pass
    try:
        if kill:
            proc.terminate()
        code = proc.wait()
    except KeyboardInterrupt:
        proc.terminate()
        proc.wait()
        raise
    if code != 0 and not kill:
        lines = (out / "logs" / "rerun_export.log").read_text(encoding="utf-8", errors="replace").splitlines()
        why = next((ln for ln in reversed(lines) if "error" in ln), lines[-1] if lines else f"exit code {code}")
        warnings.warn(f"rig.rrd not written: {why}", UserWarning, stacklevel=3)


class ModelWork(threading.Thread):
    """The report's model-only parts (the model, its safe window, ``campbell.png`` into ``campbell_png``),
    computed on a thread while the launcher reads the bag's results; the .rrd ``export`` process (if
    any) is sent the model part of its view (rerun_export.send_model_plots) before the Campbell plot; the
    launcher sends it the steps' model modes and peaks next (:func:`send_step_models`)."""

    def __init__(self, config: Any, campbell_png: Path, export: subprocess.Popen | None = None) -> None:
        super().__init__(name="report-model", daemon=True)
        self.config = config
        self.campbell_png = campbell_png
        self.export = export
        self.result: tuple[Any, dict[str, Any]] | None = None
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            from .report import safe_window_section, write_campbell_plot

            model = assemble_spindle(self.config)
            self.result = (model, safe_window_section(self.config, model))
        except BaseException as err:  # noqa: BLE001 - raised where the result is used
            self.error = err
            return
        finally:
            if self.export is not None and self.export.stdin is not None:
                from .rerun_export import send_model_plots

                # its stdin stays open for the step models the launcher sends after them (send_step_models)
                send_model_plots(self.export, self.config, *(self.result or (None, None)), more=True)
        try:
            write_campbell_plot(self.campbell_png, self.config, *self.result)
        except (OSError, SpindleSimError):   # e.g. a full disk: write_plots tries again and reports it
            self.campbell_png.unlink(missing_ok=True)

    def products(self) -> tuple[Any, dict[str, Any]]:
        self.join()
        if self.error is not None:
            raise self.error
        assert self.result is not None
        return self.result


def send_step_models(export: subprocess.Popen | None, config: Any, models: Any) -> None:
    """Send the .rrd ``export`` (if any) the steps' model modes and FRF peaks the report computed
    (report.step_models), after the model work's plots: its FRF panels take them instead of solving
    each step's eigenproblem again; this closes its stdin."""
    if export is not None and export.stdin is not None and not export.stdin.closed:
        from .rerun_export import send_step_models as send

        send(export, config, models)
