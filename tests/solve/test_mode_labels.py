"""Mode labels of the paper's Example 1 at three speeds.

Expected multiplicities follow from the model's structure (docs/design.md): four identical disks give
three balanced and one unbalanced group for n = 0 (one each) and n = 1 (cos/sin pairs), four-fold
n = 2, 3 modes in each direction, and the five rigid-body modes of the hub on its bearings.
"""

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.solve.modal import modes
from hdd_spindle_sim.units import rpm_to_rad_s

EXAMPLE1 = Path(__file__).resolve().parents[2] / "config" / "paper_example1.yaml"
SPINNING = {"(0,0) balanced": 3, "(0,0) unbalanced": 1, "(0,1) balanced backward": 3, "(0,1) balanced forward": 3,
            "(0,1) unbalanced backward": 1, "(0,1) unbalanced forward": 1, "(0,2) backward": 4, "(0,2) forward": 4,
            "(0,3) backward": 4, "(0,3) forward": 4, "axial": 1, "lateral": 2, "rocking backward": 1,
            "rocking forward": 1}
AT_REST = {"(0,0) balanced": 3, "(0,0) unbalanced": 1, "(0,1) balanced": 6, "(0,1) unbalanced": 2, "(0,2)": 8,
           "(0,3)": 8, "axial": 1, "lateral": 2, "rocking": 2}


@pytest.fixture(scope="module")
def model():
    return assemble_spindle(load_config(EXAMPLE1))


@pytest.mark.parametrize("speed_rpm,expected", [(0.0, AT_REST), (6000.0, SPINNING), (11700.0, SPINNING)])
def test_example1_label_multiplicities(model, speed_rpm, expected):
    assert dict(Counter(modes(model, rpm_to_rad_s(speed_rpm)).labels)) == expected


def test_example1_ordering_at_11700_rpm(model):
    """Backward (0,2) falls below the unbalanced (0,1) backward mode at top speed, forward (0,3) is highest
    of the disk modes, and the unbalanced (0,1) pair sits below its balanced pair (hub coupling softens it)."""
    md = modes(model, rpm_to_rad_s(11700.0))
    f = lambda label: md.frequency_hz[md.find(label)]  # noqa: E731
    assert f("(0,2) backward").max() < f("(0,1) unbalanced backward").min()
    assert f("(0,1) unbalanced backward")[0] < f("(0,1) balanced backward").min()
    assert f("(0,1) unbalanced forward")[0] < f("(0,1) balanced forward").min()
    disk = [fr for fr, lab in zip(md.frequency_hz, md.labels) if lab.startswith("(")]
    assert np.isclose(max(disk), f("(0,3) forward").max())



def test_no_whirl_direction_at_rest():
    """At rest there is no gyroscopic term: the forward and backward whirl of a lateral or rocking pair
    coincide, so neither member has a direction (as AT_REST above), also with the hub's centre of mass
    off the span midpoint, where translation and rocking couple. Here the eigensolver returns the
    lower rocking pair as two forward-whirling combinations of the degenerate pair."""
    from hdd_spindle_sim.model.disk import assemble_disk, rescale_disk

    base = load_config(EXAMPLE1.parent / "paper_example2.yaml", ["disk.n_elements=8"])
    cfg = load_config(EXAMPLE1.parent / "paper_example2.yaml",
                      ["disk.n_elements=8", "disk.youngs_modulus_pa=6.9e10", "hub.cm_offset_m=0.0015"])
    model = assemble_spindle(cfg, disk=rescale_disk(assemble_disk(base.disk), cfg.disk))
    rigid = [lab for lab in modes(model, 0.0).labels if lab.split()[0] in ("lateral", "rocking", "axial")]
    assert len(rigid) == 5 and all(lab in ("lateral", "rocking", "axial") for lab in rigid)
    assert all(lab.split()[0] not in ("lateral", "rocking") or len(lab.split()) == 2
               for lab in modes(model, rpm_to_rad_s(3000.0)).labels)



@pytest.mark.parametrize("speed_rpm", [0.0, 6000.0])
def test_labels_of_a_subset_equal_the_full_labelling(model, speed_rpm):
    """labels_of (a few modes' labels only) against modes_of_eigensystem's labels of all modes, for single
    modes, every other mode, one mode of each degenerate cluster and all. The degenerate-cluster rule
    (members that disagree on a direction lose it) does not act on the paper's models, so it is made to:
    a (0,2) forward mode is given the eigenvalue of the four-fold (0,2) backward cluster, and all five
    must come out "(0,2)"."""
    import scipy.linalg

    from hdd_spindle_sim.solve.modal import kept_modes, labels_of, modes_of_eigensystem

    speed = rpm_to_rad_s(speed_rpm)
    lam, vec = scipy.linalg.eig(model.state_space(speed)[0])
    cases = [lam]
    if speed_rpm > 0:
        idx = kept_modes(lam)
        labels = modes_of_eigensystem(model, speed, lam, vec).labels
        merged = lam.copy()
        merged[idx[labels.index("(0,2) forward")]] = lam[idx[labels.index("(0,2) backward")]]
        cases.append(merged)
    for lam_case in cases:
        idx = kept_modes(lam_case)
        full = modes_of_eigensystem(model, speed, lam_case, vec).labels
        shapes = vec[: model.n_dof, idx] * 3.7   # any scale: labels_of normalises
        eig = lam_case[idx]
        n = len(idx)
        firsts = [k for k in range(n) if k == 0 or abs(eig[k] - eig[k - 1]) > 1e-9 * abs(eig[k])]
        for which in ([0], [n - 1], list(range(0, n, 2)), list(range(1, n, 2)), firsts, list(range(n))):
            assert labels_of(model, speed, eig, shapes, np.array(which)) == tuple(full[k] for k in which)
        assert labels_of(model, speed, eig, shapes, np.array([], dtype=int)) == ()
    if speed_rpm > 0:
        assert Counter(full)["(0,2)"] == 5   # the rule acted: the four-fold backward cluster and the forward mode
