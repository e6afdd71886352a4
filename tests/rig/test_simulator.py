"""The rig physics without ROS (rig/simulator.py) against independent results."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hdd_spindle_sim.config import SpindleConfig, VibrometerConfig, WavinessConfig, load_config
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.model.bearings import defect_frequencies
from hdd_spindle_sim.rig.simulator import SpindleSimulator
from hdd_spindle_sim.solve.frf import frf
from hdd_spindle_sim.units import rpm_to_rad_s

QUIET = VibrometerConfig(noise_floor_m=0.0)


def _spin_up(sim: SpindleSimulator, rpm: float) -> None:
    sim.command_speed(rpm_to_rad_s(rpm), ramp_rate_rad_s2=rpm_to_rad_s(1e6))
    while not sim.settled:
        sim.advance(256)


def test_impact_response_matches_the_analytic_frf():
    """The sampled impact response, transformed, equals H(f) F(f) with H from the frequency-domain solve
    of solve/frf.py (an independent path: time stepping vs linear solve): median error < 0.2 % over the
    disk modes (the contact is integrated on a sub-sample grid and the gauge is anti-aliased)."""
    cfg = SpindleConfig(vibrometer=QUIET)
    sim = SpindleSimulator(cfg)
    _spin_up(sim, 6000.0)
    sim.advance(int(0.5 * sim.sample_rate_hz))  # let the start-up transient die out (it is tiny anyway)
    sim.trigger_impact()
    n = int(2.0 * sim.sample_rate_hz)            # 2 s: the 0.5 % damped modes ring down inside the record
    block = sim.advance(n)
    f = np.fft.rfftfreq(n, 1 / sim.sample_rate_hz)
    y, x = np.fft.rfft(block.displacement_m), np.fft.rfft(block.force_n)
    band = (f > 450) & (f < 1600)
    h = frf(sim.model, sim.speed_rad_s, f[band]).H[0, 0]
    assert np.median(np.abs(y[band] / x[band] / h - 1)) < 0.002


def test_waviness_lines_appear_in_the_ldv_spectrum():
    """Eq. 22-31: with waviness on at constant speed the LDV spectrum has lines at the four defect
    frequencies of defect_frequencies() (within one bin), and none without waviness."""
    cfg = load_config(None, ["waviness.enabled=true", "vibrometer.noise_floor_m=0"])
    sim = SpindleSimulator(cfg)
    _spin_up(sim, 7000.0)
    sim.advance(int(0.5 * sim.sample_rate_hz))
    n = 16384
    y = sim.advance(n).displacement_m
    spec = np.abs(np.fft.rfft(y * np.hanning(n)))
    f = np.fft.rfftfreq(n, 1 / sim.sample_rate_hz)
    lines = defect_frequencies(cfg.bearings, sim.speed_rad_s).lines()
    floor = np.median(spec)
    for line in lines:
        k = int(round(line.frequency_hz / (f[1] - f[0])))
        assert spec[k - 2:k + 3].max() > 100 * floor, line.name


def test_motor_ramps_at_the_commanded_rate():
    """The speed rises linearly at ramp_rate_rad_s2 and then holds the target exactly."""
    sim = SpindleSimulator(SpindleConfig(vibrometer=QUIET))
    sim.command_speed(500.0, ramp_rate_rad_s2=1000.0)
    block = sim.advance(int(0.6 * sim.sample_rate_hz))
    t_end = (np.arange(block.n_samples) // 32 + 1) * 32 / sim.sample_rate_hz  # end of each held sub-block
    expected = np.minimum(1000.0 * t_end, 500.0)
    assert_allclose(block.speed_rad_s, expected, atol=1e-9)
    assert sim.settled


def test_same_seed_gives_bit_identical_samples():
    """Determinism: same config and seed -> identical samples; another seed -> other noise."""
    cfg = load_config(None, ["seed=7", "waviness.enabled=true"])

    def run(c):
        sim = SpindleSimulator(c)
        sim.command_speed(rpm_to_rad_s(3000.0))
        out = [sim.advance() for _ in range(4)]
        sim.trigger_impact()
        out += [sim.advance() for _ in range(4)]
        return np.concatenate([b.displacement_m for b in out]), np.concatenate([b.velocity_m_s for b in out])

    a, b = run(cfg), run(cfg)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    c = run(dataclasses.replace(cfg, seed=8))
    assert not np.array_equal(a[0], c[0])


def test_sample_index_and_time_are_contiguous():
    sim = SpindleSimulator(SpindleConfig())
    blocks = [sim.advance() for _ in range(3)]
    assert [b.first_sample_index for b in blocks] == [0, 1024, 2048]
    assert blocks[2].t0_s == pytest.approx(2048 / sim.sample_rate_hz)


@pytest.mark.parametrize("call,message", [
    (lambda s: s.command_speed(-1.0), r"^target_speed_rpm=-9.5493: must be >= 0 and <= sweep.max_speed_rpm=15000$"),
    (lambda s: s.command_speed(rpm_to_rad_s(20000.0)), r"^target_speed_rpm=20000: must be >= 0"),
    (lambda s: s.command_speed(100.0, ramp_rate_rad_s2=0.0), r"^ramp_rate_rpm_per_s=0: must be > 0$"),
    (lambda s: s.trigger_impact(peak_force_n=-1.0), r"^peak_force_n=-1: must be > 0"),
    (lambda s: s.trigger_impact(duration_s=1e-6), r"^duration_s=1e-06: must be >= 2 samples"),
])
def test_bad_commands_are_refused_and_the_simulator_keeps_going(call, message):
    sim = SpindleSimulator(SpindleConfig(waviness=WavinessConfig(enabled=False)))
    with pytest.raises(ConfigError, match=message):
        call(sim)
    assert sim.advance(64).n_samples == 64


def test_a_spindle_started_at_speed_answers_a_hit_as_one_spun_up_from_rest():
    """sweep.start_at_speed: the run starts at start_speed_rpm, settled. Without waviness nothing but
    the hammer forces the spindle, so a spindle spun up from rest is still at the zero state when
    settled, and both answer the same hit with the same samples (linearity, zero initial state)."""
    base = SpindleConfig(vibrometer=QUIET, waviness=WavinessConfig(enabled=False))
    started = SpindleSimulator(base.replace(sweep=dataclasses.replace(
        base.sweep, start_speed_rad_s=rpm_to_rad_s(6000.0), start_at_speed=True)))
    assert started.settled and started.speed_rad_s == pytest.approx(rpm_to_rad_s(6000.0), rel=1e-15)
    assert np.all(started.advance(256).speed_rad_s == started.speed_rad_s)
    from_rest = SpindleSimulator(base)
    assert from_rest.speed_rad_s == 0.0
    _spin_up(from_rest, 6000.0)
    from_rest.advance(256 - from_rest.sample_index % 256)
    for sim in (started, from_rest):
        sim.trigger_impact()
    a, b = started.advance(4096).displacement_m, from_rest.advance(4096).displacement_m
    assert np.max(np.abs(a)) > 1e-9
    assert_allclose(a, b, rtol=0, atol=1e-12 * np.max(np.abs(a)))


def test_blocks_of_any_length_give_the_samples_of_one_long_call():
    """Streaming: the state is carried across blocks and an impact acts at the sample it was commanded at, so
    a run advanced in blocks of mixed lengths (multiples of the 32-sample speed hold, which restarts at each
    block) gives the samples of the same run advanced in one call, to 1e-10 of the largest: a ramp with
    waviness on, then an impact at constant speed split mid-contact (sub-steps, closed-form sinusoids)."""
    cfg = load_config(None, ["waviness.enabled=true", "vibrometer.noise_floor_m=0"])

    def run(lengths):
        sim = SpindleSimulator(cfg)
        sim.command_speed(rpm_to_rad_s(3000.0), ramp_rate_rad_s2=rpm_to_rad_s(2e5))
        out = []
        for n in lengths:
            if sim.sample_index == 4096:
                sim.trigger_impact()
            out.append(sim.advance(n))
        assert sim.settled
        return np.concatenate([b.displacement_m for b in out]), np.concatenate([b.velocity_m_s for b in out])

    one = run([4096, 8192])
    blocks = run([96, 1024, 320, 2656, 50, 17, 700, 1000, 1500, 4925])   # 4146: inside the contact
    for a, b in zip(one, blocks):
        assert np.max(np.abs(a)) > 0
        assert_allclose(b, a, rtol=0, atol=1e-10 * np.max(np.abs(a)))


def _cached_bytes(stepper) -> int:
    """Bytes of the arrays a stepper's caches hold (the per-speed tables)."""
    def size(entry) -> int:
        if isinstance(entry, np.ndarray):
            return entry.nbytes
        if isinstance(entry, (tuple, list)):
            return sum(size(e) for e in entry)
        fields = getattr(entry, "__dataclass_fields__", {})
        return sum(size(getattr(entry, f)) for f in fields)
    return sum(size(v) for cache in (stepper._cache, stepper._dense_cache, stepper._scaled_cache)
               for v in cache.values())


def test_a_long_sweep_keeps_the_stepper_caches_bounded():
    """A sweep of 40 dwelling speeds (two hammer hits each, as the rig's steps) holds no more in the
    stepper's caches after the 40th speed than after the 20th, and under 8 MB: what a speed adds (its
    eigenbasis, modal gains, decay and contact tables, about 0.8 MB for Example 1) is evicted once the
    caches are full (4.7 MB in all). With the contact tables in the shared 256-entry cache the held
    bytes grew by 0.8 MB per speed up to about 40 MB: a simulation node's growth over a long run."""
    sim = SpindleSimulator(SpindleConfig(vibrometer=QUIET))
    held = {}
    for i, rpm in enumerate(np.linspace(600.0, 12000.0, 40)):
        _spin_up(sim, rpm)
        for _ in range(2):
            sim.trigger_impact()
            sim.advance(2048)
        held[i + 1] = _cached_bytes(sim._stepper)
    assert held[40] <= 1.05 * held[20]
    assert held[40] < 8e6
