"""Suite-wide setup.

``make test`` runs the suite on every core with pytest-xdist (one process per core, whole files per
worker). Each worker then gets one numba thread unless the environment says otherwise: two workers
with two OpenMP threads each would oversubscribe a 2-core machine (spinning threads waiting on each
other), and no test here is about thread scaling (speed is measured in bench/). Must run before numba
is first imported, hence here.
"""
import os

if os.environ.get("PYTEST_XDIST_WORKER") and "NUMBA_NUM_THREADS" not in os.environ:
    os.environ["NUMBA_NUM_THREADS"] = "1"
