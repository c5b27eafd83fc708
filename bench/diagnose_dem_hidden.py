"""Benchmark: the DEM diagnosis on a matrix of hidden-effect sets (#12 "Hidden effects").

Each set is what an outside check would hand the diagnosis: ITT curves made by this engine from small synthetic
sections (dem2d.fixture lattice discs, 22 mm of 0.5 mm disks, ~380 disks; the test sets' geometry, other seeds),
with ONE effect of the library planted (or none), base factors off the START (sheng2020) by 20-40 %,
replicate specimens per condition and a few per cent of specimen-to-specimen load scatter. Each set is diagnosed
through the library as the CLI does (``diagnose_dem`` with its defaults: refit_top 3, max_steps 3, the run cache
in ``--out``), and the answer is held against the planted effect:

* ``ok``: ``missing`` is exactly the planted effect ([] on a null set);
* ``final/noise``: the final error over the replicate scatter (peak load, curve), 1.3 = the ladder's own
  "at the scatter" line.

Designs (conditions × replicates):

* ``rap``: rap_pct 0, 15, 30, 45 × 3 replicates (12 specimens) — interface, friction, softening and null sets;
* ``ageing``: ageing_h 0, 10, 20, 40 × 3 replicates, 25 % RAP in every specimen (12 specimens) — the
  condition effects ``mortar:ageing_h``, ``strength:ageing_h`` and a null set.

Magnitudes are the size a researcher cares about, not huge: an interface factor 0.5 (weak) or 2 (strong), an
ageing that stiffens the mortar × 1.8 over 0-40 h (viscosity alike, strength × 1.25), a strength trend × 1.5
over 0-40 h, friction × 2.5, softening G_f = 5 × the snap-back minimum.

    python bench/diagnose_dem_hidden.py [--only NAME[,NAME]] [--json OUT.json] [--out DIR] [--workers 2]
    python bench/diagnose_dem_hidden.py --list

``--out`` (default $TMPDIR/asphalt-dem-hidden) keeps the specimens, the curve files, the run cache and one JSON
per set: a rerun is free, a set stopped by a timeout resumes where it stopped.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

# the repository root first (bench/dem2d.py would otherwise shadow the dem2d package)
_HERE = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE]
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

L = math.log
#: ageing range of the ageing design (h); condition effects are per unit of the column about its mean
AGE = (0.0, 10.0, 20.0, 40.0)
RAP = (0.0, 15.0, 30.0, 45.0)
SPAN = AGE[-1] - AGE[0]

#: name -> (design, planted effect tokens beyond the base, planted values, base factors (stiffness, strength),
#: scatter, seed of the scatter)
SETS = {
    "null-rap": ("rap", [], {}, (0.7, 1.3), 0.02, 11),
    "null-ageing": ("ageing", [], {}, (1.3, 0.75), 0.03, 12),
    "interface:rap-weak": ("rap", ["interface:rap"], {"rap_mortar_strength": L(0.5)}, (0.65, 1.35), 0.02, 13),
    "interface:rap-strong": ("rap", ["interface:rap"], {"rap_mortar_strength": L(2.0)}, (1.3, 0.8), 0.02, 14),
    "interface:aggregate": ("rap", ["interface:aggregate"], {"agg_mortar_strength": L(0.5)}, (0.75, 1.25), 0.02, 15),
    "mortar:ageing_h": ("ageing", ["mortar:ageing_h"],
                        {"mortar_ageing_h_a": L(1.8) / SPAN, "mortar_ageing_h_b": L(1.8) / SPAN,
                         "mortar_ageing_h_c": L(1.25) / SPAN}, (0.7, 1.3), 0.02, 16),
    "strength:ageing_h": ("ageing", ["strength:ageing_h"], {"strength_ageing_h_c": L(1.5) / SPAN}, (1.25, 0.7),
                          0.02, 17),
    "friction": ("rap", ["friction"], {"friction": L(2.5)}, (0.7, 1.3), 0.02, 18),
    "softening": ("rap", ["softening"], {"softening_ratio": L(5.0)}, (0.7, 1.3), 0.02, 19),
}
#: the same effects planted larger (not in the default matrix; ``--only NAME`` or ``--strong``): whether a miss
#: above is the magnitude (the data's resolution) or the method — mortar stiffness and viscosity × 3 with the
#: strengths × 1.5 over 0-40 h, friction × 4, G_f = 15 × the snap-back minimum, a RAP interface × 3
STRONG = {
    "mortar:ageing_h-strong": ("ageing", ["mortar:ageing_h"],
                               {"mortar_ageing_h_a": L(3.0) / SPAN, "mortar_ageing_h_b": L(3.0) / SPAN,
                                "mortar_ageing_h_c": L(1.5) / SPAN}, (0.7, 1.3), 0.02, 26),
    "friction-strong": ("rap", ["friction"], {"friction": L(4.0)}, (0.7, 1.3), 0.02, 27),
    "softening-strong": ("rap", ["softening"], {"softening_ratio": L(15.0)}, (0.7, 1.3), 0.02, 28),
    "interface:rap-stronger": ("rap", ["interface:rap"], {"rap_mortar_strength": L(3.0)}, (1.3, 0.8), 0.02, 29),
}
#: effects added after the matrix was fixed (``--only NAME``; not in the default matrix, whose numbers the docs
#: keep): crack bridging, the bonds' softening tail at ψ = 0.3 (and 0.1) of the strength to the effect's default tail end
MORE = {
    "bridging": ("rap", ["bridging"], {"bridging_force_ratio": 0.3}, (0.7, 1.3), 0.02, 20),
    "bridging-weak": ("rap", ["bridging"], {"bridging_force_ratio": 0.1}, (0.7, 1.3), 0.02, 21),
}
ALL_SETS = {**SETS, **STRONG, **MORE}


def null_sets(n):
    """``--nulls N``: N more null sets of each design (nothing planted), each on its own specimens (seeds offset by
    1000 × K), base factors drawn in 0.7-1.4 and scatter in 2-3 % from seed K: the false-name rate of the
    ladder's gates, where the matrix has one null set per design."""
    import numpy as np

    out = {}
    for k in range(1, n + 1):
        rng = np.random.default_rng(4000 + k)
        for design in ("rap", "ageing"):
            fs, ft = (float(x) for x in np.round(rng.uniform(0.7, 1.4, 2), 2))
            out[f"null-{design}-s{k}"] = (design, [], {}, (fs, ft), float(np.round(rng.uniform(0.02, 0.03), 3)),
                                          4000 + 10 * k + (design == "ageing"), 1000 * k)
    return out


def expected(name):
    return list(ALL_SETS[name][1])


def items_for(design, offset=0):
    """[(specimen id, Specimen, conditions)]: 4 conditions × 3 replicates, seeds distinct from the tests' (and
    ``offset`` added: other sections of the same design)."""
    from dem2d.fixture import make_disc_specimen

    out = []
    if design == "rap":
        for rap in RAP:
            for k in range(3):
                out.append((f"r{rap:g}-{k}", make_disc_specimen(22.0, 0.5, rap_pct=rap, seed=700 + offset + int(rap) + k,
                                                               grain_mm=(1.5, 3.5), thickness_mm=50),
                            {"rap_pct": rap}))
    elif design == "ageing":
        for i, age in enumerate(AGE):
            for k in range(3):
                out.append((f"a{age:g}-{k}", make_disc_specimen(22.0, 0.5, rap_pct=25.0, seed=800 + offset + 10 * i + k,
                                                               grain_mm=(1.5, 3.5), thickness_mm=50),
                            {"ageing_h": age}))
    else:
        raise ValueError(design)
    return out


def make_set(name, out_dir, runner, start):
    """Write the set's specimens and curves under out_dir/NAME; returns (curves path, specimens dir, truth)."""
    from diagnose.dem import make_itt_set
    from imaging.specimen_io import save_specimen

    design, toks, vals, (fs, ft), scatter, seed, *off = ALL_SETS[name]
    d = Path(out_dir) / name.replace(":", "_")
    spec_dir = d / "specimens"
    spec_dir.mkdir(parents=True, exist_ok=True)
    items = items_for(design, *off)
    for sid, sp, _ in items:
        p = spec_dir / f"{sid}.npz"
        if not p.exists():
            save_specimen(p, sp)
    values = {"stiffness": L(fs), "strength": L(ft), **vals}
    curves = d / "curves.csv"
    _, truth = make_itt_set(items, start, runner, tokens=["stiffness", "strength", *toks], values=values,
                            scatter=scatter, seed=seed, path=curves)
    return curves, spec_dir, truth


def sparse_curves(src, dst, fractions=(0.85, 0.75, 0.65)):
    """``--sparse``: each specimen's curve thinned to what the lab's IDEAL-CT file holds (five points: the origin, the
    peak, the first crossings of 85/75/65 % of the peak after it, linearly interpolated)."""
    import csv

    import numpy as np

    with open(src, newline="") as fh:
        rows = list(csv.DictReader(fh))
    by = {}
    for r in rows:
        by.setdefault(r["specimen"], []).append(r)
    out = []
    for rs in by.values():
        d = np.array([float(r["displacement_mm"]) for r in rs])
        f = np.array([float(r["load_kN"]) for r in rs])
        i = int(np.argmax(f))
        pts = [(0.0, 0.0), (d[i], f[i])]
        for q in fractions:
            lv = q * f[i]
            k = next((k for k in range(i, len(f) - 1) if f[k] >= lv > f[k + 1]), None)
            if k is not None:
                t = (f[k] - lv) / (f[k] - f[k + 1])
                pts.append((d[k] + t * (d[k + 1] - d[k]), lv))
        for x, y in pts:
            out.append({**rs[0], "displacement_mm": f"{x:.6g}", "load_kN": f"{y:.6g}"})
    with open(dst, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(out)
    return dst


def run_set(name, out_dir, runner, start, log=None, sparse=False, report=False):
    from diagnose.dem import diagnose_dem

    from asphalt_dem.fileio import write_json

    s0 = dict(runner.stats)
    t0 = time.perf_counter()
    curves, spec_dir, truth = make_set(name, out_dir, runner, start)
    if sparse:
        curves = sparse_curves(curves, Path(curves).with_name("curves_sparse.csv"))
    t1 = time.perf_counter()
    from diagnose.dem import effects as E

    # the MORE sets are diagnosed as a user who suspects an opt-in effect would (--include: every opt-in effect
    # offered beside the default library); the matrix, the strong sets and the nulls with the default library
    opt = tuple(sorted(k for k, c in E.known().items() if c.opt_in)) if name in MORE else ()
    d = diagnose_dem(curves, spec_dir, params=start, runner=runner, log=log, include=opt)
    wall = time.perf_counter() - t1
    j = d.to_json()
    write_json(Path(out_dir) / name.replace(":", "_") / ("diagnosis_sparse.json" if sparse else "diagnosis.json"), j)
    if report:  # the diagnose CLI's --report: overlays, residuals, ladder, verdict
        from diagnose.dem.report import write_report

        write_report(d, Path(out_dir) / name.replace(":", "_") / ("report_sparse" if sparse else "report"))
    exp = expected(name)
    nz = j["noise"]
    fe = j["final_error"]
    row = {"set": name, "design": ALL_SETS[name][0], "planted": exp, "planted_values": truth["values"],
           "scatter": truth["scatter"], "missing": j["missing"], "dropped": j.get("dropped", []),
           "ok": j["missing"] == exp,
           "final_error": fe, "start_error": j["steps"][0]["error"],
           "noise": {k: nz.get(k) for k in ("peak_load_pct", "curve_pct")},
           "final_over_noise": {"peak_load": fe["peak_load_pct"] / nz["peak_load_pct"] if nz.get("peak_load_pct") else None,
                                "curve": fe["curve_pct"] / nz["curve_pct"] if nz.get("curve_pct") else None},
           "final_factors": j["final_factors"], "verdict": j["verdict"],
           "runs": runner.stats["runs"] - s0["runs"], "cache_hits": runner.stats["cache_hits"] - s0["cache_hits"],
           "make_s": t1 - t0, "wall_s": wall,
           "steps": [{"model": s["model"], "accepted": s["accepted"], "rejected": s["rejected"],
                      "tie": s.get("tie"), "discrimination": s.get("discrimination"),
                      "candidates": [{k: c.get(k) for k in ("effect", "score_p", "pooled_score_p", "predicted_delta_bic",
                                                            "refit", "delta_bic", "F_p", "wald_z", "rejected")}
                                     for c in s["candidates"]]} for s in j["steps"]]}
    return row


def fmt_row(r):
    fo = r["final_over_noise"]
    f = lambda x: "-" if x is None else f"{x:.2f}"  # noqa: E731
    drop = f" (dropped {', '.join(r['dropped'])})" if r.get("dropped") else ""
    return (f"| {r['set']} | {', '.join(r['planted']) or '(none)'} | {', '.join(r['missing']) or '[]'}{drop} | "
            f"{'yes' if r['ok'] else 'NO'} | {r['final_error']['peak_load_pct']:.2f} / {r['noise']['peak_load_pct']:.2f} "
            f"({f(fo['peak_load'])}) | {r['final_error']['curve_pct']:.2f} / {r['noise']['curve_pct']:.2f} "
            f"({f(fo['curve'])}) | {r['runs']} (+{r['cache_hits']} cached) | {r['wall_s']:.0f} |")


HEADER = ("| set | planted | named (`missing`) | ok | final / noise peak load % (×) | final / noise curve % (×) "
          "| runs | wall s |\n|---|---|---|---|---|---|---|---|")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma-separated set names (default: all); --list shows them")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--strong", action="store_true", help="the larger plantings (STRONG) instead of the matrix")
    ap.add_argument("--nulls", type=int, default=0, metavar="N",
                    help="N more null sets per design on other sections (the false-name rate); with --only-nulls alone")
    ap.add_argument("--only-nulls", action="store_true", help="run only the --nulls sets")
    ap.add_argument("--sparse", action="store_true",
                    help="diagnose each set's curves thinned to the lab's five points per specimen (origin, peak, 85/75/65 %%)")
    ap.add_argument("--report", action="store_true", help="also write each set's report (pictures, verdict) to OUT/SET/report")
    ap.add_argument("--json", help="write the rows here")
    ap.add_argument("--out", default=os.path.join(tempfile.gettempdir(), "asphalt-dem-hidden"),
                    help="specimens, curves, run cache and per-set JSON (kept: reruns are free)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    extra = null_sets(a.nulls)
    ALL_SETS.update(extra)
    if a.only_nulls and not extra:
        print("--only-nulls needs --nulls N (N >= 1)", file=sys.stderr)
        return 2
    if a.list:
        for k, v in ALL_SETS.items():
            print(f"{k:<24} design {v[0]:<7} planted {v[1] or '(none)'} {v[2]} base {v[3]} scatter {v[4]}")
        return 0
    names = list(STRONG if a.strong else SETS) if not a.only else [x.strip() for x in a.only.split(",") if x.strip()]
    nulls = list(extra)
    names = nulls if a.only_nulls else names + [k for k in nulls if k not in names]
    for n in names:
        if n not in ALL_SETS:
            print(f"unknown set {n!r}; known: {', '.join(ALL_SETS)}", file=sys.stderr)
            return 2
    from dem2d.params import load_params
    from diagnose.dem import Runner

    start = load_params()
    load0 = os.getloadavg()
    log = None if a.quiet else (lambda s: print(f"  {s}", file=sys.stderr))
    rows = []
    with Runner(cache=os.path.join(a.out, "cache"), n_workers=a.workers, progress=False) as runner:
        for n in names:
            print(f"== {n}", file=sys.stderr, flush=True)
            rows.append(run_set(n, a.out, runner, start, log=log, sparse=a.sparse, report=a.report))
            print(fmt_row(rows[-1]), flush=True)
            if a.json:
                from asphalt_dem.fileio import write_json

                write_json(a.json, {"rows": rows, "partial": True})
    load1 = os.getloadavg()
    print(f"\n{HEADER}")
    for r in rows:
        print(fmt_row(r))
    print(f"\n{sum(r['ok'] for r in rows)}/{len(rows)} sets named exactly; load average (1/5/15 min) "
          + "/".join(f"{x:.1f}" for x in load0) + " -> " + "/".join(f"{x:.1f}" for x in load1)
          + f" on {os.cpu_count()} cores (a shared machine)")
    if a.json:
        from asphalt_dem.fileio import write_json

        write_json(a.json, {"rows": rows, "load_average": [load0, load1], "workers": a.workers,
                            "start": start.get("name")})
    return 0 if all(r["ok"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
