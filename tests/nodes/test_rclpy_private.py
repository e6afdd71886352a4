"""Tests of nodes/_rclpy_private.py, the one module that uses rclpy's private internals.

Reference: rclpy's own exceptions, raised as rclpy raises them, for the error texts read. The version
check and the rule that no other module names these internals: tests/test_private_apis.py.
"""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")

from hdd_spindle_sim.nodes import _rclpy_private as private  # noqa: E402


def test_the_error_texts_read_are_rclpys():
    """rclpy's InvalidParameterValueException for a value an ``on_set`` check refused: the reason comes
    back as our check worded it; an rcl init error without its prefix and source location."""
    from rclpy.exceptions import InvalidParameterValueException

    err = InvalidParameterValueException("stall_timeout_s", 0.0, "stall_timeout_s=0.0: must be a float in [0.1, 3600]")
    assert private.parameter_refusal_reason(err) == "stall_timeout_s=0.0: must be a float in [0.1, 3600]"
    assert private.parameter_refusal_reason(ValueError("x")) is None
    text = "failed to initialize rcl: Couldn't parse remap rule: '-r __ns:=x', at /tmp/src/rcl/arguments.c:1"
    assert private.init_error_text(RuntimeError(text)) == "Couldn't parse remap rule: '-r __ns:=x'"


def test_log_writes_the_line_rclpys_logger_writes(capfd):
    """``private.log`` (no caller lookup) gives the console line ``RcutilsLogger.info`` gives, and
    nothing below the logger's level. Reference: rclpy's own logger, on the same stream."""
    import rclpy.logging
    from rclpy.logging import LoggingSeverity

    logger = rclpy.logging.get_logger("hdd_log_test")
    logger.info("reference line")
    private.log(logger, LoggingSeverity.INFO, "fast line")
    private.log(logger, LoggingSeverity.DEBUG, "below the level")
    lines = [ln for ln in capfd.readouterr().err.splitlines() if "hdd_log_test" in ln]
    assert len(lines) == 2, lines
    ref, fast = (ln.split("]", 2) for ln in lines)   # "[INFO", " [time", " [name]: text"
    assert (fast[0], fast[2]) == (ref[0], ref[2].replace("reference line", "fast line")), lines
