"""diagnose.dem.cache: a cached DEM run is reused only by the code that made it (#12, the code version).

* the fingerprint (``code_version``) follows the source bytes of the code a run goes through: a comment in a
  contact law changes the ITT's and not the DSR's; pictures, the fitting, docs change nothing (a copy of the
  project's packages, read by a fresh interpreter);
* a run loads no project engine module the fingerprint leaves out (one tiny ITT run in a fresh interpreter); the
  versions of the numerical libraries the engine imports (numpy, numba …) are in it;
* the cache: the same code version hits, another misses, an entry of the format before code versions (or one
  that does not say its code) misses cleanly; ``ASPHALT_DEM_CACHE_CODE=ignore`` reuses other code's runs, says so
  on stderr and in ``code_json``; through a :class:`~diagnose.dem.runner.Runner` with real (tiny) runs.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("asphalt_dem", "dem2d", "dem3d", "rheology", "diagnose")


def _fingerprints(root):
    """{test: code_version} computed by a fresh interpreter whose project packages are those under ``root``."""
    code = ("import json, diagnose.dem.cache as c; "
            "print(json.dumps({t: c.code_version(t) for t in ('itt', 'dsr', 'dynmod')}))")
    env = {**os.environ, "PYTHONPATH": str(root)}
    out = subprocess.run([sys.executable, "-c", code], cwd=root, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    d = tmp_path_factory.mktemp("code")
    for p in PACKAGES:
        shutil.copytree(ROOT / p, d / p, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return d


def _touch(path, text="\n# a comment that changes the source bytes\n"):
    with open(path, "a") as fh:
        fh.write(text)


def test_fingerprint_follows_the_run_code_only(tree):
    f0 = _fingerprints(tree)
    assert f0 == _fingerprints(tree)  # deterministic: the same bytes, the same fingerprint
    assert len(set(f0.values())) == 3  # each test its own code
    # not in any run: pictures, the fitting and the ladder (they choose runs, do not make them), the CLI
    for p in ("dem2d/plots.py", "diagnose/dem/fitting.py", "diagnose/dem/ladder.py", "diagnose/dem/cli_calibrate.py",
              "dem2d/cli_itt.py"):
        _touch(tree / p)
    assert _fingerprints(tree) == f0
    # a contact law (imported by the kernels, found through the imports): the ITT's code changes, not the DSR's
    _touch(tree / "dem2d/contacts/softening.py")
    f1 = _fingerprints(tree)
    assert f1["itt"] != f0["itt"] and f1["dsr"] == f0["dsr"] and f1["dynmod"] == f0["dynmod"]
    # the ITT's run function (diagnose/dem/protocol.py) and the Dask task (runner.py, every test's)
    _touch(tree / "diagnose/dem/protocol.py")
    f2 = _fingerprints(tree)
    assert f2["itt"] != f1["itt"] and f2["dsr"] == f1["dsr"]
    _touch(tree / "diagnose/dem/runner.py")
    f3 = _fingerprints(tree)
    assert all(f3[t] != f2[t] for t in f3)
    # the 3D engine: the DSR's and the dynamic-modulus test's, not the ITT's
    _touch(tree / "dem3d/kernels.py")
    f4 = _fingerprints(tree)
    assert f4["itt"] == f3["itt"] and f4["dsr"] != f3["dsr"] and f4["dynmod"] != f3["dynmod"]


def test_a_run_loads_no_engine_module_outside_the_fingerprint(tmp_path):
    """One tiny ITT run in a fresh interpreter: every dem2d / dem3d / rheology / asphalt_dem module it loads that
    was not loaded before it started (with the run modules imported: ``cache.RUN_MODULES``), and every dem2d and
    rheology module at all, is one :func:`code_modules` hashes; its result carries the code version."""
    code = r"""
import json, sys
from dem2d.fixture import make_disc_specimen
from dem2d.params import load_params
from diagnose.dem.runner import execute
from diagnose.dem.cache import code_modules, code_version
import diagnose.dem.protocol  # a run module (hashed whole, its imports not followed: they read and check files)
before = set(sys.modules)
spec = make_disc_specimen(10.0, 0.5, rap_pct=30.0, seed=3, grain_mm=(1.5, 3.0), thickness_mm=50)
st = {"test": "itt", "scale": 1.0, "diameter_lab_mm": 10.0, "thickness_mm": 50.0, "rate_lab_mm_min": 50.0,
      "rate_dem_mm_min": 50.0, "stop_fraction": 0.6, "max_travel_fraction": 0.002,
      "itt_options": {"steps_to_reference": 2000}}
r = execute("itt", spec, load_params(), st)
top = ("asphalt_dem", "dem2d", "dem3d", "rheology")
# what the run loaded, and every dem2d / rheology module at all (a run calls into them)
loaded = sorted(m for m in sys.modules if m.split(".")[0] in top
                and (m not in before or m.split(".")[0] in ("dem2d", "rheology")))
print(json.dumps({"status": r["status"], "code_version": r["code_version"], "now": code_version("itt"),
                  "loaded": loaded, "hashed": [m for m, _ in code_modules("itt")]}))
"""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                         check=True, timeout=300)
    j = json.loads(out.stdout.strip().splitlines()[-1])
    assert j["status"] == "ok"
    assert j["code_version"] == j["now"]
    # the ones a run loads (dem2d.fixture: the test's own specimen maker, loaded before the run, not by it)
    missing = [m for m in j["loaded"] if m not in j["hashed"] and m != "dem2d.fixture"]
    assert not missing, f"loaded by a run but not in its code version: {missing}"
    assert {"dem2d.kernels", "dem2d.contacts.softening", "diagnose.dem.protocol"} <= set(j["hashed"])


# ------------------------------------------------------------------------------------------------ the cache
def _old_put(directory, key, result):
    """How the cache wrote an entry before code versions (DIR/kk/KEY.json, no code_version)."""
    p = Path(directory) / key[:2] / f"{key}.json"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(result))


def test_cache_hits_the_same_code_only(tmp_path):
    from diagnose.dem.cache import RunCache

    key = "ab" + "0" * 62
    r = {"status": "ok", "peak_load_kN": 1.0, "code_version": "a" * 24}
    c = RunCache(tmp_path)
    c.put(key, r)
    assert (tmp_path / "ab" / key / f"{'a' * 24}.json").is_file()
    for cache in (c, RunCache(tmp_path)):  # in memory and from disk
        assert cache.get(key, "a" * 24) == r  # the same code: a hit
        assert cache.get(key, "b" * 24) is None  # other code: a miss
        assert cache.get(key, "b" * 24, any_code=True) == r  # ... unless told to ignore the code
    # both versions side by side (two branches share a cache without evicting each other)
    r2 = {**r, "peak_load_kN": 2.0, "code_version": "b" * 24}
    c.put(key, r2)
    assert RunCache(tmp_path).get(key, "b" * 24) == r2 and RunCache(tmp_path).get(key, "a" * 24) == r
    # told to ignore the code, the newest entry is reused: on disk, and in a cache held in memory only
    import os

    os.utime(tmp_path / "ab" / key / f"{'a' * 24}.json", (1e9, 1e9))
    assert c.get(key, "c" * 24, any_code=True) == r2 and RunCache(tmp_path).get(key, "c" * 24, any_code=True) == r2
    m = RunCache(None)
    m.put(key, r)
    m.put(key, r2)
    assert m.get(key, "c" * 24, any_code=True) == r2
    assert m.get("ef" + "0" * 62, "a" * 24) is None and "ef" + "0" * 62 not in m.mem  # a miss leaves nothing behind
    # a result that does not say which code made it is not kept
    c.put("cd" + "0" * 62, {"status": "ok"})
    assert not (tmp_path / "cd").exists() and RunCache(tmp_path).get("cd" + "0" * 62, "a" * 24, any_code=True) is None


def test_old_format_entries_miss_cleanly(tmp_path):
    from diagnose.dem.cache import RunCache

    key = "ef" + "1" * 62
    _old_put(tmp_path, key, {"status": "ok", "peak_load_kN": 9.0})  # before code versions
    assert RunCache(tmp_path).get(key, "a" * 24) is None
    assert RunCache(tmp_path).get(key, "a" * 24, any_code=True) is None  # ignore does not resurrect it
    # an entry in today's place that does not say its code, or says another than its name, or is damaged
    d = tmp_path / key[:2] / key
    d.mkdir(parents=True)
    (d / f"{'a' * 24}.json").write_text(json.dumps({"status": "ok", "peak_load_kN": 9.0}))
    (d / f"{'c' * 24}.json").write_text(json.dumps({"status": "ok", "code_version": "d" * 24}))
    (d / f"{'e' * 24}.json").write_text("{not json")
    for code in ("a", "c", "e"):
        assert RunCache(tmp_path).get(key, code * 24) is None
    assert RunCache(tmp_path).get(key, "a" * 24, any_code=True) is None
    # and a put beside them works
    c = RunCache(tmp_path)
    c.put(key, {"status": "ok", "code_version": "a" * 24})
    assert RunCache(tmp_path).get(key, "a" * 24) == {"status": "ok", "code_version": "a" * 24}


@pytest.fixture(scope="module")
def client():
    from dask.distributed import Client, LocalCluster

    # one in-process worker: it sees this process's code version (patched below to stand for a code change)
    cl = LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0", silence_logs=40)
    c = Client(cl)
    yield c
    c.close()
    cl.close()


@pytest.fixture(scope="module")
def job():
    from dem2d.fixture import make_disc_specimen
    from dem2d.params import load_params
    from diagnose.dem.protocol import specimen_hash
    from diagnose.dem.runner import Job

    spec = make_disc_specimen(10.0, 0.5, rap_pct=30.0, seed=3, grain_mm=(1.5, 3.0), thickness_mm=50)
    st = {"test": "itt", "scale": 1.0, "diameter_lab_mm": 10.0, "thickness_mm": 50.0, "rate_lab_mm_min": 50.0,
          "rate_dem_mm_min": 50.0, "stop_fraction": 0.6, "max_travel_fraction": 0.002,
          "itt_options": {"steps_to_reference": 2000}}
    return Job(spec, specimen_hash(spec), load_params(), st)


def _run(tmp_path, client, job):
    from diagnose.dem.runner import Runner

    r = Runner(cache=tmp_path / "cache", client=client, progress=False)
    res = r.run([job])[0]
    return r, res


def test_runner_reruns_after_a_code_change(tmp_path, client, job, monkeypatch, capsys):
    from asphalt_dem.errors import InputError
    from diagnose.dem import cache

    real = cache.code_version("itt")
    # an entry of the old format with a stale answer: a miss, never replayed
    _old_put(tmp_path / "cache", job.key, {"status": "ok", "peak_load_kN": 999.0, "displacement_mm": [0.0],
                                           "load_kN": [999.0]})
    r1, a = _run(tmp_path, client, job)
    assert r1.stats["runs"] == 1 and a["status"] == "ok" and a["peak_load_kN"] != 999.0
    assert a["code_version"] == real
    r2, b = _run(tmp_path, client, job)  # the same code: from the cache
    assert r2.stats == {**r2.stats, "runs": 0, "cache_hits": 1} and b == a
    assert r2.code_json("itt") == {"fingerprint": real, "modules": len(cache.code_modules("itt")),
                                   "cache_code": "check", "cache_hits_other_code": 0, "runs_other_worker_code": 0}
    # a code change (this process's and its in-process worker's code version) makes the run again
    monkeypatch.setitem(cache._CODE, "itt", ("f" * 24, cache.code_modules("itt")))
    r3, c = _run(tmp_path, client, job)
    assert r3.stats["runs"] == 1 and c["code_version"] == "f" * 24
    assert c["peak_load_kN"] == a["peak_load_kN"]  # (the code did not really change: the same answer)
    kept = sorted(p.stem for p in (tmp_path / "cache" / job.key[:2] / job.key).glob("*.json"))
    assert kept == sorted([real, "f" * 24])  # both versions kept, side by side
    # the escape: ASPHALT_DEM_CACHE_CODE=ignore reuses another code version's run, loudly, and says so in the JSON
    monkeypatch.setitem(cache._CODE, "itt", ("e" * 24, cache.code_modules("itt")))
    monkeypatch.setattr(cache, "_WARNED", [])
    monkeypatch.setenv("ASPHALT_DEM_CACHE_CODE", "ignore")
    capsys.readouterr()
    r4, d = _run(tmp_path, client, job)
    assert r4.stats["runs"] == 0 and r4.stats["cache_hits"] == 1 and d["peak_load_kN"] == a["peak_load_kN"]
    j = r4.code_json("itt")
    assert j["cache_code"] == "ignore" and j["cache_hits_other_code"] == 1 and j["fingerprint"] == "e" * 24
    assert "ASPHALT_DEM_CACHE_CODE=ignore" in capsys.readouterr().err
    monkeypatch.setenv("ASPHALT_DEM_CACHE_CODE", "sometimes")
    with pytest.raises(InputError, match="ASPHALT_DEM_CACHE_CODE"):
        _run(tmp_path, client, job)


def test_fingerprint_names_the_numerical_libraries():
    """numba compiles the kernels and a bonded-disk run is chaotic in its round-off: the versions of the libraries
    the engine imports are part of the code version."""
    from importlib import metadata

    from diagnose.dem.cache import code_modules

    for test in ("itt", "dsr", "dynmod"):
        libs = dict(m for m in code_modules(test) if m[0].startswith("lib:"))
        for name in ("numpy", "numba", "llvmlite"):
            assert libs.get(f"lib:{name}") == f"{name}=={metadata.version(name)}", (test, libs)
        # the scheduler, the plots and the progress bar are not the run's code: upgrading them keeps the cache
        assert not any(k[4:] in ("dask", "distributed", "matplotlib", "tqdm", "threadpoolctl") for k in libs), libs
        assert dict(code_modules(test)).get("python")
