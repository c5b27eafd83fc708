"""The twin profile: a post-peak effect screened and tested on jitter-averaged responses.

A bonded-disk run is chaotic in its parameters (a 0.1 % change moves a crack path: ``noise.run_jitter_sd``),
and the post-peak is its jitteriest part (16–20 % on the hidden-effect matrix's 22 mm discs). Two things then
hide a post-peak effect that the curves do carry (measured, docs/diagnose_dem.md "Post-peak effects"):

* its finite-difference column at the null (one run at ``Param.step``) is the run's jitter divided by the step;
* the calibrated base is the luckiest of the runs its fit visited (Levenberg–Marquardt keeps the lowest RSS):
  on the planted-friction set the base's run (stiffness 0.963, strength 1.66) scored RSS 85 where the run at
  the moment-matched factors (0.727, 1.421; the jitter-averaged best base is 0.712, 1.404) scored 222, so any
  other single run — a scan point, a refit's trial — pays for the base's luck (on the planted-softening set every single-run scan point of ``friction`` scored 1.9–3.3× the
  base's RSS).

The twin profile compares like with like. Every model point is the mean residual of ``len(TWIN_SIGNS)`` runs at
the base factors shifted by ±``TWIN_STEP`` (ln) in a ± pattern (the linear response cancels in the mean; the
crack paths do not: the runs' jitter of the mean falls as 1/√K), and the base factors of every point —
the base's own, and each scan value of the effect's parameter — are re-matched on the twins' mean moments
(mean ln peak ratio, mean ln pre-peak slope ratio: the calibration's start, :func:`~diagnose.dem.fitting._moments`).
The statistics are the ladder's, on the twins' mean residuals: BIC over specimens × components, the F test of
the drop, the profile's z (the root of the likelihood ratio along the effect's parameter, :func:`profile_z`)
and the signature gate (the condition-level test on the signature's kinds). An effect opts in with ``Effect.twin_scan`` (multiples of its
difference step, the scan values); it is run only where the base is above the runs' resolution
(:func:`~diagnose.dem.ladder.resolution`) — at the resolution there is nothing left to explain.
"""
from __future__ import annotations

import math
import os

import numpy as np
from scipy import stats

from .fitting import Point, _moments, broyden_update, secant_step

#: the twins' shift of the base factors (ln units, each ±): large enough to move crack paths (at ×(1 ± 1e-3)
#: most of the 22 mm discs keep theirs), small against any factor the diagnosis resolves
TWIN_STEP = 0.02
#: the twins' sign patterns on (stiffness, strength): the mean of the four is the centre to first order
TWIN_SIGNS = ((1, 1), (1, -1), (-1, 1), (-1, -1))
#: secant steps of the base factors on the twins' mean moments at every profile point (all points alike, from
#: the current fit's factors)
TWIN_MATCH = 1
#: the ladder runs the twin test only when enabled: off by default (measured, docs/diagnose_dem.md "Post-peak
#: effects": on the planted friction and softening sets it names neither — its pooled gains there come with no
#: post-peak gain, signature p = 1, and the signature gate sets them aside — and on the DEM-free test it names a
#: null set in 1 of 16 draws); ASPHALT_DEM_TWINS=1 in the environment turns it on
ENABLED = os.environ.get("ASPHALT_DEM_TWINS", "") not in ("", "0")


def twin_thetas(model, theta, step=TWIN_STEP, signs=TWIN_SIGNS):
    """The twins of ``theta``: the base factors (stiffness, strength) shifted by ± ``step``."""
    js, jt = model.names.index("stiffness"), model.names.index("strength")
    lo, hi = model.bounds()
    out = []
    for a, b in signs:
        t = np.array(theta, float).copy()
        t[js] += a * step
        t[jt] += b * step
        out.append(np.clip(t, lo, hi))
    return out


def _mean_of(prob, pts):
    """(mean residual vector, mean moments, [Point]) of a group of twin Points; None if one was refused."""
    if not pts or not all(p.ok for p in pts):
        return None
    r = np.mean([p.r for p in pts], axis=0)
    m = np.mean([_moments(prob, p)[0] for p in pts], axis=0)
    return r, m, pts


def twin_profile(prob, model, starts, B0=None, n_match=None, desc="twins"):
    """For each start θ (the effect's parameters held), the twins' mean residual with the base factors re-matched
    on the twins' mean moments by ``n_match`` secant steps (all points in one batch per step). Returns
    ([{theta, r, moments, rss}] of each point's last match, the moment Jacobian B used). The last, not the best:
    the current fit's own factors are the luckiest of its fit's runs, and their twins (2 % away) keep part of that
    luck (measured on the planted-friction set: the base's twins at its fit's factors beat its matched twins)."""
    n_match = TWIN_MATCH if n_match is None else n_match
    js, jt = model.names.index("stiffness"), model.names.index("strength")
    lo, hi = model.bounds()
    K = len(TWIN_SIGNS)
    cur = [np.array(t, float) for t in starts]
    B = [np.array(B0 if B0 is not None else [[0.0, 1.0], [1.0, 0.0]], float) for _ in starts]
    best = [None] * len(starts)
    prev = [None] * len(starts)
    for it in range(n_match + 1):
        idx = [i for i in range(len(cur)) if cur[i] is not None]
        if not idx:
            break
        thetas = [t for i in idx for t in twin_thetas(model, cur[i])]
        pts = prob.evaluate(model, thetas, desc=f"{desc}: twins {it}")
        for n, i in enumerate(idx):
            g = _mean_of(prob, pts[n * K:(n + 1) * K])
            if g is None:
                cur[i] = None
                continue
            r, m, _ = g
            rec = {"theta": cur[i].copy(), "r": r, "moments": m, "rss": float(r @ r)}
            best[i] = rec  # the last match, for every point alike: a best-of would keep the base's own luck
            if prev[i] is not None:
                B[i] = broyden_update(B[i], prev[i]["theta"], cur[i], prev[i]["moments"], m, js, jt)
            prev[i] = rec
            cur[i] = secant_step(B[i], m, cur[i], js, jt, lo, hi) if it < n_match else None
    return best, B


def profile_z(v, rss, null, sigma2):
    """The profile's z: the signed root of the likelihood-ratio statistic along the effect's parameter,
    z = √((RSS(null) − min RSS)/σ²) (ΔRSS = σ² is one unit of χ²; the profile's analogue of the Wald z, which a
    one-run finite-difference covariance would read through the runs' jitter), with v̂ the best profile point
    and SE = |v̂ − null| / z. ``v``, ``rss``: the profile points, the null's first. Returns (z, v̂, SE)."""
    v, rss = np.asarray(v, float), np.asarray(rss, float)
    if v.size < 2 or not sigma2 > 0:
        return 0.0, float("nan"), float("nan")
    i = int(np.argmin(rss))
    z = math.sqrt(max(float(rss[0] - rss[i]), 0.0) / sigma2)
    vh = float(v[i])
    return z, vh, (abs(vh - null) / z if z > 0 else float("inf"))


def twin_test(prob, fit, m2, theta_null, scan, kinds, cl_within, n_eff):
    """The twin profile of one candidate (model ``m2``, parameters at their null ``theta_null``) at the scan
    values ``scan`` ([θ] with the effect's parameters set): the base re-matched and each scan value re-matched,
    all on twins' means. Returns a dict with the statistics and the best point, or None where runs were refused.

    ``cl_within(a)`` gives the condition-level weights of a kind-level residual (the ladder's within-condition
    scatter, at least the runs' jitter); ``kinds`` the signature's components."""
    from .ladder import _kind_means, _kind_rows, ladder_bic

    k0 = fit.k
    # the base (the effect's parameters at their null: the start's own parameter set) and every scan value are
    # one batch from the same start — the current fit's base factors — matched alike (the same steps, the same
    # moment Jacobian): a base matched fewer times than its rivals, or kept at its fit's own (luckiest) factors,
    # would be compared unlike its rivals
    starts = [np.array(theta_null, float)]
    for th in scan:
        t = np.array(th, float).copy()
        t[:k0] = fit.theta[:k0]
        starts.append(t)
    allp, _ = twin_profile(prob, m2, starts, desc="twins")
    b, pts = allp[0], allp[1:]
    if b is None:
        return None
    ok = [p for p in pts if p is not None]
    if not ok:
        return None
    rows = _kind_rows(prob, fit.point.results)
    j = k0
    best = min(ok, key=lambda p: p["rss"])
    n = n_eff
    kc = len(m2.params)
    bic_b, bic_c = ladder_bic(b["rss"], k0, n), ladder_bic(best["rss"], kc, n)
    dk = kc - k0
    dof = max(n - kc, 1)
    F = max(b["rss"] - best["rss"], 0.0) / dk / max(best["rss"] / dof, 1e-300)
    # the profile along the effect's (first) parameter: the base (its null) and the scan values
    vs = [float(theta_null[j])] + [float(p["theta"][j]) for p in ok]
    rs = [b["rss"]] + [p["rss"] for p in ok]
    z, vh, se = profile_z(vs, rs, float(theta_null[j]), best["rss"] / dof)
    # the signature gate on the twins' means: the kind-level residual of the best point against the base's
    a_b = _kind_means(rows, kinds, b["r"][:, None])[:, 0]
    a_c = _kind_means(rows, kinds, best["r"][:, None])[:, 0]
    w = cl_within(a_c)
    rss_cur, rss_new = float(np.sum((a_b * w) ** 2)), float(np.sum((a_c * w) ** 2))
    S = len(prob.ds.specimens)
    dfw = S - len(prob.ds.groups())
    Fc = max(rss_cur - rss_new, 0.0) / dk
    return {"base_theta": b["theta"], "base_rss": b["rss"], "theta": best["theta"], "rss": best["rss"],
            "bic_base": bic_b, "bic": bic_c, "delta_bic": bic_c - bic_b, "F": float(F),
            "F_p": float(stats.f.sf(F, dk, dof)), "n_params": kc, "wald_z": float(z), "v_hat": vh, "se": se,
            "profile": [{"value": float(v), "rss": float(r)} for v, r in zip(vs, rs)],
            "condition_level": {"kinds": list(kinds), "F": float(Fc), "df": [int(dk), int(dfw)],
                                "p": float(stats.f.sf(Fc, dk, max(dfw, 1))), "rss_cur": rss_cur, "rss_new": rss_new},
            "runs": len(TWIN_SIGNS) * getattr(prob, "runs_per_point", len(prob.ds.specimens)) * (TWIN_MATCH + 1) * (1 + len(ok))}


def as_point(prob, model, theta, desc="twins: best"):
    """The single run at ``theta`` (the accepted fit's point: its curves and errors)."""
    return prob.evaluate(model, [theta], desc=desc)[0]


def twin_refits(prob, fit, sc, at_res, cand, log=None):
    """The ladder's hook: every candidate whose effect sets ``twin_scan`` is tested by its twin profile
    (:func:`twin_test`) where the current fit is above the runs' resolution (``at_res`` False). Returns
    [(token, Fit, cinfo)] as the ladder's refits are, with the twin test's numbers (``delta_bic``, ``F_p``,
    ``condition_level_refit``, ``wald_z``; ``twin``: the profile) for the ladder's gates; the candidate's JSON
    row (``cand[token]["twin"]``) gets the test whatever its outcome. No runs where the fit is at the runs'
    resolution or no candidate opts in."""
    from . import effects as E
    from .fitting import Fit
    from .ladder import _within, n_eff

    if not ENABLED or at_res or "stiffness" not in fit.model.names or "strength" not in fit.model.names:
        return []
    out = []
    for t, info in sc.items():
        eff = E.make(t, prob.ds)
        mults = getattr(eff, "twin_scan", None)
        if not mults or info.get("cl") is None or "model" not in info:
            continue
        m2, th0 = info["model"], info["theta"]
        lo, hi = m2.bounds()
        scan = []
        for mult in mults:
            th = np.array(th0, float).copy()
            for j in range(fit.k, len(m2.params)):
                th[j] += mult * m2.params[j].step
            th = np.clip(th, lo, hi)
            if np.array_equal(th[fit.k:], th0[fit.k:]) or any(np.array_equal(th, x) for x in scan):
                continue
            scan.append(th)
        cl = info["cl"]
        res = twin_test(prob, fit, m2, th0, scan, cl["kinds"], lambda a, cl=cl: _within(prob, cl, a), n_eff(prob))
        if res is None:
            cand[t]["twin"] = {"note": "a twin run was refused"}
            continue
        pt = as_point(prob, m2, res["theta"], desc=f"twins +{t}")
        if not pt.ok:
            cand[t]["twin"] = {"note": "the best twin point's own run was refused"}
            continue
        f2 = Fit(m2, pt, np.zeros((pt.r.size, len(m2.params))), 0, [], [], True, "twin profile",
                 fit.point_sizes, fit.jitter)
        err, _ = prob.errors(pt.results)
        tw = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in res.items() if k not in ("theta",)}
        tw["base_factors"] = fit.model.public(res["base_theta"])
        tw["factors"] = m2.public(res["theta"])
        cinfo = {"refit": True, "from": "twin profile", "error": err, "bic": res["bic"],
                 "delta_bic": res["delta_bic"], "n_params": res["n_params"], "factors": tw["factors"],
                 "F": res["F"], "F_p": res["F_p"], "condition_level_refit": res["condition_level"],
                 "wald_z_profile": res["wald_z"], "twin": tw}
        cand[t].update(twin=tw)
        if log:
            log(f"twins +{t}: {tw['factors']} dBIC {res['delta_bic']:+.1f}, F p {res['F_p']:.2g}, "
                f"profile z {res['wald_z']:.2f}, signature p {res['condition_level']['p']:.2g}")
        out.append((t, f2, cinfo))
    return out


__all__ = ["TWIN_STEP", "TWIN_SIGNS", "TWIN_MATCH", "twin_thetas", "twin_profile", "twin_test", "twin_refits",
           "as_point", "Point"]
