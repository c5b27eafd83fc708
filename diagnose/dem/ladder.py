"""``diagnose --dem itt``: the error ladder of the DEM, from a calibrated base to the effect it misses.

1. **Base.** ``stiffness`` and ``strength`` are calibrated (:func:`~diagnose.dem.fitting.calibrate`):
   ``steps[0]``.
2. **Weights.** Each residual component is scaled by its RMS in the calibrated base (at least the run
   jitter): the replicate scatter holds the specimens' microstructure, which the DEM reproduces specimen by
   specimen, so the statistics estimate the variance over n = specimens × components independent units.
3. **Score.** Each applicable effect of the library (:mod:`diagnose.dem.effects`) is tried *from the current
   fit*: its parameters' finite-difference columns at their null values (one run per parameter and
   specimen) are appended to the current fit's Jacobian (the calibration's own sensitivities, reused); the
   score is n·R² of the residual on them (Rao's score statistic, χ²(k) under "absent"), the predicted BIC
   change n·ln(1 − R²) + k ln n ranks the candidates.
4. **Refit.** The strongest ``refit_top`` candidates are refitted by Levenberg–Marquardt, from the best point
   of a *profile scan* along the candidate's own parameters (``SCAN_STEPS`` difference steps, each point with
   the base factors re-matched: :func:`profile_scan`), updating the Jacobian by Broyden from each trial (one
   run per specimen per iteration).
5. **Accept.** The refit with the lowest BIC = n ln(RSS/n) + k ln n (ties within ``TIE_BIC`` go to fewer
   parameters) is accepted only if BIC falls by more than ``BIC_MARGIN``, the F test (ΔRSS/Δk)/(RSS/(n−k))
   gives p < ``F_ALPHA`` (the rheology diagnose's constants) and one new parameter is ≥ ``WALD_Z`` standard
   errors from its null; a candidate with a condition-level test must also lower the condition-level residual
   on its signature's kinds with its refit (p < ``SIGNATURE_ALPHA``). When the current error is already at the
   replicate scatter (both measures within ``SCATTER_FACTOR`` × the scatter) *and* at the runs' own resolution
   (every component's RMS within ``SCATTER_FACTOR`` × the run jitter, :func:`resolution`) only a candidate
   whose score is significant at ``F_ALPHA`` is refitted: ``missing`` = [] when the base explains the curves
   within the scatter.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from asphalt_dem import replicates

from ..core import Diagnosis as _RheologyDiagnosis
from ..ranking import F_ALPHA, Step, decide
from . import effects as E
from .fitting import (MAX_ITER, START_TOL, Point, Problem, _code_json, _finite, _moments, _surface,
                      broyden_update, estimate_jitter, jitter_probe, levenberg_marquardt, load_start,
                      refresh_jacobian, rescore, scaling_start, secant_step, surrogate_fit)
from .protocol import get_test
from .runner import Runner
from .twins import twin_refits

#: candidates refitted per step: an interface effect and a condition trend on the same residual kind are only told
#: apart when both are refitted (measured: the tests' planted interface:rap set scored mortar:rap_pct 0.034,
#: strength:rap_pct 0.053, interface:rap 0.068; with 2 refits strength:rap_pct was named, with 3 interface:rap,
#: 0.397 for 0.4, BIC −57)
REFIT_TOP = 3
#: the error is "at the replicate scatter" when both contract measures are within this factor of it
SCATTER_FACTOR = replicates.AT_SCATTER
#: an accepted effect moves at least one of its parameters this many standard errors from its null
WALD_Z = 3.0
#: the refit's start scan: these multiples of the candidate's difference step from its null (one step to the
#: other side too: a strong interface, a falling trend)
SCAN_STEPS = (-1.0, 1.0, 2.0, 3.0)
#: the signature gate: a refit tested at the condition level must lower the condition-level residual on its
#: signature's kinds at this significance (a confirmation of the pooled gates, which hold the 0.001 level)
SIGNATURE_ALPHA = 0.05
#: moment-matching steps of the base factors at each scan point (the profile scan, :func:`profile_scan`)
PROFILE_MATCH = 2
#: a candidate's screening column is one run at this multiple of its parameter's difference step from its null
#: (unless the parameter sets its own ``Param.screen_step``): one run's jitter does not shrink with the step,
#: the effect's signal grows with it, and the score (n·R²) does not depend on the column's scale
SCREEN_MULT = 2.0
#: the score's base columns: a plane through the current model's runs within this distance of the current fit
#: (fitted units, max norm; :func:`smooth_jacobian`)
SMOOTH_RADIUS = 0.25
SCORE_ON_PLANE = True
#: the condition-level tests' floor of the within-condition scatter is the runs' jitter at tiny perturbations of
#: the base factors (ln ± FINE_STEP: the response does not move, the crack paths do; :func:`estimate_fine_jitter`)
FINE_STEP = 1e-3
BASE = ("stiffness", "strength")


@dataclass
class DemStep(Step):
    """A rung of the DEM ladder: the rheology ladder's step (``bic`` is the ladder's BIC over the independent
    units, :func:`ladder_bic`) plus the per-specimen errors and the condition-level discrimination."""

    per_specimen: list = field(default_factory=list)
    discrimination: str = ""
    resolution: dict = field(default_factory=dict)  # per component: the fit's RMS / the runs' jitter
    screening: dict = field(default_factory=dict)  # how the candidates were scored (base columns, refit rule)
    drop_tests: list = field(default_factory=list)  # backward elimination after this step's effect (backward_check)
    polish: dict | None = None  # the accepted model taken to its optimum before the next step (polish_fit)

    @property
    def ladder_bic(self):
        return self.bic

    @property
    def results(self):
        return self.fit.point.results

    @property
    def tokens(self):
        return self.fit.model.tokens

    def to_json(self):
        sd, pub, corr, _ = self.fit.uncertainty()
        return {"model": self.model, "error": self.error, "bic": self.bic, "n_params": self.fit.k,
                "rss": self.fit.rss, "factors": self.fit.model.public(self.fit.theta),
                "stderr": dict(zip(self.fit.model.names, map(float, pub))),
                "candidates": self.candidates, "skipped": self.skipped, "accepted": self.accepted,
                "tie": self.tie, "discrimination": self.discrimination, "resolution": self.resolution,
                "screening": self.screening, "drop_tests": self.drop_tests, "polish": self.polish, "rejected": self.rejected, "iterations": self.fit.iterations,
                "wall_s": round(self.wall_s, 3)}


@dataclass
class DemDiagnosis:
    problem: Problem
    steps: list
    verdict: str = ""
    wall_s: float = 0.0
    files: list = field(default_factory=list)

    @property
    def dataset(self):
        return self.problem.ds

    @property
    def noise(self):
        return self.problem.noise

    @property
    def test(self):
        return self.problem.test.name

    @property
    def start_model(self):
        return self.steps[0].model

    @property
    def missing(self):
        """The accepted effects still in the final model, in the order accepted (an effect dropped by the
        backward check, :func:`backward_check`, is not missing: a later one explains what it had taken)."""
        cur = []  # the ladder replayed: each step's acceptance, then its backward check's drops
        for s in self.steps:
            if s.accepted and s.accepted not in cur:
                cur.append(s.accepted)
            for r in getattr(s, "drop_tests", []) or []:
                if r.get("dropped") and r["effect"] in cur:
                    cur.remove(r["effect"])
        return cur

    @property
    def dropped(self):
        """Effects the backward check dropped that are not in the final model (one offered again after its
        replacement was itself dropped, and accepted again, is in ``missing``, not here)."""
        final = set(self.missing)
        out = []
        for s in self.steps:
            for r in getattr(s, "drop_tests", []) or []:
                if r.get("dropped") and r["effect"] not in final and r["effect"] not in out:
                    out.append(r["effect"])
        return out

    # the ladder's reading is the rheology diagnose's: the last step's model and error
    final_model = _RheologyDiagnosis.final_model
    final_error = _RheologyDiagnosis.final_error

    def final_params(self):
        """The final model's resolved parameter set at the dataset's mean conditions; a model with an effect that
        needs the bond geometry (``softening``) is resolved on the first measured specimen's bond radii, as
        ``calibrate`` does (the provenance says so)."""
        from .fitting import bond_info

        f = self.steps[-1].fit
        pr = self.problem
        cond, on_first = {}, getattr(f.model, "needs_bond", False)
        if on_first:
            ms0 = pr.ds.specimens[0]
            cond = {**ms0.conditions, "_bond": bond_info(ms0, pr.start, pr.settings[0])}
        p = dict(f.model.resolved(pr.start, f.theta, cond))
        p["name"] = f"diagnosed:{f.model.string}"
        p["provenance"] = (f"asphalt-dem diagnose --dem {self.test}: {f.model.string} fitted to "
                           f"{len(self.dataset.specimens)} measured specimens ({self.dataset.where}); condition "
                           "effects at the dataset's mean conditions"
                           + (f"; fracture energies resolved on the bond radii of specimen {pr.ds.specimens[0].specimen}"
                              if on_first else ""))
        return p

    def to_json(self):
        return _finite({
            "start_model": self.start_model,
            "start_params": self.problem.start.get("name", ""),
            "test": self.test,
            "noise": self.noise.to_json(),
            "steps": [s.to_json() for s in self.steps],
            "missing": self.missing,
            "dropped": self.dropped,
            "final_model": self.final_model,
            "final_error": self.final_error,
            "final_factors": self.steps[-1].fit.model.public(self.steps[-1].fit.theta),
            "final_params": self.final_params(),
            "residuals": {"start": self.steps[0].per_specimen, "final": self.steps[-1].per_specimen},
            "n_specimens": len(self.dataset.specimens),
            "conditions": self.dataset.condition_names,
            "verdict": self.verdict,
            "runs": dict(self.problem.runner.stats),
            "code_version": _code_json(self.problem),
            "ladder_options": dict(getattr(self, "options", {})),
            "files": [str(f) for f in self.files],
            "wall_s": round(self.wall_s, 2)})


def within_scatter(error, noise, measures=("peak_load_pct", "curve_pct")):
    """Every contract measure of the test (``VirtualTest.measures``) within ``SCATTER_FACTOR`` × the replicate
    scatter in the same measure."""
    if not noise.available:
        return False
    return all(error[m] <= SCATTER_FACTOR * getattr(noise, m) for m in measures)


#: the words of the contract measures in the ladder's messages (label, unit)
_MEASURE_WORDS = {"peak_load_pct": ("peak load", " %"), "curve_pct": ("curve", " %"),
                  "G_star_pct": ("|G*|", " %"), "phase_deg": ("phase", "°")}


def _scatter_text(measures, error, noise):
    """"peak load 1.23 % vs 2.34 %, curve …" (each measure against its replicate scatter)."""
    out = []
    for m in measures:
        lab, u = _MEASURE_WORDS.get(m, (m, ""))
        out.append(f"{lab} {error[m]:.2f}{u} vs {getattr(noise, m):.2f}{u}")
    return ", ".join(out)


def resolution(prob, results):
    """Per residual component, the current fit's RMS (percent) over the runs' jitter (at least the component's
    floor): ({component: ratio}, all ≤ ``SCATTER_FACTOR``). Each curve runs on its own specimen, so a right
    model leaves the runs' resolution plus the lab's specimen-to-specimen load scatter — not the replicate
    scatter, which holds the specimens' microstructure that the DEM reproduces specimen by specimen (measured
    on the hidden-effect matrix: on the 2 % null set the base's RMS is at the jitter in every component, on the
    3 % one 1.7 × in peak load — the lab's scatter adds to the load components; with an effect missing the
    peak-load RMS is 2.4-3.5 × the jitter while the contract measures sit at the replicate scatter). It only
    decides whether the shortcut applies; the gates decide what is named. Without a jitter probe: ({}, True)."""
    from .protocol import MIN_SCALE

    jit = prob.noise.jitter or {}
    if not jit:
        return {}, True
    MIN_SCALE = getattr(prob.test, "min_scale", MIN_SCALE)
    comp = {c: [] for c in prob.test.components}
    for ms, r in zip(prob.ds.specimens, results):
        parts = prob.test.residual_parts(ms, r)
        for c in comp:
            comp[c].extend(parts[c].tolist())
    ratio = {c: float(np.sqrt(np.mean(np.square(v)))) / max(jit.get(c, 0.0), MIN_SCALE[c])
             for c, v in comp.items() if v}
    return ratio, all(x <= SCATTER_FACTOR for x in ratio.values())


def _step(prob, fit, t0):
    err, per = prob.errors(fit.point.results)
    st = DemStep(fit.model.string, fit, err, ladder_bic(fit.rss, fit.k, n_eff(prob)), fit.k, fit.rss,
                 per_specimen=per, wall_s=time.perf_counter() - t0)
    return st


def n_eff(prob):
    """Independent units of the ladder's statistics: specimens × residual components (the points of one
    specimen share its deviation; counting them singly would make any effect look significant). A test may count its
    own (``VirtualTest.n_units``: the virtual DSR's, see there)."""
    units = getattr(prob.test, "n_units", None)
    if units is not None:
        return int(units(prob.ds))
    return len(prob.ds.specimens) * len(prob.test.components)


def ladder_bic(rss, k, n):
    """BIC with the residual variance estimated (Gaussian): n ln(RSS/n) + k ln n, over n independent units."""
    return float(n * math.log(max(rss, 1e-300) / n) + k * math.log(n))


def nested_test(rss_without, k_without, rss_with, k_with, ne):
    """The gates' numbers of a model with ``k_with`` parameters against the model it nests, over ``ne``
    independent units: (ΔBIC = BIC_with − BIC_without, F = ΔRSS/Δk / (RSS_with / (n − k_with)), its p) — the
    acceptance of a refit, of its extension and the backward check's drop test all read these."""
    dk = max(k_with - k_without, 1)
    dof = max(ne - k_with, 1)
    dbic = ladder_bic(rss_with, k_with, ne) - ladder_bic(rss_without, k_without, ne)
    F = (max(rss_without - rss_with, 0.0) / dk) / max(rss_with / dof, 1e-300)
    return float(dbic), float(F), float(stats.f.sf(F, dk, dof))


def wald_z(f, k0):
    """The largest |θ − null| / SE over a fit's parameters from index ``k0`` on (the effect's), with their
    standard errors as JSON reports them (a fit whose Jacobian is fresh)."""
    sd, pub, _, _ = f.uncertainty()
    nulls = f.model.null()
    z = max((abs(f.theta[j] - nulls[j]) / sd[j] if sd[j] > 0 else math.inf) for j in range(k0, f.k))
    return float(z), dict(zip(f.model.names[k0:], map(float, pub[k0:])))


def ladder_weights(prob, fit):
    """Residual scales of the ladder: each component's RMS in the calibrated base (at least its run jitter).

    The replicate scatter includes the specimens' microstructure, which the DEM reproduces specimen by
    specimen (each curve runs on its own specimen), so it overstates what a right model leaves; the base's own
    residuals set the scale instead, and the statistics estimate the variance (F test, BIC). Updates the
    problem's scales; returns the base Fit with its residuals and Jacobian re-weighted (no runs)."""
    test = prob.test
    comp = {c: [] for c in test.components}
    rows = []
    for ms, r in zip(prob.ds.specimens, fit.point.results):
        parts = test.residual_parts(ms, r)
        for c in test.components:
            comp[c].extend(parts[c].tolist())
            rows.extend([c] * len(parts[c]))
    jit = prob.noise.jitter or {}
    from .protocol import MIN_SCALE

    MIN_SCALE = getattr(prob.test, "min_scale", MIN_SCALE)
    old = dict(prob.scales)
    new = {c: max(float(np.sqrt(np.mean(np.square(v)))) if v else old[c], jit.get(c, 0.0), MIN_SCALE[c])
           for c, v in comp.items()}
    prob.scales = new
    prob.noise.ladder_scales = new
    f = np.array([old[c] / new[c] for c in rows])
    fit.point = Point(fit.point.theta, fit.point.r * f, fit.point.results, [])
    fit.J = fit.J * f[:, None]
    if fit.jitter is not None and fit.jitter.size == f.size:
        fit.jitter = fit.jitter * f
    return fit


def screen_step(param, theta_j, lo, hi):
    """A parameter's screening step at ``theta_j`` (its sign flipped where the bound is in the way)."""
    h = param.screen_step if param.screen_step is not None else SCREEN_MULT * param.step
    return h if lo <= theta_j + h <= hi else -h


def smooth_jacobian(prob, fit, radius=SMOOTH_RADIUS):
    """The current model's response near its fit from every run of it already made (the calibration's matched
    start, jitter probe, Levenberg–Marquardt trials and difference columns; a refit's scan and trials): a plane
    r(θ) ≈ a + J (θ − θ_fit) through the runs within ``radius`` by least squares (fitting._surface), as the
    response-surface fit reads it. A finite-difference column at step 0.1 divides one run's jitter by 0.1 (a
    0.1 % change moves a crack path and the peak by several %), so the base columns the score projects out are
    mostly jitter; the plane averages it over the runs. Used where it resolves every slope at least as well as a
    forward difference at the parameter's step does (the slopes' variance factor diag((XᵀX)⁻¹) ≤ 2/step², with at
    least p + 2 runs; the difference points themselves are among the runs, so a plane through more runs can only
    do better, up to the response's curvature within ``radius``). Returns (J, a, runs in the plane, "plane"), or
    the fit's own finite-difference (J, r, n, "finite differences"). No runs."""
    c = fit.theta
    seen = {}
    for m, q in prob.archive:
        if (m == fit.model.string and q.ok and q.r.size == fit.point.r.size
                and np.max(np.abs(q.theta - c)) <= radius + 1e-12):
            seen.setdefault(tuple(np.round(q.theta, 12)), q)
    pts = [rescore(prob, q) for q in seen.values()]
    if len(pts) >= fit.k + 2:
        a, J, _, XtXi, _ = _surface(pts, c)
        fd = np.array([2.0 / p.step ** 2 for p in fit.model.params])
        if np.all(np.isfinite(J)) and np.all(np.diag(XtXi)[1:] <= fd * (1 + 1e-9)):
            return J, a, len(pts), "plane"
    return fit.J, fit.point.r, len(pts), "finite differences"


def _score(prob, fit, tokens, log=None):
    """Score every candidate token at the current fit: one batch of runs (one per new parameter and
    specimen, at its screening step: :func:`screen_step`). The base columns are the current model's smoothed
    response (:func:`smooth_jacobian`), and a candidate's column is its run against that plane's value at the
    fit (not against the fit's own run, whose jitter the column would otherwise carry with the opposite sign
    and, regressed on the fit's residual, explain). Returns {token: dict} with model, θ at the null, extended
    Jacobian, GN start, statistics."""
    J0, ref, n_plane, how = smooth_jacobian(prob, fit)
    # the residual scored: the plane's value at the fit (the runs' jitter averaged) where the runs determine one
    r0 = ref if SCORE_ON_PLANE else fit.point.r
    prob.score_base = {"jacobian": how, "runs": n_plane, "radius": SMOOTH_RADIUS}
    N = r0.size
    out, thetas, owners = {}, [], []
    for tok in tokens:
        m2 = prob.model(fit.model.tokens + [tok])
        th = np.concatenate([fit.theta, m2.null()[fit.k:]])
        lo, hi = m2.bounds()
        cols = []
        for j in range(fit.k, len(m2.params)):
            p = m2.params[j]
            h = screen_step(p, th[j], lo[j], hi[j])
            t = th.copy()
            t[j] += h
            thetas.append((m2, t))
            owners.append((tok, h))
            cols.append(len(thetas) - 1)
        out[tok] = {"model": m2, "theta": th, "cols": cols, "screen_steps": [owners[c][1] for c in cols]}
    # one batch over all candidates (models differ, so group the jobs by model)
    # (a stack's sections are combined per specimen by Problem.points)
    pts = prob.points(thetas, desc="score candidates")
    rss0 = float(r0 @ r0)
    base_pred = _gn_rss(J0, r0)
    rows = _kind_rows(prob, fit.point.results)
    for tok, info in out.items():
        cols, bad = [], []
        for ci in info["cols"]:
            pt = pts[ci]
            h = owners[ci][1]
            if not pt.ok:
                bad.extend(pt.refused)
                continue
            cols.append((pt.r - ref) / h)
        k = len(info["cols"])
        if bad or not cols:
            info.update(score=0.0, k=k, p=1.0, pooled_p=1.0, cl=None, dbic=math.inf,
                        note=f"refused at the null: {bad[:2]}")
            continue
        J2 = np.column_stack([J0] + cols)
        pred = _gn_rss(J2, r0)
        ne = n_eff(prob)
        frac = max(base_pred - pred, 0.0) / max(rss0, 1e-300)
        score = ne * frac  # N·R² of the residual on the new columns (Rao's score / LM statistic)
        delta = np.linalg.lstsq(J2, -r0, rcond=None)[0]
        lo, hi = info["model"].bounds()
        start = np.clip(info["theta"] + delta, lo, hi)
        info.update(J=J2, score=score, k=k, p=float(stats.chi2.sf(score, k)),
                    dbic=ne * math.log(max(1.0 - frac, 1e-12)) + k * math.log(ne), start=start, rss0=rss0, note="")
        info["pooled_p"] = info["p"]
        eff = E.make(tok, prob.ds)
        cl = condition_level(prob, rows, r0, J0, cols, eff.kinds)
        info["cl"] = cl
        # the signature gate's test, on the effect's gate kinds when it names others (Effect.gate_kinds)
        info["cl_gate"] = (condition_level(prob, rows, r0, J0, cols, eff.gate_kinds)
                           if eff.gate_kinds is not None and tuple(eff.gate_kinds) != tuple(eff.kinds) else cl)
        if cl is not None:  # the test on the kinds the signature names replaces the pooled score's p
            info["p"] = cl["p"]
    return out


def estimate_fine_jitter(prob, fit, step=FINE_STEP, desc="base"):
    """The runs' own jitter at tiny perturbations: two runs at θ ± ``step`` (alternate signs per parameter) and
    the fit's run give the second difference e = (r₊ + r₋)/2 − r₀ per component, SD √(mean e² / 1.5) (percent).
    The calibration's probe (fitting.estimate_jitter, ±0.1) also carries the response's curvature over ±10 %:
    measured on the planted mortar:ageing_h set, pre-peak 11 % there against 2.9 % from runs at ×(1 ± 1e-3) of
    the same base (peak load 3.9 against 4.9 %), so a floor at the coarse probe hid a pre-peak trend of ±4 %
    across the conditions. 2 runs per specimen. Sets ``prob.noise.jitter_fine``; None when a run is refused."""
    probe = jitter_probe(prob, fit.model, fit.point, step, desc=f"{desc}: fine jitter probe")
    if probe is None:
        return None
    jit = probe[1]
    prob.noise.jitter_fine = jit
    return jit


def _cl_jitter(prob):
    """The condition-level tests' jitter floor per component (percent): the fine probe's where measured."""
    return getattr(prob.noise, "jitter_fine", None) or prob.noise.jitter or {}


def _kind_rows(prob, results):
    """(specimen index, component) of every row of the weighted residual vector."""
    spec, comp = [], []
    for s, (ms, r) in enumerate(zip(prob.ds.specimens, results)):
        parts = prob.test.residual_parts(ms, r)
        for c in prob.test.components:
            spec.extend([s] * len(parts[c]))
            comp.extend([c] * len(parts[c]))
    return np.array(spec), np.array(comp, dtype=object)


def _kind_means(rows, kinds, M):
    """Per specimen and kind: the mean of the rows of M (N × m) → (S·|kinds|) × m, kind-major."""
    spec, comp = rows
    S = int(spec.max()) + 1 if spec.size else 0
    out = []
    for q in kinds:
        for s in range(S):
            idx = np.flatnonzero((spec == s) & (comp == q))
            out.append(M[idx].mean(axis=0) if idx.size else np.full(M.shape[1], np.nan))
    return np.array(out)


def condition_level(prob, rows, r0, J0, cols, kinds):
    """The condition-level F test of a condition/interface effect on the residual kinds its signature names.

    The unit of a condition effect is the condition (the specimens of one condition share it): on each named
    kind q the per-specimen mean residual a_sq (and the Jacobian's rows likewise) is scaled by the scatter of
    the residual between replicate specimens of one condition, s_q² = Σ_s (a_sq − ā_g(s)q)² / (S − G) (at least
    the runs' jitter), the same unit as the rheology's specimen-level test (diagnose.ranking). With RSS_cur the
    kind-level residual after the current model's own columns and RSS_new after those plus the effect's,
    F = (RSS_cur − RSS_new) / k on (k, S − G). Returns a dict (with ``a``, ``X``, ``w`` for the refit's
    check), or None when the test does not apply (no named kinds, or fewer than 2 replicate degrees of freedom)."""
    spec, comp = rows
    S_all = len(prob.ds.specimens)
    # a kind the data do not hold on every specimen (sparse curves: no pre-peak points) is left out
    kinds = [q for q in kinds if q in prob.test.components
             and all(np.any((spec == s) & (comp == q)) for s in range(S_all))]
    groups = list(prob.ds.groups().values())
    S, G = len(prob.ds.specimens), len(groups)
    dfw = S - G
    if not kinds or dfw < 2:
        return None
    a = _kind_means(rows, kinds, r0[:, None])[:, 0]
    X = _kind_means(rows, kinds, np.column_stack([J0] + list(cols)))
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(X))):
        return None
    gid = np.empty(S, int)
    for g, idx in enumerate(groups):
        gid[idx] = g
    jit = _cl_jitter(prob)
    w, s2 = [], {}
    for i, q in enumerate(kinds):
        aq = a[i * S:(i + 1) * S]
        dev = aq - np.array([aq[gid == g].mean() for g in gid])
        floor = (jit.get(q, 0.0) / prob.scales[q]) ** 2
        s2[q] = max(float(dev @ dev) / dfw, floor, 1e-12)
        w.extend([1.0 / math.sqrt(s2[q])] * S)
    w = np.array(w)
    aw, Xw = a * w, X * w[:, None]
    k0 = J0.shape[1]
    rss_cur = _gn_rss(Xw[:, :k0], aw)
    rss_new = _gn_rss(Xw, aw)
    k = X.shape[1] - k0
    F = max(rss_cur - rss_new, 0.0) / max(k, 1)
    n = a.size
    return {"kinds": kinds, "F": float(F), "df": [int(k), int(dfw)], "p": float(stats.f.sf(F, k, dfw)),
            "rss_cur": float(rss_cur), "rss_new": float(rss_new), "n_specimens": S, "n_conditions": G,
            "predicted_delta_bic": float(n * math.log(max(rss_new, 1e-300) / max(rss_cur, 1e-300)) + k * math.log(n)),
            "scatter_pct": {q: float(math.sqrt(s2[q]) * prob.scales[q]) for q in kinds},
            "w": w, "_a": a, "_X": X, "_k0": k0, "_gid": gid}


def _within(prob, cl, a):
    """Per kind, the within-condition variance of the kind-level residual ``a`` (at least the run jitter)."""
    S, dfw = cl["n_specimens"], cl["df"][1]
    gid = cl["_gid"]
    jit = _cl_jitter(prob)
    w = []
    for i, q in enumerate(cl["kinds"]):
        aq = a[i * S:(i + 1) * S]
        dev = aq - np.array([aq[gid == g].mean() for g in gid])
        s2 = max(float(dev @ dev) / dfw, (jit.get(q, 0.0) / prob.scales[q]) ** 2, 1e-12)
        w.extend([1.0 / math.sqrt(s2)] * S)
    return np.array(w)


def refit_condition_level(prob, rows, cl, r_new, dk):
    """The condition-level F test of a refit, on its own runs: the kind-level residual the refit leaves against
    the current model's best on those kinds (its own columns, linearised), both scaled by the within-condition
    scatter of the refit's residual (the pure error under the larger model, as an F test's denominator is:
    the current model's within-condition scatter still holds the effect's specimen-by-specimen part, which the
    refit reproduces on each specimen's own microstructure). F on (k, S − G); the BIC on the same units."""
    a_new = _kind_means(rows, cl["kinds"], r_new[:, None])[:, 0]
    w = _within(prob, cl, a_new)
    rss_new = float(np.sum((a_new * w) ** 2))
    rss_cur = _gn_rss(cl["_X"][:, :cl["_k0"]] * w[:, None], cl["_a"] * w)
    F = max(rss_cur - rss_new, 0.0) / max(dk, 1)
    n = a_new.size
    return {"kinds": list(cl["kinds"]), "F": float(F), "df": [int(dk), cl["df"][1]],
            "p": float(stats.f.sf(F, dk, cl["df"][1])), "rss_cur": float(rss_cur), "rss_new": rss_new,
            "delta_bic": float(n * math.log(max(rss_new, 1e-300) / max(rss_cur, 1e-300)) + dk * math.log(n)),
            "scatter_pct": {q: float(prob.scales[q] / w[i * cl["n_specimens"]]) for i, q in enumerate(cl["kinds"])}}

def condition_level_start(info, lo, hi):
    """The refit's start that the condition-level test points to: the effect's part of the weighted
    least-squares step of the test's linearisation (the kind-level residual on the current model's columns and
    the effect's), the base factors held (``profile_scan`` re-matches them), clipped to the bounds; None without
    a condition-level test or when it leaves the effect at its null."""
    cl = info.get("cl")
    if cl is None or "_X" not in cl:
        return None
    w = cl["w"]
    step = np.linalg.lstsq(cl["_X"] * w[:, None], -cl["_a"] * w, rcond=None)[0]
    k0 = cl["_k0"]
    step[:k0] = 0.0  # the base factors stay: profile_scan re-matches them at the point
    th = np.clip(info["theta"] + step, lo, hi)
    if not np.all(np.isfinite(th)) or np.allclose(th[k0:], info["theta"][k0:]):
        return None
    return th


def profile_scan(prob, model, thetas, desc="scan", n_match=PROFILE_MATCH):
    """The candidate's scan points, each with the base factors re-matched: ([Point] as scanned, [Point]
    profiled). An effect that moves the mean peak load or the pre-peak slope (a weaker interface lowers every RAP
    specimen's peak) is confounded with ``stiffness`` and ``strength``, which the current fit set without it: at
    the current fit's base factors a scan point pays for the mean shift it adds and looks worse than the null
    even at the planted value. At each scan point the two moments the calibration's start matches (mean ln peak
    ratio, mean ln pre-peak slope ratio: :func:`~diagnose.dem.fitting.scaling_start`) are matched again by
    ``n_match`` secant steps on (ln stiffness, ln strength) — a profile of the fit along the candidate's own
    parameters, all scan points in one batch per step; the best point of each (lowest RSS) is returned."""
    pts = prob.evaluate(model, thetas, desc=f"{desc}: scan") if thetas else []
    names = model.names
    if not pts or "stiffness" not in names or "strength" not in names:
        return pts, list(pts)
    js, jt = names.index("stiffness"), names.index("strength")
    lo, hi = model.bounds()
    best, cur, mom, B = list(pts), list(pts), [None] * len(pts), [None] * len(pts)
    for i, p in enumerate(pts):
        if p.ok:
            mom[i], which = _moments(prob, p)
            B[i] = np.array([[0.0, 1.0], [1.0, 0.0]]) if which == "slope" else np.array([[0.0, 1.0], [-1.0, 1.0]])
    for it in range(n_match):
        idx, new = [], []
        for i, p in enumerate(cur):
            if mom[i] is None or np.max(np.abs(mom[i])) < START_TOL:
                continue
            t = secant_step(B[i], mom[i], p.theta, js, jt, lo, hi)
            if t is None:
                continue
            idx.append(i)
            new.append(t)
        if not new:
            break
        for i, t, q in zip(idx, new, prob.evaluate(model, new, desc=f"{desc}: profile {it + 1}")):
            if not q.ok:
                mom[i] = None
                continue
            mn = _moments(prob, q)[0]
            B[i] = broyden_update(B[i], cur[i].theta, t, mom[i], mn, js, jt)
            cur[i], mom[i] = q, mn
            if q.rss < best[i].rss:
                best[i] = q
    return pts, best


def condition_level_accepts(ci):
    """A refit passes the condition-level route of the acceptance (``run_ladder``): its condition-level test on
    its own runs passes the pooled gates' levels (BIC below −BIC_MARGIN, F p < F_ALPHA) and its pooled BIC falls.
    (The ladder offers the route only to refits tested on their signature's own kinds: an effect gated on every
    kind, ``Effect.gate_kinds``, has its evidence pooled already.)"""
    from ..ranking import BIC_MARGIN

    cl = ci.get("condition_level_refit")
    return (cl is not None and cl.get("delta_bic", math.inf) < -BIC_MARGIN and cl["p"] < F_ALPHA
            and ci.get("delta_bic") is not None and ci["delta_bic"] < 0)


def accepted_on_text(ci):
    """The JSON row's and the verdict's words for a refit accepted on the condition-level route."""
    cl = ci["condition_level_refit"]
    return (f"the condition level: its refit lowers the condition-level residual on {', '.join(cl['kinds'])} "
            f"{cl['rss_cur']:.3g} -> {cl['rss_new']:.3g} (BIC {cl['delta_bic']:+.1f}, F p = {cl['p']:.2g}); "
            f"pooled BIC {ci['delta_bic']:+.1f}")


#: the accepted refit of a multi-parameter effect is tried further along its own direction, at these multiples of
#: its parameters' distance from their nulls (:func:`extend_refit`)
EXTEND_MULTS = (1.5, 2.0)
#: ... for effects with at least this many parameters: a one-parameter effect's start scan runs along its own axis
#: at several steps (SCAN_STEPS), a multi-parameter one's along the diagonal or the linear step only
EXTEND_MIN_PARAMS = 2


def extend_refit(prob, fit, chosen, info, rows, cand, *, mults=None, max_iter=MAX_ITER, log=None):
    """The accepted refit of an effect with several parameters, tried further along its own direction: its
    parameters at ``mults`` × their distance from the null, each point with the base factors re-matched
    (:func:`profile_scan`); from the best, if it beats the refit, Levenberg–Marquardt again. The refit starts from
    the scan's diagonal or the condition-level regression's linear step, both taken at the null, and a trend's
    response is not linear in it: measured on the hidden bench's mortar × 3 set, the refit ended at a 0.0142,
    b 0.0139, c 0.0048 /h (planted 0.0275, 0.0275, 0.0101; RSS 111.8) with its Broyden iterations spent, where
    the point at 2 × (0.0285, 0.0278, 0.0096) profiles to RSS 94.7. The gates were passed by the refit as it was;
    this only moves its end point (and its reported numbers) where the runs say it is better. Returns ``chosen``
    (the same tuple, or one with the extended fit and its row updated)."""
    mults = EXTEND_MULTS if mults is None else mults
    t, f2, ci = chosen
    m2 = f2.model
    k0 = fit.k
    null = m2.null()
    lo, hi = m2.bounds()
    pts = []
    for mult in mults:
        th = f2.theta.copy()
        th[k0:] = null[k0:] + mult * (f2.theta[k0:] - null[k0:])
        pts.append(np.clip(th, lo, hi))
    held, prof = profile_scan(prob, m2, pts, desc=f"extend +{t}")
    best = min((q for q in prof + held if q.ok), key=lambda q: q.rss, default=None)
    rec = {"multiples": list(mults), "rss_refit": f2.rss,
           "scan": [{"factors": m2.public(b.theta), "profiled_rss": (b.rss if b.ok else None)} for b in prof]}

    def unused(**why):  # the refit as it was stands; its row says what the extension found
        rec.update(used=False, **why)
        cand[t]["extended"] = ci["extended"] = rec
        return chosen

    if best is None or not best.rss < f2.rss:
        return unused()
    try:
        f3 = levenberg_marquardt(prob, m2, best.theta, start=best, J0=f2.J, max_iter=max_iter, log=log,
                                 desc=f"extend +{t}", broyden=True)
    except Exception as e:  # noqa: BLE001 - the refit as it was stands
        return unused(error=f"{type(e).__name__}: {e}")
    if not f3.rss < f2.rss:
        return unused()
    ne = n_eff(prob)
    dk = max(f3.k - fit.k, 1)
    err, _ = prob.errors(f3.point.results)
    dbic, F, F_p = nested_test(fit.rss, fit.k, f3.rss, f3.k, ne)
    new = {**ci, "error": err, "bic": ladder_bic(f3.rss, f3.k, ne), "delta_bic": dbic, "F": F, "F_p": F_p,
           "factors": m2.public(f3.theta)}
    if info.get("cl_gate") is not None:
        new["condition_level_refit"] = refit_condition_level(prob, rows, info["cl_gate"], f3.point.r, dk)
    # the extended point must pass the gates the refit passed: a lower pooled RSS can come with a worse
    # condition-level residual on the signature's kinds
    why = None
    if ci.get("accepted_on"):
        if not condition_level_accepts(new):
            why = "its condition-level test no longer passes the route that accepted the refit"
        else:
            new["accepted_on"] = accepted_on_text(new)
    elif "condition_level_refit" in ci and not new["condition_level_refit"]["p"] < SIGNATURE_ALPHA:
        why = "its condition-level residual no longer passes the signature gate"
    if why:
        return unused(reason=f"the extended point (RSS {f3.rss:.4g}) was set aside: {why}")
    rec.update(used=True, rss=f3.rss, refit_factors=ci["factors"])
    new["extended"] = rec
    cand[t].update(new)
    if log:
        log(f"extend +{t}: RSS {f2.rss:.4g} -> {f3.rss:.4g}")
    return (t, f3, new)


def drop_gates(full_rss, red_rss, k_full, k_red, ne, cl=None):
    """The gates that keep an earlier effect once a later one is in the model (``backward_check``): the same
    gates that accepted it, now between the model with it (``full``) and the model refitted without it
    (``red``). Pooled: the ladder BIC falls by more than ``BIC_MARGIN`` with it and the F test of the residual it
    removes against the residual that remains gives p < ``F_ALPHA``. Condition level (``cl``: its kind-level
    residuals ``rss_full``, ``rss_red`` in units of the within-condition scatter, ``n``, ``dfw``): the same
    levels there, and the pooled BIC falls. Returns (kept, {numbers})."""
    from ..ranking import BIC_MARGIN

    dk = max(k_full - k_red, 1)
    dbic, F, p = nested_test(red_rss, k_red, full_rss, k_full, ne)
    out = {"delta_bic": dbic, "F": F, "F_p": p}
    kept = dbic < -BIC_MARGIN and p < F_ALPHA
    if cl is not None:
        n, dfw = cl["n"], cl["dfw"]
        Fc = max(cl["rss_red"] - cl["rss_full"], 0.0) / dk
        pc = float(stats.f.sf(Fc, dk, dfw))
        dbc = float(n * math.log(max(cl["rss_full"], 1e-300) / max(cl["rss_red"], 1e-300)) + dk * math.log(n))
        out["condition_level"] = {"kinds": list(cl["kinds"]), "F": float(Fc), "p": pc, "delta_bic": dbc,
                                  "rss_with": float(cl["rss_full"]), "rss_without": float(cl["rss_red"])}
        kept = kept or (dbc < -BIC_MARGIN and pc < F_ALPHA and dbic < 0)
    return kept, out


def _cl_pair(prob, rows, cl, full, red):
    """The condition-level residuals of the model with an effect (``full``, its own runs) and without it
    (``red``: its linearised best on those kinds, its own Jacobian's columns — as the acceptance scores the
    current model, :func:`refit_condition_level`), both scaled by the within-condition scatter of the larger
    model's: the ``cl`` argument of :func:`drop_gates`."""
    a_full = _kind_means(rows, cl["kinds"], full.point.r[:, None])[:, 0]
    a_red = _kind_means(rows, cl["kinds"], red.point.r[:, None])[:, 0]
    X_red = _kind_means(rows, cl["kinds"], red.J)
    w = _within(prob, cl, a_full)
    return {"kinds": cl["kinds"], "rss_full": float(np.sum((a_full * w) ** 2)),
            "rss_red": _gn_rss(X_red * w[:, None], a_red * w), "n": a_full.size, "dfw": cl["df"][1]}


def backward_check(prob, fit, earlier, cl_of, *, max_iter=MAX_ITER, log=None):
    """Backward elimination after a later effect is accepted: each effect accepted at an earlier step is refitted
    *out* of the current model (the other parameters from the current fit, the base factors re-matched by the
    profile scan, then Levenberg–Marquardt), and kept only if the model with it still passes the gates that
    accepted it (:func:`drop_gates`, on the pooled units and — for an effect tested at the condition level — on
    its condition-level kinds). Forward selection alone keeps a first effect that took, on the data it saw, the
    pattern of one it had not yet been offered: measured on the hidden bench's friction × 4 set, interface:rap
    (0.50) was named at step 1 — sheng2020's friction is a RAP table, so a friction factor raises the low-RAP
    peaks most, as a weaker RAP interface lowers the high-RAP ones — and friction (× 2.48) at step 2.

    Returns (fit, [test rows]); the fit is the reduced one where an effect is dropped (one at a time, the
    weakest first, then the rest tested again against it)."""
    from ..ranking import BIC_MARGIN

    tests = []
    rows = _kind_rows(prob, fit.point.results)
    ne = n_eff(prob)
    while True:
        cands = [e for e in earlier if e in fit.model.tokens]
        if not cands:
            return fit, tests
        trial = []
        for e in cands:
            toks = [t for t in fit.model.tokens if t != e]
            m_red = prob.model(toks)
            keep = [j for j, nm in enumerate(fit.model.names) if nm in set(m_red.names)]
            th = fit.theta[keep]
            lo, hi = m_red.bounds()
            th = np.clip(th, lo, hi)
            held, prof = profile_scan(prob, m_red, [th], desc=f"drop -{e}")
            p0 = min((q for q in prof + held if q.ok), key=lambda q: q.rss, default=None)
            if p0 is None:
                tests.append({"effect": e, "dropped": False, "reason": "the model without it is refused"})
                continue
            try:
                red = levenberg_marquardt(prob, m_red, p0.theta, start=p0, J0=fit.J[:, keep], max_iter=max_iter,
                                          log=log, desc=f"drop -{e}", broyden=True)
            except Exception as ex:  # noqa: BLE001 - reported; the effect stays
                tests.append({"effect": e, "dropped": False, "reason": f"refit without it failed: {ex}"})
                continue
            cl = cl_of.get(e)
            if cl is not None and red.point.r.size != fit.point.r.size:
                raise RuntimeError(f"backward check of {e}: the model without it has {red.point.r.size} residuals, "
                                   f"the model with it {fit.point.r.size}")
            pair = _cl_pair(prob, rows, cl, fit, red) if cl is not None else None
            kept, nums = drop_gates(fit.rss, red.rss, fit.k, red.k, ne, pair)
            row = {"effect": e, "dropped": not kept, "without": red.model.string,
                   "factors_without": red.model.public(red.theta), "error_without": prob.errors(red.point.results)[0],
                   **nums}
            cl_txt = (f"; condition level BIC {nums['condition_level']['delta_bic']:+.1f}, p = "
                      f"{nums['condition_level']['p']:.2g}" if pair else "")
            row["reason"] = ((f"with {e} the model still passes its gates" if kept else
                              f"the later effects explain what {e} had taken") +
                             f" (with it: BIC {nums['delta_bic']:+.1f} against the margin -{BIC_MARGIN:g}, F p = "
                             f"{nums['F_p']:.2g}{cl_txt})")
            trial.append((row, red))
            tests.append(row)
            if log:
                log(f"drop test -{e}: {'dropped' if not kept else 'kept'} (BIC with it {nums['delta_bic']:+.1f})")
        out = [(r, red) for r, red in trial if r["dropped"]]
        if not out:
            return fit, tests
        row, red = max(out, key=lambda x: x[0]["delta_bic"])  # the weakest first
        for r, _ in out:
            if r is not row:
                r["dropped"] = False
                r["reason"] = (f"kept for now: {row['effect']} was dropped first (the weakest) and the rest are "
                               f"tested again without it; this test: {r['reason']}")
        fit = refresh_jacobian(prob, red, desc=f"-{row['effect']}: Jacobian")
        rows = _kind_rows(prob, fit.point.results)
        earlier = [e for e in earlier if e != row["effect"]]


def after_acceptance(prob, fit, accepted, cl_of, *, max_iter=MAX_ITER, log=None):
    """The backward check after the step that accepted ``accepted[-1]``: every earlier effect is refitted out
    (:func:`backward_check`); where one is dropped, the step's own effect is tested the same way against the
    model left, because the gates that accepted it compared it with a model that held the dropped one (the
    reviewer's case: a later effect accepted beside an earlier one that it then replaces must still earn its
    place against what remains). Returns (fit, [test rows], the step's own row last where it was tested)."""
    fit, tests = backward_check(prob, fit, accepted[:-1], cl_of, max_iter=max_iter, log=log)
    if any(r["dropped"] for r in tests):
        fit, again = backward_check(prob, fit, accepted[-1:], cl_of, max_iter=max_iter, log=log)
        for r in again:
            r["retest"] = True
            r["reason"] = f"tested again after the drop: {r['reason']}"
        tests = tests + again
    return fit, tests


def _with_twins(prob, fit, sc, at_res, cand, refits, log=None):
    """The refits with every twin-profile test (:func:`diagnose.dem.twins.twin_refits`) in place of the same
    candidate's Levenberg–Marquardt refit (kept in its JSON row as ``lm_refit``). Not run where a refit already
    passes the BIC margin, the F test and its signature gate (the step names that one; the post-peak effects
    are tried again at the next step)."""
    from ..ranking import BIC_MARGIN

    if any(ci["delta_bic"] < -BIC_MARGIN and ci["F_p"] < F_ALPHA
           and ci.get("condition_level_refit", {"p": 0.0})["p"] < SIGNATURE_ALPHA for _, _, ci in refits):
        return refits
    tw = twin_refits(prob, fit, sc, at_res, cand, log=log)
    if not tw:
        return refits
    names = {x[0] for x in tw}
    for t, _, ci in refits:
        if t in names:
            cand[t]["lm_refit"] = {k: v for k, v in ci.items() if k in ("delta_bic", "F_p", "factors", "error")}
    for t, _, ci in tw:
        cand[t].update(ci)
    return [x for x in refits if x[0] not in names] + tw


def _gn_rss(J, r):
    """RSS after the (unconstrained) Gauss–Newton step of the linearisation."""
    delta = np.linalg.lstsq(J, -r, rcond=None)[0]
    e = r + J @ delta
    return float(e @ e)


def run_ladder(prob, base_fit, *, refit_top=REFIT_TOP, max_steps=3, exclude=(), max_iter=MAX_ITER, log=None,
               backward=True, polish="auto", include=()):
    if polish not in ("auto", "always", "never"):
        raise ValueError(f"polish must be 'auto', 'always' or 'never', not {polish!r}")
    steps = []
    fit = base_fit
    accepted, cl_of = [], {}  # the effects in the model, in the order accepted; their condition-level tests
    dropped_at = {}  # effect -> the step whose backward check dropped it
    t0 = time.perf_counter()
    # ``max_steps`` counts the effects in the model: a step whose effect the backward check dropped again does
    # not use one up (each dropped effect is excluded from then on, so the loop ends within the library's size)
    # (an effect offered again after its replacement was dropped can be accepted and dropped more than once, so
    # the bound is wide; each such round excludes one more effect for good, and the ladder ends well within it)
    for _ in range(max_steps + 1 + 4 * len(E.known())):
        step = _step(prob, fit, t0)
        steps.append(step)
        t0 = time.perf_counter()
        if len(accepted) >= max_steps:
            step.skipped.append({"effect": "*", "reason": f"max_steps={max_steps} reached"})
            break
        toks, skipped = E.candidates(fit.model.tokens, prob.ds, exclude=exclude, include=include)
        step.skipped = skipped + [{"effect": e, "reason": f"dropped by the backward check at step {k}"}
                                  for e, k in dropped_at.items()]
        if not toks:
            break
        at_scatter = within_scatter(step.error, prob.noise, prob.test.measures)
        res_ratio, at_res = resolution(prob, fit.point.results)
        step.resolution = res_ratio
        # the shortcut "at the scatter" holds only where the fit is also at the runs' own resolution
        at_scatter = at_scatter and at_res
        if not prob.noise.jitter_fine and getattr(prob.test, "jittery", True):  # once, at the calibrated base
            jf = estimate_fine_jitter(prob, fit)
            if log and jf:
                log("base: run jitter at ×(1 ± 1e-3) (%): " + ", ".join(f"{c} {v:.2g}" for c, v in jf.items()))
        sc = _score(prob, fit, toks, log=log)
        # a candidate tested on its signature's kinds is ranked by that test, the others by the pooled BIC
        order = sorted(sc, key=lambda t: (sc[t]["p"] if sc[t]["cl"] is not None else 1.0, sc[t]["dbic"]))
        rows = _kind_rows(prob, fit.point.results)
        cand = {t: {"effect": t, "score": round(sc[t]["score"], 3), "score_df": sc[t]["k"], "score_p": sc[t]["p"],
                    "predicted_delta_bic": (round(sc[t]["dbic"], 3) if math.isfinite(sc[t]["dbic"]) else None),
                    "bic": (step.ladder_bic + sc[t]["dbic"]) if math.isfinite(sc[t]["dbic"]) else None,
                    "error": None, "from": "score step", "refit": False,
                    "pooled_score_p": sc[t]["pooled_p"], "screen_steps": sc[t]["screen_steps"],
                    **({"condition_level": {k: v for k, v in sc[t]["cl"].items() if k != "w" and k[0] != "_"}}
                       if sc[t]["cl"] is not None else {}),
                    **({"note": sc[t]["note"]} if sc[t]["note"] else {})} for t in order}
        # worth a refit: a predicted BIC fall, on the kinds the candidate is tested on where it has that test
        tofit = [t for t in order if math.isfinite(sc[t]["dbic"])
                 and (sc[t]["cl"]["predicted_delta_bic"] if sc[t]["cl"] is not None else sc[t]["dbic"]) < 0][:refit_top]
        # ... and, where the fit is clearly unexplained — its error above the replicate scatter AND its residual
        # above the runs' own resolution — the best-ranked candidates up to refit_top whatever their predicted
        # BIC: a one-run screening column at a kink or through the runs' jitter can predict no fall for an effect
        # that its refit (profile scan, Levenberg–Marquardt on its own runs) finds; the gates decide (measured:
        # the full-size benchmark, base 14.6 % peak error against 7.5 % scatter, interface:rap never refitted)
        clearly_off = (prob.noise.available and not within_scatter(step.error, prob.noise, prob.test.measures)
                       and not at_res)
        if clearly_off:
            tofit += [t for t in order if t not in tofit and math.isfinite(sc[t]["dbic"])][:max(refit_top - len(tofit), 0)]
        step.screening = {**getattr(prob, "score_base", {}), "screen_mult": SCREEN_MULT,
                          "refit_rule": ("clearly above the scatter and the runs' resolution: the top "
                                         f"{refit_top} refitted" if clearly_off else "predicted BIC fall")}
        if at_scatter:
            tofit = [t for t in tofit if sc[t]["p"] < F_ALPHA]
            if not tofit:
                step.candidates = list(cand.values())
                step.rejected = {"effect": order[0] if order else None,
                                 "reason": (f"the error is at the replicate scatter ("
                                            + _scatter_text(prob.test.measures, step.error, prob.noise)
                                            + (f"; every residual component within {SCATTER_FACTOR:g} × the runs' "
                                               "jitter" if getattr(prob.test, "jittery", True) else "") + ") "
                                            f"and no candidate's score is significant (best p = "
                                            f"{sc[order[0]]['p']:.2g} ≥ {F_ALPHA:g})" if order else "no candidates")}
                step.wall_s += time.perf_counter() - t0
                if log:
                    log(f"step {len(steps)}: {fit.model.string}: at the replicate scatter, stop")
                break
        refits = []
        for t in tofit:
            info = sc[t]
            m2 = info["model"]
            p0 = Point(info["theta"], fit.point.r, fit.point.results, [])
            th0, J0 = info["theta"], info["J"]
            # a scan along the candidate's own parameters, in its difference steps from the null (SCAN_STEPS,
            # the current fit's parameters held): an effect with a kink (a weakening interface takes over as the
            # limiting bond) or one seen on a single kind is not found by the pooled Gauss-Newton step from the
            # null; the refit starts from the best point (with a fresh finite-difference Jacobian there)
            lo, hi = m2.bounds()
            scan = []
            for mult in (E.make(t, prob.ds).scan_steps or SCAN_STEPS):
                th = info["theta"].copy()
                for j in range(fit.k, len(m2.params)):
                    th[j] += mult * m2.params[j].step
                th = np.clip(th, lo, hi)
                if np.array_equal(th[fit.k:], info["theta"][fit.k:]) or any(np.array_equal(th, x) for x in scan):
                    continue  # a step clipped onto the null (a bound there) or onto another scan point
                scan.append(th)
            # … and the point the condition-level test's own regression asks for (the Gauss–Newton step on the
            # condition means of the signature's kinds, base factors included): where a multi-parameter effect's
            # direction is not the diagonal its difference steps scan (mortar:COL planted with its stiffness
            # trend × 3 and its strength trend × 1.5: the diagonal's best point was 0.013 against 0.027 planted)
            th_cl = condition_level_start(info, lo, hi)
            if th_cl is not None and not any(np.array_equal(th_cl, x) for x in scan):
                scan.append(th_cl)
            held, prof = profile_scan(prob, m2, scan, desc=f"refit +{t}")
            cand[t]["scan"] = [{"factors": m2.public(a.theta), "rss": (a.rss if a.ok else None),
                                "profiled": m2.public(b.theta), "profiled_rss": (b.rss if b.ok else None)}
                               for a, b in zip(held, prof)]
            best = min((pt for pt in prof if pt.ok), key=lambda pt: pt.rss, default=None)
            if best is not None and best.rss < p0.rss:
                p0, th0, J0 = best, best.theta, None
            try:
                f2 = levenberg_marquardt(prob, m2, th0, start=p0, J0=J0, max_iter=max_iter,
                                         log=log, desc=f"refit +{t}", broyden=True)
            except Exception as e:  # noqa: BLE001 - a candidate that cannot be fitted is reported, not fatal
                cand[t].update(refit=True, refit_error=f"{type(e).__name__}: {e}")
                continue
            err, _ = prob.errors(f2.point.results)
            dk = max(f2.k - fit.k, 1)
            ne = n_eff(prob)
            dbic, F, F_p = nested_test(fit.rss, fit.k, f2.rss, f2.k, ne)
            cinfo = {"refit": True, "from": "refit", "error": err, "bic": ladder_bic(f2.rss, f2.k, ne),
                     "delta_bic": dbic, "n_params": f2.k, "factors": m2.public(f2.theta), "F": F, "F_p": F_p}
            if info.get("cl_gate") is not None:  # reported, and it tells apart candidates that both pass
                cinfo["condition_level_refit"] = refit_condition_level(prob, rows, info["cl_gate"], f2.point.r, dk)
            cand[t].update(cinfo)
            refits.append((t, f2, cinfo))
        # a post-peak effect is tested by its twin profile where the fit is above the runs' resolution
        # (diagnose.dem.twins: jitter-averaged runs, the base re-matched alike); its numbers replace a refit's
        refits = _with_twins(prob, fit, sc, at_res, cand, refits, log)
        step.candidates = list(cand.values())
        # the signature gate: an effect tested on its signature's kinds at the condition level must explain its
        # signature there with its refit's own runs — a pooled gain that the condition-level residual on those
        # kinds does not share is a luckier point of the runs' jitter elsewhere (measured: mortar:rap_pct on
        # a planted-friction set, pooled BIC -23, its condition-level residual 24 -> 40, p = 1)
        off = [x for x in refits if "condition_level_refit" in x[2]
               and not x[2]["condition_level_refit"]["p"] < SIGNATURE_ALPHA]
        for t, _, ci in off:
            cl = ci["condition_level_refit"]
            cand[t]["rejected"] = ci["rejected"] = (
                f"its refit does not explain its signature ({', '.join(cl['kinds'])}) across the "
                f"conditions: condition-level F = {cl['F']:.3g}, p = {cl['p']:.2g} ≥ {SIGNATURE_ALPHA:g} "
                f"(residual {cl['rss_cur']:.3g} -> {cl['rss_new']:.3g})")
        gated = refits
        refits = [x for x in refits if x not in off]
        if not refits:
            if gated:
                step.rejected = {"effect": gated[0][0], "reason": gated[0][2]["rejected"]}
            elif order:
                step.rejected = {"effect": order[0], "reason": (
                    "no candidate's predicted BIC falls, so none was refitted" if not tofit else
                    "no candidate could be refitted")}
            step.wall_s += time.perf_counter() - t0
            break
        # the choice among the refits and the BIC gate are the rheology ladder's (diagnose.ranking.decide:
        # lowest refit BIC; refits within TIE_BIC of it, or with the same error measures, tie and the one with
        # fewest parameters is taken; accepted only if its BIC falls by more than BIC_MARGIN)
        by = {x[0]: x for x in refits}
        rows_ = [{"effect": t, "bic": ci["bic"], "delta_bic": ci["delta_bic"], "n_params": ci["n_params"],
                  "error": ci["error"]} for t, _, ci in refits]
        dec = decide(rows_, from_floor=False)
        tied = [by[dec.chosen]] + [by[t] for t in dec.tie]
        discr = None
        clr = [x for x in tied if "condition_level_refit" in x[2]]
        if (len(clr) > 1 and len(clr) == len(tied)
                and len({tuple(x[2]["condition_level_refit"]["kinds"]) for x in clr}) == 1):
            # effects tested on their signature's kinds are told apart there: the one whose refit leaves the
            # smaller condition-level residual on those kinds (e.g. interface:rap leaves a 0 % RAP condition
            # untouched, strength:COL moves every condition along exp(c·x)); the pooled BIC cannot, as both
            # leave the other kinds alike
            clr.sort(key=lambda x: (x[2]["n_params"], x[2]["condition_level_refit"]["rss_new"]))
            tied = clr
            a, b = clr[0], clr[1]
            discr = (f"{a[0]} chosen over {b[0]}: on the residual kinds their signatures name "
                     f"({', '.join(a[2]['condition_level_refit']['kinds'])}) its refit leaves a condition-level residual of "
                     f"{a[2]['condition_level_refit']['rss_new']:.3g} against {b[2]['condition_level_refit']['rss_new']:.3g} "
                     f"(units of the replicate scatter; the current model leaves {a[2]['condition_level_refit']['rss_cur']:.3g})")
            if a[0] != dec.chosen:  # the gate of the one told apart
                dec = decide([r for r in rows_ if r["effect"] == a[0]], from_floor=False)
        chosen = tied[0]
        # the refit's own evidence over all kinds (its runs, not the linearised score): the shared BIC gate, then
        # the F test of its residual drop against the residual that remains (estimated variance, not a floor)
        gate = chosen[2]["delta_bic"]
        ok = dec.accepted
        why = None if ok else dec.rejected["reason"]
        if ok and not chosen[2]["F_p"] < F_ALPHA:
            ok = False
            why = (f"BIC falls ({gate:+.1f}) but the F test of its residual drop against the residual that "
                   f"remains gives p = {chosen[2]['F_p']:.2g} ≥ {F_ALPHA:g}")
        if not ok:
            # the condition-level route: a condition effect whose evidence lies in one residual kind (mortar:COL
            # in the rise) moves the pooled RSS by that kind's share only — every kind is scaled by the base's
            # own residual (ladder_weights), so no single kind can carry the pooled gates however clear it is.
            # Such a refit is accepted on its condition-level test at the pooled gates' levels (BIC margin,
            # F_ALPHA) on its own runs, if it also lowers the pooled BIC; the Wald z below still applies
            alt = [x for x in refits if condition_level_accepts(x[2]) and sc[x[0]]["cl"] is not None
                   and x[2]["condition_level_refit"]["kinds"] == sc[x[0]]["cl"]["kinds"]]
            if alt:
                alt.sort(key=lambda x: x[2]["condition_level_refit"]["delta_bic"])
                chosen, tied, discr = alt[0], [alt[0]], None
                cl = chosen[2]["condition_level_refit"]
                gate = cl["delta_bic"]
                ok, why = True, None
                chosen[2]["accepted_on"] = cand[chosen[0]]["accepted_on"] = accepted_on_text(chosen[2])
        if ok:
            # the chosen refit's finite-difference Jacobian: its standard errors, and the next step's scores
            f2 = refresh_jacobian(prob, chosen[1], desc=f"+{chosen[0]}: Jacobian")
            z, se = wald_z(f2, fit.k)
            if "wald_z_profile" in chosen[2]:  # a twin-profile test: the profile's own z (diagnose.dem.twins)
                z = chosen[2]["wald_z_profile"]
            chosen[2].update(wald_z=float(z), stderr=se)
            cand[chosen[0]].update(wald_z=chosen[2]["wald_z"], stderr=chosen[2]["stderr"])
            if not z >= WALD_Z:
                ok = False
                why = (f"{'condition-level ' if chosen[2].get('accepted_on') else ''}BIC falls ({gate:+.1f}) but its parameters stay within {WALD_Z:g} "
                       f"standard errors of their null values (largest |z| = {z:.2g}): the gain is the runs' "
                       "jitter, not the effect")
            elif chosen[1].k - fit.k >= EXTEND_MIN_PARAMS and getattr(prob.test, "jittery", True):
                # every gate passed on the refit as it was; its end point may move further along its direction
                chosen = extend_refit(prob, fit, chosen, sc[chosen[0]], rows, cand, max_iter=max_iter, log=log)
                if chosen[2]["extended"].get("used"):
                    f3 = refresh_jacobian(prob, chosen[1], desc=f"+{chosen[0]}: Jacobian (extended)")
                    z3, se3 = wald_z(f3, fit.k)
                    chosen[2].update(wald_z_refit=chosen[2]["wald_z"], wald_z=z3, stderr=se3)
                    cand[chosen[0]].update(wald_z_refit=chosen[2]["wald_z_refit"], wald_z=chosen[2]["wald_z"],
                                           stderr=chosen[2]["stderr"])
        step.wall_s += time.perf_counter() - t0
        if log:
            log(f"step {len(steps)}: {fit.model.string}: best {chosen[0]} dBIC {chosen[2]['delta_bic']:.1f} -> "
                f"{'accept' if ok else 'stop'}")
        if not ok:
            cand[chosen[0]]["rejected"] = why
            step.rejected = {"effect": chosen[0], "reason": why}
            break
        step.accepted = chosen[0]
        step.tie = [] if discr else [x[0] for x in tied[1:]]
        if discr:
            step.discrimination = discr
        cand[chosen[0]]["accepted"] = True
        for x in tied[1:]:
            cand[x[0]]["tie_with" if not discr else "told_apart_from"] = chosen[0]
        fit = chosen[1]
        accepted.append(chosen[0])
        # the drop test's condition-level route only where acceptance offered one (a refit tested on its
        # signature's own kinds; friction and softening gate on every kind and have their evidence pooled)
        info_c = sc[chosen[0]]
        cl_of[chosen[0]] = (info_c.get("cl_gate") if info_c.get("cl") is not None and info_c.get("cl_gate") is not None
                            and list(info_c["cl_gate"]["kinds"]) == list(info_c["cl"]["kinds"]) else None)
        if len(accepted) >= 2 and backward:
            fit, step.drop_tests = after_acceptance(prob, fit, accepted, cl_of, max_iter=max_iter, log=log)
            for r in step.drop_tests:
                if r["dropped"]:
                    accepted.remove(r["effect"])
                    exclude = tuple(exclude) + (r["effect"],)  # not offered again
                    dropped_at[r["effect"]] = len(steps) - 1
            if any(r["dropped"] and r.get("retest") for r in step.drop_tests):
                # the step's own effect, tested again against the model left, was dropped too: the earlier
                # effects it had replaced at this step earned their place against the model before it, so they
                # are offered again (the reviewer's case: else the model could end with neither)
                back = [r["effect"] for r in step.drop_tests if r["dropped"] and not r.get("retest")]
                exclude = tuple(x for x in exclude if x not in back)
                for e in back:
                    dropped_at.pop(e, None)
        # the polish where the step's end point came from a continuation on a Jacobian carried over from another
        # point: the extension's (from the refit's) and the model left by a drop (the full model's columns); a
        # plain refit ends on its own Broyden iterations from its own scan (measured: on the full-size bench the
        # polish of the interface:rap refit lowered nothing and its 45 runs changed the next step's screening
        # plane into a 126-run refit, 13.1 -> 15.6 min)
        carried = (chosen[2].get("extended", {}).get("used") or any(r["dropped"] for r in step.drop_tests))
        if polish == "always" or (polish == "auto" and carried):
            fit, step.polish = polish_fit(prob, fit, max_iter=max_iter, log=log)
        t0 = time.perf_counter()
    else:  # the bound reached right after an acceptance: the last model still gets its step (final_model reads it)
        step = _step(prob, fit, t0)
        step.skipped.append({"effect": "*", "reason": "the ladder's step bound reached"})
        steps.append(step)
    return steps


def polish_fit(prob, fit, *, max_iter=MAX_ITER, log=None):
    """The accepted model taken to its own optimum before the next step scores anything (where its end point came
    from a continuation on a carried-over Jacobian: ``run_ladder``): Levenberg–Marquardt
    from the accepted refit (its fresh Jacobian, Broyden after), kept where it lowers the RSS (its Jacobian then
    refreshed). A refit whose iterations ran out leaves part of its own model's misfit, and the next step's
    candidate refit, whose Levenberg–Marquardt moves every parameter, is credited with finishing that
    convergence: measured on the hidden bench's mortar × 3 set, `friction` (× 1.35, not planted) passed the gates
    at step 2 with ΔBIC −9.7, F p = 6e-4, z 3.19 after a mortar refit that had stopped at 8.0 % peak-load error.
    Returns (fit, {what was done})."""
    try:
        f = levenberg_marquardt(prob, fit.model, fit.theta, start=fit.point, J0=fit.J, max_iter=max_iter, log=log,
                                desc=f"polish {fit.model.string}", broyden=True)
    except Exception as e:  # noqa: BLE001 - the accepted fit stands
        return fit, {"used": False, "error": f"{type(e).__name__}: {e}"}
    info = {"rss_accepted": fit.rss, "rss": f.rss, "iterations": f.iterations}
    if not f.rss < fit.rss * (1.0 - 1e-9):
        return fit, {**info, "used": False}
    f = refresh_jacobian(prob, f, desc=f"polish {fit.model.string}: Jacobian")
    if log:
        log(f"polish {fit.model.string}: RSS {fit.rss:.4g} -> {f.rss:.4g}")
    return f, {**info, "used": True, "factors": f.model.public(f.theta)}


def diagnose_dem(curves=None, specimens_dir=None, *, params=None, preset=None, dataset=None, specimens=None,
                 runner=None, cache=None, scheduler=None, progress=True, exclude=(), refit_top=REFIT_TOP, max_steps=3,
                 max_iter=MAX_ITER, log=None, test="itt", itt_options=None, backward=True, polish="auto",
                 include=()):
    """Calibrate the base (``stiffness``, ``strength``) and climb the ladder; a :class:`DemDiagnosis`.

    Arguments as :func:`~diagnose.dem.fitting.calibrate`; ``exclude``: effect names never tried;
    ``include``: opt-in effect names to offer too (``bridging``); ``refit_top``: candidates refitted per step; ``max_steps``: effects in the final model at most;
    ``backward``: the backward check after each later acceptance (:func:`after_acceptance`); ``polish``: "auto"
    (where a step's end point came from a carried-over Jacobian), "always" or "never" (:func:`polish_fit`).
    """
    from .protocol import read_itt_curves

    t0 = time.perf_counter()
    ds = dataset if dataset is not None else read_itt_curves(curves, specimens_dir, specimens=specimens, test=test)
    for opt, xs in (("--exclude", exclude), ("--include", include)):
        E.check_names(xs, opt, ds)
    test_ = get_test(ds.test, itt_options=itt_options)
    start = load_start(params, preset, test_)
    own = runner is None
    runner = runner or Runner(cache=cache, scheduler=scheduler, progress=progress)
    try:
        prob = Problem(ds, start, runner, test=test_, log=log)
        model = prob.model(list(getattr(test_, "base", BASE)))
        th0, p0, _ = scaling_start(prob, model, model.null(), log=log, desc="base")
        if getattr(test_, "jittery", True):
            estimate_jitter(prob, model, p0, log=log, desc="base")
            p0 = rescore(prob, p0)
        # Levenberg–Marquardt for the base (not calibrate's response surface: the ladder's score columns and gates are
        # built on its Jacobian; measured: on the planted interface:rap set the surface's base left interface:rap at
        # score p = 0.83, the LM base names it, error 15.6 → 4.9 %)
        base = levenberg_marquardt(prob, model, th0, start=p0, max_iter=max_iter, log=log, desc="base")
        base = ladder_weights(prob, base)
        steps = run_ladder(prob, base, refit_top=refit_top, max_steps=max_steps, exclude=tuple(exclude),
                           max_iter=max_iter, log=log, backward=backward, polish=polish, include=tuple(include))
    finally:
        if own:
            runner.close()
    d = DemDiagnosis(prob, steps)
    d.options = {"refit_top": refit_top, "max_steps": max_steps, "exclude": list(exclude), "include": list(include),
                 "backward_check": bool(backward), "polish": polish}
    from .verdict import verdict

    d.verdict = (getattr(prob.test, "verdict", None) or verdict)(d)
    d.wall_s = time.perf_counter() - t0
    return d
