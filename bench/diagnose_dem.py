"""Benchmark: ``diagnose --dem itt`` (calibrated base + every candidate of the ladder) over 9 engine-made curves
of ~3,000-disk specimens: 5 RAP contents (0, 10, 20, 30, 40 %) with 1, 2, 2, 2, 2 replicates (``--rap-set old``: the
earlier 3 contents 10, 25, 40 % × 3), ``interface:rap`` planted at × 0.4 with
stiffness × 0.6 and strength × 1.4 (from sheng2020), 2 % specimen-to-specimen load scatter. Target: the
diagnosis within 15 minutes on 2 cores.

Each case is the same diagnosis from a cold start on one LocalCluster (started once, its time reported apart):

* ``new``: the project's runner, the content cache on (a run asked for twice — the calibrated base's runs reused
  by the ladder, a Jacobian column that is a scan point — is run once);
* ``reference`` (``--reference nocache``, default): the same diagnosis with the run cache disabled (every run
  asked for is run; identical jobs inside one batch are still run once); ``--reference serial``: the cache on,
  a one-worker cluster (serial execution); ``--reference scaling``: the cache on, every run at dem2d's own
  quasi-static rule (max(20,000, 500 × disks across) steps per 1 % travel) instead of the diagnosis' 2× faster
  one (``diagnose.dem.protocol.STEPS_PER_DISK_ACROSS``): the cost of the scaling and whether the answer moves;
  ``--reference none``: no reference.

The runs' own CPU time (``time.process_time`` in each worker) is summed too: on a machine shared with other
jobs the wall time measures the machine, the CPU time / workers what the diagnosis costs on idle cores.

Printed: a table per stage (the batches' names: ``base``, ``score candidates``, ``refit +EFFECT``,
``+EFFECT`` = the accepted refit's fresh Jacobian), runs, cache hits, wall time, runs/s, the workers' summed run
time, and per case the total wall time, peak memory (main process and each worker, ru_maxrss) and the answer;
the machine's load average before and after (the machine may be shared). ``--json OUT`` writes it all.

    python bench/diagnose_dem.py [--quick] [--json OUT.json] [--workers 2] [--disks 3000] [--reference nocache]
"""
from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

# the repository root first (bench/dem2d.py would otherwise shadow the dem2d package)
_HERE = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE]
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TARGET_S = 15 * 60.0
#: RAP contents and replicates per content (9 specimens). Five contents, 0 % among them, as in the DEM diagnose
#: tests (tests/diagnose/_dem_sets.py): interface:rap acts only on RAP-mortar bonds, strength:rap_pct and
#: mortar:rap_pct move every content along exp(c x); the condition means tell them apart only with more
#: conditions than the base (2) and the effect (1) have parameters. The earlier set (10/25/40 % × 3: three
#: conditions, no spare one) did not name the planted interface:rap.
RAP_SETS = {"five": ((0.0, 1), (10.0, 2), (20.0, 2), (30.0, 2), (40.0, 2)),
            "old": ((10.0, 3), (25.0, 3), (40.0, 3))}
RAP = tuple(r for r, _ in RAP_SETS["old"])  # (bench/itt_scaling.py reads _specimens(disks, 3): the old set)
PLANT = {"stiffness": math.log(0.6), "strength": math.log(1.4), "rap_mortar_strength": math.log(0.4)}


def _specimens(disks, replicates=None, rap_set=None):
    """(D, items): ``rap_set`` a key of RAP_SETS (contents with their replicates), else RAP × ``replicates``."""
    from dem2d.fixture import make_disc_specimen

    disk = 0.5
    # a hex lattice of radius-r disks fills π/(2√3) of the disc: N ≈ 0.9069 (D/2)² / r²
    D = round(2 * disk * math.sqrt(disks / 0.9069), 1)
    grain = (2.0, 6.0) if D >= 40 else (1.5, 3.5)
    items = []
    plan = RAP_SETS[rap_set] if rap_set else [(r, replicates) for r in RAP]
    for rap, n in plan:
        for k in range(n):
            items.append((f"r{rap:g}-{k}", make_disc_specimen(D, disk, rap_pct=rap, seed=300 + int(rap) + k,
                                                             grain_mm=grain, thickness_mm=50.0), {"rap_pct": rap}))
    return D, items


def _main_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def diagnosis_path(json_path, case):
    """Where a case's full diagnosis JSON goes: beside the bench's own (OUT.json -> OUT.diagnosis[-CASE].json)."""
    if not json_path:
        return None
    stem = str(json_path)[:-5] if str(json_path).endswith(".json") else str(json_path)
    tag = "" if case == "new" else "-" + "".join(ch if ch.isalnum() else "_" for ch in case.split(":")[0])
    return f"{stem}.diagnosis{tag}.json"


def run_case(name, runner, ds, start, log, itt_options=None, json_path=None):
    from diagnose.dem import diagnose_dem

    t0, c0 = time.perf_counter(), time.process_time()
    d = diagnose_dem(dataset=ds, params=start, runner=runner, log=log, itt_options=itt_options)
    wall, main_cpu = time.perf_counter() - t0, time.process_time() - c0
    j = d.to_json()
    dpath = diagnosis_path(json_path, name)
    if dpath:  # the whole diagnosis (steps, candidates with their scores, scans, refits): why it named what it did
        from asphalt_dem.fileio import write_json

        write_json(dpath, j)
    rss = runner.worker_peak_rss_mb() or {}
    return {"case": name, "wall_s": wall, "runs": runner.stats["runs"], "cache_hits": runner.stats["cache_hits"],
            "refused": runner.stats["refused"], "runs_per_s": runner.stats["runs"] / wall if wall > 0 else None,
            "worker_run_s": sum(s["run_s"] for s in runner.stages.values()),
            "worker_cpu_s": sum(s.get("cpu_s", 0.0) for s in runner.stages.values()),
            "main_cpu_s": main_cpu, "steps": sum(s.get("steps", 0) for s in runner.stages.values()),
            "stops": _sum_stops(runner.stages),
            "steps_per_1pct_diameter_travel": d.problem.settings[0]["itt_options"]["steps_to_reference"],
            "stages": {k: dict(v) for k, v in runner.stages.items()},
            "peak_rss_mb": {"main": _main_rss_mb(), "workers": {str(k): v for k, v in rss.items()}},
            "missing": j["missing"], "final_model": j["final_model"], "start_error": j["steps"][0]["error"],
            "final_error": j["final_error"], "noise": {k: j["noise"][k] for k in ("peak_load_pct", "curve_pct")},
            "final_factors": j["final_factors"], "diagnosis_json": dpath,
            "base_factors": j["steps"][0]["factors"],
            "ladder": [{"model": st["model"], "accepted": st["accepted"], "rejected": st["rejected"],
                        "refitted": [c["effect"] for c in st["candidates"] if c.get("refit")]}
                       for st in j["steps"]]}


def _sum_stops(stages):
    out = {}
    for s in stages.values():
        for k, v in s.get("stops", {}).items():
            out[k] = out.get(k, 0) + v
    return out


def print_case(c):
    print(f"\n{c['case']}: {c['wall_s']:.1f} s wall, {c['runs']} runs, {c['cache_hits']} cache hits, "
          f"{c['refused']} refused, {c['runs_per_s']:.3f} runs/s; workers' run time {c['worker_run_s']:.1f} s "
          f"(CPU {c['worker_cpu_s']:.1f} s), main process CPU {c['main_cpu_s']:.1f} s (fits, scheduler); "
          f"peak memory main {c['peak_rss_mb']['main']:.0f} MB, workers "
          + ", ".join(f"{v:.0f}" for v in c["peak_rss_mb"]["workers"].values()) + " MB")
    print(f"  quasi-static scaling: {c['steps_per_1pct_diameter_travel']} steps per 1 % travel; {c['steps']} steps "
          f"in all ({c['steps'] / max(c['runs'], 1):.0f} per run); runs stopped by " +
          ", ".join(f"{k} {v}" for k, v in sorted(c["stops"].items())))
    print(f"  {'stage':<34} {'jobs':>5} {'runs':>5} {'hits':>5} {'wall s':>8} {'runs/s':>7} {'run s':>8} {'CPU s':>8}")
    for k, s in c["stages"].items():
        rps = s["runs"] / s["wall_s"] if s["wall_s"] > 0 else float("nan")
        print(f"  {k:<34} {s['jobs']:>5} {s['runs']:>5} {s['cache_hits']:>5} {s['wall_s']:>8.1f} {rps:>7.3f} "
              f"{s['run_s']:>8.1f} {s.get('cpu_s', 0.0):>8.1f}")
    e0, e = c["start_error"], c["final_error"]
    print(f"  -> missing {c['missing']}; peak load error {e0['peak_load_pct']:.2f} -> {e['peak_load_pct']:.2f} %, curve "
          f"{e0['curve_pct']:.2f} -> {e['curve_pct']:.2f} % (replicate scatter {c['noise']['peak_load_pct']:.2f} %, "
          f"{c['noise']['curve_pct']:.2f} %)")


def _idle(c, workers):
    """What the case would take on idle cores: the runs' CPU time spread over the workers, plus the main
    process' CPU time (fits, Dask scheduler; it overlaps the runs in part, so this is an upper estimate)."""
    return c["worker_cpu_s"] / workers + c["main_cpu_s"]


def _partial(a, out, cases, running=None):
    """Write what is measured so far (a long benchmark stopped by a timeout keeps its stages so far)."""
    if a.json:
        from asphalt_dem.fileio import write_json

        write_json(a.json, {**out, "cases": cases + ([running] if running else []), "partial": True,
                            "load_average_now": os.getloadavg()})


def _sample_load(out):
    """The 1-minute load average, sampled every minute during the new case (``load_average_samples``)."""
    out.setdefault("load_average_samples", []).append(round(os.getloadavg()[0], 2))


def _every(seconds, fn):
    """Call ``fn`` every ``seconds`` in a daemon thread until the returned event is set."""
    import threading

    ev = threading.Event()

    def loop():
        while not ev.wait(seconds):
            try:
                fn()
            except RuntimeError:  # a stage added while it was copied: the next minute writes it
                pass

    threading.Thread(target=loop, daemon=True).start()
    return ev


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the measurements here")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--disks", type=int, default=None, help="disks per specimen, about (default 3000; --quick 400)")
    ap.add_argument("--quick", action="store_true", help="a small version: ~400-disk specimens")
    ap.add_argument("--reference", choices=("nocache", "serial", "scaling", "none"), default="nocache")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--cache", help="the new case's run cache, kept (default: a fresh temporary one: a cold start); "
                                    "for iterating on a size, not for the timing")
    ap.add_argument("--rap-set", choices=sorted(RAP_SETS), default="five",
                    help="RAP contents x replicates of the 9 specimens (default five: 0/10/20/30/40 %% x 1/2/2/2/2; "
                         "old: 10/25/40 %% x 3, the set before 2026-12-16 13:50)")
    a = ap.parse_args()
    disks = a.disks or (400 if a.quick else 3000)

    from dask.distributed import Client, LocalCluster

    from dem2d.params import load_params
    from diagnose.dem import Runner, make_itt_set, read_itt_curves

    load0 = os.getloadavg()
    D, items = _specimens(disks, rap_set=a.rap_set)
    n_disks = [int(((s.phase >= 1) & (s.phase <= 3)).sum()) for _, s, _ in items]
    # dem2d's single-run rule (dem2d.itt.IttRun): max(20000, 500 x disks across), 0.5 mm disks
    dem2d_steps = int(max(20000, 500 * D / (2 * 0.5)))
    start = load_params()
    tmp = tempfile.TemporaryDirectory()
    out = {"diameter_mm": D, "disk_mm": 0.5, "n_disks": n_disks, "workers": a.workers, "cpu_count": os.cpu_count(),
           "load_average_start": load0, "target_s": TARGET_S, "reference": a.reference, "quick": a.quick,
           "rap_set": a.rap_set, "specimens": [(sid, cd["rap_pct"]) for sid, _, cd in items]}
    log = None if a.quiet else (lambda s: print(f"  {s}", file=sys.stderr))
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=40)
    client = Client(cluster)
    out["cluster_start_s"] = time.perf_counter() - t0
    cases = []
    try:
        with Runner(client=client, progress=not a.quiet) as planter:
            t0 = time.perf_counter()
            curves = os.path.join(tmp.name, "curves.csv")
            make_itt_set(items, start, planter, tokens=["stiffness", "strength", "interface:rap"], values=PLANT,
                         scatter=0.02, seed=7, path=curves)
            out["planted"] = {"runs": planter.stats["runs"], "wall_s": time.perf_counter() - t0}
        ds = read_itt_curves(curves, specimens={k: s for k, s, _ in items})
        with Runner(cache=a.cache or os.path.join(tmp.name, "cache"), client=client, progress=not a.quiet) as r:
            stop = _every(60.0, lambda: (_sample_load(out), _partial(a, out, cases, {
                "case": "new", "running": True, "stages": {k: dict(v) for k, v in r.stages.items()}})))
            try:
                cases.append(run_case("new", r, ds, start, log, json_path=a.json))
            finally:
                stop.set()
        print_case(cases[-1])
        _partial(a, out, cases)
        if a.reference == "nocache":
            with Runner(cache=False, client=client, progress=not a.quiet) as r:
                cases.append(run_case("reference: run cache disabled", r, ds, start, log, json_path=a.json))
            print_case(cases[-1])
        if a.reference == "scaling":
            with Runner(cache=os.path.join(tmp.name, "cache-dem2d-rule"), client=client, progress=not a.quiet) as r:
                cases.append(run_case(f"reference: dem2d's rule ({dem2d_steps} steps/1 %)", r, ds, start, log,
                                      itt_options={"steps_to_reference": dem2d_steps}, json_path=a.json))
            print_case(cases[-1])
    finally:
        client.close()
        cluster.close()
    if a.reference == "serial":
        cl1 = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=40)
        c1 = Client(cl1)
        try:
            with Runner(cache=os.path.join(tmp.name, "cache-serial"), client=c1, progress=not a.quiet) as r:
                cases.append(run_case("reference: serial (1 worker)", r, ds, start, log, json_path=a.json))
        finally:
            c1.close()
            cl1.close()
        print_case(cases[-1])
    out["cases"] = cases
    out["load_average_end"] = os.getloadavg()
    new = cases[0]
    ls = out.get("load_average_samples") or [float("nan")]
    print(f"\n{len(items)} specimens of {min(n_disks)}-{max(n_disks)} disks (D = {D} mm), {a.workers} workers, "
          f"{os.cpu_count()} cores; cluster start {out['cluster_start_s']:.1f} s; planted curves "
          f"{out['planted']['runs']} runs, {out['planted']['wall_s']:.1f} s; load average (1/5/15 min) at start "
          + "/".join(f"{x:.1f}" for x in load0) + ", at end " + "/".join(f"{x:.1f}" for x in out["load_average_end"])
          + f"; during the new case (1-min, every minute) min {min(ls):.1f}, mean {sum(ls) / len(ls):.1f}, "
          f"max {max(ls):.1f} (a shared machine: other developers' jobs run beside this one)")
    for c in cases:
        print(f"  {c['case']:<32} {c['wall_s']:8.1f} s  {c['runs']:5d} runs  {c['cache_hits']:5d} cache hits  "
              f"idle-core estimate {_idle(c, a.workers):7.1f} s  "
              f"-> missing {c['missing']}")
    if len(cases) > 1:
        print(f"  new / reference wall time: {new['wall_s'] / cases[1]['wall_s']:.2f}, runs' CPU time: "
              f"{new['worker_cpu_s'] / max(cases[1]['worker_cpu_s'], 1e-9):.2f}")
    if not a.quick and disks >= 3000:
        print(f"  target {TARGET_S / 60:.0f} min: wall time {new['wall_s'] / 60:.1f} min "
              f"({'met' if new['wall_s'] <= TARGET_S else 'NOT met'} on this machine as loaded), idle-core estimate "
              f"{_idle(new, a.workers) / 60:.1f} min ({'met' if _idle(new, a.workers) <= TARGET_S else 'NOT met'})")
    if a.json:
        from asphalt_dem.fileio import write_json

        write_json(a.json, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
