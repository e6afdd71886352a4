"""The sweep planner without ROS (rig/sweep_planner.py with rig/impact_steps.py).

Reference: the rules in the planner's and the hammer program's module docstrings, worked out by hand
for a small sweep (docstrings give the arithmetic), driven by a kinematic rig that keeps the
simulator's command contract (nodes/simulation.py: a command stamped ``t`` acts at ``t + lead``; a
state every block, stamped at the block's end, counts the impacts that acted before it; the motor
ramps at its constant rate and is settled when at its target).
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from hdd_spindle_sim.config import HammerConfig, SweepConfig
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.rig.impact_steps import ImpactSteps
from hdd_spindle_sim.rig.sweep_planner import (ImpactSeries, LogLine, SpeedSetpoint, SpindleReading, StatusUpdate,
                                               StepProgram, SweepOutcome, SweepPlanner, goal_sweep)

BLOCK_S, LEAD_S = 0.25, 0.5
# 100, 110, 120 rad/s at 100 rad/s^2; records 0.1 s with 2 ms pre-trigger: hit period 0.107 s, a record
# ends 0.098 s after its trigger
SWEEP = SweepConfig(start_speed_rad_s=100.0, stop_speed_rad_s=120.0, step_speed_rad_s=10.0, ramp_rate_rad_s2=100.0,
                    settle_time_s=0.03, impacts_per_step=3, record_length_s=0.1, pre_trigger_s=0.002)


class KinematicRig:
    """States every ``block_s`` from the commands it was given (module docstring)."""

    def __init__(self, lead_s: float = LEAD_S, block_s: float = BLOCK_S) -> None:
        self.lead_s, self.block_s = lead_s, block_s
        self.k, self.t, self.speed, self.target = 0, 0.0, 0.0, 0.0
        self.speed_commands: list[tuple[float, float]] = []
        self.hits: list[float] = []

    def take(self, outputs) -> None:
        for out in outputs:
            if isinstance(out, SpeedSetpoint):
                self.speed_commands.append((out.stamp_s + self.lead_s, out.target_speed_rad_s))
            elif isinstance(out, ImpactSeries):
                self.hits += [out.stamp_s + self.lead_s + i * out.period_s for i in range(out.n_impacts)]
        self.speed_commands.sort()

    def _ramp_to(self, t: float) -> None:
        dv = SWEEP.ramp_rate_rad_s2 * (t - self.t)
        up = self.target >= self.speed
        self.speed = min(self.target, self.speed + dv) if up else max(self.target, self.speed - dv)
        self.t = t

    def state(self) -> SpindleReading:
        t = self.k * self.block_s
        self.k += 1
        while self.speed_commands and self.speed_commands[0][0] < t:
            at, target = self.speed_commands.pop(0)
            self._ramp_to(at)
            self.target = target
        self._ramp_to(t)
        return SpindleReading(t, self.speed, self.target, self.speed == self.target,
                              sum(h < t for h in self.hits), self.lead_s)


def _run(planner: SweepPlanner, rig: KinematicRig, n_states: int = 40, until: str = "done"):
    """Feed ``n_states`` states (stopping after the one that reaches phase ``until``); every output, by state time."""
    log = []
    for i in range(n_states):
        state = rig.state()
        out = planner.on_state(state, wall_s=0.01 * i)
        rig.take(out)
        log += [(state.t_s, o) for o in out]
        if planner.phase == until:
            break
    return log


def _of(log, kind):
    return [(t, o) for t, o in log if isinstance(o, kind)]


def _planner(**kwargs) -> SweepPlanner:
    program = ImpactSteps(SWEEP, HammerConfig(), series=kwargs.pop("series", True),
                          plan_ahead=kwargs.pop("plan_ahead", True))
    planner = SweepPlanner(SWEEP, program, **kwargs)
    planner.request(SWEEP.speeds_rad_s(), SWEEP.impacts_per_step, goal=kwargs.get("wait_for_last_frf_s", 0) > 0)
    return planner


def test_plan_ahead_series_and_step_cost():
    """Step 0: speed command at 0 acts at 0.5, the ramp to 100 rad/s takes 1 s: settled on the state at
    1.5; its series is stamped 1.5 + 0.03 (settling) = 1.53, 3 impacts 0.107 s apart, with the next
    speed stamped 1.53 + 3 * 0.107 = 1.851. Once a state (2.25) shows an impact started, step 1's series
    goes out stamped 1.851 + 0.1 (ramp of 10 rad/s) + 0.03 + 0.25 (one state period) = 2.231. Each step
    then costs 3 * 0.107 + 0.1 + 0.03 + 0.25 = 0.701 s from first impact to first impact; the last
    record (3.646 + 0.098) has passed on the state at 3.75: "done"."""
    log = _run(_planner(), KinematicRig())
    series = [o for _, o in _of(log, ImpactSeries)]
    assert [(o.first_impact_id, o.n_impacts) for o in series] == [(1, 3), (4, 3), (7, 3)]
    assert [o.stamp_s for o in series] == pytest.approx([1.53, 2.231, 2.932], abs=1e-12)
    assert all(o.period_s == pytest.approx(0.107, abs=1e-15) for o in series)
    assert [t for t, o in _of(log, ImpactSeries)] == [1.5, 2.25, 2.75]   # each sent on the state named above
    speeds = [o for _, o in _of(log, SpeedSetpoint)]
    assert [o.stamp_s for o in speeds] == pytest.approx([0.0, 1.851, 2.552], abs=1e-12)
    assert [o.target_speed_rad_s for o in speeds] == [100.0, 110.0, 120.0]
    first_hits = [o.stamp_s + LEAD_S for o in series]
    assert [b - a for a, b in zip(first_hits, first_hits[1:])] == pytest.approx([0.701, 0.701], abs=1e-12)
    done = [(t, o) for t, o in _of(log, StatusUpdate) if o.state == "done"]
    assert [(t, o.progress, o.message) for t, o in done] == [(3.75, 1.0, "3 steps")]


def test_every_state_gets_one_status_stamped_like_it():
    """The heartbeat rule: each state is answered with statuses stamped at its time, at least one and a
    heartbeat only when nothing else went out; before the sweep can start, 'idle' with the planned steps."""
    rig = KinematicRig()
    waiting = SweepPlanner(SWEEP, ImpactSteps(SWEEP, HammerConfig()), can_start=lambda: False)
    waiting.request(SWEEP.speeds_rad_s(), 3)
    out = waiting.on_state(rig.state(), wall_s=0.0)
    assert [(o.state, o.n_steps, o.target_speed_rad_s, o.heartbeat) for o in out] == [("idle", 3, 100.0, True)]
    log = _run(_planner(), KinematicRig())
    times = sorted({t for t, _ in log})
    assert times == [0.25 * k for k in range(16)]
    for t in times:
        statuses = [o for s, o in _of(log, StatusUpdate) if s == t]
        assert statuses and all(o.stamp_s == t for o in statuses)
        assert [o.heartbeat for o in statuses] in ([True], [False] * len(statuses))
    assert [o.progress for _, o in _of(log, StatusUpdate)] == sorted(o.progress for _, o in _of(log, StatusUpdate))


def test_one_impact_at_a_time_without_a_command_lead():
    """Lead 0 (commands act on arrival): one impact per command, stamped at the state that fires it; the
    next one once the previous record (0.098 s from the state that showed it started) has passed."""
    rig = KinematicRig(lead_s=0.0)
    log = _run(_planner(), rig)
    series = [(t, o) for t, o in _of(log, ImpactSeries)]
    assert all(o.n_impacts == 1 and o.stamp_s == t for t, o in series)
    assert [o.first_impact_id for _, o in series] == list(range(1, 10))
    # step 0: settled on the state at 1.0 (no lead), fired at 1.25 (0.03 s settling); each impact is seen on
    # the next state and its record has passed one state later
    assert [t for t, _ in series[:3]] == [1.25, 1.75, 2.25]
    assert not any(isinstance(o, SpeedSetpoint) and o.stamp_s > t for t, o in log)   # nothing sent ahead


def test_stall_rule():
    """No state for stall_timeout_s wall seconds while a sweep runs: 'failed', naming the step; a goal's
    result says 'failed'. Idle and before the first state, the wall clock alone fails nothing."""
    planner = SweepPlanner(SWEEP, ImpactSteps(SWEEP, HammerConfig()), stall_timeout_s=2.0)
    assert planner.tick(wall_s=100.0) == []
    planner.request(SWEEP.speeds_rad_s(), 3, goal=True)
    assert planner.tick(wall_s=200.0) == []   # pending: waits for its first state
    rig = KinematicRig()
    planner.on_state(rig.state(), wall_s=300.0)
    assert [o for o in planner.tick(wall_s=302.0) if not isinstance(o, LogLine)] == []
    out = planner.tick(wall_s=302.01)
    status = [o for o in out if isinstance(o, StatusUpdate)]
    assert [(o.state, o.message, o.step_index) for o in status] == \
        [("failed", "step_index=0: no /spindle/state for stall_timeout_s=2 s (simulation stalled or dead)", 0)]
    assert [o for o in out if isinstance(o, SweepOutcome)] == \
        [SweepOutcome("failed", "step_index=0: no /spindle/state for stall_timeout_s=2 s", 3, 0, 0)]
    assert planner.tick(wall_s=400.0) == []


def test_record_end_rule_waits_for_the_last_frf():
    """With an FRF wait the last step ends in 'analyzing' (stamped 3.75, the state its records passed
    on); states are not answered then; an FRF stamped before the sweep started is not counted; the last
    step's FRF gives 'done' and the goal's result with every step and FRF."""
    planner = _planner(wait_for_last_frf_s=5.0)
    rig = KinematicRig()
    log = _run(planner, rig, until="analyzing")
    assert [(t, o.state) for t, o in _of(log, StatusUpdate)][-1] == (3.75, "analyzing")
    assert planner.on_state(rig.state(), wall_s=1.0) == []
    for step in (0, 1):
        assert planner.on_frf(step, 2.0 + step, wall_s=1.0) == []
    assert planner.on_frf(2, -1.0, wall_s=1.0) == []   # stamped before the sweep's start (t = 0)
    out = planner.on_frf(2, 3.4, wall_s=1.1)
    assert [(o.state, o.stamp_s) for o in out if isinstance(o, StatusUpdate)] == [("done", 3.75)]
    assert [o for o in out if isinstance(o, SweepOutcome)] == [SweepOutcome("done", "3 steps", 3, 3, 3)]


def test_record_end_rule_gives_up_after_the_wait():
    """No FRF of the last step within wait_for_last_frf_s: 'done' once the wait has passed, saying so."""
    planner = _planner(wait_for_last_frf_s=5.0)
    _run(planner, KinematicRig(), until="analyzing")   # 'analyzing' from wall 0.15 s (the 16th state)
    assert [o for o in planner.tick(wall_s=5.15) if not isinstance(o, LogLine)] == []
    out = planner.tick(wall_s=5.16)
    note = "3 steps; no /frf of step 2 within wait_for_last_frf_s=5 s"
    assert [(o.state, o.message) for o in out if isinstance(o, StatusUpdate)] == [("done", note)]
    assert [o for o in out if isinstance(o, SweepOutcome)] == [SweepOutcome("done", note, 3, 3, 0)]


def test_cancel_holds_the_speed_and_reports_the_steps_done():
    """Cancel on the state at 2.75 (step 1 impacting, step 2's speed sent ahead, stamped 2.552): a speed
    command for step 1's 110 rad/s stamped max(2.552, 2.75) = 2.75 holds the spindle, then the status
    'canceled' naming step 2/3. The goal's result waits for the FRF of the step done (step 0): 1 of 3
    steps, 1 FRF. Nothing follows the cancel on later states but 'canceled' heartbeats."""
    planner = _planner(wait_for_last_frf_s=5.0)
    rig = KinematicRig()
    _run(planner, rig, n_states=11)
    state = rig.state()
    assert (state.t_s, planner.step, planner.phase) == (2.75, 1, "impacting")
    out = planner.on_state(state, wall_s=1.0, cancel=True)
    kinds = [type(o).__name__ for o in out if not isinstance(o, LogLine)]
    assert kinds == ["SpeedSetpoint", "StatusUpdate"]
    assert (out[0].stamp_s, out[0].target_speed_rad_s) == (2.75, 110.0)
    status = [o for o in out if isinstance(o, StatusUpdate)][0]
    assert (status.state, status.step_index) == ("canceled", 1)
    assert status.message.startswith("canceled by the /sweep client at step 2/3 (step_index 1, 1050 rpm")
    later = planner.on_state(rig.state(), wall_s=1.1, cancel=True)
    assert [(o.state, o.heartbeat) for o in later] == [("canceled", True)]
    out = planner.on_frf(0, 2.03, wall_s=1.2)
    assert out == [SweepOutcome("canceled", status.message, 3, 1, 1)]


def test_cancel_result_after_the_frf_wait():
    """No FRF of the steps done: the canceled goal's result comes once the FRF wait has passed, with 0 FRFs."""
    planner = _planner(wait_for_last_frf_s=5.0)
    rig = KinematicRig()
    _run(planner, rig, n_states=11)
    planner.on_state(rig.state(), wall_s=1.0, cancel=True)
    assert [o for o in planner.tick(wall_s=6.0) if not isinstance(o, LogLine)] == []
    out = planner.tick(wall_s=6.01)
    assert [o.n_frfs for o in out if isinstance(o, SweepOutcome)] == [0]
    assert any(isinstance(o, LogLine) and "no /frf of step_index 0 within 5 s" in o.text for o in out)


def test_sim_time_bound_covers_the_sweep():
    """The launcher's estimate: per step the ramp, two state periods, the settling, the command lead and
    the impacts: (1 + 0.5 + 0.03 + 0.5 + 3 * 0.107) + 2 * (0.1 + 1.351) = 5.253 s with a series, against
    3.75 s run above; one at a time, each impact takes at most lead + 2 blocks + record: 6.153 s."""
    speeds = SWEEP.speeds_rad_s()
    assert _planner().sim_time_s(speeds, block_s=BLOCK_S, lead_s=LEAD_S) == pytest.approx(5.253, abs=1e-12)
    one_by_one = _planner(series=False)
    assert one_by_one.sim_time_s(speeds, block_s=BLOCK_S, lead_s=0.0) == pytest.approx(
        (1.0 + 0.5 + 0.03 + 3 * 0.6) + 2 * (0.1 + 0.53 + 1.8), abs=1e-12)
    log = _run(one_by_one, KinematicRig(lead_s=0.0), n_states=80)
    assert log[-1][0] <= one_by_one.sim_time_s(speeds, block_s=BLOCK_S, lead_s=0.0)


@pytest.mark.parametrize("goal, match", [
    (dict(speeds_rpm=[1000.0, 20000.0]), r"speeds_rpm\[1\]=20000: must be in \[0, 15000\]"),
    (dict(start_speed_rpm=0.0, stop_speed_rpm=1000.0, step_speed_rpm=0.0), r"step_speed_rpm=0: must be > 0"),
    (dict(start_speed_rpm=float("nan")), r"start_speed_rpm=nan: must be a finite number of rpm >= 0"),
    (dict(speeds_rpm=[1000.0], impacts_per_step=101), r"impacts_per_step=101: must be in \[0, 100\]"),
])
def test_bad_goals_are_refused(goal, match):
    fields = dict(speeds_rpm=[], start_speed_rpm=0.0, stop_speed_rpm=0.0, step_speed_rpm=0.0, impacts_per_step=0)
    with pytest.raises(ConfigError, match=match):
        goal_sweep(SimpleNamespace(**{**fields, **goal}), SweepConfig())


def test_goal_defaults():
    """A list goal's rpm become rad/s (2 pi / 60); 0 impacts per step means the config's."""
    speeds, impacts = goal_sweep(SimpleNamespace(speeds_rpm=[600.0, 1200.0], impacts_per_step=0), SWEEP)
    assert speeds == pytest.approx([20 * 3.141592653589793, 40 * 3.141592653589793], rel=1e-15)
    assert impacts == 3


def test_a_sweep_cut_before_its_first_step_is_done_at_once_with_its_note():
    """A request with the steps ending early (fluid bearings, on_unstable: stop) says why in its "done"
    message; with no steps at all it is "done" on the first state, with no speed or impact sent."""
    cut = _planner()
    cut.request(SWEEP.speeds_rad_s()[:2], SWEEP.impacts_per_step, end_note="; stopped before step_index 2")
    done = [o for _, o in _of(_run(cut, KinematicRig()), StatusUpdate) if o.state == "done"]
    assert [o.message for o in done] == ["2 steps; stopped before step_index 2"]
    empty = _planner()
    empty.request([], SWEEP.impacts_per_step, end_note="; stopped before step_index 0")
    log = _run(empty, KinematicRig(), n_states=3)
    assert not _of(log, SpeedSetpoint) and not _of(log, ImpactSeries)
    assert [o.message for _, o in _of(log, StatusUpdate) if o.state == "done"] == ["0 steps; stopped before step_index 0"]


def test_a_step_program_is_abstract_and_an_incomplete_one_is_refused_at_construction():
    """StepProgram's hooks are abstract: the bare class and a program lacking one hook cannot be built
    (TypeError naming the hook); the hooks are exactly the program methods the planner calls (read from
    its source), and both programs of the rig (impacts, runout) implement them all."""
    import inspect
    import re

    from hdd_spindle_sim.rig import sweep_planner
    from hdd_spindle_sim.rig.runout_steps import RunoutSteps

    called = set(re.findall(r"\.program\.(\w+)\(", inspect.getsource(sweep_planner.SweepPlanner)))
    assert called == set(StepProgram.__abstractmethods__) and len(called) == 8
    with pytest.raises(TypeError, match="abstract"):
        StepProgram()
    hooks = {name: (lambda self, *args, **kwargs: None) for name in called}
    incomplete = type("Incomplete", (StepProgram,), {k: v for k, v in hooks.items() if k != "on_measuring"})
    with pytest.raises(TypeError, match="on_measuring"):
        incomplete()
    complete = type("Complete", (StepProgram,), hooks)()
    assert isinstance(complete, StepProgram)
    assert ImpactSteps.__abstractmethods__ == frozenset() and RunoutSteps.__abstractmethods__ == frozenset()
    SweepPlanner(SWEEP, ImpactSteps(SWEEP, HammerConfig()))
    SweepPlanner(SWEEP, RunoutSteps(SWEEP))
