"""The 2D DEM's indirect tensile test against the FHWA PTF IDEAL-CT data (issues 12 and 15).

    python samples/itt_vs_lab.py --json OUT.json [--out out/itt_vs_lab] [--seeds 2] [--workers 2]
                                 [--data ../shared/data/fhwa-ptf-polymer] [--quick] [--no-softening]
                                 [--slices N]

Reads the data from ../shared (GPL-3.0: never copied here). Steps (docs/itt_vs_lab.md):

1. sections: per lane, ``--seeds`` synthetic 100 mm sections of the lane's as-produced gradation
   (imaging.sections, 0.8 mm disks, grains from 2.36 mm, 7 % air voids), 62 mm thick;
2. mortar: per lane and ageing, the recovered binder's DSR sweep (pav_h 0 for STOA, 20 for LTOA; 40 as a
   sensitivity) → a Burgers binder at 25 °C → the mortar's Burgers contacts (dem2d.mortar, one
   binder→mortar factor);
3. measured: ideal_ct_points.csv (peak and the 85/75/65 % post-peak points per specimen), loads brought to
   62 mm thickness (×62/t: exact in 2D) and the plate rate to the nominal 50 mm/min; the lab↔section
   similarity is diagnose.dem's (displacement and load × D_lab/D_section, rate / that);
4. calibrate (diagnose.dem.fitting's Levenberg–Marquardt) ``stiffness`` and ``strength`` on lane 1 STOA;
   predict lanes 2–4 STOA and every lane's LTOA with the same factors; the row errors; the diagnosis of
   what is missing; with softening bonds (``softening``) the ladder brittle → softening;
5. the ageing transfer (``--no-ageing-transfer`` to skip): ``mortar:ltoa`` fitted on lane 1's LTOA/STOA ratio of
   the displacement at peak, lanes 2-4 held out; named in ``missing`` when it carries (JSON ``ageing_transfer``).

Writes OUT.json ({"rows": [...], "missing": [...], ...}), OUT_DIR/curves.png and the run cache
OUT_DIR/cache (a rerun is free). ``--slices N``: every ladder step's factors (no refit) with each lab specimen as
N sections of its lane side by side under one plate travel (dem2d.idealct.parallel_slices), JSON ``slices``
and OUT_DIR/slices_MODEL.png.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from asphalt_dem.errors import InputError  # noqa: E402
from asphalt_dem.fileio import save_figure, write_json  # noqa: E402

DATA = ROOT / ".." / "shared" / "data" / "fhwa-ptf-polymer"
LANES = (1, 2, 3, 4)
PAV_FOR = {0: 0, 1: 20}  # ltoa → pav_h of the binder sweep standing for it
THICKNESS_MM = 62.0
RATE_MM_MIN = 50.0
#: start point of the calibration (from four hand runs of lane 1, docs/itt_vs_lab.md): binder→mortar
#: factor on the binder's tensile Burgers elements, and a factor on the sheng2020 bond strengths
MORTAR_FACTOR0 = 40.0
STRENGTH0 = 2.3
ITT_OPTIONS = {"steps_to_reference": 10000}
#: the runs go this factor beyond diagnose.dem's ITT travel (max(1.15 × the last measured point, 2 × the
#: peak's)), so a softened model that peaks late still shows its drop to 65 % (a run stops once it is there)
TRAVEL_FACTOR = 1.3
#: start of the softening step (from a scan of lane 1 STOA, docs/itt_vs_lab.md): the base's stiffness, its
#: strength × SOFT_STRENGTH0 (a softening bond carries load past its onset, so the peak comes at a lower
#: strength) and G_f = SOFT_RATIO0 × the snap-back minimum (diagnose.dem's softening_ratio; 1 = brittle)
SOFT_STRENGTH0 = 0.8
SOFT_RATIO0 = 20.0
#: start of the bridging step's knee force ratio ψ (diagnose.dem's bridging_force_ratio; 0 = no tail): from the
#: null its one-sided difference step is the fit's only information, so the step starts inside (docs/itt_vs_lab.md
#: "Crack bridging": the probes at the softened calibration, ψ 0.1-0.3)
BRIDGE_PSI0 = 0.1


def log(msg):
    print(f"[itt_vs_lab {time.strftime('%H:%M:%S')}] {msg}", flush=True)


# ------------------------------------------------------------------------------------------------ inputs
def sections(data, out, n_seeds, quick):
    from imaging.sections import read_gradation, synth_specimens
    from asphalt_dem.specimen_io import load_specimen

    secs, info = {}, {}
    for lane in LANES:
        g, src = read_gradation(data / "gradation.csv", f"lane{lane}_pct_passing")
        seeds = list(range(1, n_seeds + 1))
        paths = synth_specimens(g, seeds, out / "sections" / f"lane{lane}", prefix=f"lane{lane}", source=src)
        secs[lane] = [load_specimen(p) for p in paths]
        info[lane] = json.loads((out / "sections" / f"lane{lane}" / "sections.json").read_text())
    return secs, info


def binders(data, out):
    from asphalt_dem.measurements import load
    from dem2d.mortar import binder_burgers, sweep_subset

    cache = out / "binders.json"
    if cache.exists():
        return {tuple(map(int, k.split(","))): v for k, v in json.loads(cache.read_text()).items()}
    sw = load(data / "binder_sweeps.csv").sweep
    res = {}
    for lane in LANES:
        for pav in (0, 20, 40):
            m = (sw.conditions["lane"] == lane) & (sw.conditions["pav_h"] == pav)
            res[(lane, pav)] = binder_burgers(sweep_subset(sw, m, data / "binder_sweeps.csv"), 25.0)
    write_json(cache, {f"{k[0]},{k[1]}": v for k, v in res.items()})
    return res


def fracture_energies(params):
    """{class: G_f (J/m²)} of the classes of a resolved parameter set that carry softening bonds."""
    return {c: float(v["fracture_energy_J_m2"]) for c, v in params["classes"].items() if "fracture_energy_J_m2" in v}


def energy_transfer(jobs, ref_gf, ratio):
    """The jobs with each mortar-bearing class's fracture energy set to the calibration's (J/m²), at least this
    lane's own snap-back minimum (× the effect's margin): G_f a material property carried from lane 1 STOA, where
    the ``softening`` effect carries the ratio G_f / G_min and so lowers G_f where a lane's mortar is stiffer."""
    from dataclasses import replace

    out = []
    for j in jobs:
        p = copy.deepcopy(j.params)
        for c, gf in ref_gf.items():
            cl = p["classes"].get(c)
            if cl is None or "fracture_energy_J_m2" not in cl:
                continue
            floor = float(cl["fracture_energy_J_m2"]) / ratio  # this lane's minimum × margin
            cl["fracture_energy_J_m2"] = max(float(gf), floor)
        out.append(replace(j, params=p))
    return out


def start_params(binder, factor=MORTAR_FACTOR0, strength=STRENGTH0, base=None, note="", soft=None):
    from dem2d.mortar import mortar_contacts, with_mortar
    from dem2d.params import load_params

    p = with_mortar(base or load_params("sheng2020"), mortar_contacts(binder["burgers_G"], factor), note=note)
    for c in p["classes"].values():
        for k in ("tensile_strength_Pa", "shear_strength_Pa"):
            c[k] = float(c[k]) * strength
    from dem2d.mortar import MORTAR_CLASSES

    for c in MORTAR_CLASSES if soft else ():
        p["classes"][c].update(soft)
    p["name"] = "itt_vs_lab start"
    p["mortar_from_binder"] = {"factor": factor, "strength_factor_on_sheng2020": strength,
                               "binder_burgers_G_25C": binder["burgers_G"]}
    return p


def measured(data, out):
    """Normalised lab points (thickness 62 mm, rate 50 mm/min) as a curve CSV; the raw points; summary."""
    from dem2d.idealct import load_points, load_summary, write_curves

    pts = load_points(data / "ideal_ct_points.csv")
    summ = load_summary(data / "ideal_ct_summary.csv")
    norm = []
    for e in pts:
        f = THICKNESS_MM / e["thickness_mm"]
        n = dict(e, thickness_mm=THICKNESS_MM, rate_mm_min=RATE_MM_MIN, peak_kN=e["peak_kN"] * f,
                 post_kN={q: v * f for q, v in e["post_kN"].items()}, thickness_factor=f)
        norm.append(n)
    path = write_curves(out / "curves_lab_normalised.csv", norm)
    return pts, norm, summ, path


# --------------------------------------------------------------------------------------- the virtual test
def pooled_itt(dataset, itt_options):
    """diagnose.dem's ITT with the run settings shared by the replicates of a condition (the longest travel
    and the lowest stop fraction of the group), so replicates mapped onto the same section share one run."""
    from diagnose.dem.protocol import ITT

    class PooledITT(ITT):
        def __init__(self):
            super().__init__(itt_options)
            self.by_group = {}
            for key, idx in dataset.groups().items():
                st = [ITT.settings(self, dataset.specimens[k]) for k in idx]
                self.by_group[key] = (min(s["stop_fraction"] for s in st), max(s["max_travel_fraction"] for s in st))

        def settings(self, ms):
            s = ITT.settings(self, ms)
            key = tuple((c, _round(ms.conditions.get(c, math.nan))) for c in dataset.condition_names)
            s["stop_fraction"], s["max_travel_fraction"] = self.by_group[key]
            s["max_travel_fraction"] = round(s["max_travel_fraction"] * TRAVEL_FACTOR, 6)
            s["source"] = ""  # not part of what runs
            return s

    from diagnose.dem.protocol import _round

    return PooledITT()


def dataset_for(curves_csv, secs, keep, stack=0):
    """The measured specimens ``keep`` (ids) with their DEM sections: replicate i → section i mod N; ``stack`` N > 0:
    every specimen is the stack of its lane's sections 1..N through its thickness (diagnose.dem's stacked
    specimen: one run per section, the loads combined under one plate travel)."""
    import csv

    from diagnose.dem import read_itt_curves

    with open(curves_csv, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["specimen"] in keep]
    import hashlib

    tag = hashlib.sha256("|".join(sorted(keep)).encode()).hexdigest()[:10]  # stable across runs
    tmp = curves_csv.with_name(curves_csv.stem + "-" + tag + ".csv")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    spec_map = {}
    for sid in keep:
        lane = int(sid.split("-")[0][4:])
        rep = int(sid.rsplit("-r", 1)[1])
        spec_map[sid] = list(secs[lane][:stack]) if stack > 0 else secs[lane][(rep - 1) % len(secs[lane])]
    return read_itt_curves(tmp, specimens=spec_map)


# ---------------------------------------------------------------------------------------------- the rows
def row_errors(ds, results, lab_by_id, summ):
    from dem2d.idealct import compare, curve_points, measured_work_J_m2

    per, works = [], []
    for ms, r in zip(ds.specimens, results):
        e = lab_by_id[ms.specimen]
        if r.get("status") != "ok":
            per.append({"specimen": ms.specimen, "refused": r.get("reason", "")})
            continue
        d = np.asarray(r["displacement_mm"], float)
        f = np.asarray(r["load_kN"], float)
        cp = curve_points(d, f)
        c = compare(cp, e)
        c["simulated_peak_load_kN"] = cp["peak_kN"]
        c["simulated_displacement_at_peak_mm"] = cp["displacement_at_peak_mm"]
        area = e["diameter_mm"] * e["thickness_mm"] * 1e-6
        c["model_work_to_post65_J_m2"] = cp["work_J"][65] / area if cp["work_J"].get(65) is not None else None
        c["measured_work_to_post65_J_m2"] = measured_work_J_m2(e)
        c["model_work_to_end_J_m2"] = cp["work_to_end_J"] / area
        c["stop_reason"] = r.get("stop_reason", "")
        per.append(c)
    ok = [c for c in per if "refused" not in c]
    ge = [summ[c["specimen"]]["fracture_energy_J_m2"] for c in per if c["specimen"] in summ]
    if not ok:
        return {"refused": sorted({c["refused"] for c in per}), "n_refused": len(per),
                "peak_load_error_pct": None, "displacement_at_peak_error_pct": None,
                "post_peak_displacement_error_pct": None,
                "measured_fracture_energy_J_m2": float(np.mean(ge)) if ge else None}, per

    def mean(k, absval=True):
        v = [c[k] for c in ok if c.get(k) is not None]
        return float(np.mean(np.abs(v) if absval else v)) if v else None

    row = {"peak_load_error_pct": mean("peak_load_error_pct"),
           "displacement_at_peak_error_pct": mean("displacement_at_peak_error_pct"),
           "post_peak_displacement_error_pct": mean("post_peak_displacement_error_pct"),
           "peak_load_bias_pct": mean("peak_load_error_pct", False),
           "displacement_at_peak_bias_pct": mean("displacement_at_peak_error_pct", False),
           "post_peak_travel_mm": {str(q): {"model": float(np.mean([c["post_peak"][q]["model_mm"] for c in ok])),
                                            "lab": float(np.mean([c["post_peak"][q]["lab_mm"] for c in ok])),
                                            "reached": all(c["post_peak"][q]["reached"] for c in ok)}
                                   for q in (85, 75, 65)},
           "model_peak_load_kN": mean("simulated_peak_load_kN", False),
           "model_displacement_at_peak_mm": mean("simulated_displacement_at_peak_mm", False),
           "model_work_to_post65_J_m2": mean("model_work_to_post65_J_m2", False),
           "measured_work_to_post65_J_m2": mean("measured_work_to_post65_J_m2", False),
           "n_refused": len(per) - len(ok)}
    row["measured_fracture_energy_J_m2"] = float(np.mean(ge)) if ge else None
    return row, per


def lab_run(spec, params, settings):
    """One ITT (a Dask task) as diagnose.dem's ITT runs it — the curve mapped to the lab's size by similarity —
    plus its full energy budget: the dissipated energy per D·t of the lab specimen (J/m²)."""
    import copy

    from dem2d.itt import IttRun

    s = copy.copy(spec)
    s.thickness_mm = float(settings["thickness_mm"])
    t0 = time.perf_counter()
    try:
        run = IttRun(s, params, rate_mm_min=settings["rate_dem_mm_min"], stop_fraction=settings["stop_fraction"],
                     max_travel_fraction=settings["max_travel_fraction"], threads=1, **settings.get("itt_options", {}))
        while not run.done:
            run.advance(5)
    except (InputError, RuntimeError, FloatingPointError) as e:  # a refused run is a result
        return {"status": "refused", "reason": str(e), "wall_s": time.perf_counter() - t0}
    summ = run.summary()
    en = summ["energy"]
    L = settings["scale"]
    d, f = run.curve()
    # similarity: every energy scales with L² (load × L, displacement × L); per lab D·t
    area = settings["diameter_lab_mm"] * 1e-3 * settings["thickness_mm"] * 1e-3
    # dissipated = damping + contact dissipation (viscous, breaks, and the cohesive elements' fracture_J,
    # which is a part of it) + plate friction
    diss = {k: en[k] for k in ("damping_J", "contact_dissipation_J", "plate_friction_J") if k in en}
    return {"status": "ok", "displacement_mm": (d * L).tolist(), "load_kN": (f * L).tolist(),
            "peak_load_kN": float(summ["peak_load_kN"] * L),
            "displacement_at_peak_mm": float(summ["displacement_at_peak_mm"] * L),
            "stop_reason": run.stop_reason, "steps": int(summ["steps"]), "n_disks": int(summ["n_disks"]),
            "broken_bonds": int(summ["broken_bonds"]["total"]), "energy_J": en,
            "dissipated_J_m2": float(sum(diss.values()) * L * L / area),
            "dissipated_by_kind_J_m2": {k: float(en[k] * L * L / area) for k in (*diss, "fracture_J") if k in en},
            "plate_work_J_m2": float(en["plate_work_J"] * L * L / area), "closure_pct": en.get("closure_pct"),
            "wall_s": time.perf_counter() - t0}


def stack_energy(results):
    """The energy fields of one specimen's section runs: a single run's own; a stack's, the mean of its sections'
    (per D·t of the lab specimen, so they average as the loads do); refused when any section is."""
    if len(results) == 1:
        return results[0]
    if any(r.get("status") != "ok" for r in results):
        return {"status": "refused"}
    out = {"status": "ok", "stop_reason": f"stack of {len(results)} sections: "
                                          + "; ".join(str(r.get("stop_reason", "")) for r in results)}
    for k in ("dissipated_J_m2", "plate_work_J_m2", "closure_pct"):
        out[k] = float(np.mean([r[k] for r in results]))
    kinds = set.intersection(*(set(r["dissipated_by_kind_J_m2"]) for r in results))
    out["dissipated_by_kind_J_m2"] = {k: float(np.mean([r["dissipated_by_kind_J_m2"][k] for r in results]))
                                      for k in sorted(kinds)}
    return out


def run_lab_jobs(runner, jobs, desc):
    """Results of diagnose.dem Jobs run by :func:`lab_run` on the runner's cluster, cached by content."""
    import hashlib

    from diagnose.dem.cache import code_version, run_key

    keys = ["lab-1-" + run_key(j.spec_hash, j.params, j.settings) for j in jobs]
    # the code of a lab run: the ITT's (diagnose.dem.cache.code_version) and lab_run's own source (the rest of this
    # file only chooses which jobs to run, and a job's content is in its key: editing the readings reuses every run)
    import inspect

    code = hashlib.sha256((code_version("itt") + hashlib.sha256(inspect.getsource(lab_run).encode()).hexdigest())
                          .encode()).hexdigest()[:24]
    any_code = runner.cache_code == "ignore"
    out = {k: runner.cache.get(k, code, any_code=any_code) for k in set(keys)}
    todo = {k: j for k, j in zip(keys, jobs) if out[k] is None}
    if todo:
        log(f"{desc}: {len(todo)} run(s)")
        from dask.distributed import as_completed

        cl = runner.client()
        futs = {cl.submit(lab_run, j.spec, j.params, j.settings, pure=False): k for k, j in todo.items()}
        for f in as_completed(list(futs)):  # each result cached as soon as it is back
            k = futs[f]
            out[k] = {**f.result(), "code_version": code}
            runner.cache.put(k, out[k])
            runner.stats["runs"] += 1
    return [out[k] for k in keys]


# -------------------------------------------------------------------------------------------- main flow
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True)
    ap.add_argument("--out", default="out/itt_vs_lab")
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--seeds", type=int, default=1, help="sections per lane (replicate i runs on section i mod N)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler address (default: a LocalCluster)")
    ap.add_argument("--max-iter", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="one section per lane (with --stack: the stack's N), 3 "
                                                         "calibration iterations")
    ap.add_argument("--no-softening", action="store_true")
    ap.add_argument("--softening-gf", default="estimate",
                    help="G_f of the softening bonds (J/m²) while diagnose.dem has no softening effect to fit it: "
                         "a number, 'measured' (the lab's IDEAL-CT G_f, lane 1 STOA) or 'estimate' (σ_t·δ/2, δ the "
                         "lab's travel beyond the peak to 65 %% in the section frame, σ_t the calibrated mortar strength)")
    ap.add_argument("--softening-iter", type=int, default=0,
                    help="LM iterations refitting stiffness and strength with softening bonds (0: keep the base's)")
    ap.add_argument("--softening-start", type=float, default=SOFT_RATIO0,
                    help="start of diagnose.dem's softening_ratio (G_f / snap-back minimum) in the softening step")
    ap.add_argument("--softening-strength", type=float, default=SOFT_STRENGTH0,
                    help="the softening step starts at the base's strength × this")
    ap.add_argument("--softening-transfer", choices=("ratio", "energy"), default="ratio",
                    help="how the calibrated softening reaches the predicted lanes: 'ratio' (the effect's G_f / "
                         "snap-back minimum, the minimum recomputed per lane) or 'energy' (lane 1 STOA's G_f in "
                         "J/m² per class, at least each lane's minimum)")
    ap.add_argument("--slices", type=int, default=0,
                    help="also evaluate every ladder step's calibrated factors with each lab specimen as N sections "
                         "side by side under one plate travel (seeds 1..N of its lane; dem2d.idealct.parallel_slices): the rows in 'slices' "
                         "(no refit; 0: off)")
    ap.add_argument("--stack", type=int, default=0,
                    help="calibrate and predict on stacked sections: every lab specimen is N sections of its lane "
                         "(seeds 1..N) through its thickness, their loads combined under one plate travel "
                         "(diagnose.dem's stacked specimen; the ladder refitted on the stacks; 0: one section)")
    ap.add_argument("--no-size-effect", action="store_true")
    ap.add_argument("--no-ageing-transfer", action="store_true",
                    help="no reading of the ageing transfer (mortar:ltoa fitted on lane 1 LTOA, the other lanes' LTOA "
                         "rows held out; JSON 'ageing_transfer')")
    ap.add_argument("--no-bridging", action="store_true",
                    help="no third step (stiffness+strength+softening+bridging: the bonds' softening tail, crack bridging)")
    ap.add_argument("--bridging-start", type=float, default=BRIDGE_PSI0,
                    help="start of the bridging step's knee force ratio ψ (bridging_force_ratio)")
    ap.add_argument("--pav40", action=argparse.BooleanOptionalAction, default=False,
                    help="also run every LTOA row with the 40 h PAV binder (a sensitivity)")
    a = ap.parse_args(argv)
    t_start = time.perf_counter()
    data = Path(a.data)
    if not (data / "ideal_ct_points.csv").exists():
        raise SystemExit(f"itt_vs_lab: [--data] {data} holds no ideal_ct_points.csv — fix: give the folder of "
                         "the FHWA PTF polymer data (../shared/data/fhwa-ptf-polymer)")
    if a.quick:
        a.seeds, a.max_iter = 1, 3
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)

    from diagnose.dem import Runner
    from diagnose.dem.fitting import Calibration, Problem, levenberg_marquardt

    if a.stack < 0 or a.stack == 1:
        raise SystemExit(f"itt_vs_lab: [--stack] {a.stack} — fix: give N >= 2 sections per stack (0: one section)")
    secs, sec_info = sections(data, out, max(a.seeds, a.stack), a.quick and not a.stack)
    log(f"sections: {', '.join(f'lane {k}: {len(v)} × {v[0].n} disks' for k, v in secs.items())}")
    bnd = binders(data, out)
    pts, norm, summ, curves_csv = measured(data, out)
    from dem2d.idealct import condition_stats

    stats = condition_stats(pts, summ)
    lab_by_id = {e["specimen"]: e for e in norm}
    conds = sorted(stats)
    runner = Runner(cache=out / "cache", scheduler=a.scheduler, n_workers=a.workers, progress=True)
    report = {"data": str(data), "sections": {str(k): v for k, v in sec_info.items()},
              "binders": {f"lane{k[0]}_pav{k[1]}": v for k, v in bnd.items()},
              "settings": {"thickness_mm": THICKNESS_MM, "rate_mm_min": RATE_MM_MIN, "itt_options": ITT_OPTIONS,
                           "mortar_factor0": MORTAR_FACTOR0, "strength0": STRENGTH0, "seeds": a.seeds,
                           "stack": ({"n": a.stack, "seeds": list(range(1, a.stack + 1)),
                                      "rule": "every lab specimen = its lane's sections seeds 1..N through its "
                                              "thickness; each section runs to (0.60 / N) of its own peak; the "
                                              "loads combined under one plate travel (diagnose.dem.protocol."
                                              "stack_results, fill 'hold')"} if a.stack else None),
                           "ltoa_binder": "pav_h 20"}}
    try:
        ladder = [["stiffness", "strength"]]
        if not a.no_softening:
            from diagnose.dem import effects as E

            if "softening" in E.known():
                ladder.append(["stiffness", "strength", "softening"])
                if "bridging" in E.known() and not a.no_bridging:
                    ladder.append(["stiffness", "strength", "softening", "bridging"])
            else:
                # no softening effect to fit: the base refitted with softening bonds whose fracture energy is
                # the lab's own (lane 1 STOA mean), a measured number, not a fitted one
                ladder.append(["stiffness", "strength", "+softening@" + a.softening_gf])
                report["softening_note"] = ("diagnose.dem.effects has no 'softening' effect on this branch: the "
                                            "second step runs bilinear softening bonds in the mortar-bearing classes "
                                            f"at a stated G_f (--softening-gf {a.softening_gf}), with stiffness and "
                                            f"strength refitted for {a.softening_iter} iteration(s) "
                                            "(0: the base's factors kept)")
        steps = []
        for tokens in ladder:
            steps.append(run_model(tokens, conds, stats, secs, bnd, curves_csv, lab_by_id, summ, runner, a, out,
                                   Problem, levenberg_marquardt, Calibration, steps[-1] if steps else None))
            write_json(Path(a.json), assemble(report, steps, stats, t_start))
        shown = assemble(report, steps, stats, t_start)["model"]
        final = next(st for st in steps if st["model"] == shown)  # the model the rows report
        if not a.no_ageing_transfer:
            log(f"ageing transfer: mortar:ltoa on {final['model']}, fitted on lane 1 LTOA, lanes 2-4 LTOA held out")
            report["ageing_transfer"] = ageing_transfer(final, stats, secs, bnd, curves_csv, lab_by_id, summ, runner, a)
            at = report["ageing_transfer"]
            if at.get("status") == "ok":
                hm = at["held_out_mean_abs_ratio_error_pct"]
                log(f"ageing transfer: F {at['factor']:.3g} (z {at['z']:.1f}); held-out lanes' LTOA/STOA ratio error: "
                    f"d_peak {_f(hm['displacement_at_peak']['before'])} → {_f(hm['displacement_at_peak']['after'])} %, "
                    f"peak {_f(hm['peak_load']['before'])} → {_f(hm['peak_load']['after'])} %: "
                    f"{'named' if at['named'] else 'not named'}")
                pf = at.get("power_form")
                if pf:
                    pm = pf["held_out_mean_abs_ratio_error_pct"]
                    log(f"ageing transfer, power form (F = r^(k-1), k {pf['k']:.3f}): held-out ratio error d_peak "
                        f"{_f(pm['displacement_at_peak'])} %, peak {_f(pm['peak_load'])} %")
            write_json(Path(a.json), assemble(report, steps, stats, t_start))
        if a.slices > 1:
            report["slices"] = slices(steps, data, out, conds, stats, bnd, curves_csv, lab_by_id, summ, runner, a)
            write_json(Path(a.json), assemble(report, steps, stats, t_start))
        if not a.no_size_effect:
            report["size_effect"] = size_effect(final, data, out, secs, curves_csv, runner, a)
        write_json(Path(a.json), assemble(report, steps, stats, t_start))
        plot(steps, stats, out, lab_by_id, a.stack)
    finally:
        report["runs"] = dict(runner.stats)
        runner.close()
    res = assemble(report, steps, stats, t_start)
    write_json(Path(a.json), res)
    for r in res["rows"]:
        log(f"lane {r['lane']} {'LTOA' if r['ltoa'] else 'STOA'} {r['role']:<11} peak {_f(r['peak_load_error_pct'])} % "
            f"d_peak {_f(r['displacement_at_peak_error_pct'])} % post-peak {_f(r['post_peak_displacement_error_pct'])} % "
            f"(scatter {r['scatter_peak_load_pct']:.1f} %)")
    for step in (res.get("slices") or {}).get("steps", []):
        for r in step["rows"]:
            log(f"slices ×{res['slices']['n']} {step['model']}: lane {r['lane']} {'LTOA' if r['ltoa'] else 'STOA'} "
                f"peak {_f(r['peak_load_error_pct'])} % d_peak {_f(r['displacement_at_peak_error_pct'])} % post-peak "
                f"{_f(r['post_peak_displacement_error_pct'])} % (zero-fill bound {_f(r['post_peak_error_pct_zero_fill'])} %)")
    log(f"missing: {res['missing']}; {time.perf_counter() - t_start:.0f} s")
    return 0


def _f(v):
    return "n/a" if v is None else f"{v:+.1f}" if v < 0 else f"{v:.1f}"


def run_model(tokens, conds, stats, secs, bnd, curves_csv, lab_by_id, summ, runner, a, out, Problem, lm, Calibration,
              prev=None):
    from diagnose.dem.fitting import Model  # noqa: F401  (the model's tokens → parameters)

    t0 = time.perf_counter()
    soft = {}
    gf_tok = [t for t in tokens if t.startswith("+softening@")]
    if gf_tok:
        tokens = [t for t in tokens if not t.startswith("+softening@")]
        how = gf_tok[0].split("@", 1)[1]
        if how == "measured":
            gf, why = stats[(1, 0)]["fracture_energy_J_m2"], "the lab's IDEAL-CT fracture energy, lane 1 STOA"
        elif how == "estimate":
            # a bilinear bond's force reaches 0 at δc = 2 G_f/σ_t: set δc to the lab's travel beyond the peak to
            # 65 % of it (section frame) with the calibrated mortar tensile strength
            from dem2d.params import load_params

            s_lab = stats[(1, 0)]["post_peak_travel_mm"][65] * 1e-3 * 100.0 / 152.4
            f_st = math.exp(prev["theta"]["strength"]) if prev else 1.0
            sig = load_params("sheng2020")["classes"]["mortar"]["tensile_strength_Pa"] * STRENGTH0 * f_st
            gf = sig * s_lab / 2.0
            why = (f"σ_t·δ/2 = {sig / 1e6:.3g} MPa × {s_lab * 1e3:.3g} mm / 2 (δ: the lab's travel beyond the peak to "
                   "65 %, section frame; an order-of-magnitude estimate, not a fit)")
        else:
            gf, why = float(how), "given with --softening-gf"
        soft = {"softening": "bilinear", "fracture_energy_J_m2": float(gf)}
        log(f"softening bonds: G_f = {gf:.0f} J/m² ({why})")
    name = "+".join(tokens) + (f"+softening(G_f {soft['fracture_energy_J_m2']:.0f} J/m²)" if soft else "")
    cal_ids = stats[(1, 0)]["specimens"]
    ds = dataset_for(curves_csv, secs, cal_ids, stack=a.stack)
    start = start_params(bnd[(1, 0)], note="lane 1 STOA binder (pav 0) → mortar, sheng2020 otherwise", soft=soft)
    prob = Problem(ds, start, runner, test=pooled_itt(ds, ITT_OPTIONS))
    model = prob.model(tokens)
    th0 = model.null()
    if prev is not None:  # start from the previous step's factors
        for n, v in prev["theta"].items():
            if n in model.names:
                th0[model.names.index(n)] = v
    if "softening_ratio" in model.names and "softening_ratio" not in (prev or {}).get("theta", {}):
        # the softening step starts at a lower strength and a stated ratio (a scan, docs/itt_vs_lab.md): from
        # the brittle base (ratio 1) a softening bond's first difference step hardens the curve past the
        # travel limit and gives the fit no gradient
        th0[model.names.index("softening_ratio")] = math.log(a.softening_start)
        if "strength" in model.names:
            th0[model.names.index("strength")] += math.log(a.softening_strength)
        log(f"{'+'.join(tokens)}: start softening_ratio {a.softening_start:g}, strength × {a.softening_strength:g} "
            "of the base's")
    if "bridging_force_ratio" in model.names and "bridging_force_ratio" not in (prev or {}).get("theta", {}):
        th0[model.names.index("bridging_force_ratio")] = a.bridging_start
        from diagnose.dem.effects.bridging import tail_opening

        log(f"{'+'.join(tokens)}: start bridging_force_ratio {a.bridging_start:g} (tail to "
            f"{tail_opening(start) * 1e3:g} mm of opening)")
    if soft and a.softening_iter <= 0 and prev is not None:
        # the base's factors kept: the step shows what the softening bonds alone change
        log(f"{name}: the base's factors kept (no refit)")
        res0 = prob.combine(run_lab_jobs(runner, prob.jobs(model, th0), f"{name}: lane 1 STOA"))
        bad = [(ms.specimen, r.get("reason", "")) for ms, r in zip(ds.specimens, res0) if r.get("status") != "ok"]
        err, per = prob.errors(res0) if not bad else ({}, [])
        cj = {"factors": prev["calibration"]["factors"], "stderr": prev["calibration"]["stderr"], "error": err,
              "bic": None, "specimens": per, "params": model.resolved(start, th0, {}),
              "refused_points": bad, "message": "not refitted: the previous step's factors"}
        fit_theta = th0
    else:
        log(f"calibrating {name} on lane 1 STOA ({len(ds.specimens)} specimens, "
            + (f"each a stack of sections 1..{a.stack})" if a.stack else f"{a.seeds} section(s))"))
        if a.stack:
            # on stacks the start is far off (the stack's peak is below its sections' mean: 35 % under the lab's at
            # the single section's start, and Levenberg-Marquardt found no step from there, docs/itt_vs_lab.md):
            # diagnose.dem's matched start first (stiffness and strength by the mean peak and displacement-at-peak
            # ratios, the other parameters held), as `asphalt-dem calibrate` does
            from diagnose.dem.fitting import scaling_start

            th0, p0, _ = scaling_start(prob, model, th0, log=log, desc=f"calibrate {name}")
            log(f"{name}: matched start {model.public(th0)}")
            fit = lm(prob, model, th0, start=p0, max_iter=a.softening_iter if soft else a.max_iter,
                     desc=f"calibrate {name}", log=log)
        else:
            fit = lm(prob, model, th0, max_iter=a.softening_iter if soft else a.max_iter, desc=f"calibrate {name}")
        cal = Calibration(prob, fit, time.perf_counter() - t0)
        cj = cal.to_json()  # a softening model resolves on the first specimen's bond radii (Calibration.params)
        fit_theta = fit.theta
    log(f"{name}: factors {cj['factors']} ± {cj['stderr']}, error {cj['error']}")
    theta = dict(zip(model.names, map(float, fit_theta)))
    rows, per_spec = [], {}
    setup = {}
    for key in conds:  # every condition's jobs first, so the cluster runs them side by side
        lane, ltoa = key
        dsk = ds if key == (1, 0) else dataset_for(curves_csv, secs, stats[key]["specimens"], stack=a.stack)
        b = bnd[(lane, PAV_FOR[ltoa])]
        st = start_params(b, note=f"lane {lane} {'LTOA (pav 20)' if ltoa else 'STOA (pav 0)'} binder → mortar", soft=soft)
        pk = Problem(dsk, st, runner, test=pooled_itt(dsk, ITT_OPTIONS))
        setup[key] = (dsk, b, pk.jobs(model, fit_theta), pk)
    if a.softening_transfer == "energy" and "softening_ratio" in model.names:
        # the calibrated fracture energy per mortar-bearing class (J/m², lane 1 STOA's first specimen) carried to
        # the predictions instead of the ratio to each lane's minimum
        ref_gf = fracture_energies(setup[(1, 0)][2][0].params)
        for key in conds:
            if key != (1, 0):
                dsk, b, jobs, pk = setup[key]
                setup[key] = (dsk, b, energy_transfer(jobs, ref_gf, math.exp(theta["softening_ratio"])), pk)
    all_jobs = [j for key in conds for j in setup[key][2]]
    all_res = iter(run_lab_jobs(runner, all_jobs, f"{name}: predictions"))
    for key in conds:
        lane, ltoa = key
        ids = stats[key]["specimens"]
        dsk, b, jobs, pk = setup[key]
        flat = [next(all_res) for _ in jobs]
        results = pk.combine(flat)
        row, per = row_errors(dsk, results, lab_by_id, summ)
        if a.stack:  # how many of the row's readings rest on a section's held last load (protocol.STACK_FILL)
            from diagnose.dem.protocol import stack_hold_flags

            fl = [stack_hold_flags(r, float(ms.displacement_mm[-1])) for ms, r in zip(dsk.specimens, results)
                  if r.get("status") == "ok"]
            row["stack_hold"] = {"specimens": len(fl), "peak_beyond_a_held_end": sum(f.get("peak", False) for f in fl),
                                 "last_point_beyond_a_held_end": sum(f.get("last_point", False) for f in fl),
                                 "hold_minus_zero_max_pct": [round(r["stack"]["hold_minus_zero_max_pct"], 2)
                                                             for r in results if r.get("stack")]}
        e0 = stack_energy(flat[:len(pk.section_settings[0])])
        if e0.get("status") == "ok":
            row["model_dissipated_energy_J_m2"] = e0["dissipated_J_m2"]
            row["model_dissipated_by_kind_J_m2"] = e0["dissipated_by_kind_J_m2"]
            row["model_plate_work_J_m2"] = e0["plate_work_J_m2"]
            row["energy_closure_pct"] = e0["closure_pct"]
            row["energy_from"] = (f"{dsk.specimens[0].specimen}'s run, to its end ({e0['stop_reason']})" if not a.stack
                                  else f"{dsk.specimens[0].specimen}'s stack: the mean of its section runs, each to "
                                       f"its own end ({e0['stop_reason']}), not the stack's energy at one travel")
        row["softening_transfer"] = a.softening_transfer if "softening_ratio" in model.names else None
        row["fracture_energy_by_class_J_m2"] = fracture_energies(jobs[0].params)
        row.update({"lane": lane, "ltoa": ltoa, "role": "calibration" if key == (1, 0) else "prediction",
                    "scatter_peak_load_pct": stats[key]["scatter_peak_load_pct"], "n_specimens": len(ids),
                    "measured_peak_load_kN": float(np.mean([lab_by_id[i]["peak_kN"] for i in ids])),
                    "measured_displacement_at_peak_mm": stats[key]["displacement_at_peak_mm"],
                    "binder_G_star_25C_1Hz_Pa": b["G_star_1Hz_Pa"]})
        if ltoa and a.pav40:  # the 40 h PAV binder as a sensitivity (does not enter the row's errors)
            b40 = bnd[(lane, 40)]
            st40 = start_params(b40, note=f"lane {lane} LTOA sensitivity: pav 40 binder", soft=soft)
            p40 = Problem(dsk, st40, runner, test=pooled_itt(dsk, ITT_OPTIONS))
            r40, _ = row_errors(dsk, p40.combine(run_lab_jobs(runner, p40.jobs(model, fit_theta),
                                                              f"{name}: lane {lane} pav40")), lab_by_id, summ)
            row["pav40_sensitivity"] = {k: r40.get(k) for k in ("peak_load_error_pct", "displacement_at_peak_error_pct",
                                                                 "peak_load_bias_pct", "displacement_at_peak_bias_pct",
                                                                 "post_peak_displacement_error_pct")}
        rows.append(row)
        per_spec[f"lane{lane}_{'LTOA' if ltoa else 'STOA'}"] = {"specimens": per, "curves": [
            {"specimen": ms.specimen, "displacement_mm": r.get("displacement_mm"), "load_kN": r.get("load_kN")}
            for ms, r in zip(dsk.specimens, results)]}
    return {"model": name, "tokens": tokens, "softening_in_start": soft, "refitted": not (soft and a.softening_iter <= 0), "theta": theta, "calibration": cj, "rows": rows,
            "per_specimen": per_spec, "wall_s": time.perf_counter() - t0}


#: the ageing transfer's search (``ageing_transfer``): at most this many runs of lane 1 LTOA beyond the prediction's
#: own, stopping once its mean signed displacement-at-peak error is within AGEING_TOL_PCT
AGEING_RUNS = 4
AGEING_TOL_PCT = 2.0
#: the search's range of ln F (F 0.1 … 10)
LN_F_BOUNDS = (math.log(0.1), math.log(10.0))


def ageing_transfer(step, stats, secs, bnd, curves_csv, lab_by_id, summ, runner, a, run_row=None):
    """Does the PAV-aged binder carry the mixtures' long-term ageing? Read on the ageing's own contrast: a lane's
    LTOA row over its STOA row, the same sections under both mortars, so what the sections and the lane's transfer
    get wrong in both cancels. With the mortar of the 20 h PAV sweep the model's LTOA/STOA ratio of the displacement
    at peak falls far below the lab's (docs/itt_vs_lab.md "The ageing transfer"): the signature of an aged mortar
    too stiff for its strength. The library effect ``mortar:ltoa`` with a = b = ln F (the LTOA mortar's Burgers
    stiffnesses and viscosities × F, relaxation times kept) and c = 0 (strength unchanged) is fitted on lane 1 alone:
    F by a bracketed secant on the ratio's error (the prediction's own runs at F = 1, then at most ``AGEING_RUNS``
    runs); its standard error from the lab ratio's (the replicates' scatter of both means) over the slope in ln F,
    a lower bound (the section's own scatter is not in it). Lanes 2-4 are then run at F and held out: the effect
    is named when F is resolved from 1 (z ≥ 2) and the held-out lanes' mean |ratio error| of the displacement at
    peak falls by more than twice their mean standard error of the lab ratio, with that of the peak load not rising
    by more than twice its own. ``run_row(lane, ln F, what)`` → the LTOA row at F (default: the DEM runs; the
    tests give a stand-in)."""

    if step.get("softening_in_start"):
        return {"status": "skipped", "reason": "the step carries softening bonds in its start (--softening-gf); "
                                               "the transfer is read on the ladder's effects only"}
    t0 = time.perf_counter()
    tokens, theta = step["tokens"], dict(step["theta"])
    if "stiffness" not in tokens:
        return {"status": "skipped", "reason": "the step has no stiffness factor"}
    stoa = {r["lane"]: r for r in step["rows"] if r["ltoa"] == 0}

    def rows_at(pairs, what):
        """The LTOA rows at [(lane, ln F)], every run of them in one batch (the cluster runs them side by side)."""
        if run_row is not None:
            return [run_row(lane, ln_f, what) for lane, ln_f in pairs]
        from diagnose.dem.fitting import Problem

        setups = []
        for lane, ln_f in pairs:
            dsk = dataset_for(curves_csv, secs, stats[(lane, 1)]["specimens"], stack=a.stack)
            st = start_params(bnd[(lane, PAV_FOR[1])], note=f"lane {lane} LTOA (pav 20) binder → mortar")
            pk = Problem(dsk, st, runner, test=pooled_itt(dsk, ITT_OPTIONS))
            model = pk.model(tokens)
            th = np.asarray([theta[n] + (ln_f if n == "stiffness" else 0.0) for n in model.names], float)
            setups.append((dsk, pk, pk.jobs(model, th)))
        flat = iter(run_lab_jobs(runner, [j for _, _, jobs in setups for j in jobs], what))
        return [row_errors(dsk, pk.combine([next(flat) for _ in jobs]), lab_by_id, summ)[0] for dsk, pk, jobs in setups]

    def row_at(lane, ln_f, what):
        return rows_at([(lane, ln_f)], what)[0]

    def ratio_err(lane, row, q):
        """(model LTOA/STOA ratio / the lab's − 1) × 100 of quantity q ('displacement_at_peak' or 'peak_load'):
        each row's bias is its mean signed error against the condition's replicates."""
        bl, bs = row.get(f"{q}_bias_pct"), stoa.get(lane, {}).get(f"{q}_bias_pct")
        if bl is None or bs is None:
            return None
        return 100.0 * ((1.0 + bl / 100.0) / (1.0 + bs / 100.0) - 1.0)

    def ratio_se(lane, q):
        """the lab ratio's standard error (%): the replicates' scatter of both conditions' means"""
        f = {"displacement_at_peak": "scatter_displacement_at_peak_pct", "peak_load": "scatter_peak_load_pct"}[q]
        return math.sqrt(sum((stats[(lane, t)][f] / math.sqrt(stats[(lane, t)]["n"])) ** 2 for t in (0, 1)))

    def lab_ratio(lane, q):
        f = {"displacement_at_peak": "displacement_at_peak_mm", "peak_load": "peak_load_kN"}[q]
        return stats[(lane, 1)][f] / stats[(lane, 0)][f]

    def g(row):
        return ratio_err(1, row, "displacement_at_peak")

    r0 = next((r for r in step["rows"] if r["lane"] == 1 and r["ltoa"] == 1), None) or row_at(1, 0.0, "lane 1 LTOA")
    if g(r0) is None:
        return {"status": "refused", "reason": f"lane 1 (STOA or LTOA) has no result at F = 1: {r0.get('refused')}"}
    pts = [(0.0, g(r0), r0)]  # (ln F, the ratio's error %, the LTOA row)
    # first step: the displacement at peak taken as ∝ 1/F (a brittle bond peaks at strength / stiffness)
    x = math.log(max(0.2, min(5.0, 1.0 + g(r0) / 100.0)))
    refused = []  # factors whose run was refused (e.g. a section's overlap limit), with the reason
    for _ in range(AGEING_RUNS if abs(g(r0)) > AGEING_TOL_PCT else 0):
        r = row_at(1, x, f"ageing transfer: lane 1 LTOA, F {math.exp(x):.3g}")
        if g(r) is None:  # refused: step back half-way towards the point that ran with the smallest error
            refused.append({"factor": math.exp(x), "refused": r.get("refused"), "ln_factor": x})
            x = 0.5 * (x + min(pts, key=lambda p: abs(p[1]))[0])
            continue
        pts.append((x, g(r), r))
        if abs(g(r)) <= AGEING_TOL_PCT:
            break
        lo = [p for p in pts if p[1] < 0]
        hi = [p for p in pts if p[1] > 0]
        if lo and hi:  # bracketed: the secant between the nearest points on each side (regula falsi)
            p1, p2 = min(lo, key=lambda p: abs(p[1])), min(hi, key=lambda p: abs(p[1]))
        else:  # the last two points, extrapolated
            p1, p2 = pts[-2], pts[-1]
        if p2[1] == p1[1] or (p2[0] - p1[0]) * (p2[1] - p1[1]) > 0:
            break  # the ratio does not rise as the mortar softens here: no transfer factor to read
        x = p1[0] - p1[1] * (p2[0] - p1[0]) / (p2[1] - p1[1])
        x = max(LN_F_BOUNDS[0], min(LN_F_BOUNDS[1], x))
        for rf in refused:  # never beyond a factor that was refused: half-way to it from the best point
            best_x = min(pts, key=lambda p: abs(p[1]))[0]
            if (rf["ln_factor"] - best_x) * (x - rf["ln_factor"]) >= 0:
                x = 0.5 * (rf["ln_factor"] + best_x)
        if any(abs(x - p[0]) < 1e-9 for p in pts):
            break  # the secant asks for a point already run (at a bound): nothing more to learn
    best = min(pts, key=lambda p: abs(p[1]))
    at_bound = abs(best[1]) > AGEING_TOL_PCT and any(abs(best[0] - b) < 1e-9 for b in LN_F_BOUNDS)
    distinct = {}
    for p in pts:
        distinct.setdefault(round(p[0], 12), p)
    near = sorted(distinct.values(), key=lambda p: abs(p[0] - best[0]))[:2]
    slope = ((near[1][1] - near[0][1]) / (near[1][0] - near[0][0])
             if len(near) == 2 and near[1][0] != near[0][0] else None)  # % of the ratio per unit of ln F
    se = abs(ratio_se(1, "displacement_at_peak") / slope) if slope else None
    z = abs(best[0]) / se if se else 0.0
    # the held-out lanes at F, and (where the binder sweeps are known) at the power form's factors, in one batch
    lr = None
    if bnd is not None and all((ln, p) in bnd and bnd[(ln, p)].get("G_star_1Hz_Pa") for ln in LANES for p in (0, 20)):
        lr = {ln: math.log(bnd[(ln, 20)]["G_star_1Hz_Pa"] / bnd[(ln, 0)]["G_star_1Hz_Pa"]) for ln in LANES}
        if not lr[1] > 0:
            lr = None
    km1 = best[0] / lr[1] if lr else None
    pairs = [(lane, best[0]) for lane in LANES[1:]] + ([(lane, km1 * lr[lane]) for lane in LANES[1:]] if lr else [])
    got = rows_at(pairs, f"ageing transfer: lanes {LANES[1]}-{LANES[-1]} LTOA at F {math.exp(best[0]):.3g}"
                         + (" and at the power form's factors" if lr else ""))
    held = []
    for lane, ra in zip(LANES[1:], got):
        rb = next((r for r in step["rows"] if r["lane"] == lane and r["ltoa"] == 1), None) or {}
        held.append({"lane": lane, "ltoa": 1, "refused": ra.get("refused"),
                     "lab_ratio": {q: lab_ratio(lane, q) for q in RATIO_QS},
                     "lab_ratio_stderr_pct": {q: ratio_se(lane, q) for q in RATIO_QS},
                     "ratio_error_pct": {side: {q: ratio_err(lane, r, q) for q in RATIO_QS}
                                         for side, r in (("before", rb), ("after", ra))},
                     "before": {q: rb.get(q) for q in AGE_KEYS}, "after": {q: ra.get(q) for q in AGE_KEYS}})

    # the held-out lanes whose runs gave both readings (a refused run is no evidence either way: listed, left out;
    # at least two lanes must remain)
    ran = [h for h in held if None not in [h["ratio_error_pct"][s][q] for s in ("before", "after")
                                           for q in RATIO_QS]]

    def mean_abs(side, q):
        v = [h["ratio_error_pct"][side][q] for h in ran]
        return float(np.mean(np.abs(v))) if len(ran) >= 2 else None

    summary = {q: {"before": mean_abs("before", q), "after": mean_abs("after", q),
                   "lab_ratio_stderr_pct": float(np.mean([h["lab_ratio_stderr_pct"][q] for h in ran or held])),
                   "lanes": [h["lane"] for h in ran]}
               for q in RATIO_QS}
    # the same factor carried as a power of each lane's binder stiffening instead of per unit of ltoa: F_L =
    # r_L^(k−1), r the 20 h PAV binder's |G*| (25 °C, 1 Hz) over the unaged one's, k − 1 = ln F / ln r_1 from lane 1
    # (mortar:COL with COL = ln r: a one-parameter alternative, reported beside the named form, not used to name)
    power = None
    if lr:
        pw = [{"lane": lane, "factor": math.exp(km1 * lr[lane]), "binder_ratio": math.exp(lr[lane]),
               "refused": rp.get("refused"), "ratio_error_pct": {q: ratio_err(lane, rp, q) for q in RATIO_QS},
               "after": {q: rp.get(q) for q in AGE_KEYS}} for lane, rp in zip(LANES[1:], got[len(LANES) - 1:])]
        ok = [x for x in pw if None not in x["ratio_error_pct"].values()]
        power = {"k": 1.0 + km1, "binder_ratio_lane1": math.exp(lr[1]), "held_out": pw, "lanes": [x["lane"] for x in ok],
                 "held_out_mean_abs_ratio_error_pct": {
                     q: (float(np.mean([abs(x["ratio_error_pct"][q]) for x in ok])) if len(ok) >= 2 else None)
                     for q in RATIO_QS}}
    d, pk_ = summary["displacement_at_peak"], summary["peak_load"]
    named = (z >= 2.0 and None not in (d["before"], d["after"], pk_["before"], pk_["after"])
             and d["before"] - d["after"] > 2.0 * d["lab_ratio_stderr_pct"]
             and pk_["after"] - pk_["before"] <= 2.0 * pk_["lab_ratio_stderr_pct"])
    return {"status": "ok", "effect": "mortar:ltoa", "model": step["model"],
            "meaning": "the LTOA mortar's Burgers stiffnesses and viscosities × F on top of the 20 h PAV binder's "
                       "(relaxation times kept, strength unchanged): mortar:ltoa with a = b = ln F per unit of ltoa, "
                       "c = 0; read on each lane's LTOA/STOA ratio (the same sections under both mortars)",
            "factor": math.exp(best[0]), "ln_factor": best[0], "ln_factor_stderr": se, "z": z, "at_bound": at_bound,
            "stderr_note": "the lab ratio's standard error (replicates of both conditions) over the slope of the "
                           "ratio's error in ln F; the section's own scatter is not in it (a lower bound)",
            "fitted_on": {"lane": 1, "lab_ratio": {q: lab_ratio(1, q) for q in RATIO_QS},
                          "search": [{"factor": math.exp(p[0]), "ratio_error_pct": {
                              q: ratio_err(1, p[2], q) for q in RATIO_QS},
                              **{q: p[2].get(q) for q in AGE_KEYS}} for p in sorted(pts, key=lambda p: p[0])]},
            "refused": refused, "held_out": held, "held_out_mean_abs_ratio_error_pct": summary, "power_form": power,
            "named": bool(named), "wall_s": time.perf_counter() - t0}


AGE_KEYS = ("peak_load_error_pct", "displacement_at_peak_error_pct", "peak_load_bias_pct",
            "displacement_at_peak_bias_pct", "post_peak_displacement_error_pct")
#: the two ratios the ageing transfer reads, LTOA over STOA
RATIO_QS = ("displacement_at_peak", "peak_load")


#: the slices' runs go on until the load is below this fraction of their own peak, so the stack reaches its 65 %
#: point before a slice's run ends (the two fills of parallel_slices then agree: docs/itt_vs_lab.md)
SLICE_STOP = 0.3


def slices(steps, data, out, conds, stats, bnd, curves_csv, lab_by_id, summ, runner, a):
    """Each ladder step's calibrated factors (no refit) with every lab specimen as ``a.slices`` sections of its
    lane side by side under one plate travel (sections seeds 1..N, dem2d.idealct.parallel_slices): a 2D section
    is one slice of the 62 mm thickness, and slices whose cracks run out of step decline slower than any one of
    them. The rows' errors as the ladder's (the stack against every replicate of the condition), the post-peak
    both with a stopped slice's load held (the rows) and dropped to 0 (``post_peak_error_pct_zero_fill``)."""
    from dataclasses import replace

    from diagnose.dem.fitting import Problem
    from dem2d.idealct import parallel_slices

    n = int(a.slices)
    secs_n, _ = sections(data, out, n, False)
    res = {"n": n, "stop_fraction": SLICE_STOP, "sections": {str(k): [s.n for s in v] for k, v in secs_n.items()},
           "note": ("no refit: each step's factors from its calibration on one section per lane; every replicate of "
                    "a condition is held against the same stack of the lane's sections 1..N"), "steps": []}
    for step in steps:
        soft = step.get("softening_in_start") or {}
        setup = {}
        for key in conds:
            lane, ltoa = key
            b = bnd[(lane, PAV_FOR[ltoa])]
            st = start_params(b, note=f"lane {lane} {'LTOA (pav 20)' if ltoa else 'STOA (pav 0)'} binder → mortar",
                              soft=soft)
            jobs = []
            for sec in secs_n[lane]:  # one job per section: a condition's replicates share their run settings
                dsk = dataset_for(curves_csv, {lane: [sec]}, stats[key]["specimens"])
                pk = Problem(dsk, st, runner, test=pooled_itt(dsk, ITT_OPTIONS))
                model = pk.model(step["tokens"])
                j = pk.jobs(model, np.asarray([step["theta"][nm] for nm in model.names], float))[0]
                jobs.append(replace(j, settings=dict(j.settings, stop_fraction=SLICE_STOP)))
            setup[key] = (dsk, jobs)
        all_res = iter(run_lab_jobs(runner, [j for key in conds for j in setup[key][1]],
                                    f"slices ×{n} {step['model']}"))
        rows, curves = [], {}
        for key in conds:
            lane, ltoa = key
            dsk, jobs = setup[key]
            rr = [next(all_res) for _ in jobs]
            ok = [r for r in rr if r.get("status") == "ok"]
            tag = f"lane{lane}_{'LTOA' if ltoa else 'STOA'}"
            row = {"lane": lane, "ltoa": ltoa, "role": "calibration" if key == (1, 0) else "prediction",
                   "scatter_peak_load_pct": stats[key]["scatter_peak_load_pct"], "n_slices": len(ok),
                   "refused": [r.get("reason", "") for r in rr if r.get("status") != "ok"]}
            if ok:
                stack = {}
                for fill in ("hold", "zero"):
                    d, f = parallel_slices([(r["displacement_mm"], r["load_kN"]) for r in ok], fill=fill)
                    stack[fill] = {"status": "ok", "displacement_mm": d.tolist(), "load_kN": f.tolist()}
                er, _ = row_errors(dsk, [stack["hold"]] * len(dsk.specimens), lab_by_id, summ)
                ez, _ = row_errors(dsk, [stack["zero"]] * len(dsk.specimens), lab_by_id, summ)
                row.update({k: er.get(k) for k in ("peak_load_error_pct", "displacement_at_peak_error_pct",
                                                   "post_peak_displacement_error_pct", "peak_load_bias_pct",
                                                   "displacement_at_peak_bias_pct", "post_peak_travel_mm",
                                                   "model_peak_load_kN", "model_displacement_at_peak_mm",
                                                   "model_work_to_post65_J_m2", "measured_work_to_post65_J_m2")})
                row["post_peak_error_pct_zero_fill"] = ez.get("post_peak_displacement_error_pct")
                row["per_slice"] = [{"peak_load_kN": r["peak_load_kN"], "displacement_at_peak_mm":
                                     r["displacement_at_peak_mm"], "stop_reason": r.get("stop_reason")} for r in ok]
                curves[tag] = {"slices": [{"displacement_mm": r["displacement_mm"], "load_kN": r["load_kN"]}
                                          for r in ok], "stack": stack["hold"]}
            rows.append(row)
        res["steps"].append({"model": step["model"], "rows": rows, "curves": curves,
                             "mean_post_peak_displacement_error_pct": _mean([r.get("post_peak_displacement_error_pct")
                                                                            for r in rows]),
                             "mean_peak_load_error_pct": _mean([r.get("peak_load_error_pct") for r in rows]),
                             "mean_displacement_at_peak_error_pct": _mean([r.get("displacement_at_peak_error_pct")
                                                                          for r in rows])})
    plot_slices(res, stats, out, lab_by_id)
    return res


def size_effect(step, data, out, secs, curves_csv, runner, a):
    """Lane 1 STOA specimen r1 on its 100 mm section and on a 152.4 mm section of the same gradation (seed 1,
    same disks), with the calibrated parameters: the lab-frame peak load and displacement at peak of each."""
    from diagnose.dem.fitting import Problem
    from imaging.sections import read_gradation, synth_specimens
    from asphalt_dem.specimen_io import load_specimen
    from diagnose.dem import read_itt_curves

    g, src = read_gradation(data / "gradation.csv", "lane1_pct_passing")
    big = load_specimen(synth_specimens(g, [1], out / "sections" / "lane1-full", prefix="lane1-full", source=src,
                                        diameter_mm=152.4)[0])
    import csv

    with open(curves_csv, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["specimen"] == "lane1-STOA-r1"]
    tmp = out / "curves_size_effect.csv"
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    res = {}
    model_tokens = step["tokens"]
    for label, sp in (("100mm", secs[1][0]), ("152.4mm", big)):
        ds = read_itt_curves(tmp, specimens={"lane1-STOA-r1": sp})
        st = step["calibration"]["params"]
        pr = Problem(ds, st, runner, test=pooled_itt(ds, ITT_OPTIONS))
        r = run_lab_jobs(runner, pr.jobs(pr.model([]), np.zeros(0)), f"size effect {label}")[0]
        res[label] = {"n_disks": int(sp.n), "status": r.get("status"),
                      "peak_load_kN": r.get("peak_load_kN"), "displacement_at_peak_mm": r.get("displacement_at_peak_mm"),
                      "reason": r.get("reason")}
    if all(v["status"] == "ok" for v in res.values()):
        res["ratio_full_over_section"] = {
            "peak_load": res["152.4mm"]["peak_load_kN"] / res["100mm"]["peak_load_kN"],
            "displacement_at_peak": res["152.4mm"]["displacement_at_peak_mm"] / res["100mm"]["displacement_at_peak_mm"]}
    res["model"] = step["model"]
    res["note"] = ("both runs mapped to the lab's 152.4 mm by similarity (the 152.4 mm run is at scale 1); the ratio is "
                   "the size effect the 100 mm stand-in leaves out")
    return res


def assemble(report, steps, stats, t_start):
    out = dict(report)
    if not steps:
        return out
    miss, verdict = missing(steps, stats)
    # the rows are the final model's: the base, plus each later step only while the ladder accepted the ones before
    final = steps[0]
    for st in steps[1:]:
        new = [t for t in st["tokens"] if t not in final["tokens"]]
        if new and all(t in miss for t in new) and st.get("accepted_by_ladder", True):
            final = st
        else:
            break
    if len(steps) > 1 and final is not steps[-1]:
        verdict += (f"; the rows are {final['model']}'s, the later step(s) "
                    f"{', '.join(s['model'] for s in steps[steps.index(final) + 1:])} are in 'ladder'")
    rows = []
    for r in final["rows"]:
        row = {k: r.get(k) for k in ("lane", "ltoa", "role", "peak_load_error_pct", "displacement_at_peak_error_pct",
                                     "scatter_peak_load_pct", "post_peak_displacement_error_pct")}
        row.update({k: v for k, v in r.items() if k not in row})
        rows.append(row)
    out["rows"] = rows
    out["model"] = final["model"]
    out["ladder"] = [{"model": s["model"], "factors": s["calibration"]["factors"], "stderr": s["calibration"]["stderr"],
                      "calibration_error": s["calibration"]["error"], "bic": s["calibration"]["bic"],
                      "mean_post_peak_displacement_error_pct": _mean([r.get("post_peak_displacement_error_pct")
                                                                      for r in s["rows"]]),
                      "mean_peak_load_error_pct": _mean([r.get("peak_load_error_pct") for r in s["rows"]]),
                      "mean_displacement_at_peak_error_pct": _mean([r.get("displacement_at_peak_error_pct")
                                                                    for r in s["rows"]]),
                      "rows": [{k: r.get(k) for k in ("lane", "ltoa", "peak_load_error_pct",
                                                       "displacement_at_peak_error_pct",
                                                       "post_peak_displacement_error_pct",
                                                       "model_dissipated_energy_J_m2")} for r in s["rows"]],
                      "wall_s": s["wall_s"]} for s in steps]
    at = report.get("ageing_transfer") or {}
    if at.get("status") == "ok":
        hm = at["held_out_mean_abs_ratio_error_pct"]
        dd, pp = hm["displacement_at_peak"], hm["peak_load"]
        words = (f"with the 20 h PAV binder's mortar the model's LTOA/STOA ratio of the displacement at peak is far "
                 f"below the lab's; mortar:ltoa (the LTOA mortar's stiffness and viscosity × {at['factor']:.2f}, "
                 f"z {at['z']:.1f}) fitted on lane 1 takes the held-out lanes' mean |error| of that ratio from "
                 f"{_f(dd['before'])} to {_f(dd['after'])} % (the lab ratio's standard error {dd['lab_ratio_stderr_pct']:.1f} %), "
                 f"of the peak ratio {_f(pp['before'])} → {_f(pp['after'])} %")
        if at["named"]:
            miss = miss + ["mortar:ltoa"]
            verdict += "; " + words + ": the binder's 20 h PAV ageing, carried 1:1, over-stiffens the aged mixtures' mortar"
        else:
            verdict += "; " + words + ": not named (needs z ≥ 2 and a held-out fall beyond twice the standard error)"
    out["missing"], out["verdict"] = miss, verdict
    out["calibration"] = {k: v for k, v in final["calibration"].items() if k not in ("history",)}
    out["per_specimen"] = {s["model"]: s["per_specimen"] for s in steps}
    out["measured"] = {f"lane{k[0]}_{'LTOA' if k[1] else 'STOA'}": {kk: vv for kk, vv in v.items() if kk != "specimens"}
                       for k, v in stats.items()}
    out["wall_s"] = time.perf_counter() - t_start
    return out


def _mean(v):
    v = [x for x in v if x is not None]
    return float(np.mean(v)) if v else None


def missing(steps, stats):
    """What the calibrated base leaves unexplained, read from the ladder: an effect is missing when adding it
    lowers the post-peak error (its signature) beyond the replicates' scatter of the post-peak travel and the
    base's post-peak error is beyond that scatter; the brittle base alone says so from its residuals."""
    base = steps[0]
    cal = next(r for r in base["rows"] if r["role"] == "calibration")
    # the replicates' scatter of the post-peak travel at lane 1 STOA: the post-peak noise floor
    noise = stats[(1, 0)]["scatter_post_peak_travel_pct"]
    words = []
    miss = []
    e0 = cal.get("post_peak_displacement_error_pct")
    if e0 is not None and e0 > 2 * noise:
        words.append(f"the calibrated {base['model']} misses the post-peak travel by {e0:.0f} % on lane 1 STOA "
                     f"(replicate scatter ~{noise:.0f} %): its signature is 'post-peak displacements too short at the "
                     "right peak'" if _short(cal) else
                     f"the calibrated {base['model']} misses the post-peak travel by {e0:.0f} % on lane 1 STOA")
        if len(steps) > 1:
            soft = next(r for r in steps[1]["rows"] if r["role"] == "calibration")
            e1 = soft.get("post_peak_displacement_error_pct")
            if e1 is not None and e0 - e1 > noise:
                miss.append("softening")
                words.append(f"with softening bonds it falls to {e1:.0f} %")
            else:
                e1s = "no result" if e1 is None else f"{e1:.0f} %"
                words.append(f"softening bonds as run here ({steps[1]['model']}) do not bring it down beyond the "
                             f"scatter ({e1s}): the ladder does not show the effect, so nothing is named missing "
                             "by it (the signature still points at softening)")
        else:
            miss.append("softening")
            words.append("the ladder's softening step was not run (--no-softening, or no softening bonds on "
                         "this branch): the effect is named from its signature")
        # a later step (bridging after softening) is named when it lowers the calibration's post-peak error beyond
        # the scatter again, from the step it extends, which must itself have been named
        prev = steps[1] if len(steps) > 1 and "softening" in miss else None
        for st in steps[2:]:
            new = [t for t in st["tokens"] if t not in (prev or st)["tokens"]]
            if prev is None or not new:
                break
            ep = next(r for r in prev["rows"] if r["role"] == "calibration").get("post_peak_displacement_error_pct")
            e2 = next(r for r in st["rows"] if r["role"] == "calibration").get("post_peak_displacement_error_pct")
            z = resolved_z(st, new)
            b0, b1 = prev["calibration"].get("bic"), st["calibration"].get("bic")
            dbic = f", ΔBIC {b1 - b0:+.1f}" if b0 is not None and b1 is not None else ""
            zs = ", ".join(f"{n} {v:.3g} ± {se:.2g} (z {zz:.1f})" for n, (v, se, zz) in z.items())
            if ep is not None and e2 is not None and ep - e2 > noise and z and all(zz >= 2.0 for _, _, zz in z.values()):
                miss.extend(new)
                words.append(f"with {' and '.join(new)} on top ({st['model']}) it falls to {e2:.0f} % ({zs}{dbic})")
                prev = st
            elif ep is not None and e2 is not None and ep - e2 > noise:
                words.append(f"{' and '.join(new)} on top ({st['model']}) lowers it to {e2:.0f} %{dbic}, but its "
                             f"parameter is not resolved from its null ({zs}; named only at z ≥ 2): not named")
                break
            else:
                words.append(f"{' and '.join(new)} on top ({st['model']}) does not bring it down beyond the scatter "
                             f"({'no result' if e2 is None else f'{e2:.0f} %'} against {ep if ep is None else round(ep)} %)")
                break
    return miss, "; ".join(words) if words else "the calibrated base explains the post-peak within the scatter"


def resolved_z(step, tokens):
    """{parameter: (fitted value, its standard error, |value − null| / SE)} of the effects ``tokens`` in a ladder
    step's calibration (fitted units: a log factor's SE is the public SE over the factor). A parameter without a
    usable SE (absent, None, NaN, ≤ 0: e.g. the pseudo-inverse of a zero Jacobian column) is *not resolved*:
    z = 0, so the naming rule never takes a missing uncertainty for a certain one."""
    from diagnose.dem import effects as E

    cal = step["calibration"]
    out = {}
    for t in tokens:
        for prm in E.make(t).params:
            v = step["theta"].get(prm.name)
            se = (cal.get("stderr") or {}).get(prm.name)
            if v is None:
                out[prm.name] = (math.nan, math.nan, 0.0)
                continue
            se = math.nan if se is None else float(se)
            se = se / math.exp(v) if prm.log_factor else se
            ok = math.isfinite(se) and se > 0
            out[prm.name] = (float(v), se, abs(v - prm.null) / se if ok else 0.0)
    return out


def _short(row):
    t = row.get("post_peak_travel_mm", {})
    return all(v["model"] < v["lab"] for v in t.values()) if t else False


def plot_lab_points(ax, specimens, lab_by_id, lw=0.6):
    """The lab's five points of each specimen (origin, peak, 85/75/65 % of the peak after it), dotted, one
    legend entry: every picture of the DEM against the IDEAL-CT draws them so (also bench/itt_vs_lab_probes.py)."""
    for k, sid in enumerate(specimens):
        e = lab_by_id[sid]
        ax.plot([0, e["peak_mm"]] + [e["post_mm"][q] for q in (85, 75, 65)],
                [0, e["peak_kN"]] + [e["post_kN"][q] for q in (85, 75, 65)], "o:", color="k", ms=3, lw=lw,
                label="lab points" if k == 0 else None)


def plot(steps, stats, out, lab_by_id, stack=0):
    from asphalt_dem.plotting import pyplot
    plt = pyplot()

    fig, axs = plt.subplots(2, 4, figsize=(18, 8), sharex=True)
    for ax, key in zip(axs.T.ravel(), sorted(stats)):
        lane, ltoa = key
        tag = f"lane{lane}_{'LTOA' if ltoa else 'STOA'}"
        for s, color in zip(steps, ("tab:red", "tab:blue", "tab:green")):
            for k, c in enumerate(s["per_specimen"][tag]["curves"]):
                if c["displacement_mm"]:
                    ax.plot(c["displacement_mm"], c["load_kN"], color=color, lw=0.8, alpha=0.7,
                            label=f"DEM {s['model']}" if k == 0 else None)
        plot_lab_points(ax, stats[key]["specimens"], lab_by_id)
        ax.set_title(f"lane {lane} {'LTOA' if ltoa else 'STOA'}")
        ax.grid(alpha=0.3)
    for ax in axs[-1]:
        ax.set_xlabel("plate travel (mm, 152.4 mm specimen)")
    for ax in axs[:, 0]:
        ax.set_ylabel("load (kN, 62 mm thick)")
    axs[0, 0].legend(fontsize=8)
    fig.suptitle("IDEAL-CT, FHWA PTF lanes 1–4: DEM curves (lines" + (f"; each a stack of {stack} sections through the "
                 "thickness, calibrated on stacks" if stack else "") + ") and the lab's points (dots: peak, 85/75/65 %)")
    save_figure(fig, out / "curves.png")
    plt.close(fig)


def plot_slices(res, stats, out, lab_by_id):
    from asphalt_dem.plotting import pyplot
    plt = pyplot()

    for step in res["steps"]:
        fig, axs = plt.subplots(2, 4, figsize=(18, 8), sharex=True)
        for ax, key in zip(axs.T.ravel(), sorted(stats)):
            lane, ltoa = key
            tag = f"lane{lane}_{'LTOA' if ltoa else 'STOA'}"
            c = step["curves"].get(tag)
            if c:
                for k, sl in enumerate(c["slices"]):
                    ax.plot(sl["displacement_mm"], sl["load_kN"], color="tab:gray", lw=0.6, alpha=0.8,
                            label="one section (seeds 1..N)" if k == 0 else None)
                ax.plot(c["stack"]["displacement_mm"], c["stack"]["load_kN"], color="tab:blue", lw=1.8,
                        label=f"{res['n']} sections side by side (mean load)")
            plot_lab_points(ax, stats[key]["specimens"], lab_by_id)
            ax.set_title(f"lane {lane} {'LTOA' if ltoa else 'STOA'}")
            ax.grid(alpha=0.3)
        for ax in axs[-1]:
            ax.set_xlabel("plate travel (mm, 152.4 mm specimen)")
        for ax in axs[:, 0]:
            ax.set_ylabel("load (kN, 62 mm thick)")
        axs[0, 0].legend(fontsize=8)
        fig.suptitle(f"IDEAL-CT, FHWA PTF lanes 1–4: {step['model']} (factors of the one-section calibration), "
                     f"each specimen as {res['n']} sections side by side, against the lab's points")
        name = "slices_" + step["model"].replace("+", "_") + ".png"
        save_figure(fig, out / name)
        plt.close(fig)


if __name__ == "__main__":
    try:
        sys.exit(main())
    except InputError as e:
        print(f"itt_vs_lab: {e}", file=sys.stderr)
        sys.exit(2)
