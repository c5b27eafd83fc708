"""Detectability of a planted DEM effect (an oracle: the truth is known): how large is the planted effect's
signature per condition against the runs' jitter and the replicate scatter?

A bonded-disk run is chaotic in its parameters (a 0.1 % change moves a crack path and the peak by several %),
so each model is run at K tiny perturbations of its parameters (ln factors ± ``--eps``, 1e-3 by default: the
response does not move, the crack paths do) and its residual against the measured curves is averaged over
those K draws. Compared per residual kind (peak load, pre-peak load, displacement at peak, post-peak) and per
condition:

* the **planted** model (the truth the curves were made with) and the **base** (stiffness + strength at the
  factors given, e.g. the diagnosis' calibrated base);
* ``signal``: per condition, the base's mean residual minus the planted model's, less its mean over the
  specimens (the base's own factors absorb a common shift: what is left is the pattern across the conditions
  that an effect has to explain);
* ``jitter_sd``: one run's jitter per kind (the SD of the K draws about their mean, √(K/(K−1)));
* ``replicate_sd``: the within-condition SD of the measured-curve residual under the planted model (what the
  specimen-to-specimen scatter leaves);
* ``snr``: √(Σ_g n_g signal_g²) / √(jitter_sd² + replicate_sd²): the pattern's size in units of what one run
  per specimen resolves (about the condition-level test's √F for an effect that had exactly this pattern).

    python bench/diagnose_dem_oracle.py --set interface:rap-strong --base 1.31,0.832 [--out DIR] [--k 4]
    python bench/diagnose_dem_oracle.py --full [--disks 3000] --base 0.70,1.24 [--cache DIR]

``--set``: a set of bench/diagnose_dem_hidden.py (made under ``--out`` as that bench makes it, same cache);
``--full``: the set of bench/diagnose_dem.py (five RAP contents, interface:rap × 0.4 planted).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE]
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(1, _HERE)  # the two benches' set definitions (imported by module name below)

import numpy as np  # noqa: E402

KINDS = ("pre_peak", "peak_load", "displacement_at_peak", "post_peak")


def perturbations(theta, k, eps):
    """K tiny perturbations of θ: alternating signs on the base factors (the first two entries)."""
    out = []
    signs = [(1, 1), (-1, -1), (1, -1), (-1, 1), (2, 1), (1, 2), (-2, -1), (-1, -2)]
    for i in range(k):
        t = np.array(theta, float).copy()
        a, b = signs[i % len(signs)]
        t[0] += a * eps
        t[1] += b * eps
        out.append(t)
    return out


def kind_means(prob, pt):
    """(S × kinds) matrix of each specimen's mean residual per kind (percent; NaN where a kind is absent)."""
    M = np.full((len(prob.ds.specimens), len(KINDS)), np.nan)
    for s, (ms, r) in enumerate(zip(prob.ds.specimens, pt.results)):
        parts = prob.test.residual_parts(ms, r)
        for q, name in enumerate(KINDS):
            if parts[name].size:
                M[s, q] = float(np.mean(parts[name]))
    return M


def oracle(prob, planted, base, k, eps):
    from diagnose.dem.fitting import Model

    tok_p, th_p = planted
    mp = Model(tok_p, prob.ds)
    mb = Model(["stiffness", "strength"], prob.ds)
    th_b = np.array(base, float)
    pts = prob.evaluate(mp, perturbations(th_p, k, eps), desc="oracle: planted")
    ptb = prob.evaluate(mb, perturbations(th_b, k, eps), desc="oracle: base")
    P = np.array([kind_means(prob, p) for p in pts])  # K × S × kinds
    B = np.array([kind_means(prob, p) for p in ptb])
    groups = list(prob.ds.groups().values())
    gid = np.empty(len(prob.ds.specimens), int)
    for g, idx in enumerate(groups):
        gid[idx] = g
    out = {"k": k, "eps": eps, "kinds": {}}
    Pm, Bm = P.mean(axis=0), B.mean(axis=0)
    for q, name in enumerate(KINDS):
        if not np.all(np.isfinite(Pm[:, q])):
            continue
        jit = float(np.sqrt(np.mean(np.concatenate([(P[:, :, q] - Pm[:, q]).ravel(), (B[:, :, q] - Bm[:, q]).ravel()]) ** 2)
                            * k / (k - 1)))
        d = Bm[:, q] - Pm[:, q]
        dg = np.array([d[idx].mean() for idx in groups])
        ng = np.array([len(idx) for idx in groups])
        dg_c = dg - np.sum(ng * dg) / ng.sum()
        # within-condition SD of the planted model's residual (the specimen scatter the data carry)
        dev = Pm[:, q] - np.array([Pm[idx, q].mean() for idx in groups])[gid]
        rep = float(math.sqrt(float(dev @ dev) / max(len(gid) - len(groups), 1)))
        out["kinds"][name] = {
            "planted_mean_by_condition": [round(float(Pm[idx, q].mean()), 2) for idx in groups],
            "base_mean_by_condition": [round(float(Bm[idx, q].mean()), 2) for idx in groups],
            "signal_by_condition": [round(float(x), 2) for x in dg_c],
            "jitter_sd": round(jit, 2), "replicate_sd": round(rep, 2),
            "snr": round(float(math.sqrt(np.sum(ng * dg_c ** 2)) / math.hypot(jit, rep)), 2),
            "planted_rms": round(float(np.sqrt(np.mean(Pm[:, q] ** 2))), 2),
            "base_rms": round(float(np.sqrt(np.mean(Bm[:, q] ** 2))), 2)}
    out["conditions"] = [dict(prob.ds.specimens[idx[0]].conditions) for idx in groups]
    out["replicates"] = [len(idx) for idx in groups]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", help="a set of bench/diagnose_dem_hidden.py")
    ap.add_argument("--full", action="store_true", help="the set of bench/diagnose_dem.py")
    ap.add_argument("--disks", type=int, default=3000)
    ap.add_argument("--base", required=True, help="stiffness,strength factors of the base (e.g. the diagnosis')")
    ap.add_argument("--out", default=os.path.join(tempfile.gettempdir(), "asphalt-dem-hidden"))
    ap.add_argument("--cache", default=None, help="run cache (default: OUT/cache)")
    ap.add_argument("--k", type=int, default=4)
    ap.add_argument("--eps", type=float, default=1e-3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json")
    a = ap.parse_args()
    from dem2d.params import load_params
    from diagnose.dem import Runner, make_itt_set, read_itt_curves
    from diagnose.dem.fitting import Problem
    from diagnose.dem.protocol import get_test

    start = load_params()
    fs, ft = (float(x) for x in a.base.split(","))
    base = [math.log(fs), math.log(ft)]
    cache = a.cache or os.path.join(a.out, "cache")
    with Runner(cache=cache, n_workers=a.workers, progress=False) as runner:
        if a.full:
            import diagnose_dem as B

            D, items = B._specimens(a.disks, rap_set="five")
            d = Path(a.out) / f"full-{a.disks}"
            d.mkdir(parents=True, exist_ok=True)
            curves = d / "curves.csv"
            make_itt_set(items, start, runner, tokens=["stiffness", "strength", "interface:rap"], values=B.PLANT,
                         scatter=0.02, seed=7, path=curves)
            ds = read_itt_curves(curves, specimens={k: s for k, s, _ in items})
            toks = ["stiffness", "strength", "interface:rap"]
            vals = B.PLANT
            name = f"full-{a.disks}"
        else:
            import diagnose_dem_hidden as H

            curves, spec_dir, truth = H.make_set(a.set, a.out, runner, start)
            ds = read_itt_curves(curves, spec_dir)
            toks = ["stiffness", "strength", *H.SETS[a.set][1]]
            design, _, vv, (s0, t0), _, _ = H.SETS[a.set]
            vals = {"stiffness": math.log(s0), "strength": math.log(t0), **vv}
            name = a.set
        prob = Problem(ds, start, runner, test=get_test(ds.test))
        from diagnose.dem.fitting import Model

        mp = Model(toks, ds)
        th_p = [vals.get(n, p.null) for n, p in zip(mp.names, mp.params)]
        res = oracle(prob, (toks, th_p), base, a.k, a.eps)
        res.update(set=name, planted={n: math.exp(v) if p.log_factor else v for n, p, v in zip(mp.names, mp.params, th_p)},
                   base={"stiffness": fs, "strength": ft}, runs=dict(runner.stats))
    print(json.dumps(res, indent=1))
    if a.json:
        from asphalt_dem.fileio import write_json

        write_json(a.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
