"""The ``disk_flutter`` config section: off by default (nothing added), and one-line errors for bad input.

References: the README's rule for a user's mistake (one line naming the field, the value and what is
allowed; exit status 2, no traceback); the section's docstring for the ranges; the sampling theorem
for the band's upper limit (the LDV's Nyquist frequency); the stack's disk indices (0 = lowest).
"""

import subprocess
import sys
from pathlib import Path

import pytest

from hdd_spindle_sim.config import config_from_dict, config_to_dict, load_config
from hdd_spindle_sim.errors import ConfigError

CONFIG = Path(__file__).resolve().parents[1] / "config"
ON = "disk_flutter.psd_n2_per_hz=1e-10"


def test_off_by_default():
    cfg = load_config(CONFIG / "paper_example2.yaml")
    assert not cfg.disk_flutter.enabled
    assert cfg.disk_flutter.disk_indices(cfg.stack.n_disks) == (0, 1, 2)
    assert config_from_dict(config_to_dict(cfg)) == cfg


def test_yaml_round_trip_and_units():
    cfg = load_config(CONFIG / "paper_example2.yaml", [ON, "disk_flutter.f_low_hz=500", "disk_flutter.f_high_hz=3000",
                                                      "disk_flutter.disks=[0, 2]", "disk_flutter.sector_deg=90",
                                                      "disk_flutter.angle_deg=45", "disk_flutter.inner_radius_m=0.03",
                                                      "disk_flutter.seed=9"])
    fl = cfg.disk_flutter
    assert fl.enabled and fl.disk_indices(3) == (0, 2)
    assert fl.angle_rad == pytest.approx(0.7853981633974483, rel=1e-12)
    data = config_to_dict(cfg)
    assert data["disk_flutter"]["angle_deg"] == pytest.approx(45.0)
    assert config_from_dict(data) == cfg


@pytest.mark.parametrize("overrides,message", [
    (["disk_flutter.psd_n2_per_hz=-1e-9"], r"^disk_flutter.psd_n2_per_hz=-1e-09: must be >= 0 and <= 1$"),
    ([ON, "disk_flutter.f_low_hz=3000", "disk_flutter.f_high_hz=2000"],
     r"^disk_flutter.f_low_hz=3000: must be < disk_flutter.f_high_hz=2000 by at least 10 Hz$"),
    ([ON, "disk_flutter.f_low_hz=2000", "disk_flutter.f_high_hz=2000"],
     r"^disk_flutter.f_low_hz=2000: must be < disk_flutter.f_high_hz=2000 by at least 10 Hz$"),
    ([ON, "disk_flutter.f_high_hz=9000"],
     r"^disk_flutter.f_high_hz=9000: must be <= 8192 \(the Nyquist frequency of vibrometer.sample_rate_hz=16384\)$"),
    ([ON, "disk_flutter.disks=[1, 3]"],
     r"^disk_flutter.disks=\[1, 3\]: disk 3 is not on the stack; must be disk indices 0 to 2 \(0 = lowest\)$"),
    ([ON, "disk_flutter.disks=[-1]"], r"^disk_flutter.disks\[0\]=-1: must be >= 0 and <= 63$"),
    ([ON, "disk_flutter.disks=[0.5]"], r"^disk_flutter.disks=\[0.5\]: must be whole disk indices$"),
    ([ON, "disk_flutter.disks=[1, 1]"], r"^disk_flutter.disks=\[1, 1\]: must not repeat a disk$"),
    ([ON, "disk_flutter.sector_deg=0"], r"^disk_flutter.sector_deg=0: must be > 0 and <= 360$"),
    ([ON, "disk_flutter.inner_radius_m=0.05"],
     r"^disk_flutter.inner_radius_m=0.05: must be >= 0.017 and < 0.047 \(on the disk, from its clamp to its rim\)$"),
])
def test_bad_flutter_input_gives_one_line(overrides, message):
    with pytest.raises(ConfigError, match=message) as info:
        load_config(CONFIG / "paper_example2.yaml", overrides)
    assert "\n" not in str(info.value)


def test_an_unused_band_is_not_checked_while_off():
    """Off (PSD 0), the band is not held to the LDV rate: a slow LDV with the default band loads."""
    assert not load_config(None, ["vibrometer.sample_rate_hz=4096"]).disk_flutter.enabled


def test_cli_prints_one_line_and_exits_2():
    run = subprocess.run([sys.executable, "-m", "hdd_spindle_sim", "runout", str(CONFIG / "paper_example2.yaml"),
                          "--rpm", "7200", "--set", ON, "--set", "disk_flutter.disks=[5]"], capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.strip() == ("hdd-spindle-rig: error: disk_flutter.disks=[5]: disk 5 is not on the stack; "
                                  "must be disk indices 0 to 2 (0 = lowest)")
