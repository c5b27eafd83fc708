"""Ranking missing effects: score test at the effect's null, refit of the strongest few, acceptance.

One step of the ladder, from the current fit:

1. **Score (Lagrange-multiplier) test** of every applicable candidate. The residual vector is
   r = [100·ln(|G*|model/|G*|meas)/s_G, (δ_model − δ_meas)/s_δ], with s_G, s_δ the replicate noise floor's
   standard deviations (or, without replicates, the current fit's RMS residual of each block). The
   extended model (current + candidate) is linearised at θ = (current fit, candidate at its null): J holds
   the derivatives of r with respect to every parameter (finite differences; the statistic does not depend
   on how each column is scaled). LM = rᵀJ(JᵀJ)⁻¹Jᵀr / (rᵀr/N) — N times the share of the residual that the
   linearised extension can explain — is χ²(k) under "the effect is absent" (Rao 1948; Breusch & Pagan
   1980). A parameter that is not identified at the null (a retardation time when the element's
   compliance is zero) is scanned on a grid and the largest LM kept (Davies 1987).
   Candidates are ranked by the predicted BIC change −LM + k·ln N.
2. The strongest ``refit_top`` candidates are **refitted** (``rheology.fit``, warm-started from the
   current fit).
3. The best refit (lowest BIC) is **accepted** only if it earns its parameters: BIC falls by more than
   ``BIC_MARGIN`` *and*, when replicates give a noise floor, the F test of its RSS drop against that floor
   (F = ΔRSS/Δk / s², s² from replicates) has p < ``F_ALPHA``. Refits whose BIC is within ``TIE_BIC`` of the
   best, or whose |G*| and phase errors both agree with the best's within ``TIE_ERR_REL``, explain the data
   equally well: a tie, the one with fewest parameters is taken, the others are reported as tied.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from . import library
from .residuals import errors

BIC_MARGIN = 6.0  # "strong" evidence on the Kass & Raftery (1995) scale
#: … and so are refits whose contract error measures (|G*| %, phase °) both agree with the best's within
#: this relative margin: they explain the data equally well
TIE_ERR_REL = 0.03
TIE_BIC = 6.0  # within "strong" evidence of the best, the simpler effect is taken
F_ALPHA = 0.001
#: significance a condition effect needs against the specimen-to-specimen scatter within condition groups
#: (:func:`specimen_level_test`): that test has only (specimens − groups) degrees of freedom, 6 for three
#: replicates at three levels, where p < 0.001 would need F > 35 — a 3 % replicate scatter would then hide
#: a 20 % condition effect; 0.01 keeps the false-acceptance rate of a pure specimen scatter at about 1 %
SPECIMEN_ALPHA = 0.01
GRID_POINTS = 7
POLISH_STARTS = 8


@dataclass
class Weights:
    """Residual scales: modulus in percent (100·ln ratio), phase in degrees; ``from_floor`` says whether
    they come from replicates."""

    G_pct: float
    phase_deg: float
    from_floor: bool
    dof: int = 0  # degrees of freedom of the floor estimate (replicate points − groups)


def weights_for(floor, sweep, model_cplx):
    if floor is not None and floor.available and floor.G_sd_pct > 0 and floor.phase_sd_deg > 0:
        return Weights(floor.G_sd_pct, floor.phase_sd_deg, True, max(floor.n_points - floor.n_groups, 1))
    g = 100.0 * np.log(np.abs(model_cplx) / sweep.modulus_Pa)
    p = np.degrees(np.angle(model_cplx)) - sweep.phase_deg
    return Weights(max(float(np.sqrt(np.mean(g ** 2))), 1e-3), max(float(np.sqrt(np.mean(p ** 2))), 1e-3), False)


def resid_vector(cplx, sweep, w):
    g = 100.0 * np.log(np.abs(cplx) / sweep.modulus_Pa) / w.G_pct
    p = (np.degrees(np.angle(cplx)) - sweep.phase_deg) / w.phase_deg
    return np.concatenate([g, p])


def _safe_eval(model, theta, sweep):
    with np.errstate(all="ignore"):
        c = model.complex_modulus(np.asarray(theta, float), sweep)
    c = np.asarray(c, complex)
    if not np.all(np.isfinite(c)) or np.any(np.abs(c) <= 0):
        return None
    return c


def _column(model, theta, j, sweep, w, r0, param=None, at_null=False):
    """Finite-difference derivative column of r with respect to θ_j (natural units, scaled step)."""
    v = float(theta[j])
    if at_null or v == 0.0:
        scale = abs(param.init) if param is not None and param.init else 1.0
        h = 1e-4 * scale
        lo = param.lo if param is not None else -math.inf
        hi = param.hi if param is not None else math.inf
        sign = 1.0 if v + h <= hi else -1.0
        if v - h < lo and v + h > hi:
            return None
        t = np.array(theta, float)
        t[j] = v + sign * h
        c = _safe_eval(model, t, sweep)
        if c is None:
            return None
        return (resid_vector(c, sweep, w) - r0) / (sign * h)
    h = 1e-5 * abs(v)
    tp, tm = np.array(theta, float), np.array(theta, float)
    tp[j] += h
    tm[j] -= h
    cp, cm = _safe_eval(model, tp, sweep), _safe_eval(model, tm, sweep)
    if cp is None or cm is None:
        return None
    return (resid_vector(cp, sweep, w) - resid_vector(cm, sweep, w)) / (2 * h)


def lm_statistic(J, r):
    """N·(uncentred R²) of r regressed on the columns of J (least squares via SVD, rank-aware)."""
    N = r.size
    rr = float(r @ r)
    if rr <= 0:
        return 0.0
    # scale columns to unit norm: conditioning, not the statistic
    norms = np.linalg.norm(J, axis=0)
    keep = norms > 0
    Js = J[:, keep] / norms[keep]
    U, s, _ = np.linalg.svd(Js, full_matrices=False)
    tol = s.max() * max(Js.shape) * 1e-10 if s.size else 0
    U = U[:, s > tol]
    proj = U.T @ r
    return float(N * (proj @ proj) / rr)


def _grid(p):
    lo, hi = p.lo, p.hi
    v0 = p.init if p.init else 1.0
    if p.transform.startswith("log") or (v0 > 0 and not p.transform.startswith("none")):
        a = math.log10(lo) if math.isfinite(lo) and lo > 0 else math.log10(abs(v0)) - 3
        b = math.log10(hi) if math.isfinite(hi) and hi > 0 else math.log10(abs(v0)) + 3
        a, b = max(a, math.log10(abs(v0)) - 4), min(b, math.log10(abs(v0)) + 4)
        return list(10.0 ** np.linspace(a, b, GRID_POINTS))
    a = lo if math.isfinite(lo) else v0 - 2 * abs(v0)
    b = hi if math.isfinite(hi) else v0 + 2 * abs(v0)
    return list(np.linspace(a, b, GRID_POINTS))


@dataclass
class Score:
    effect: str
    lm: float
    k: int
    p_value: float
    predicted_dbic: float
    nuisance: dict = field(default_factory=dict)
    start: dict = field(default_factory=dict)  # a Gauss-Newton start for the new parameters
    step_error: dict | None = None  # error measures of the model at that start (current fit + GN step)
    note: str = ""


def _time_grid(p, log_fr_range):
    """Grid of a time-like nuisance (retardation time, s): the data's reduced time scales 1/ω_r."""
    lo, hi = log_fr_range
    w = 2 * np.pi * 10.0 ** np.linspace(lo, hi, GRID_POINTS + 2)[1:-1]
    return list(1.0 / w)


def score_candidate(parse_model, current_model, fit, token, sweep, w, log_fr_range=None):
    """Score test of adding ``token`` to ``current_model`` at the current fit (a :class:`Score`)."""
    ext = parse_model(f"{current_model}+{token}", sweep, tref_C=getattr(fit, "tref_C", None))
    names = list(ext.param_names)
    objs = library.param_objects(ext)
    cur = fit.params
    new = [n for n in names if n not in cur]
    if not new:
        return Score(token, 0.0, 0, 1.0, math.inf, note="adds no parameter")
    pobj = {p.name: p for p in objs} if objs else {}
    theta = np.empty(len(names))
    nuis = []
    for i, n in enumerate(names):
        if n in cur:
            theta[i] = cur[n]
        else:
            p = pobj.get(n)
            if p is None:
                return Score(token, 0.0, len(new), 1.0, math.inf, note=f"no metadata for {n}")
            if p.null is None:
                theta[i] = p.init
                nuis.append(i)
            else:
                theta[i] = p.null
    tested = [i for i, n in enumerate(names) if n in new and i not in nuis]
    k = len(tested)
    if k == 0:
        return Score(token, 0.0, len(new), 1.0, math.inf, note="no parameter with a null")
    grids = []
    for i in nuis:
        p = pobj[names[i]]
        if names[i].endswith("_s") and log_fr_range is not None:
            grids.append(_time_grid(p, log_fr_range))
        elif p.transform.startswith("logit") and math.isfinite(p.lo) and math.isfinite(p.hi):
            grids.append(list(np.linspace(p.lo, p.hi, GRID_POINTS + 2)[1:-1]))
        else:
            grids.append(_grid(p))
    combos = [()]
    for g in grids:
        combos = [c + (v,) for c in combos for v in g]
    if len(combos) > 50:
        combos = combos[:: max(1, len(combos) // 50)]
    c0 = _safe_eval(ext, theta, sweep)
    if c0 is None:
        return Score(token, 0.0, k, 1.0, math.inf, note="the model cannot be evaluated at the null")
    r0 = resid_vector(c0, sweep, w)
    # the current parameters' columns do not depend on the nuisance values at the null
    base_cols = []
    for j, n in enumerate(names):
        if n in cur:
            col = _column(ext, theta, j, sweep, w, r0)
            if col is not None:
                base_cols.append(col)
    lm_base = lm_statistic(np.column_stack(base_cols), r0) if base_cols else 0.0
    best, best_t, best_cols = -1.0, None, None
    for combo in combos:
        t = theta.copy()
        for i, v in zip(nuis, combo):
            t[i] = v
        cols, idx = [], []
        for j in tested:
            col = _column(ext, t, j, sweep, w, r0, param=pobj[names[j]], at_null=True)
            if col is not None:
                cols.append(col)
                idx.append(j)
        if not cols:
            continue
        J = np.column_stack(base_cols + cols)
        lm = max(lm_statistic(J, r0) - lm_base, 0.0)
        if lm > best:
            best, best_t, best_cols = lm, t, (J, idx)
    if best < 0:
        return Score(token, 0.0, k, 1.0, math.inf, note="no usable derivative at the null")
    # Gauss-Newton step of the linearised extension: a start for the refit
    J, idx = best_cols
    try:
        delta = np.linalg.lstsq(J, -r0, rcond=None)[0]
    except np.linalg.LinAlgError:
        delta = np.zeros(J.shape[1])
    start = {}
    for j, dv in zip(idx, delta[len(base_cols):]):
        p = pobj[names[j]]
        v = float(best_t[j] + dv)
        if not (p.lo < v < p.hi) or (p.transform.startswith("log") and v <= 0):
            ref = abs(p.init) if p.init else 1.0
            v = min(max(v, p.lo + 1e-3 * ref if math.isfinite(p.lo) else v), p.hi - 1e-3 * ref
                    if math.isfinite(p.hi) else v)
            if p.transform.startswith("log") and v <= 0:
                v = abs(dv) if dv != 0 else ref * 1e-2
        start[names[j]] = v
    for i in nuis:
        start[names[i]] = float(best_t[i])
    N = r0.size
    kk = len(new)
    pv = float(stats.chi2.sf(best, k))
    t_start = np.array([start.get(n, theta[i]) for i, n in enumerate(names)])
    c_start = _safe_eval(ext, t_start, sweep)
    step_err = errors(sweep.modulus_Pa, c_start, sweep.phase_deg) if c_start is not None else None
    return Score(token, best, kk, pv, -best + kk * math.log(N),
                 nuisance={names[i]: float(best_t[i]) for i in nuis}, start=start, step_error=step_err)


@dataclass
class Step:
    model: str
    fit: object
    error: dict
    bic: float
    n_params: int
    rss: float
    candidates: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    accepted: str | None = None
    tie: list = field(default_factory=list)
    rejected: dict | None = None
    refused: list = field(default_factory=list)  # refits refused before the choice (specimen-level gate)
    contest: dict | None = None  # a condition effect against the per-specimen factor: which won and why
    reason: str = ""  # why the decision of this step went the way it did
    wall_s: float = 0.0

    def to_json(self):
        return {"model": self.model, "error": self.error, "bic": self.bic, "n_params": self.n_params,
                "candidates": self.candidates, "skipped": self.skipped, "accepted": self.accepted,
                "tie": self.tie, "rejected": self.rejected, "refused": self.refused, "contest": self.contest,
                "reason": self.reason, "wall_s": round(self.wall_s, 3)}


def predict(fit, sweep):
    """The fit's complex modulus at the sweep's points; a runaway parameter (a viscosity at 1e300 Pa·s,
    meaning "no flow") may overflow to an exact limit, which is not an error here."""
    with np.errstate(all="ignore"):
        return np.asarray(fit.predict(sweep), complex)


def rss_of(fit, sweep, w):
    c = predict(fit, sweep)
    r = resid_vector(c, sweep, w)
    return float(r @ r), c


def _condition_column(token):
    """The condition column of a condition effect token (``stiffening:rap_pct`` → ``rap_pct``), else None."""
    if ":" not in token:
        return None
    name, col = token.split(":", 1)
    if not bool(library.meta(library.effects().get(name), "takes_column", False)):
        return None
    return col


def specimen_level_test(sweep, w, cur_cplx, new_cplx, dk, token):
    """F test of a condition effect against the specimen-to-specimen scatter within condition groups.

    In a laboratory series each condition level is its own specimens, so the experimental unit of a
    condition effect is the specimen, not the point: group means that differ no more than replicate
    specimens of one condition do are specimen variation, however many points each specimen holds.
    Applies when ``token`` is a condition effect whose column is a specimen-level condition (constant
    within every specimen) and the groups hold replicates (specimens − groups ≥ 2); else None.

    Per specimen s and quantity q (modulus, phase; residuals scaled by the point weights ``w``): a_sq, b_sq
    the mean residual of the current fit and of the refit, d_sq the mean deviation of the specimen from
    its replicate-group means (the data alone, no model). With m̄ the mean points per specimen,
    s²_q = max(Σ_s d_sq² / (S − G), 1/m̄) (1/m̄: the point noise alone), and
    F = Σ_q Σ_s (a_sq² − b_sq²) / s²_q / dk on (dk, S − G) degrees of freedom.
    """
    col = _condition_column(token)
    if col is None:
        return None
    from rheology.effects.specimen import specimen_groups

    from .residuals import replicate_groups

    cols, groups = specimen_groups(sweep)
    if col not in cols:
        return None
    names = list(groups)
    S, G = len(names), len(set(groups.values()))
    dfw = S - G
    if dfw < 2:
        return None
    spec = np.asarray(sweep.specimen, dtype=object)
    n = sweep.n
    ra, rb = resid_vector(cur_cplx, sweep, w), resid_vector(new_cplx, sweep, w)
    # deviation of each point from its replicate group's mean, scaled like the residuals
    gid = replicate_groups(sweep)
    data = np.concatenate([100.0 * np.log(sweep.modulus_Pa) / w.G_pct, sweep.phase_deg / w.phase_deg])
    dev = np.full(2 * n, np.nan)
    for g in np.unique(gid):
        idx = np.flatnonzero(gid == g)
        if len(set(spec[idx])) < 2:
            continue
        for off in (0, n):
            dev[idx + off] = data[idx + off] - data[idx + off].mean()
    num, ssw = np.zeros(2), np.zeros(2)
    m_bar = n / S
    for s in names:
        idx = np.flatnonzero(spec == s)
        for q, off in enumerate((0, n)):
            num[q] += ra[idx + off].mean() ** 2 - rb[idx + off].mean() ** 2
            d = dev[idx + off]
            d = d[np.isfinite(d)]
            if d.size == 0:
                return None
            ssw[q] += d.mean() ** 2
    s2 = np.maximum(ssw / dfw, 1.0 / m_bar)
    F = max(float(np.sum(num / s2)) / dk, 0.0)
    return {"F": F, "df": [int(dk), int(dfw)], "p": float(stats.f.sf(F, dk, dfw)), "column": col,
            "n_specimens": S, "n_groups": G,
            "scatter_ratio": [float(np.sqrt(x * m_bar)) for x in s2]}


@dataclass
class Decision:
    """What one step decides from its refits (see :func:`decide`)."""

    chosen: str | None
    accepted: bool
    tie: list = field(default_factory=list)
    rejected: dict | None = None
    refused: list = field(default_factory=list)
    contest: dict | None = None
    reason: str = ""


def decide(refits, *, from_floor, score_order=()):
    """The decision of one ladder step, from its refitted candidates alone (no fitting here).

    ``refits``: one dict per refitted candidate with ``effect``, ``bic``, ``delta_bic`` (refit BIC minus
    the current fit's), ``n_params`` (of the extended model), ``error`` ({"G_star_pct", "phase_deg"}),
    ``F_p`` (when ``from_floor``: the F test against the replicate floor) and optionally
    ``specimen_level`` (:func:`specimen_level_test`). ``score_order``: the effects in score-test order
    (only to say so when the refit order differs).

    1. A condition effect whose specimen-level test has p ≥ ``SPECIMEN_ALPHA`` is refused: its condition groups
       differ no more than replicate specimens do.
    2. The rest are ordered by refit BIC (not by score); refits within ``TIE_BIC`` of the best, or whose
       error measures agree with the best's within ``TIE_ERR_REL``, are a tie, and the one with fewest
       parameters (then lowest BIC) is chosen.
    3. It is accepted only if its BIC falls by more than ``BIC_MARGIN`` and, with a replicate floor, its
       F test has p < ``F_ALPHA``.
    """
    refused, live = [], []
    for r in refits:
        sp = r.get("specimen_level")
        if sp is not None and not sp["p"] < SPECIMEN_ALPHA:
            refused.append({"effect": r["effect"], "delta_bic": r["delta_bic"], "reason": (
                f"its condition groups differ no more than replicate specimens of one condition do "
                f"(specimen-level F = {sp['F']:.2f} on {sp['df'][0]} and {sp['df'][1]} degrees of freedom, "
                f"p = {sp['p']:.2g} ≥ {SPECIMEN_ALPHA:g}; {sp['n_specimens']} specimens in {sp['n_groups']} groups): "
                f"specimen-to-specimen variation, not an effect of {sp['column']}")})
        else:
            live.append(r)
    if not live:
        first = refused[0] if refused else None
        return Decision(None, False, rejected=first, refused=refused, reason=(
            f"every refit was refused: {first['effect']} — {first['reason']}" if first else "no refit"))
    live = sorted(live, key=lambda r: r["bic"])
    best = live[0]
    e_best = best["error"]

    def same_error(e):
        return all(abs(e[k] - e_best[k]) <= TIE_ERR_REL * max(e_best[k], 1e-12) for k in e_best)

    tied = [r for r in live if r["bic"] <= best["bic"] + TIE_BIC or same_error(r["error"])]
    tied.sort(key=lambda r: (r["n_params"], r["bic"]))
    ch = tied[0]
    reason = f"{ch['effect']} has the lowest refit BIC ({ch['delta_bic']:+.1f})" if ch is best else (
        f"{ch['effect']} ({ch['n_params']} parameters, BIC {ch['delta_bic']:+.1f}) ties with {best['effect']} "
        f"({best['n_params']} parameters, BIC {best['delta_bic']:+.1f}): they explain the data equally well, "
        "the one with fewer parameters is taken")
    order = [e for e in score_order if any(r["effect"] == e for r in refits)]
    if order and order[0] != best["effect"] and order[0] in [r["effect"] for r in live]:
        reason += f" (the score test ranked {order[0]} first; the refit decides)"
    ok = ch["delta_bic"] < -BIC_MARGIN
    rejected = None
    if not ok:
        rejected = {"effect": ch["effect"],
                    "reason": f"BIC change {ch['delta_bic']:+.1f} does not beat -{BIC_MARGIN:g}"}
    elif from_floor and not ch["F_p"] < F_ALPHA:
        ok = False
        rejected = {"effect": ch["effect"], "reason": (
            f"BIC falls ({ch['delta_bic']:+.1f}) but the F test against the replicate noise floor "
            f"gives p = {ch['F_p']:.2g} ≥ {F_ALPHA:g}: the refit does not lower the residual "
            "measured against the replicate scatter (it trades one quantity for the other)")}
    if rejected:
        reason = f"{reason}; not accepted: {rejected['reason']}"
    contest = _contest(ch, ok, live, refused)
    return Decision(ch["effect"], ok, [r["effect"] for r in tied[1:]], rejected, refused, contest, reason)


def _contest(ch, ok, live, refused):
    """A condition effect against the per-specimen factor in one step: which was chosen and why (None when
    the step did not weigh the two against each other)."""
    per = library.specimen_effect()
    spec = next((r for r in live if r["effect"] == per), None)
    conds = [r for r in live if _condition_column(r["effect"]) is not None]
    # a refused condition effect competed only if its refit would have earned its parameters point by point
    ref_c = [r for r in refused if _condition_column(r["effect"]) is not None and r["delta_bic"] < -BIC_MARGIN]
    if _condition_column(ch["effect"]) is not None and spec is not None:
        return {"chosen": ch["effect"], "over": per, "reason": (
            f"{ch['effect']} explains the residual with a model of {ch['n_params']} parameters against "
            f"{spec['n_params']} with the per-specimen factor (BIC {ch['delta_bic']:+.1f} against "
            f"{spec['delta_bic']:+.1f}), and its "
            "condition groups differ more than replicate specimens do; the per-specimen factor only explains "
            "what varies among replicates of one condition")}
    if per is None or ch["effect"] != per:
        return None
    if ref_c:
        r = min(ref_c, key=lambda r: r["delta_bic"])
        return {"chosen": per, "over": r["effect"], "reason": f"{r['effect']} was refused: {r['reason']}"}
    if conds:
        c = min(conds, key=lambda r: r["bic"])
        return {"chosen": per, "over": c["effect"], "reason": (
            f"the per-specimen factor (within condition groups) lowers BIC by {-ch['delta_bic']:.1f} against "
            f"{-c['delta_bic']:.1f} for {c['effect']}: the replicates of one condition differ more than the "
            "conditions do")}
    return None


def run_ladder(sweep, start_fit, start_model, fit_fn, parse_model, w, *, refit_top=3, max_steps=6,
               exclude=(), log=None):
    """The error ladder from ``start_fit``: returns the list of :class:`Step` (the last one has no
    accepted effect unless ``max_steps`` ran out)."""
    steps = []
    model, fit = start_model, start_fit
    N = 2 * sweep.n
    for _ in range(max_steps + 1):
        t0 = time.perf_counter()
        rss, cplx = rss_of(fit, sweep, w)
        step = Step(model, fit, errors(sweep.modulus_Pa, cplx, sweep.phase_deg), float(fit.bic),
                    len(fit.params), rss)
        steps.append(step)
        if len(steps) > max_steps:
            step.skipped.append({"effect": "*", "reason": f"max_steps={max_steps} reached"})
            break
        toks, skipped = library.candidates(model, sweep, exclude=exclude)
        lf = np.log10(sweep.frequency_Hz) + (np.asarray(fit.log_shift(sweep)) if hasattr(fit, "log_shift") else 0)
        lfr = (float(np.min(lf)), float(np.max(lf)))
        step.skipped = skipped
        scores = []
        for tok in toks:
            try:
                scores.append(score_candidate(parse_model, model, fit, tok, sweep, w, lfr))
            except Exception as e:  # noqa: BLE001 - a candidate that cannot be built is skipped, said why
                step.skipped.append({"effect": tok, "reason": f"{type(e).__name__}: {e}"})
        scores.sort(key=lambda s: s.predicted_dbic)
        # candidates not refitted keep the contract's keys: error of the current fit moved by the score
        # test's Gauss-Newton step, and the BIC the score test predicts (marked "from": "score step")
        cand = {s.effect: {"effect": s.effect, "score": round(s.lm, 3), "score_df": s.k,
                           "score_p": s.p_value, "predicted_delta_bic": round(s.predicted_dbic, 3)
                           if math.isfinite(s.predicted_dbic) else None,
                           "error": s.step_error, "bic": float(fit.bic + s.predicted_dbic)
                           if math.isfinite(s.predicted_dbic) else None, "from": "score step",
                           "refit": False, **({"note": s.note} if s.note else {})} for s in scores}
        refits = []
        for s in [s for s in scores if math.isfinite(s.predicted_dbic)][:refit_top]:
            m2 = f"{model}+{s.effect}"
            f2, errs = None, []
            # warm starts (Gauss-Newton step of the score test; the current fit) and, only when neither
            # improves on the current fit, a cold start: the current fit may sit in a basin (a Burgers
            # whose Kelvin spring mimics a network) from which the extension cannot move
            for init in ({**fit.params, **s.start}, fit, None):
                if init is None and f2 is not None and f2.bic - fit.bic < -BIC_MARGIN:
                    break
                try:
                    ff = fit_fn(sweep, m2, init)
                except Exception as e:  # noqa: BLE001
                    errs.append(f"{type(e).__name__}: {e}")
                    continue
                if f2 is None or ff.bic < f2.bic:
                    f2 = ff
            if f2 is None:
                cand[s.effect].update(refit=True, refit_error="; ".join(errs))
                continue
            rss2, c2 = rss_of(f2, sweep, w)
            dk = max(len(f2.params) - len(fit.params), 1)
            info = {"refit": True, "from": "refit", "error": errors(sweep.modulus_Pa, c2, sweep.phase_deg),
                    "bic": float(f2.bic), "delta_bic": float(f2.bic - fit.bic), "n_params": len(f2.params)}
            if w.from_floor:
                F = max(rss - rss2, 0.0) / dk
                info["F"] = F
                info["F_p"] = float(stats.f.sf(F, dk, w.dof))
            spec = specimen_level_test(sweep, w, cplx, c2, dk, s.effect)
            if spec is not None:
                info["specimen_level"] = spec
            cand[s.effect].update(info)
            refits.append((s.effect, f2, info))
        step.candidates = list(cand.values())
        if not refits:
            step.wall_s = time.perf_counter() - t0
            break
        order = [s.effect for s in scores if math.isfinite(s.predicted_dbic)]
        dec = decide([{**info, "effect": eff} for eff, _, info in refits], from_floor=w.from_floor,
                     score_order=order)
        byname = {eff: (eff, f2, info) for eff, f2, info in refits}
        for r in dec.refused:
            cand[r["effect"]]["rejected"] = r["reason"]
        step.refused = dec.refused
        step.contest = dec.contest
        step.reason = dec.reason
        if dec.chosen is None:  # every refit refused
            step.rejected = dec.rejected
            step.wall_s = time.perf_counter() - t0
            break
        chosen = byname[dec.chosen]
        tied = [chosen] + [byname[e] for e in dec.tie]
        ok = dec.accepted
        if not ok:
            cand[chosen[0]]["rejected"] = dec.rejected["reason"]
            step.rejected = dec.rejected
        step.wall_s = time.perf_counter() - t0
        if log:
            log(f"step {len(steps)}: {model}: best {chosen[0]} dBIC {chosen[2]['delta_bic']:.1f}"
                f" -> {'accept' if ok else 'stop'} ({step.wall_s:.1f} s)")
        if not ok:
            break
        # polish the accepted model with more starts (warm and cold): the next step starts from it, and an
        # extension must not be accepted later only to repair a local optimum of this one
        best_fit = chosen[1]
        for init in (best_fit, None):
            try:
                ff = fit_fn(sweep, f"{model}+{chosen[0]}", init, n_starts=POLISH_STARTS)
            except Exception:  # noqa: BLE001 - the unpolished fit stands
                continue
            if ff.bic < best_fit.bic - 1e-6:
                best_fit = ff
        chosen = (chosen[0], best_fit, chosen[2])
        step.accepted = chosen[0]
        step.tie = [x[0] for x in tied[1:]]
        cand[chosen[0]]["accepted"] = True
        for x in tied[1:]:
            cand[x[0]]["tie_with"] = chosen[0]
        model, fit = f"{model}+{chosen[0]}", chosen[1]
    _ = N
    return steps
