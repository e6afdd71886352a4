"""The rig's executor: rclpy's ``SingleThreadedExecutor`` with a short path for messages and timers.

On every wait rclpy's executor gathers each entity of each node, enters every handle, builds a new
wait set, and runs each ready callback as a ``Task`` through two coroutines: 0.3-0.5 ms of CPU per
message in the rig's nodes, more than most of their callbacks' own work (``bench/bench_executor.py``).
:class:`RigExecutor` keeps one wait set while the nodes' entities stay the same, and calls a ready
subscription's or timer's plain (not ``async``) callback directly. One ``spin_once`` serves every
such callback that one wait found ready (rclpy's serves one per call and keeps the rest for the
next), timers before messages as rclpy orders them.

Everything else goes rclpy's own way, unchanged, through the base class's ``spin_once(0)``: a ready
service, client or waitable (the parameter services, the sweep's action server), a node's guard
condition, ``async`` callbacks, timer callbacks that take a ``TimerInfo``, and every pending task
(futures, an action's execute callback) before any wait. ``spin_until_future_complete`` is rclpy's.
A callback's exception propagates out of ``spin_once`` as with rclpy's executor.

Not EventsExecutor (rclpy.experimental): that one lost transient-local messages and hung the rig
(BENCHMARKS.md). This one waits on the same rcl wait set as rclpy's, so what a wait sees is the same.

It builds on rclpy's ``Executor`` internals, so like nodes/_rclpy_private.py it is written for rclpy 9.1
(ROS 2 Kilted) and importing it with another version raises
:class:`~hdd_spindle_sim.errors.DependencyError`: the executor's pending tasks and their lock
(``_tasks``, ``_tasks_lock``), its wake-up and SIGINT guard conditions (``_guard``, ``_sigint_gc``), its
shutdown flag (``_is_shutdown``), a guard condition's ``_executor_triggered`` mark, a subscription's
``_callback_type``, and rcl's wait set (``_rclpy.WaitSet``). No other module names these
(tests/test_private_apis.py); a message is taken with nodes/_rclpy_private.py's ``take``.
"""

from __future__ import annotations

import inspect
from collections.abc import Iterator
from contextlib import contextmanager

from ..errors import require_version
from ._rclpy_private import LIBRARY, SUPPORTED, installed_version, take

require_version(LIBRARY, installed_version(), SUPPORTED)

from rclpy.exceptions import InvalidHandle, TimerCancelledError  # noqa: E402 - after the check
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402 - after the check
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy  # noqa: E402 - after the check
from rclpy.subscription import Subscription  # noqa: E402 - after the check
from rclpy.timer import TimerInfo  # noqa: E402 - after the check


def _plain(callback) -> bool:
    """Whether ``callback`` can be called directly: not a coroutine function."""
    return callback is not None and not inspect.iscoroutinefunction(callback)


def _wants_timer_info(callback) -> bool:
    try:
        return any(p.annotation is TimerInfo for p in inspect.signature(callback).parameters.values())
    except (TypeError, ValueError):   # no signature to read (a builtin): as rclpy, no TimerInfo
        return False


class _Plan:
    """The nodes' entities as one wait set holds them, and which of them take the short path."""

    def __init__(self, executor: RigExecutor, entities: tuple[list, ...]) -> None:
        self.entities = entities
        subs, timers, clients, services, waitables, node_guards = entities
        self.subs, self.timers, self.clients, self.services, self.waitables = subs, timers, clients, services, waitables
        self.guards = [g for g in (executor._guard, executor._sigint_gc) if g is not None] + node_guards
        self.node_guards = node_guards
        self.sub_of = {s.handle.pointer: s for s in subs}
        self.timer_of = {t.handle.pointer: t for t in timers}
        self.short_subs = {s.handle.pointer for s in subs if _plain(s.callback)
                           and s._callback_type is Subscription.CallbackType.MessageOnly}
        self.short_timers = {t.handle.pointer for t in timers
                             if _plain(t.callback) and not _wants_timer_info(t.callback)}
        counts = [len(subs), len(self.guards), len(timers), len(clients), len(services), 0]
        for waitable in waitables:
            n = waitable.get_num_entities()
            counts[0] += n.num_subscriptions
            counts[1] += n.num_guard_conditions
            counts[2] += n.num_timers
            counts[3] += n.num_clients
            counts[4] += n.num_services
            counts[5] += n.num_events
        self.wait_set = _rclpy.WaitSet(*counts, executor.context.handle)

    def fill(self) -> None:
        ws = self.wait_set
        ws.clear_entities()
        for sub in self.subs:
            ws.add_subscription(sub.handle)
        for timer in self.timers:
            ws.add_timer(timer.handle)
        for client in self.clients:
            ws.add_client(client.handle)
        for service in self.services:
            ws.add_service(service.handle)
        for guard in self.guards:
            ws.add_guard_condition(guard.handle)
        for waitable in self.waitables:
            waitable.add_to_wait_set(ws)


class RigExecutor(SingleThreadedExecutor):
    """A ``SingleThreadedExecutor`` whose ``spin_once`` serves plain subscription and timer callbacks
    directly (module docstring); use it as rclpy's."""

    def __init__(self, *, context=None) -> None:
        super().__init__(context=context)
        self._plan: _Plan | None = None
        self.n_short = 0   # callbacks served by the short path
        self.n_long = 0    # spin_once calls handed to rclpy's own path

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        """rclpy's shutdown (its guard conditions destroyed), and the kept wait set dropped with it: at
        a known point, not whenever the executor is collected."""
        done = super().shutdown(timeout_sec)
        self._plan = None
        return done

    def _entities(self) -> tuple[list, ...]:
        nodes = self.get_nodes()
        return ([s for n in nodes for s in n.subscriptions], [t for n in nodes for t in n.timers],
                [c for n in nodes for c in n.clients], [s for n in nodes for s in n.services],
                [w for n in nodes for w in n.waitables], [g for n in nodes for g in n.guards])

    def _current_plan(self) -> _Plan:
        entities = self._entities()
        if self._plan is None or self._plan.entities != entities:   # compared by identity, element by element
            self._plan = _Plan(self, entities)
        return self._plan

    def _tasks_pending(self) -> bool:
        with self._tasks_lock:
            if self._tasks:
                self._tasks = [t for t in self._tasks if not t[0].done()]
            return bool(self._tasks)

    def _long_path(self, timeout_sec: float | None) -> None:
        self.n_long += 1
        super().spin_once(timeout_sec)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        if self._tasks_pending():
            return self._long_path(timeout_sec)
        plan = self._current_plan()
        with self.context.handle:
            plan.fill()
            plan.wait_set.wait(-1 if timeout_sec is None or timeout_sec < 0 else int(timeout_sec * 1e9))
        if self._is_shutdown:
            return None
        if not self.context.ok():
            raise ExternalShutdownException()
        ws = plan.wait_set
        long_path = False
        for pointer in ws.get_ready_entities("timer"):
            if pointer not in plan.short_timers:
                long_path = True
                continue
            timer = plan.timer_of[pointer]
            try:
                if not timer.handle.is_timer_ready():
                    continue
                timer.handle.call_timer()
            except (InvalidHandle, TimerCancelledError):   # destroyed or cancelled by a callback
                continue
            self.n_short += 1
            timer.callback()
        for pointer in ws.get_ready_entities("subscription"):
            if pointer not in plan.short_subs:
                long_path = long_path or pointer in plan.sub_of
                continue
            sub = plan.sub_of[pointer]
            msg = take(sub)   # None also when a callback of this wait destroyed it
            if msg is None:
                continue
            self.n_short += 1
            sub.callback(msg)
        ready_guards = ws.get_ready_entities("guard_condition")
        for guard in plan.node_guards:   # rclpy's path re-triggers and serves them (as its own wait would)
            if guard.handle.pointer in ready_guards:
                guard._executor_triggered = True
                long_path = True
        if long_path or ws.get_ready_entities("service") or ws.get_ready_entities("client") \
                or any(w.is_ready(ws) for w in plan.waitables):
            self._long_path(0.0)
        return None


@contextmanager
def serving(node) -> Iterator[RigExecutor]:
    """A :class:`RigExecutor` of ``node``'s own for the ``with`` block; removed and shut down after it."""
    executor = RigExecutor(context=node.context)
    executor.add_node(node)
    try:
        yield executor
    finally:
        executor.remove_node(node)
        executor.shutdown()


def spin(node) -> None:
    """``rclpy.spin(node)`` on a :class:`RigExecutor` of its own: until rclpy is shut down."""
    with serving(node) as executor:
        while executor.context.ok() and not executor._is_shutdown:
            executor.spin_once()
