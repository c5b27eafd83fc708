"""One-change probes of samples/itt_vs_lab.py's calibrated model: why the post-peak does not carry across lanes
(docs/itt_vs_lab.md, "Why the post-peak does not carry across lanes").

    python bench/itt_vs_lab_probes.py --from OUT.json --cache DIR --json PROBES.json CASE [CASE ...]

``--from``: the sample's JSON (its ``ladder`` gives the calibrated factors of ``stiffness+strength`` and
``stiffness+strength+softening``). CASE = ``LANE:LTOA:SEED`` plus any of ``:model=base`` (the brittle base
instead of the softened model), ``:rate=F`` (plate rate × F), ``:gf=F`` (every softening class's G_f × F),
``:shape=exponential`` (the softening law), ``:stiff=F`` (binder → mortar factor × F), ``:binder=LANE,PAV``
(another binder sweep), ``:bridge=PSI,W_MM`` (the ``bridging`` effect on top of the model: its knee's force ratio ψ
and the tail's end in mm of contact opening, dem2d/contacts/softening.py). Each case is one DEM run (a condition's replicates share their run settings), cached
by content under ``DIR`` (sections under DIR/../sections); printed and written: peak, displacement at peak,
the row's errors, the post-peak travel, the dissipation by kind. Data from ../shared (GPL-3.0, read only).
Example (the doc's seeds table): ``... 1:0:2 1:0:3 1:0:4 1:0:2:model=base``.
"""
import argparse
import copy
import importlib.util
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
_spec = importlib.util.spec_from_file_location("itt_vs_lab", ROOT / "samples" / "itt_vs_lab.py")
S = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(S)


def parse(case):
    parts = case.split(":")
    if len(parts) < 3:
        raise SystemExit(f"itt_vs_lab_probes: case {case!r} — fix: LANE:LTOA:SEED[:key=value...]")
    d = {"lane": int(parts[0]), "ltoa": int(parts[1]), "seed": int(parts[2])}
    for p in parts[3:]:
        k, v = p.split("=", 1)
        d[k] = v
    return d


def factors(sample_json):
    lad = {s["model"]: s["factors"] for s in json.loads(Path(sample_json).read_text())["ladder"]}
    base = lad["stiffness+strength"]
    soft = next(v for k, v in lad.items() if "softening" in k)
    return base, soft


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from", dest="src", required=True)
    ap.add_argument("--cache", required=True)
    ap.add_argument("--json", required=True)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--plot", help="PNG: each case's curve, one panel per lane, ageing and section, over the lab's points")
    ap.add_argument("cases", nargs="+")
    a = ap.parse_args(argv)
    from diagnose.dem import Runner
    from diagnose.dem.fitting import Problem
    from dem2d.contacts.softening import SHAPES, critical_opening
    from dem2d.idealct import condition_stats
    from imaging.sections import read_gradation, synth_specimens
    from asphalt_dem.specimen_io import load_specimen

    base_f, soft_f = factors(a.src)
    cache = Path(a.cache)
    out = cache.parent
    out.mkdir(parents=True, exist_ok=True)
    data = S.DATA
    bnd = S.binders(data, out)
    pts, norm, summ, curves_csv = S.measured(data, out)
    stats = condition_stats(pts, summ)
    lab_by_id = {e["specimen"]: e for e in norm}
    runner = Runner(cache=cache, n_workers=a.workers, progress=False)
    todo = []
    for c in map(parse, a.cases):
        lane = c["lane"]
        g, src = read_gradation(data / "gradation.csv", f"lane{lane}_pct_passing")
        p = synth_specimens(g, [c["seed"]], out / "sections" / f"lane{lane}", prefix=f"lane{lane}", source=src)[0]
        key = (lane, c["ltoa"])
        ds = S.dataset_for(curves_csv, {lane: [load_specimen(p)]}, stats[key]["specimens"])
        bkey = tuple(map(int, c["binder"].split(","))) if "binder" in c else (lane, S.PAV_FOR[c["ltoa"]])
        st = S.start_params(bnd[bkey], factor=S.MORTAR_FACTOR0 * float(c.get("stiff", 1.0)))
        pk = Problem(ds, st, runner, test=S.pooled_itt(ds, S.ITT_OPTIONS))
        f = dict(base_f if c.get("model") == "base" else soft_f)
        toks = ["stiffness", "strength"] if c.get("model") == "base" else ["stiffness", "strength", "softening"]
        if "bridge" in c:
            from diagnose.dem.effects import bridging as B

            psi, w_mm = map(float, c["bridge"].split(","))
            B.TAIL_OPENING_M = w_mm * 1e-3  # this case's tail (the jobs are resolved just below)
            toks.append("bridging")
            f["bridging_force_ratio"] = psi
        model = pk.model(toks)
        jobs = []
        for j in pk.jobs(model, [math.log(f[p.name]) if p.log_factor else f[p.name] for p in model.params]):
            prm, stg = j.params, j.settings
            if "gf" in c or "shape" in c:
                prm = copy.deepcopy(prm)
                for cl in prm["classes"].values():
                    if "fracture_energy_J_m2" in cl:
                        cl["fracture_energy_J_m2"] = float(cl["fracture_energy_J_m2"]) * float(c.get("gf", 1.0))
                        if "shape" in c:
                            cl["softening"] = c["shape"]
            if "rate" in c:
                stg = dict(stg, rate_dem_mm_min=stg["rate_dem_mm_min"] * float(c["rate"]))
            jobs.append(replace(j, params=prm, settings=stg))
        todo.append((c, ds, jobs))
    t0 = time.time()
    try:
        res = iter(S.run_lab_jobs(runner, [j for _, _, js in todo for j in js], "probe"))
    finally:
        runner.close()
    report = []
    for c, ds, js in todo:
        rr = [next(res) for _ in js]
        row, _ = S.row_errors(ds, rr, lab_by_id, summ)
        r0 = rr[0]
        report.append({"case": c, "row": row, "dissipated_by_kind_J_m2": r0.get("dissipated_by_kind_J_m2"),
                       "curve": {"d": r0.get("displacement_mm"), "f": r0.get("load_kN")},
                       "gf": S.fracture_energies(js[0].params),
                       # each softening class's first-branch opening δc = 2 G_f / strength (mm), and its tail's
                       # end where it bridges (mm of contact opening)
                       "dc_mm": {k: 1e3 * critical_opening(float(v["fracture_energy_J_m2"]),
                                                           float(v["tensile_strength_Pa"]), 1.0, SHAPES["bilinear"])
                                 for k, v in js[0].params["classes"].items() if "fracture_energy_J_m2" in v},
                       "tail_mm": {k: 1e3 * float(v["bridging_opening_m"])
                                   for k, v in js[0].params["classes"].items() if "bridging_opening_m" in v}})
        if row.get("peak_load_error_pct") is None:
            print(c, "refused:", row.get("refused"), flush=True)
            continue
        pp = row["post_peak_travel_mm"]
        print(c, "peak %.2f kN at %.2f mm" % (row["model_peak_load_kN"], row["model_displacement_at_peak_mm"]),
              "| error peak %.1f d_peak %.1f post-peak %.1f %%" % (
                  row["peak_load_error_pct"], row["displacement_at_peak_error_pct"],
                  row["post_peak_displacement_error_pct"]),
              "| travel", [round(v["model"], 2) for v in pp.values()], "lab", [round(v["lab"], 2) for v in pp.values()],
              "| dissipated", {k: round(v) for k, v in (r0.get("dissipated_by_kind_J_m2") or {}).items()}, flush=True)
    Path(a.json).write_text(json.dumps(report))
    if a.plot:
        plot(report, norm, stats, a.plot)
    print("wall %.0f s" % (time.time() - t0))
    return 0


def plot(report, norm, stats, path):
    from asphalt_dem.fileio import save_figure
    from asphalt_dem.plotting import pyplot

    plt = pyplot()
    lab = {e["specimen"]: e for e in norm}
    panels = sorted({(r["case"]["lane"], r["case"]["ltoa"], r["case"]["seed"]) for r in report})
    nc = min(4, len(panels))
    nr = (len(panels) + nc - 1) // nc
    fig, axs = plt.subplots(nr, nc, figsize=(4.5 * nc, 3.6 * nr), squeeze=False)
    for ax, key in zip(axs.ravel(), panels):
        for r in report:
            c = r["case"]
            if (c["lane"], c["ltoa"], c["seed"]) != key or not r["curve"]["d"]:
                continue
            what = ", ".join(f"{k} {v}" for k, v in c.items() if k not in ("lane", "ltoa", "seed")) or "the model"
            ax.plot(r["curve"]["d"], r["curve"]["f"], lw=0.9, label=what)
        S.plot_lab_points(ax, stats[key[:2]]["specimens"], lab, lw=0.5)
        ax.set_title(f"lane {key[0]} {'LTOA' if key[1] else 'STOA'}, section {key[2]}", fontsize=9)
        ax.set_xlabel("plate travel (mm, 152.4 mm specimen)")
        ax.set_ylabel("load (kN, 62 mm thick)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    for ax in axs.ravel()[len(panels):]:
        ax.set_visible(False)
    fig.suptitle("IDEAL-CT probes (bench/itt_vs_lab_probes.py): DEM curves, one change each, and the lab's points")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
