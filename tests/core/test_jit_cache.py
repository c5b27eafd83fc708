"""Cached kernels from different processes do not link into each other (asphalt_dem.jit._distinct_symbol_ids).

numba names compiled functions NAME$uid with a per-process counter and keeps the names in its cache files;
two files written by different processes could hold one name with two bodies, and a process loading both
ran one body for both (dem3d's find_pairs sorted with dem2d's sort after a dem2d run: 31 of 178 bonds)."""
import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

_MOD = """
import numpy as np
import asphalt_dem.jit  # noqa: F401  (what every kernel module imports first)
from numba import njit


@njit(cache=True)
def {name}(a):
    return np.{fn}(a)
"""

# advance numba's function counter by PAD compilations, then run the modules named on the command line;
# PAD 3 makes the sort's quicksort helpers get the argsort's uids in fresh processes (numba 0.68)
_RUN = """
import sys
import numpy as np
sys.path.insert(0, {root!r})
import asphalt_dem.jit  # noqa: F401
from numba import njit
for _ in range(int(sys.argv[2])):
    njit(lambda x: x + 1)(1.0)
a = np.array([3, 1, 2, 5, 4, 0, 7, 6] * 4, np.int64)
ok = True
if "a" in sys.argv[1]:
    import ma
    ok &= bool((ma.f(a) == np.sort(a)).all())
if "b" in sys.argv[1]:
    import mb
    ok &= bool((a[mb.g(a)] == np.sort(a)).all())
print("ok" if ok else "WRONG")
"""


def test_sort_and_argsort_cached_by_two_processes_both_load_right(tmp_path):
    (tmp_path / "ma.py").write_text(_MOD.format(name="f", fn="sort"))
    (tmp_path / "mb.py").write_text(_MOD.format(name="g", fn="argsort"))
    (tmp_path / "run.py").write_text(textwrap.dedent(_RUN.format(root=str(ROOT))))

    def run(which, pad):
        r = subprocess.run([sys.executable, "run.py", which, str(pad)], cwd=tmp_path, capture_output=True,
                           text=True, timeout=300, env={k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"})
        assert r.returncode == 0, r.stderr
        return r.stdout.strip()

    assert run("a", 3) == "ok"  # writes ma's cache
    assert run("b", 0) == "ok"  # writes mb's cache in another process
    assert len(list((tmp_path / "__pycache__").glob("*.nbc"))) == 2
    assert run("ab", 0) == "ok"  # loads both: each its own body


def test_two_processes_number_their_functions_apart():
    code = ("import sys; sys.path.insert(0, %r); import asphalt_dem.jit; "
            "from numba.core.bytecode import FunctionIdentity as F; print(next(F._unique_ids))" % str(ROOT))
    ids = [int(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                              timeout=120).stdout) for _ in range(2)]
    assert abs(ids[0] - ids[1]) > 10**9, ids
