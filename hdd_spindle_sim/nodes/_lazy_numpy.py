"""NumPy's submodules that no node uses, made to load at their first use only, in the node starter.

SciPy's vendored array-api-compat namespace for NumPy (``scipy._lib.array_api_compat.numpy``, imported
with ``scipy.linalg`` and so with the model) clones NumPy's namespace: ``from numpy import *`` and a
``getattr`` of every public name. That imports each submodule NumPy itself loads only on first use,
among them ``numpy.f2py`` (the Fortran wrapper generator: its parser compiles a few hundred regular
expressions at import), ``numpy.testing`` (with ``unittest``) and ``numpy.ma``. In the node starter,
whose imports outlast the launcher's head start on the rig's start-up path, that was about 0.12 s of
its 0.8 s of CPU (ten pairs side by side, BENCHMARKS.md).

:func:`defer_unused_numpy_submodules` puts each of :data:`DEFERRED` in ``sys.modules`` and on
``numpy`` as a module of :class:`importlib.util.LazyLoader`: the clone gets the module object, and the
module's code runs at the first read of one of its attributes, so code that does use one gets it whole,
as imported. Called by the starter before anything imports SciPy; the other processes (the CLI, the
tests) import NumPy as it comes.
"""

from __future__ import annotations

import importlib.util
import sys

DEFERRED = ("numpy.f2py", "numpy.testing", "numpy.ma")


def defer_unused_numpy_submodules() -> list[str]:
    """Make each module of :data:`DEFERRED` not yet imported load at its first attribute read; return
    the names so made (none where NumPy lacks one or it is imported already)."""
    import numpy

    deferred = []
    for name in DEFERRED:
        if name in sys.modules:
            continue
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            continue
        spec.loader = importlib.util.LazyLoader(spec.loader)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)   # LazyLoader: runs nothing yet
        setattr(numpy, name.rpartition(".")[2], module)   # as the import system binds a submodule it loaded
        deferred.append(name)
    return deferred
