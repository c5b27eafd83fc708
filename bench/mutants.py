"""Mutation run: apply hand-made source mutants one at a time and see whether the tests notice.

    python bench/mutants.py --list
    python bench/mutants.py --check          # does every mutant still apply (no test run)?
    python bench/mutants.py [--only NAME[,NAME…]] [--tests PATH,…] [--timeout S] [--json OUT.json] [--keep]
    python bench/mutants.py --baseline-only

Each mutant is a text patch (``old`` → ``new``, an exact string that must occur ``count`` times) on a
temporary copy of the tree (the files git tracks plus untracked, unignored ones: uncommitted work is
included). Its target test subset runs there with ``pytest -x`` and a fresh ``NUMBA_CACHE_DIR``, so no
kernel compiled from the unmutated source can be picked up (numba's cache keys on a kernel's own file;
an inlined helper patched in another file would otherwise go unnoticed). The verdict per mutant:

* ``killed`` — the tests fail (what we want);
* ``survived`` — the tests pass with the mutant in: a hole in the suite;
* ``stale`` — the ``old`` text is not in the source any more (the code moved: update the mutant);
* ``timeout`` — the subset ran longer than ``--timeout``.

Before the mutants, the union of their target subsets runs once on an unmutated copy (the baseline):
a failing baseline would make every "killed" meaningless, so the run stops there. ``needs`` names a
branch whose tests kill the mutant (written elsewhere); such a mutant may survive until it is merged.

The machine is shared and the subsets compile numba kernels afresh: a full run takes tens of minutes;
run the mutants of what you touched with ``--only``. Exit status: 0 when every mutant run is killed,
1 when one survived (or went stale, or timed out), 2 when the baseline fails.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class Mutant:
    name: str
    path: str
    old: str
    new: str
    tests: tuple
    why: str
    count: int = 1
    needs: str | None = None  # a branch whose tests kill it


MUTANTS = [
    # --- dem2d: fracture and friction (the killing tests of the first three are branch soften's) -------
    Mutant("dem2d-bond-tension-2x", "dem2d/kernels.py",
           "if -fn1 > P[q, 13]:", "if -fn1 > 2.0 * P[q, 13]:", ("tests/dem2d",),
           "bonds break in tension at twice their strength (the ITS moves 1.16 → 1.47 MPa)", needs="soften"),
    Mutant("dem2d-plate-no-coulomb-cap", "dem2d/kernels.py",
           "ksw, muw * f)", "ksw, 1e300 * f)", ("tests/dem2d",),
           "no Coulomb cap on the plate friction", count=2, needs="soften"),
    Mutant("dem2d-no-friction-after-break", "dem2d/kernels.py",
           "fs1 = fs0 + P[q, 11] * dus", "fs1 = 0.0 * (fs0 + P[q, 11] * dus)", ("tests/dem2d",),
           "a broken bond carries no shear force (friction after breakage off)", needs="soften"),
    Mutant("dem2d-viscosity-not-time-scaled", "dem2d/params.py",
           "                v = v / time_scale\n", "                v = v\n", ("tests/dem2d",),
           "viscosities not divided by the time scale of the sped-up loading"),
    # --- measurement CSV reader -------------------------------------------------------------------
    Mutant("csv-accepts-frequency-le-0", "asphalt_dem/measurements.py",
           'if rec["frequency_Hz"] <= 0:', "if False:", ("tests/core/test_csv_refusals.py",),
           "the reader accepts frequencies ≤ 0"),
    Mutant("csv-accepts-phase-outside-0-90", "asphalt_dem/measurements.py",
           'if not 0.0 <= rec["phase_deg"] <= 90.0:', "if False:", ("tests/core/test_csv_refusals.py",),
           "the reader accepts a phase angle outside 0–90°"),
    Mutant("csv-accepts-inf", "asphalt_dem/measurements.py",
           "if math.isnan(v) or math.isinf(v):", "if math.isnan(v):", ("tests/core/test_csv_refusals.py",),
           "the reader accepts ±inf"),
    Mutant("csv-accepts-mscr-stress-le-0", "asphalt_dem/measurements.py",
           'if test == "mscr" and rec["stress_kPa"] <= 0:', "if False:", ("tests/core/test_csv_refusals.py",),
           "the reader accepts an MSCR stress ≤ 0"),
    Mutant("csv-accepts-ragged-rows", "asphalt_dem/measurements.py",
           "if len(cells) != len(header):", "if False:", ("tests/core/test_csv_refusals.py",),
           "a row of the wrong length is read by zip (cells silently dropped)"),
    Mutant("csv-empty-header-accepted", "asphalt_dem/measurements.py",
           "    if not out:\n        raise InputError(\"the file has a header but no data rows\"",
           "    if False:\n        raise InputError(\"the file has a header but no data rows\"",
           ("tests/core/test_csv_refusals.py",), "a header with no rows is read as an empty dataset"),
    Mutant("write-not-atomic", "asphalt_dem/fileio.py",
           "    try:\n        yield Path(tmp)\n", "    try:\n        os.unlink(tmp)\n        tmp = str(path)\n        yield path\n",
           ("tests/core",), "outputs written in place: a failed write leaves a half-written file"),
    # --- diagnose decisions -------------------------------------------------------------------------
    Mutant("diagnose-score-order-not-refit-bic", "diagnose/ranking.py",
           'live = sorted(live, key=lambda r: r["bic"])',
           'live = sorted(live, key=lambda r: list(score_order).index(r["effect"]) '
           'if r["effect"] in score_order else 0)',
           ("tests/diagnose/test_decisions.py",), "diagnose without its refit-BIC ordering (score order instead)"),
    Mutant("diagnose-no-f-test-gate", "diagnose/ranking.py",
           'elif from_floor and not ch["F_p"] < F_ALPHA:', "elif False:", ("tests/diagnose/test_decisions.py",),
           "diagnose without its F-test gate against the replicate floor"),
    Mutant("diagnose-tie-by-bic-not-parameters", "diagnose/ranking.py",
           'tied.sort(key=lambda r: (r["n_params"], r["bic"]))', 'tied.sort(key=lambda r: r["bic"])',
           ("tests/diagnose/test_decisions.py",), "a tie taken by BIC instead of the fewest parameters"),
    Mutant("diagnose-bic-margin-sign", "diagnose/ranking.py",
           'ok = ch["delta_bic"] < -BIC_MARGIN', 'ok = ch["delta_bic"] < BIC_MARGIN',
           ("tests/diagnose/test_decisions.py",), "a BIC change inside the margin accepted"),
    Mutant("diagnose-no-specimen-level-gate", "diagnose/ranking.py",
           'if sp is not None and not sp["p"] < SPECIMEN_ALPHA:', "if False:",
           ("tests/diagnose/test_decisions.py", "tests/diagnose/test_condition_vs_specimen.py"),
           "a condition effect not tested against the specimen-to-specimen scatter"),
    Mutant("specimen-factor-across-conditions", "rheology/effects/specimen.py",
           "if ok and len(set(per.values())) > 1:", "if False:",
           ("tests/diagnose/test_condition_vs_specimen.py",),
           "the per-specimen factor free across condition groups (it can mimic any condition effect)"),
    Mutant("diagnose-no-kk-check", "diagnose/core.py",
           'kk = _kk_check(sweep, where) if check_kk else', 'kk = {"checked": False} if True else',
           ("tests/diagnose/test_real_and_cli.py::test_bad_input_fails_kramers_kronig",),
           "the Kramers–Kronig check of the data skipped"),
    # --- rheology --------------------------------------------------------------------------------------
    Mutant("mscr-recovery-definition", "rheology/mscr.py",
           "R = (e1 - e10) / e1 * 100.0", "R = (e1 - e10) / ec * 100.0", ("tests/rheology/test_mscr_by_hand.py",),
           "MSCR R divided by the accumulated strain instead of the cycle's creep strain"),
    Mutant("mscr-jnr-definition", "rheology/mscr.py",
           "Jnr = e10 / levels", "Jnr = er / levels", ("tests/rheology/test_mscr_by_hand.py",),
           "MSCR Jnr from the accumulated strain instead of the cycle's unrecovered strain"),
    Mutant("wlf-sign", "rheology/isotherms.py",
           "return -C1 * dT / (C2 + dT)", "return C1 * dT / (C2 + dT)", ("tests/rheology/test_fit.py",),
           "the WLF shift with the wrong sign"),
    Mutant("bounds-hs-lower-wrong", "rheology/bounds.py",
           "return Gm + phi / (1.0 / (Gi - Gm) + 6.0 * (Km + 2.0 * Gm) * (1.0 - phi) / (5.0 * Gm * (3.0 * Km + 4.0 * Gm)))",
           "return Gm + phi / (1.0 / (Gi - Gm) + 6.0 * (Km + 2.0 * Gm) / (5.0 * Gm * (3.0 * Km + 4.0 * Gm)))",
           ("tests/rheology/test_bounds.py",), "the Hashin–Shtrikman bound without its (1 − φ)"),
    # --- dem3d kernels: every linear law is one recurrence (rheology/discrete.py) whose rows the kernel reads
    Mutant("gk-first-order-update", "rheology/discrete.py",
           "b = (1.0 - K * dt / (2.0 * Cv)) / a", "b = 1.0 - K * dt / Cv", ("tests/dem3d/test_engine_stepping.py",),
           "a first-order Kelvin update in the gk law's row (explicit decay 1 − KΔt/C of the state "
           "instead of the time-centred (1 − KΔt/2C)/(1 + KΔt/2C))"),
    Mutant("burgers-first-order-update", "rheology/discrete.py",
           "B / A, dt / (2.0 * Ck * A), 0.0)", "1.0 - Kk * dt / Ck, dt / (2.0 * Ck * A), 0.0)",
           ("tests/dem3d/test_engine_stepping.py",),
           "a first-order Kelvin update in the Burgers row (explicit decay of the Kelvin state)"),
    Mutant("kernel-one-state-first-order", "dem3d/kernels.py",
           "g1n * (f_n + fo)", "g1n * 2.0 * f_n", ("tests/dem3d/test_engine_stepping.py",),
           "the kernel's one-state normal update with the end-of-step force only (2g·F⁺ for g·(F⁺ + F)): "
           "the old gk/burgers mutants' meaning, in the one kernel that now advances every law"),
    Mutant("network-spring-lagged", "rheology/discrete.py",
           "return _row(invC + Ke, aF,", "return _row(invC, aF,", ("tests/dem3d/test_engine_stepping.py",),
           "the network spring's force one step behind (F⁺ = Fv⁺ + Fe instead of Fv⁺ + Fe⁺)"),
    Mutant("linear-contact-softer-in-kernel", "dem3d/contacts/linear.py",
           'return discrete.spring_row(p["k"])', 'return discrete.spring_row(0.2 * p["k"])',
           ("tests/dem3d/test_filler_bounds.py",),
           "the kernel's linear (filler) contacts 5× softer than the law's closed form says: the filled "
           "mastic falls below the contact-level bounds of its own law table"),
    Mutant("bounds-stieltjes-voigt-not-series", "rheology/bounds.py",
           "return 1.0 / (s / z + (1.0 - s))", "return s * z + (1.0 - s)",
           ("tests/dem3d/test_rubber_bounds.py::test_lens_holds_on_exact_networks_and_bites",),
           "the Stieltjes lens built from parallel (Voigt) instead of series combinations"),
    Mutant("burgers-row-maxwell-viscosity-0.7", "rheology/discrete.py",
           "Km, Cm, Kk, Ck = float(Km), float(Cm), float(Kk), float(Ck)",
           "Km, Cm, Kk, Ck = float(Km), 0.7 * float(Cm), float(Kk), float(Ck)",
           ("tests/dem3d/test_rubber_bounds.py::test_rubber_phase_lies_in_tellegen_cone_and_stieltjes_lens",),
           "the kernel's Burgers contacts flow 1/0.7× faster than the law's closed form: the rubber mastic's "
           "phase leaves the lens of its own elastic network (tests/dem3d/test_dsr.py kills it too)"),
    Mutant("rubber-contact-not-series", "dem3d/mastic_laws.py",
           '(B, R): ("bitumen-rubber", lambda: bitumen_filler(kr_n, kr_s)),',
           '(B, R): ("bitumen-rubber", lambda: bitumen_filler(2.0 * kr_n, 2.0 * kr_s)),',
           ("tests/dem3d/test_rubber_bounds.py",),
           "the bitumen–rubber contact stiffer than a bitumen and a rubber element in series (the lens's premise)"),
    # --- imaging (branch imaging replaces the remembered TIGHT bounds by planted-truth ones) -------------
    Mutant("imaging-void-threshold", "imaging/_segment.py",
           "void_ratio: float = 0.38", "void_ratio: float = 0.60", ("tests/imaging",),
           "the void threshold moved up into the dark mortar (0.38 → 0.60 of the mortar level)",
           needs="imaging"),
    Mutant("imaging-aggregate-seed-threshold", "imaging/_segment.py",
           "stone = mask & (g > 1.0 + p.seed_frac * (t_agg - 1.0))",
           "stone = mask & (g > 1.0 + 1.6 * p.seed_frac * (t_agg - 1.0))", ("tests/imaging",),
           "stone seeds need a brighter tone (dull stones and RAP are missed)", needs="imaging"),
]


def tree_files():
    """The files of the tree: git's tracked and untracked-unignored ones; outside a git checkout (an
    exported tree, ``git archive BRANCH``), every file but caches and build outputs."""
    r = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, capture_output=True)
    if r.returncode == 0 and (ROOT / ".git").exists():
        return [f for f in r.stdout.decode().split("\0") if f and (ROOT / f).is_file()]
    skip = {"__pycache__", ".git", ".venv", ".pytest_cache", "build", "out"}
    return [p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*")
            if p.is_file() and not skip & set(p.relative_to(ROOT).parts) and p.suffix not in (".nbi", ".nbc", ".pyc")]


def copy_tree(dest):
    for f in tree_files():
        d = dest / f
        d.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / f, d)


def apply(m, tree):
    p = tree / m.path
    if not p.exists():
        return f"{m.path} does not exist"
    text = p.read_text()
    n = text.count(m.old)
    if n != m.count:
        return f"'{m.old[:60]}' occurs {n} times in {m.path}, expected {m.count}"
    p.write_text(text.replace(m.old, m.new))
    return None


def run_tests(tree, tests, timeout, cache):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(tree), "PYTHONDONTWRITEBYTECODE": "1"}
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, "", time.perf_counter() - t0
    tail = (r.stdout + r.stderr).strip().splitlines()
    return r.returncode, "\n".join(tail[-3:]), time.perf_counter() - t0


def one(m, timeout, keep):
    with tempfile.TemporaryDirectory(prefix=f"mutant-{m.name}-") as tmp:
        tree, cache = Path(tmp) / "tree", Path(tmp) / "numba"
        copy_tree(tree)
        err = apply(m, tree)
        if err:
            return {"verdict": "stale", "detail": err, "wall_s": 0.0}
        rc, tail, wall = run_tests(tree, m.tests, timeout, cache)
        if keep:
            shutil.copytree(tree, ROOT / "bench" / "results" / f"mutant-{m.name}", dirs_exist_ok=True)
    if rc is None:
        return {"verdict": "timeout", "detail": f"over {timeout} s", "wall_s": wall}
    if rc == 0:
        return {"verdict": "survived", "detail": tail, "wall_s": wall}
    if rc in (4, 5):  # pytest: a target path missing / no tests collected — the subset is wrong, not a kill
        return {"verdict": "stale", "detail": "no tests collected: " + tail, "wall_s": wall}
    return {"verdict": "killed", "detail": tail, "wall_s": wall}


def baseline(ms, timeout):
    tests = list(dict.fromkeys(t for m in ms for t in m.tests))
    with tempfile.TemporaryDirectory(prefix="mutant-baseline-") as tmp:
        tree = Path(tmp) / "tree"
        copy_tree(tree)
        rc, tail, wall = run_tests(tree, tests, timeout * max(1, len(tests)), Path(tmp) / "numba")
    return rc, tail, wall, tests


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--list", action="store_true", help="list the mutants and their target tests, run nothing")
    ap.add_argument("--check", action="store_true",
                    help="only check that every chosen mutant still applies (its old text occurs count times, its "
                         "target tests exist), run no test: exit 1 when one is stale")
    ap.add_argument("--only", default="", help="comma-separated mutant names (default: all)")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant's test run (default 900)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run of the target tests")
    ap.add_argument("--baseline-only", action="store_true", help="only the unmutated run")
    ap.add_argument("--json", default=None, help="write the results here")
    ap.add_argument("--keep", action="store_true", help="keep each mutated tree under bench/results/")
    ap.add_argument("--tests", default=None,
                    help="comma-separated test paths that replace every chosen mutant's own subset")
    a = ap.parse_args(argv)
    names = [x.strip() for x in a.only.split(",") if x.strip()]
    known = {m.name: m for m in MUTANTS}
    bad = [n for n in names if n not in known]
    if bad:
        print(f"unknown mutant(s) {bad}; --list shows them", file=sys.stderr)
        return 2
    ms = [known[n] for n in names] if names else MUTANTS
    if a.tests:
        from dataclasses import replace

        ms = [replace(m, tests=tuple(t.strip() for t in a.tests.split(",") if t.strip())) for m in ms]
    if a.list:
        for m in ms:
            print(f"{m.name:38s} {m.path:32s} {' '.join(m.tests)}" + (f"   [needs {m.needs}]" if m.needs else ""))
            print(f"{'':38s} {m.why}")
        print(f"{len(ms)} mutants")
        return 0
    if a.check:
        n_stale = 0
        for m in ms:
            p = ROOT / m.path
            err = (f"{m.path} does not exist" if not p.exists() else
                   None if p.read_text().count(m.old) == m.count else
                   f"'{m.old[:60]}' occurs {p.read_text().count(m.old)} times, expected {m.count}")
            missing = [t for t in m.tests if not (ROOT / t.split("::")[0]).exists()]
            if missing:
                err = (err + "; " if err else "") + f"target tests missing: {missing}"
            n_stale += err is not None
            print(f"{'stale' if err else 'applies':9s} {m.name:38s} {err or ''}")
        print(f"{len(ms) - n_stale} apply, {n_stale} stale")
        return 1 if n_stale else 0
    res = {"mutants": [], "baseline": None}
    if not a.no_baseline:
        rc, tail, wall, tests = baseline(ms, a.timeout)
        res["baseline"] = {"rc": rc, "tests": tests, "wall_s": round(wall, 1), "tail": tail}
        print(f"baseline ({len(tests)} test paths, {wall:.0f} s): {'pass' if rc == 0 else 'FAIL'}", flush=True)
        if rc != 0:
            print(tail, file=sys.stderr)
            return 2
        if a.baseline_only:
            return 0
    for m in ms:
        r = one(m, a.timeout, a.keep)
        res["mutants"].append({**asdict(m), **r})
        note = f"   (needs {m.needs})" if m.needs and r["verdict"] != "killed" else ""
        print(f"{r['verdict']:9s} {m.name:38s} {r['wall_s']:6.0f} s   {r['detail'].splitlines()[-1] if r['detail'] else ''}"
              f"{note}", flush=True)
    counts = {}
    for r in res["mutants"]:
        counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
    res["counts"] = counts
    print("; ".join(f"{k}: {v}" for k, v in sorted(counts.items())))
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(res, indent=1, default=str))
    return 0 if set(counts) <= {"killed"} else 1


if __name__ == "__main__":
    sys.exit(main())
