"""Oracle of a hidden-effect set: how large is the planted effect's signal against the runs' jitter?

The planted truth and the base (stiffness + strength, no effect) both as jitter-averaged responses: K runs at
θ + 1e-3·s_k (s_k sign patterns of 1-3 on the two base factors), the base's two factors matched to the truth's
averaged mean ln peak and mean ln early pre-peak load (secant steps, at most 5). Per specimen and residual
component (diagnose.dem.protocol ITT.residual_parts, the mean over the component's points): signal = base −
truth, the one-run jitter = the SD over the K runs; per component the signal's mean, SD and RMS over the
specimens and z = mean / (jitter·sqrt(1 + 1/K)/sqrt(S)) (12 specimens against one data draw's jitter).

    python bench/diagnose_dem_postpeak_oracle.py SET OUT_DIR [K]

OUT_DIR: the ``--out`` of bench/diagnose_dem_hidden.py after it ran SET (its curves, specimens and run cache are
read; the runs go into the same cache). Writes /tmp/postpeak/oracle2_SET.json (or $ORACLE_JSON).
"""
import importlib.util
import json
import math
import os
import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE]
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import numpy as np  # noqa: E402

C = ("pre_peak", "peak_load", "displacement_at_peak", "post_peak")
SIGNS = [(1, 1), (1, -1), (-1, 1), (-1, -1), (2, 1), (1, 2), (-2, -1), (-1, -2), (2, -2), (-2, 2), (3, 1), (1, 3)]


def main():
    spec = importlib.util.spec_from_file_location("hb", str(Path(__file__).resolve().parent / "diagnose_dem_hidden.py")); hb = importlib.util.module_from_spec(spec); spec.loader.exec_module(hb)
    from dem2d.params import load_params
    from diagnose.dem import Runner
    from diagnose.dem.fitting import Problem
    from diagnose.dem.protocol import read_itt_curves, sim_at
    name = sys.argv[1]; out = sys.argv[2]; K = int(sys.argv[3])
    start = load_params()
    d = f"{out}/{name.replace(':','_')}"
    ds = read_itt_curves(f"{d}/curves.csv", f"{d}/specimens")
    design, toks, vals, (fs, ft), sc, seed = hb.SETS[name]
    S = len(ds.specimens)
    with Runner(cache=f"{out}/cache", n_workers=2, progress=False) as r:
        prob = Problem(ds, start, r)
        mt = prob.model(["stiffness", "strength", *toks])
        mb = prob.model(["stiffness", "strength"])
        tht = np.array([{"stiffness": math.log(fs), "strength": math.log(ft), **vals}.get(n, p.null) for n, p in zip(mt.names, mt.params)])

        def draws(th, k):
            ths = []
            for a, b in SIGNS[:k]:
                t = np.array(th, float).copy(); t[0] += 1e-3 * a; t[1] += 1e-3 * b; ths.append(t)
            return ths

        def parts(pts):
            A = np.full((len(pts), S, 4), np.nan); PK = np.zeros((len(pts), S)); PRE = np.zeros((len(pts), S))
            for k, p in enumerate(pts):
                for s, (ms, res) in enumerate(zip(ds.specimens, p.results)):
                    pp = prob.test.residual_parts(ms, res)
                    for c, q in enumerate(C):
                        if len(pp[q]): A[k, s, c] = float(np.mean(pp[q]))
                    PK[k, s] = res["peak_load_kN"]
                    dd = ms.displacement_mm; m = (dd > 0) & (dd <= 0.5 * ms.displacement_at_peak_mm)
                    PRE[k, s] = float(np.sum(sim_at(res, dd[m])))
            return A, PK, PRE

        At, PKt, PREt = parts(prob.evaluate(mt, draws(tht, K)))
        pk_t, pre_t = PKt.mean(0), PREt.mean(0)
        # matched base: secant on (ln stiffness, ln strength) against (mean ln pre ratio, mean ln peak ratio)
        th = np.array([math.log(fs), math.log(ft)])
        B = np.array([[1.0, 0.0], [0.0, 1.0]])  # d(pre, peak)/d(stiff, strength)
        hist = []
        Kb = max(4, K // 2)
        prev = None
        for it in range(5):
            A, PK, PRE = parts(prob.evaluate(mb, draws(th, Kb)))
            m = np.array([np.mean(np.log(PRE.mean(0) / pre_t)), np.mean(np.log(PK.mean(0) / pk_t))])
            hist.append((np.exp(th).round(4).tolist(), m.round(4).tolist()))
            print("match", it, np.exp(th), m, flush=True)
            if np.max(np.abs(m)) < 0.01:
                break
            if prev is not None:
                dth, dm = th - prev[0], m - prev[1]
                if dth @ dth > 0:
                    B = B + np.outer(dm - B @ dth, dth) / (dth @ dth)
            prev = (th.copy(), m.copy())
            step = np.linalg.solve(B, -m)
            step = np.clip(step, -0.3, 0.3)
            th = th + step
        Ab, PKb, PREb = parts(prob.evaluate(mb, draws(th, K)))
        sig = np.nanmean(Ab, 0) - np.nanmean(At, 0)
        jt, jb = np.nanstd(At, 0, ddof=1), np.nanstd(Ab, 0, ddof=1)
        conds = [ms.conditions.get("rap_pct", ms.conditions.get("ageing_h")) for ms in ds.specimens]
        rep = prob.noise.scales
        print(f"\nset {name}: truth {mt.public(tht)}; matched base {dict(zip(mb.names, np.exp(th).round(4)))}; K={K}")
        print("replicate SD per point (%):", {q: round(rep[q], 1) for q in C})
        print("spec      cond | " + " | ".join(f"{q[:10]:>10} sig  jit_t jit_b" for q in C))
        for s, ms in enumerate(ds.specimens):
            print(f"{ms.specimen:>9} {conds[s]:>4} | " + " | ".join(f"{sig[s,c]:+7.1f} {jt[s,c]:5.1f} {jb[s,c]:5.1f}" for c in range(4)))
        res = {"set": name, "truth": mt.public(tht), "base": dict(zip(mb.names, np.exp(th).tolist())), "K": K, "comp": {}}
        for c, q in enumerate(C):
            js = float(np.sqrt(np.nanmean(np.r_[jt[:, c], jb[:, c]] ** 2)))
            m = float(np.nanmean(sig[:, c])); sd = float(np.nanstd(sig[:, c], ddof=1)); rms = float(np.sqrt(np.nanmean(sig[:, c] ** 2)))
            # detectability of the jitter-averaged column against one data draw's jitter (a model averaged over
            # K twins adds jit/√K): z = ‖sig‖ / σ, σ = jit·sqrt(1 + 1/K)
            z_col = math.sqrt(np.nansum(sig[:, c] ** 2)) / (js * math.sqrt(1 + 1 / K))
            z_mean = m / (js * math.sqrt(1 + 1 / K) / math.sqrt(S))
            res["comp"][q] = {"mean_signal": m, "sd_signal": sd, "rms_signal": rms, "jitter": js, "z_column": z_col, "z_mean": z_mean}
            print(f"  {q:22s} signal mean {m:+6.1f} %, SD {sd:5.1f}, RMS {rms:5.1f}; one-run jitter (specimen mean) {js:5.1f}; replicate SD {rep[q]:5.1f}; "
                  f"SNR/specimen (RMS/jit) {rms/js:4.2f}; z over 12 (column) {z_col:4.1f}, (mean) {z_mean:+5.1f}")
        print("\nper condition (mean over replicates): post, peak, dpk, pre")
        for cv in sorted(set(conds)):
            idx = [i for i, x in enumerate(conds) if x == cv]
            print(f"  {cv:>5}: post {np.mean(sig[idx,3]):+6.1f}  peak {np.mean(sig[idx,1]):+6.1f}  dpk {np.mean(sig[idx,2]):+6.1f}  pre {np.mean(sig[idx,0]):+6.1f}")
        res["match"] = hist
        res["sig"] = sig.tolist(); res["jt"] = jt.tolist(); res["jb"] = jb.tolist(); res["conds"] = conds
        out_json = os.environ.get("ORACLE_JSON") or f"/tmp/postpeak/oracle2_{name}.json"
        os.makedirs(os.path.dirname(out_json), exist_ok=True)
        json.dump(res, open(out_json, "w"), indent=1)
        print(r.stats)


if __name__ == "__main__":
    main()
