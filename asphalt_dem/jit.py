"""One table of numba settings that every kernel in the package is built from.

On-disk caching (``cache=True``) is on: each kernel is defined once with the decorator (never two
variants of one function under one name), which is the case where numba's cache is safe, and it
keeps the test suite and CLI start-up from recompiling on every process. Set
``ASPHALT_DEM_NO_CACHE=1`` to turn caching off (e.g. a read-only install).
"""
import os

# One OpenMP policy for every parallel kernel of the package (both DEMs), set here because every kernel
# module imports this one, before numba's threading layer starts libgomp (libgomp reads these variables
# once, when it is loaded). Only defaults: whatever the environment already says wins.
#
# Waiting: a short spin, then sleep (GOMP_SPINCOUNT=10000, ~0.1 ms). libgomp's default spins ~300,000
# times (milliseconds): on a shared machine a spinning thread whose partner was descheduled made a 2-thread
# step of either DEM several times slower than one thread (3D: 0.09x at load 15 on 2 cores). Purely passive
# waiting (OMP_WAIT_POLICY=PASSIVE, a futex sleep) pays a wake-up of tens of microseconds at each of the
# two parallel regions of a step. The short spin rides out the gap between a step's two regions and the
# threads' imbalance, and bounds what a wait can waste (bench/dem2d.py --wait-policies measures the three;
# docs/dem2d.md "Performance"). Set OMP_WAIT_POLICY=PASSIVE where the cores are busy with other jobs.
#
# Binding: none. OMP_PROC_BIND=true (dem2d's default until 2026-12-16) pins the thread that starts a
# parallel region to the first CPU of the process's mask: every process running a kernel (dask workers,
# several users' runs) then shared CPU 0 while the other cores idled (checked with os.sched_getaffinity
# after one step: {0} with binding, {0, 1} without). On a dedicated machine OMP_PROC_BIND=true may steady
# a two-thread run; set it in the environment there.
if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
    os.environ["GOMP_SPINCOUNT"] = "10000"

import numba  # noqa: E402

CACHE = os.environ.get("ASPHALT_DEM_NO_CACHE", "0") != "1"


def _distinct_symbol_ids():
    """Give this process's compiled functions names no other process's cache files can hold.

    numba names every compiled function (its own helpers too) ``NAME$uid``, uid from a counter that starts
    at 1 in every process, and cached object code keeps those names. Two cache files written by different
    processes can therefore hold the same name with different bodies — numba's quicksort helpers
    (``make_quicksort_impl.<locals>.partition``), one the argsort of dem3d's cell list, the other the sort
    of dem2d's pair keys — and a process that loads both links one body for both (numba issue #10486).
    Seen here: after a dem2d run, dem3d's ``find_pairs`` (loaded from its cache) sorted its cells with
    dem2d's sort and found 31 of a DSR cylinder's 178 bonds. Starting the counter at a random 60-bit offset
    per process keeps names of different processes apart (caches still load: the uid is not in their key).
    ``tests/core/test_jit_cache.py`` reproduces the collision and checks it is gone."""
    import itertools
    import secrets

    try:
        from numba.core.bytecode import FunctionIdentity
    except ImportError:  # a numba without this class: nothing to do
        return
    if isinstance(getattr(FunctionIdentity, "_unique_ids", None), itertools.count):
        FunctionIdentity._unique_ids = itertools.count(secrets.randbits(60) + 1)


_distinct_symbol_ids()

#: serial kernels: contact laws, helpers called from inside loops
SERIAL = dict(cache=CACHE, fastmath=True, error_model="numpy", nogil=True)
#: kernels with prange loops (race-free by construction)
PARALLEL = dict(cache=CACHE, fastmath=True, error_model="numpy", nogil=True, parallel=True)
#: small scalar helpers inlined into hot loops (no array arguments: avoids NRT refcounting)
INLINE = dict(cache=CACHE, fastmath=True, error_model="numpy", inline="always")


def njit(**overrides):
    """``numba.njit`` with the serial settings, overridable per kernel."""
    return numba.njit(**{**SERIAL, **overrides})


def pnjit(**overrides):
    """``numba.njit`` with the parallel settings."""
    return numba.njit(**{**PARALLEL, **overrides})


def set_threads(n):
    """Set numba's thread count (bounded by the machine)."""
    if n is None:
        return numba.get_num_threads()
    n = max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n
