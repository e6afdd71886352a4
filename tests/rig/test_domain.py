"""Each rig run holds a ROS domain id of its own (rig/domain.py): real flock locks, real processes."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hdd_spindle_sim.errors import RigError
from hdd_spindle_sim.rig import domain
from hdd_spindle_sim.rig.domain import DOMAIN_IDS, lease_domain


@pytest.fixture(autouse=True)
def private_lock_dir(tmp_path, monkeypatch):
    """Lock files of this test only (the real ones belong to rig runs that may be going on)."""
    monkeypatch.setattr(domain.tempfile, "gettempdir", lambda: str(tmp_path))


def test_held_ids_are_never_handed_out_twice_and_come_back_on_release():
    leases = [lease_domain(environment_id="") for _ in DOMAIN_IDS]
    ids = [lease.domain_id for lease in leases]
    assert sorted(ids) == list(DOMAIN_IDS)   # 101 runs, 101 different ids
    with pytest.raises(RigError, match=r"^no free ROS domain id in 1\.\.101: 101 rig runs"):
        lease_domain(environment_id="")
    leases[7].release()
    again = lease_domain(environment_id="")
    assert again.domain_id == ids[7]
    for lease in leases + [again]:
        lease.release()


def test_the_environment_domain_is_never_chosen():
    leases = [lease_domain(environment_id="42") for _ in range(len(DOMAIN_IDS) - 1)]
    assert 42 not in {lease.domain_id for lease in leases}
    for lease in leases:
        lease.release()


def test_an_explicit_id_is_refused_while_another_run_holds_it():
    with lease_domain(17) as first:
        assert first.domain_id == 17
        with pytest.raises(RigError, match=r"^ros_domain_id=17: taken by another rig run on this host"):
            lease_domain(17)
    with lease_domain(17) as again:
        assert again.domain_id == 17
    with pytest.raises(RigError, match=r"^ros_domain_id=233: must be an integer in 0\.\.232$"):
        lease_domain(233)


def test_a_node_process_that_inherited_the_lock_keeps_the_id_after_the_launcher_lets_go():
    lease = lease_domain(5)
    child = subprocess.Popen([sys.executable, "-c", "import sys; sys.stdin.read()"], stdin=subprocess.PIPE,
                             pass_fds=(lease.fd,))
    try:
        lease.release()   # the launcher is gone (or killed); its node lives on
        with pytest.raises(RigError, match="taken by another rig run"):
            lease_domain(5)
    finally:
        child.communicate(b"")
    with lease_domain(5) as again:   # the last holder exited: free again
        assert again.domain_id == 5
