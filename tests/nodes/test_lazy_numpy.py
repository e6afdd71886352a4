"""nodes/_lazy_numpy: in a fresh interpreter (the node starter's case), NumPy's submodules that no node uses
are not run by SciPy's import (its array-api-compat clone of NumPy's namespace), and each still works
whole at its first use.

Reference: the same calls in a fresh interpreter that imports NumPy as it comes, and the modules the
plain import runs (``numpy.f2py.crackfortran`` among them: what the deferral is for).
"""

from __future__ import annotations

import json
import subprocess
import sys

PROBE = """
import json, sys
deferred = []
if sys.argv[1] == "defer":
    from hdd_spindle_sim.nodes._lazy_numpy import defer_unused_numpy_submodules
    deferred = defer_unused_numpy_submodules()
import numpy as np
import scipy.linalg
ran = sorted(m for m in ("numpy.f2py.crackfortran", "numpy.testing._private.utils", "numpy.ma.core") if m in sys.modules)
x = np.ma.masked_invalid([1.0, float("nan"), 2.5])
np.testing.assert_array_equal(x.compressed(), [1.0, 2.5])
from numpy.ma import masked
from numpy.f2py import crackfortran
print(json.dumps({"deferred": deferred, "ran_at_import": ran, "sum": float(x.sum()), "count": int(x.count()),
                  "masked": bool(x[1] is masked), "f2py_include": callable(np.f2py.get_include),
                  "crackfortran": hasattr(crackfortran, "crackfortran"),
                  "eigh": scipy.linalg.eigh([[2.0, 1.0], [1.0, 2.0]], eigvals_only=True).tolist()}))
"""


def _probe(mode: str) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE, mode], check=True, capture_output=True, text=True, timeout=120)
    return json.loads(out.stdout)


def test_deferred_submodules_do_not_run_at_scipys_import_and_work_at_first_use():
    from hdd_spindle_sim.nodes._lazy_numpy import DEFERRED

    plain, deferred = _probe("plain"), _probe("defer")
    assert plain["deferred"] == [] and deferred["deferred"] == list(DEFERRED)
    assert plain["ran_at_import"] == ["numpy.f2py.crackfortran", "numpy.ma.core", "numpy.testing._private.utils"]
    assert deferred["ran_at_import"] == []
    for result in (plain, deferred):
        del result["deferred"], result["ran_at_import"]
    assert deferred == plain
    assert plain["sum"] == 3.5 and plain["count"] == 2 and plain["masked"] and plain["crackfortran"] and plain["f2py_include"]
    assert plain["eigh"] == [1.0, 3.0]
