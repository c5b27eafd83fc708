"""Calibration of the DEM against measured curves: named factors fitted in log space by Levenberg–Marquardt
on finite-difference Jacobians, with the posterior covariance of the fit.

A *model* is a list of effect tokens (``["stiffness", "strength", "interface:rap"]``): each maps its
parameters onto the start parameter set (:mod:`diagnose.dem.effects`). The residual vector stacks, over the
measured specimens, the load error at every measured displacement (% of that specimen's measured peak), the
peak-load error (%) and the displacement-at-peak error (%), each divided by its replicate scale (the
scatter of replicates, :func:`~diagnose.dem.protocol.itt_noise`).

The fit starts from :func:`scaling_start`: the mean log peak-load and pre-peak-slope ratios over the specimens
matched by a secant Newton iteration (robust to the runs' jitter, which swamps a step-0.1 finite-difference
Jacobian far from the optimum). One iteration solves (JᵀJ + λ·diag JᵀJ) δ = −Jᵀr, runs the trial point on every specimen, and — when it
lowers the residual — the n forward-difference columns around it: n+1 runs per specimen per iteration, all
in one parallel batch when the cluster has the workers for it (``speculative``). The covariance
s²(JᵀJ)⁻¹ at the optimum (s² = RSS/(N − p)) gives each factor's standard error and the correlation
matrix: the Laplace (Gaussian) approximation of the posterior that a sequential Monte-Carlo calibration
such as GrainLearning samples with hundreds of runs, here from tens.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from asphalt_dem.fileio import finite_json
from asphalt_dem.errors import InputError

from . import effects as E
from .protocol import get_test
from .runner import Job, Runner

MAX_ITER = 8
#: relative RSS drop below which an accepted step ends the fit
RTOL = 2e-3
LAMBDA0 = 1e-2
#: a step predicted to lower the noise-weighted RSS by less than this × the residual variance per point
#: (at most 1) is not worth its runs
CHI2_TOL = 0.5


def bond_info(ms, start, settings, section=0):
    """The run's bond radius per class (m), thickness and RAP content, as the ITT's System computes them
    (geometry only; cached on the measured specimen). ``section``: which of a stack's sections (each has its own
    geometry, so its own bond radii)."""
    key = (settings["thickness_mm"], settings.get("itt_options", {}).get("strip_fraction", 0.1), int(section))
    cache = getattr(ms, "_bond_cache", None)
    if cache is None:
        cache = ms._bond_cache = {}
    if key not in cache:
        import copy

        from dem2d.engine import System
        from dem2d.itt import flatten_caps

        sections = ms.sections() if hasattr(ms, "sections") else [(ms.spec, "", "")]
        s = copy.copy(sections[int(section)][0])
        s.thickness_mm = float(settings["thickness_mm"])
        sy = System(flatten_caps(s, key[1]), start, threads=1, check_dt=False)
        cache[key] = {"r_bond_m": [float(x) for x in sy.r_bond], "thickness_m": sy.thickness,
                      "rap_pct": float(sy.rap_pct)}
    return cache[key]


class Problem:
    """A measured dataset, its virtual test, the start parameters and the runner: evaluates models."""

    def __init__(self, dataset, start_params, runner, test=None, log=None):
        self.ds = dataset
        self.test = test or get_test(dataset.test)
        self.start = start_params
        self.runner = runner
        self.noise = self.test.noise(dataset)
        self.scales = self.noise.scales
        self.settings = [self.test.settings(ms) for ms in dataset.specimens]
        #: each specimen's section runs' settings (one for a single section; a stack through the thickness: one per
        #: section, :meth:`ITT.section_settings`)
        self.section_settings = [self._section_settings(ms, st) for ms, st in zip(dataset.specimens, self.settings)]
        self.log = log
        #: every Point evaluated on this problem, as (model string, Point): the response-surface fit reads them
        self.archive = []

    def model(self, tokens):
        return Model(tokens, self.ds)

    def _section_settings(self, ms, st):
        n = getattr(ms, "n_sections", 1)
        if n == 1:
            return [st]
        if not hasattr(self.test, "section_settings"):
            raise InputError(f"specimen {ms.specimen} is a stack of {n} sections, which the virtual test "
                             f"'{self.test.name}' does not run", path=self.ds.where, field="--specimens",
                             fix="give one DEM specimen per measured specimen for this test")
        return self.test.section_settings(ms)

    def jobs(self, model, theta):
        """The runs of one parameter point: one Job per section of every measured specimen (a single section: one
        per specimen), each section resolved on its own bond geometry. :meth:`combine` folds their results back
        into one result per specimen."""
        out = []
        for ms, sts in zip(self.ds.specimens, self.section_settings):
            secs = ms.sections() if hasattr(ms, "sections") else [(ms.spec, "", ms.spec_hash)]
            for k, ((spec, _, h), st) in enumerate(zip(secs, sts)):
                cond = ms.conditions
                if model.needs_bond:
                    cond = {**cond, "_bond": bond_info(ms, self.start, st, section=k)}
                p = model.resolved(self.start, theta, cond)
                out.append(Job(spec, h, p, st, self.test.name))
        return out

    @property
    def runs_per_point(self):
        return sum(len(s) for s in self.section_settings)

    def combine(self, results):
        """Section run results in :meth:`jobs` order → one result per measured specimen (a stack's sections
        combined by :func:`~diagnose.dem.protocol.stack_results`: parallel slices, peak and displacement at peak
        from the combined curve, refused if any section was)."""
        from .protocol import combine_sections

        return combine_sections(results, [len(sts) for sts in self.section_settings])

    def points(self, pairs, desc="DEM runs"):
        """[Point] for each (model, θ) in ``pairs``, every run in one batch (not archived: :meth:`evaluate`)."""
        jobs, spans = [], []
        for model, th in pairs:
            js = self.jobs(model, th)
            spans.append((len(jobs), len(jobs) + len(js)))
            jobs.extend(js)
        res = self.runner.run(jobs, desc=desc)
        out = []
        for (a, b), (model, th) in zip(spans, pairs):
            rs = self.combine(res[a:b])
            bad = [(ms.specimen, r.get("reason", "")) for ms, r in zip(self.ds.specimens, rs) if r.get("status") != "ok"]
            if bad:
                out.append(Point(np.array(th, float), None, rs, bad))
                continue
            r = np.concatenate([self.test.residuals(ms, x, self.scales) for ms, x in zip(self.ds.specimens, rs)])
            out.append(Point(np.array(th, float), r, rs, []))
        return out

    def evaluate(self, model, thetas, desc="DEM runs"):
        """[Point] for each θ in ``thetas``, all runs in one batch."""
        out = self.points([(model, th) for th in thetas], desc=desc)
        self.archive.extend((model.string, p) for p in out if p.ok)
        return out

    def errors(self, results):
        return self.test.errors(self.ds, results)


@dataclass
class Point:
    theta: np.ndarray
    r: np.ndarray | None  # weighted residuals (None: refused)
    results: list
    refused: list  # [(specimen, reason)]

    @property
    def ok(self):
        return self.r is not None

    @property
    def rss(self):
        return float(self.r @ self.r) if self.ok else math.inf


class Model:
    """Effect tokens → parameters; ``resolved(start, θ, conditions)`` is a run's parameter set."""

    def __init__(self, tokens, dataset):
        self.tokens = list(dict.fromkeys(tokens))
        self.effects = [E.make(t, dataset) for t in self.tokens]
        for e in self.effects:
            why = E.not_applicable(e, dataset)
            if why:
                raise InputError(f"effect {e.token} does not apply to these data: {why}",
                                 path=dataset.where, field=e.column or e.token,
                                 fix=(f"give specimens at several values of {e.column}" if e.takes_column else
                                      "fit it only on data where it can act"))
        self.params = [p for e in self.effects for p in e.params]
        self.names = [p.name for p in self.params]
        if len(set(self.names)) != len(self.names):
            raise InputError(f"model {'+'.join(self.tokens)} names a parameter twice", field="--fit",
                             fix="give each effect once")

    @property
    def string(self):
        return "+".join(self.tokens)

    def null(self):
        return np.array([p.null for p in self.params], float)

    def values(self, theta):
        return dict(zip(self.names, map(float, theta)))

    @property
    def needs_bond(self):
        return any(getattr(e, "late", False) for e in self.effects)

    def resolved(self, start, theta, conditions):
        """The parameter set of one run; ``late`` effects (softening: G_f relative to the strength and
        stiffness they meet) are applied after all others, in the order of their ``late`` rank (bridging, 2,
        after softening, True = 1: its tail follows the first branch that softening sets)."""
        p = E.copy_params(start)
        v = self.values(theta)
        for e in sorted(self.effects, key=lambda e: int(getattr(e, "late", 0))):
            p = e.apply(p, v, conditions)
        return p

    def bounds(self):
        return (np.array([p.lo for p in self.params]), np.array([p.hi for p in self.params]))

    def public(self, theta):
        return {p.name: p.public(float(t)) for p, t in zip(self.params, theta)}


@dataclass
class Fit:
    model: Model
    point: Point
    J: np.ndarray
    iterations: int
    history: list = field(default_factory=list)
    refused: list = field(default_factory=list)
    converged: bool = False
    message: str = ""
    point_sizes: list = field(default_factory=list)  # residuals per specimen (clusters of the covariance)
    jitter: np.ndarray | None = None  # the jitter probe's weighted second differences (residual-shaped)
    surrogate: dict | None = None  # the response-surface fit's covariance parts (:func:`surrogate_fit`)

    @property
    def theta(self):
        return self.point.theta

    @property
    def rss(self):
        return self.point.rss

    @property
    def n(self):
        return int(self.point.r.size)

    @property
    def k(self):
        return len(self.model.params)

    @property
    def bic(self):
        """BIC of the noise-weighted residuals (Gaussian, scale known from the replicates): RSS + k ln N."""
        return float(self.rss + self.k * math.log(self.n))

    def covariance(self):
        """(covariance, s²): the larger of the classical s²(JᵀJ)⁻¹ and the specimen-clustered sandwich
        (JᵀJ)⁻¹ Σ_s J_sᵀ r_s r_sᵀ J_s (JᵀJ)⁻¹ · G/(G−1): the points of one specimen share its
        specimen-to-specimen deviation, so they are not independent, and the independent-residual
        formula would understate the uncertainty by about √(points per specimen).

        A :func:`surrogate_fit` carries its own covariance (``surrogate["cov"]``, see there): returned as is."""
        if self.surrogate is not None:
            return np.array(self.surrogate["cov"], float), float(self.surrogate["s2"])
        J = self.J
        dof = max(self.n - self.k, 1)
        s2 = self.rss / dof
        try:
            A = np.linalg.pinv(J.T @ J)
        except np.linalg.LinAlgError:
            return np.full((self.k, self.k), np.nan), s2
        cov = A * s2
        sizes = self.point_sizes
        G = len(sizes)
        if G >= 2:
            meat = np.zeros((self.k, self.k))
            a = 0
            for n in sizes:
                g = J[a:a + n].T @ self.point.r[a:a + n]
                meat += np.outer(g, g)
                a += n
            robust = A @ meat @ A * G / (G - 1)
            if np.trace(robust) > np.trace(cov):
                cov = robust
        if self.jitter is not None and self.jitter.size == J.shape[0]:
            # the runs' resolution: a fit lands where the jitter e of the runs tilts the residual, (JᵀJ)⁻¹Jᵀe;
            # e is specimen-correlated (a crack path moves all post-peak points), so clustered; Var = E[eeᵀ]/1.5
            meat = np.zeros((self.k, self.k))
            a = 0
            for n in sizes:
                g = J[a:a + n].T @ self.jitter[a:a + n]
                meat += np.outer(g, g)
                a += n
            cov = cov + A @ meat @ A / 1.5
        return cov, s2

    def uncertainty(self):
        """(stderr of each parameter in fitted units, stderr of what JSON reports, correlation matrix)."""
        cov, s2 = self.covariance()
        sd = np.sqrt(np.clip(np.diag(cov), 0, None))
        with np.errstate(all="ignore"):
            corr = cov / np.outer(sd, sd)
        pub = [math.exp(t) * s if p.log_factor else s for p, t, s in zip(self.model.params, self.theta, sd)]
        return sd, np.array(pub), corr, s2


#: parameter step of the jitter probe (fitted units)
JITTER_STEP = 0.1


def jitter_probe(problem, model, point, step, desc):
    """Two runs at θ ± ``step`` (opposite signs for alternate parameters, clipped to the bounds) around ``point``:
    (per specimen {component: second difference e = (r₊ + r₋)/2 − r₀}, {component: SD √(mean e² / 1.5)}), in
    percent; None when a run is refused. Independent jitter σ per run gives var e = 1.5 σ²."""
    th = point.theta
    sgn = np.array([1.0 if j % 2 == 0 else -1.0 for j in range(len(th))])
    lo, hi = model.bounds()
    pts = problem.evaluate(model, [np.clip(th + step * sgn, lo, hi), np.clip(th - step * sgn, lo, hi)], desc=desc)
    if not all(p.ok for p in pts) or not point.ok:
        return None
    test = problem.test
    parts = []
    for k, ms in enumerate(problem.ds.specimens):
        a = test.residual_parts(ms, point.results[k])
        b = test.residual_parts(ms, pts[0].results[k])
        c = test.residual_parts(ms, pts[1].results[k])
        parts.append({n: 0.5 * (b[n] + c[n]) - a[n] for n in test.components})
    sd = {}
    for n in test.components:
        v = [x for e in parts for x in np.ravel(e[n]).tolist()]
        sd[n] = float(np.sqrt(np.mean(np.square(v)) / 1.5)) if v else 0.0
    return parts, sd


def estimate_jitter(problem, model, point, log=None, desc="calibrate"):
    """The runs' own jitter: a bonded-disk specimen breaks bond by bond, so a tiny parameter change can move a
    crack path and the peak. Two runs at θ ± δ (δ = ``JITTER_STEP`` on every parameter, opposite signs for
    alternate ones) give the second difference e = (r₊ + r₋)/2 − r₀, free of the linear response; its
    variance is 1.5 σ² for independent jitter σ per run. The jitter of each residual component (percent)
    is added in quadrature to the replicate scale, so that neither a fit nor an effect is credited with
    what the runs' resolution decides. Updates ``problem.scales`` and ``problem.noise.jitter``."""
    probe = jitter_probe(problem, model, point, JITTER_STEP, desc=f"{desc}: jitter probe")
    if probe is None:
        return None
    # the realised second differences, per specimen and component (percent): the covariance's jitter term
    problem.jitter_parts, jit = probe
    rep = dict(problem.noise.scales)
    problem.noise.jitter = jit
    problem.noise.replicate_scales = rep
    problem.scales = {c: float(math.hypot(rep[c], jit[c])) for c in rep}
    problem.noise.scales = problem.scales
    if log:
        log(f"{desc}: run jitter (%): " + ", ".join(f"{c} {v:.2g}" for c, v in jit.items()))
    return jit


def jitter_vector(problem):
    """The jitter probe's second differences as one weighted residual-shaped vector (None before a probe)."""
    parts = getattr(problem, "jitter_parts", None)
    if not parts:
        return None
    return np.concatenate([np.concatenate([p[c] / problem.scales[c] for c in problem.test.components])
                           for p in parts])


def rescore(problem, point):
    """The Point's residual vector under the problem's current scales (no runs)."""
    if not point.ok:
        return point
    r = np.concatenate([problem.test.residuals(ms, x, problem.scales)
                        for ms, x in zip(problem.ds.specimens, point.results)])
    return Point(point.theta, r, point.results, [])


#: the start's moment matching stops once the mean log peak-load and displacement-at-peak ratios are both
#: below this (a 2 % miss: well inside any replicate scatter and the runs' jitter)
START_TOL = 0.02
#: … or after this many matching steps (one run per specimen each)
START_ITER = 5
#: largest matching step (ln units: a factor e)
START_MAX_STEP = 1.0


#: the start's stiffness moment reads the measured points up to this fraction of the displacement at peak
SLOPE_FRACTION = 0.5


def _slope_points(ms):
    """Indices of the measured points that carry the pre-peak slope: 0 < d ≤ SLOPE_FRACTION × d_peak (all
    pre-peak points after the origin when none is that early; none for sparse data: origin, peak, post-peak)."""
    d = ms.displacement_mm
    pre = (d > 0) & (np.arange(len(d)) < ms.peak_index)
    early = pre & (d <= SLOPE_FRACTION * ms.displacement_at_peak_mm)
    return np.flatnonzero(early if early.any() else pre)


def _moments(problem, pt):
    """(mean ln P_sim/P_meas, mean ln of the pre-peak slope ratio) over the specimens of a Point: the start's
    two robust summaries. The slope ratio is Σ F_sim / Σ F_meas over the early pre-peak points (before the
    first bonds break the response is the contacts' own, continuous in the parameters); without pre-peak points
    (sparse data) the displacement at peak stands in (ln d_sim/d_meas), which jumps when a run's peak switches
    between two local maxima. Returns (moments, which): ``which`` = "slope" or "displacement_at_peak"."""
    from .protocol import sim_at

    sp = problem.ds.specimens
    lp = np.mean([math.log(max(r["peak_load_kN"], 1e-12) / ms.peak_kN) for ms, r in zip(sp, pt.results)])
    idx = [_slope_points(ms) for ms in sp]
    if all(i.size for i in idx):
        ls = np.mean([math.log(max(float(np.sum(sim_at(r, ms.displacement_mm[i]))), 1e-12)
                               / float(np.sum(ms.load_kN[i]))) for ms, r, i in zip(sp, pt.results, idx)])
        return np.array([lp, ls]), "slope"
    ld = np.mean([math.log(max(r["displacement_at_peak_mm"], 1e-12) / ms.displacement_at_peak_mm)
                  for ms, r in zip(sp, pt.results)])
    return np.array([lp, ld]), "displacement_at_peak"


def secant_step(B, m, theta, js, jt, lo, hi):
    """One secant step on the (stiffness, strength) pair ``theta[[js, jt]]`` towards zero moments ``m``
    (mean ln peak ratio, pre-peak slope ratio) with the moment Jacobian estimate ``B``, at most
    ``START_MAX_STEP`` in ln units, clipped to the bounds; None where ``B`` is singular."""
    try:
        d = np.linalg.solve(B, -m)
    except np.linalg.LinAlgError:
        return None
    d *= min(1.0, START_MAX_STEP / max(np.max(np.abs(d)), 1e-300))
    t = np.array(theta, float).copy()
    t[js] += d[0]
    t[jt] += d[1]
    return np.clip(t, lo, hi)


def broyden_update(B, theta_old, theta_new, m_old, m_new, js, jt):
    """Broyden's rank-one update of the moment Jacobian ``B`` from one secant step."""
    dth = np.array([theta_new[js] - theta_old[js], theta_new[jt] - theta_old[jt]])
    if float(dth @ dth) > 0:
        B = B + np.outer(m_new - m_old - B @ dth, dth) / float(dth @ dth)
    return B


def scaling_start(problem, model, theta0, log=None, desc="calibrate"):
    """A start for ``stiffness`` and ``strength``: match the mean log peak load and mean log displacement at
    peak over the specimens, by a secant (Broyden) Newton iteration on those two moments.

    The first step is the ITT's scaling (peak load ∝ strength, displacement at peak ∝ strength / stiffness:
    the Jacobian [[0, 1], [−1, 1]] of the two moments on (ln stiffness, ln strength)); each later step uses the
    Jacobian corrected by Broyden's rule from the runs made so far. The scaling alone is not the DEM's
    response: measured on sheng2020 (engine-made curves with planted stiffness 0.6, strength 1.4), the peak
    also falls as the mortar stiffens, so one scaling step lands at strength 1.84 (31 % high) and a
    Levenberg–Marquardt fit from there stalled at stiffness 0.74, strength 1.80 (its finite-difference
    Jacobian, step 0.1, is swamped by the runs' jitter that far from the optimum). Each matching step is one
    run per specimen. Returns (θ, Point at θ, Point at θ0): the matched point with the lowest RSS (θ0 when
    nothing beats it)."""
    hook = getattr(getattr(problem, "test", None), "matched_start", None)
    if hook is not None:  # a test's own moment match (the virtual DSR: |G*| proportional to stiffness)
        return hook(problem, model, theta0, log=log, desc=desc)
    th = np.array(theta0, float)
    names = model.names
    p0 = problem.evaluate(model, [th], desc=f"{desc}: start")[0]
    if not p0.ok or "stiffness" not in names or "strength" not in names:
        return th, p0, p0
    js, jt = names.index("stiffness"), names.index("strength")
    lo, hi = model.bounds()
    cur, (m, which) = p0, _moments(problem, p0)
    # d(moments)/d(ln stiffness, ln strength), the ITT's scaling: peak ∝ strength; the early pre-peak load ∝
    # stiffness (or the displacement at peak ∝ strength / stiffness)
    B = np.array([[0.0, 1.0], [1.0, 0.0]]) if which == "slope" else np.array([[0.0, 1.0], [-1.0, 1.0]])
    best = p0
    trail = [{"theta": model.public(th), "moments": m.tolist(), "rss": p0.rss}]
    for it in range(START_ITER):
        if np.max(np.abs(m)) < START_TOL:
            break
        t = secant_step(B, m, cur.theta, js, jt, lo, hi)
        if t is None:
            break
        pt = problem.evaluate(model, [t], desc=f"{desc}: matched start {it + 1}")[0]
        if not pt.ok:
            break
        mn = _moments(problem, pt)[0]
        B = broyden_update(B, cur.theta, t, m, mn, js, jt)
        trail.append({"theta": model.public(t), "moments": mn.tolist(), "rss": pt.rss})
        if log:
            log(f"{desc}: matched start {it + 1} {model.public(t)}: mean ln peak ratio {mn[0]:+.3f}, "
                f"{which} {mn[1]:+.3f}, RSS {pt.rss:.4g}")
        if pt.rss < best.rss:
            best = pt
        cur, m = pt, mn
    problem.start_trail = trail
    return best.theta.copy(), best, p0


def _fd_thetas(model, theta):
    lo, hi = model.bounds()
    out, steps = [], []
    for j, p in enumerate(model.params):
        h = p.step if lo[j] <= theta[j] + p.step <= hi[j] else -p.step
        t = np.array(theta, float)
        t[j] += h
        out.append(t)
        steps.append(h)
    return out, np.array(steps)


def _jacobian(r0, pts, steps):
    cols = []
    for pt, h in zip(pts, steps):
        if not pt.ok:
            return None, pt.refused
        cols.append((pt.r - r0) / h)
    return np.column_stack(cols), []


def levenberg_marquardt(problem, model, theta0, *, start=None, J0=None, max_iter=MAX_ITER, speculative=None,
                        log=None, desc="fit", broyden=False):
    """Fit ``model`` from ``theta0``. ``start``: the Point at θ0 if already run; ``J0``: its Jacobian (reused
    sensitivities: the diagnosis passes the calibrated base's columns plus the candidate's). ``broyden``: no
    finite differences during the iterations — the Jacobian is updated from every trial run by Broyden's
    rank-one secant update (one run per specimen per iteration); call :func:`refresh_jacobian` on the result
    where a finite-difference Jacobian is needed (covariance, the next step's scores)."""
    lo, hi = model.bounds()
    theta0 = np.clip(np.asarray(theta0, float), lo, hi)
    k = len(theta0)
    nsp = len(problem.ds.specimens)
    if speculative is None:
        speculative = problem.runner.n_workers >= (k + 1) * nsp
    refused = []
    if start is not None and not start.ok:
        raise InputError(f"the start point of {model.string} is refused on specimen(s) "
                         f"{', '.join(f'{s} ({w})' for s, w in start.refused)}", field="--params",
                         fix="start from parameters that run (a softer loading or a stiffer mortar)")
    if start is None or J0 is None:
        fdt, steps = _fd_thetas(model, theta0)
        pts = problem.evaluate(model, ([theta0] if start is None else []) + (fdt if J0 is None else []),
                               desc=f"{desc}: start")
        if start is None:
            start, pts = pts[0], pts[1:]
        if not start.ok:
            raise InputError(f"the start point of {model.string} is refused on specimen(s) "
                             f"{', '.join(f'{s} ({w})' for s, w in start.refused)}", field="--params",
                             fix="start from parameters that run (a softer loading or a stiffer mortar)")
        if J0 is None:
            J0, bad = _jacobian(start.r, pts, steps)
            if J0 is None:
                # a refused difference column: try the other side
                fdt2 = [t - 2 * (t - theta0) for t in fdt]
                pts2 = problem.evaluate(model, fdt2, desc=f"{desc}: start")
                J0, bad = _jacobian(start.r, pts2, -steps)
                if J0 is None:
                    raise InputError(f"finite differences around the start of {model.string} are refused: {bad}",
                                     field="--params", fix="start from parameters further from a blow-up")
    cur, J = start, J0
    lam = LAMBDA0
    hist = [{"iteration": 0, "rss": cur.rss, "theta": model.public(cur.theta), "lambda": lam}]
    it, converged, msg = 0, False, ""
    for it in range(1, max_iter + 1):
        A = J.T @ J
        g = J.T @ cur.r
        D = np.diag(np.maximum(np.diag(A), 1e-12))
        accepted = False
        for _ in range(6):
            try:
                delta = np.linalg.solve(A + lam * D, -g)
            except np.linalg.LinAlgError:
                delta = np.linalg.lstsq(A + lam * D, -g, rcond=None)[0]
            tnew = np.clip(cur.theta + delta, lo, hi)
            if np.max(np.abs(tnew - cur.theta)) < 1e-4:
                converged, msg = True, ("step below 1e-4 (fitted units)" if lam <= 1.0 else
                                        "no step lowers the residual (a minimum at the runs' resolution)")
                break
            pred = float(np.sum((cur.r + J @ (tnew - cur.theta)) ** 2))
            # "not worth its runs": below CHI2_TOL in units of the residual's own variance per point (the
            # replicate scale when the model misses by that much; less when it fits better than replicates agree)
            tol = CHI2_TOL * min(1.0, cur.rss / max(cur.r.size - k, 1))
            if cur.rss - pred < tol and lam <= LAMBDA0:
                converged, msg = True, (f"the Gauss-Newton step would lower the noise-weighted RSS by "
                                        f"{cur.rss - pred:.2g} < {tol:.2g}")
                break
            batch = [tnew]
            if speculative:
                fdt, steps = _fd_thetas(model, tnew)
                batch += fdt
            if broyden:
                batch = [tnew]
            pts = problem.evaluate(model, batch, desc=f"{desc}: iteration {it}")
            trial = pts[0]
            if not trial.ok:
                refused.append({"theta": model.public(tnew), "refused": trial.refused})
                lam *= 10.0
                continue
            if broyden:
                dth = tnew - cur.theta
                J = J + np.outer(trial.r - cur.r - J @ dth, dth) / float(dth @ dth)
            if trial.rss < cur.rss and broyden:
                drop = (cur.rss - trial.rss) / max(cur.rss, 1e-300)
                cur = trial
                lam = lam / 3.0
                accepted = True
                hist.append({"iteration": it, "rss": cur.rss, "theta": model.public(cur.theta), "lambda": lam,
                             "jacobian": "broyden"})
                if log:
                    log(f"{desc}: iteration {it}: RSS {cur.rss:.4g} ({model.public(cur.theta)})")
                if drop < RTOL:
                    converged, msg = True, f"RSS fell by {100 * drop:.2g} % (< {100 * RTOL:g} %)"
                break
            if trial.rss < cur.rss:
                if not speculative:
                    fdt, steps = _fd_thetas(model, tnew)
                    pts = [trial] + problem.evaluate(model, fdt, desc=f"{desc}: iteration {it} Jacobian")
                Jn, bad = _jacobian(trial.r, pts[1:], steps)
                if Jn is None:  # a refused column: keep the old one (Broyden-free fallback)
                    refused.append({"theta": model.public(tnew), "refused": bad, "note": "Jacobian column"})
                    Jn = J
                drop = (cur.rss - trial.rss) / max(cur.rss, 1e-300)
                ratio = (cur.rss - trial.rss) / max(cur.rss - pred, 1e-300)
                cur, J = trial, Jn
                lam = lam / 3.0 if ratio > 0.25 else lam
                accepted = True
                hist.append({"iteration": it, "rss": cur.rss, "theta": model.public(cur.theta), "lambda": lam})
                if log:
                    log(f"{desc}: iteration {it}: RSS {cur.rss:.4g} ({model.public(cur.theta)})")
                if drop < RTOL:
                    converged, msg = True, f"RSS fell by {100 * drop:.2g} % (< {100 * RTOL:g} %)"
                break
            lam *= 10.0
        if converged:
            break
        if not accepted:
            converged, msg = True, "no step lowers the residual (a minimum at the runs' resolution)"
            break
    else:
        msg = f"max_iter = {max_iter} reached"
    sizes = [len(problem.test.residuals(ms, r, problem.scales)) for ms, r in zip(problem.ds.specimens, cur.results)]
    return Fit(model, cur, J, it, hist, refused, converged, msg, sizes, jitter_vector(problem))


def refresh_jacobian(problem, fit, desc="Jacobian"):
    """Replace a fit's Jacobian by forward differences at its optimum (k runs per specimen); keeps the old one
    for a column whose run is refused."""
    fdt, steps = _fd_thetas(fit.model, fit.theta)
    pts = problem.evaluate(fit.model, fdt, desc=desc)
    J = fit.J.copy()
    for j, (pt, h) in enumerate(zip(pts, steps)):
        if pt.ok:
            J[:, j] = (pt.r - fit.point.r) / h
    fit.J = J
    fit.history.append({"iteration": fit.iterations, "rss": fit.rss, "jacobian": "finite differences"})
    return fit


# ------------------------------------------------------------------------------------ response-surface fit
#: runs within this distance of the centre (fitted units, max norm) enter the local linear response surface
SURROGATE_RADIUS = 0.2
#: step of the design runs that complete the surface's support (fitted units: the jitter probe's step)
DESIGN_STEP = 0.1
#: the fit ends when the surface's Gauss-Newton step is below this fraction of every standard error
STEP_TOL_SD = 0.5
#: most steps of the response-surface fit (one run per specimen each, plus design runs where needed)
SURROGATE_ITER = 5


def _spread_ok(T, p, step):
    if len(T) < p + 3:
        return False
    A = np.array(T)
    Tc = A - A.mean(axis=0)
    return bool(np.linalg.eigvalsh(Tc.T @ Tc / len(T))[0] >= (0.5 * step) ** 2)


def _design_topup(thetas, c, lo, hi, step, first=()):
    """θs to add around ``c`` so that the runs there determine a plane: at least p + 3 runs (two degrees of
    freedom for the runs' jitter beyond the plane's p + 1 coefficients) whose spread (RMS about their mean) is
    at least step/2 in every direction. ``first``: candidates taken first, in order, while the design is short
    (the forward-difference points of the start, which Levenberg–Marquardt from the same start runs too: one
    run cache serves both); then each added run goes ±step along the least-covered direction."""
    p = len(c)
    T = [np.asarray(t, float) for t in thetas]
    add, sign = [], 1.0
    for t in first:
        if _spread_ok(T, p, step):
            break
        t = np.clip(np.asarray(t, float), lo, hi)
        if all(np.max(np.abs(t - u)) > 1e-9 for u in T):
            add.append(t)
            T.append(t)
    for _ in range(2 * p + 4):
        if len(T) >= 2:
            A = np.array(T)
            Tc = A - A.mean(axis=0)
            w, V = np.linalg.eigh(Tc.T @ Tc / len(T))
            if len(T) >= p + 3 and w[0] >= (0.5 * step) ** 2:
                break
            v = V[:, 0]
        elif len(T) >= p + 3:
            break
        else:
            v = np.eye(p)[len(T) % p]
        for sg in (sign, -sign):
            t = np.clip(c + sg * step * v, lo, hi)
            if all(np.max(np.abs(t - u)) > 1e-9 for u in T):
                break
        else:
            break
        sign = -sign
        add.append(t)
        T.append(t)
    return add


def _surface(pts, c):
    """The local linear response surface r(θ) ≈ a + J (θ − c) through the runs ``pts`` by least squares, per
    residual: (a, J, run residuals U (K × N), (XᵀX)⁻¹, degrees of freedom K − p − 1)."""
    R = np.stack([q.r for q in pts])
    T = np.stack([q.theta for q in pts]) - c
    K, p = T.shape
    X = np.column_stack([np.ones(K), T])
    XtXi = np.linalg.pinv(X.T @ X)
    coef = XtXi @ (X.T @ R)
    return coef[0], coef[1:].T, R - X @ coef, XtXi, K - p - 1


def _blocks(sizes):
    a = 0
    for n in sizes:
        yield slice(a, a + n)
        a += n


#: the noise correction of JᵀJ keeps at least this fraction of it in every direction (a direction where the
#: runs' jitter makes up more of JᵀJ is reported as at most √(1/MIN_INFO) times the uncorrected uncertainty
#: and flagged ``weakly_identified``)
MIN_INFO = 0.1


def _corrected_bread(J, U, XtXi, dof):
    """(JᵀJ − C)⁻¹, C = (Σ over runs and residuals of u²)/(K − p − 1) · (T_cᵀT_c)⁻¹: the surface's slopes carry
    the runs' jitter, which adds C to JᵀJ on average (errors in variables), so (JᵀJ)⁻¹ alone makes the factors
    look better determined than they are and pulls the step toward the centre. Returns (bread, info kept per
    direction: the eigenvalues 1 − μ of I − B^-½ C B^-½, clipped at MIN_INFO)."""
    B = J.T @ J
    C = (float(np.sum(U * U)) / max(dof, 1)) * XtXi[1:, 1:]
    w, V = np.linalg.eigh(B)
    w = np.maximum(w, 1e-300)
    Bmh = V @ np.diag(w ** -0.5) @ V.T
    mu, Q = np.linalg.eigh(Bmh @ C @ Bmh)
    keep = np.clip(1.0 - mu, MIN_INFO, 1.0)
    bread = Bmh @ Q @ np.diag(1.0 / keep) @ Q.T @ Bmh
    return bread, keep


#: a direction keeping less than this fraction of JᵀJ after the noise correction gets design runs further out
KEEP_TARGET = 0.5
#: … at ± this distance (fitted units, max norm; within SURROGATE_RADIUS), at most WIDEN_ROUNDS pairs per step
WIDE_STEP = 0.2
WIDEN_ROUNDS = 2


def _least_informed(J, U, XtXi, dof, target):
    """The parameter direction (max norm 1) where the noise-corrected JᵀJ keeps least of itself, if below
    ``target``; else None."""
    B = J.T @ J
    C = (float(np.sum(U * U)) / max(dof, 1)) * XtXi[1:, 1:]
    w, V = np.linalg.eigh(B)
    Bmh = V @ np.diag(np.maximum(w, 1e-300) ** -0.5) @ V.T
    mu, Q = np.linalg.eigh(Bmh @ C @ Bmh)
    if 1.0 - mu[-1] >= target:
        return None
    v = Bmh @ Q[:, -1]
    return v / max(float(np.max(np.abs(v))), 1e-300)


def _surface_cov(a, J, U, XtXi, dof, x, sizes):
    """The covariance of the surface's estimate at θ = c + x, and its parts (see :func:`surrogate_fit`)."""
    k = J.shape[1]
    rhat = a + J @ x
    A, keep = _corrected_bread(J, U, XtXi, dof)
    G = len(sizes)
    m_data = np.zeros((k, k))
    m_jit = np.zeros((k, k))
    for b in _blocks(sizes):
        g = J[b].T @ rhat[b]
        m_data += np.outer(g, g)
        for u in U:
            gu = J[b].T @ u[b]
            m_jit += np.outer(gu, gu)
    m_data *= G / max(G - 1, 1)
    m_jit /= max(dof, 1)
    # the slopes' own noise N projects the data's residual: Var(Nᵀr̂) = Σ_s r̂_sᵀ Σ_s r̂_s · (T_cᵀT_c)⁻¹, with the
    # jitter covariance Σ_s of specimen s read from the runs' deviations
    rsr = sum(float(np.sum((U[:, b] @ rhat[b]) ** 2)) for b in _blocks(sizes)) / max(dof, 1)
    m_slope = rsr * XtXi[1:, 1:]
    xh = np.concatenate([[1.0], x])
    h = float(xh @ XtXi @ xh)
    data = m_data if np.trace(m_data) >= np.trace(m_jit) else m_jit
    cov = A @ (data + h * m_jit) @ A + A @ m_slope @ A
    s2 = float(rhat @ rhat) / max(rhat.size - k, 1)
    return cov, {"A": A, "meat_data": m_data, "meat_jitter": m_jit, "meat_slopes": m_slope, "leverage": h, "s2": s2, "info_kept": keep,
                 "data_term": "sandwich" if data is m_data else "jitter floor"}


def surrogate_fit(problem, model, theta0, *, start=None, max_iter=SURROGATE_ITER, radius=SURROGATE_RADIUS,
                  step=DESIGN_STEP, log=None, desc="calibrate"):
    """Fit ``model`` on a local linear response surface through the runs, not through finite differences.

    A bonded-disk run is chaotic in its parameters: a change of 0.1 % in a factor moves a crack path and the
    peak as much as any larger one (measured: ``bench/calibration_coverage.py``), so each run is the smooth
    response plus an independent jitter e. A finite-difference Jacobian divides that jitter by its step, and a
    fit that keeps its best run is the winner of a draw of noisy residuals, whose own residual understates the
    noise. Here every run already made on the problem within ``radius`` of the centre c (the matched start's,
    the jitter probe's, earlier steps') is one observation of r(θ) = a + J (θ − c) + e; the plane is fitted per
    residual by least squares (design runs at ±``step`` are added where the runs do not span every direction,
    see :func:`_design_topup`); the Gauss–Newton step of the plane, −(JᵀJ)⁻¹Jᵀa, gives the next centre (one
    run per specimen), until the step is below ``STEP_TOL_SD`` of every standard error.

    Covariance at the estimate θ̂ = c + x, with A = (JᵀJ)⁻¹ and projections per specimen s:

    * the data: the specimen-clustered sandwich A Σ_s J_sᵀ r̂_s r̂_sᵀ J_s A · G/(G−1) of the plane's residual
      r̂ = a + J x (the points of one specimen share its deviation), but at least the runs' own jitter term
      below with leverage 1 — a measured curve is matched no closer than the DEM reproduces itself (on
      engine-made curves the data *are* one jittered run);
    * the plane: h · A Σ_s Σ_runs J_sᵀ u_s u_sᵀ J_s A / (K − p − 1), u the runs' deviations from the plane
      (their jitter, specimen-clustered), h = x̂ᵀ(XᵀX)⁻¹x̂ the leverage of the estimate in the design.

    Returns a :class:`Fit` whose ``point`` is the run at θ̂, ``J`` the plane's slopes and ``surrogate`` the
    covariance and its parts."""
    lo, hi = model.bounds()
    c = np.clip(np.asarray(theta0, float), lo, hi)
    if start is None or not start.ok or np.max(np.abs(start.theta - c)) > 1e-12:
        start = problem.evaluate(model, [c], desc=f"{desc}: start")[0]
    if not start.ok:
        raise InputError(f"the start point of {model.string} is refused on specimen(s) "
                         f"{', '.join(f'{s} ({w})' for s, w in start.refused)}", field="--params",
                         fix="start from parameters that run (a softer loading or a stiffer mortar)")
    cur = rescore(problem, start)
    refused = []

    def near(c):
        seen = {}
        for m, q in problem.archive:
            if m == model.string and q.ok and np.max(np.abs(q.theta - c)) <= radius + 1e-12:
                seen.setdefault(tuple(np.round(q.theta, 12)), q)  # one observation per θ (a cached rerun is the same run)
        return [rescore(problem, q) for q in seen.values()]

    sizes = [len(problem.test.residuals(ms, r, problem.scales)) for ms, r in zip(problem.ds.specimens, cur.results)]
    hist = [{"iteration": 0, "rss": cur.rss, "theta": model.public(cur.theta)}]
    converged, msg, it, design_runs = False, f"max_iter = {max_iter} reached", 0, 0
    trust = radius  # the longest step (max norm, fitted units); halved after a step that fits worse
    for it in range(1, max_iter + 1):
        pts = near(c)
        add = _design_topup([q.theta for q in pts], c, lo, hi, step,
                            first=_fd_thetas(model, c)[0] if it == 1 else ())
        if add:
            got = problem.evaluate(model, add, desc=f"{desc}: design {it}")
            design_runs += len(add)
            refused += [{"theta": model.public(q.theta), "refused": q.refused} for q in got if not q.ok]
            pts = near(c)
        a, J, U, XtXi, dof = _surface(pts, c)
        for _ in range(WIDEN_ROUNDS):
            # a direction whose slope the runs' jitter blurs (JᵀJ mostly noise there): two runs further out along it
            v = _least_informed(J, U, XtXi, dof, KEEP_TARGET)
            if v is None:
                break
            wide = [np.clip(c + sg * WIDE_STEP * v, lo, hi) for sg in (1.0, -1.0)]
            got = problem.evaluate(model, wide, desc=f"{desc}: design {it}")
            design_runs += len(wide)
            refused += [{"theta": model.public(q.theta), "refused": q.refused} for q in got if not q.ok]
            pts = near(c)
            a, J, U, XtXi, dof = _surface(pts, c)
        delta = -_corrected_bread(J, U, XtXi, dof)[0] @ (J.T @ a)
        m = float(np.max(np.abs(delta)))
        # a step cut back to the trust radius is not a converged one, however wide the errors: the surface
        # wants to go further than it may (the errors are widest exactly when the centre is far from the minimum)
        clipped = m > trust
        if clipped:
            delta *= trust / m
        x = np.clip(c + delta, lo, hi) - c
        cov, _ = _surface_cov(a, J, U, XtXi, dof, x, sizes)
        sd = np.sqrt(np.clip(np.diag(cov), 1e-300, None))
        hist[-1].update({"runs_in_surface": len(pts), "step": x.tolist(), "step_sd": (x / sd).tolist()})
        if not clipped and np.all(np.abs(x) <= STEP_TOL_SD * sd):
            converged, msg = True, (f"the response surface's step is below {STEP_TOL_SD:g} standard errors "
                                    f"({len(pts)} runs in it)")
            break
        nxt = problem.evaluate(model, [c + x], desc=f"{desc}: step {it}")[0]
        if not nxt.ok:
            refused.append({"theta": model.public(c + x), "refused": nxt.refused})
            msg = "the surface's step is refused; stopped at the last run that ran"
            break
        nxt = rescore(problem, nxt)
        if nxt.rss > cur.rss:
            # a trust region: a step whose run fits worse is not taken (its run stays in the surface as one more
            # observation) and the next step may go half as far — a plane through jittered runs overshoots, and
            # without this the centre swings between two sides of the minimum
            trust *= 0.5
            hist.append({"iteration": it, "rss": nxt.rss, "theta": model.public(nxt.theta), "rejected": True})
            continue
        c, cur = c + x, nxt
        hist.append({"iteration": it, "rss": cur.rss, "theta": model.public(cur.theta)})
        if log:
            log(f"{desc}: step {it}: {model.public(cur.theta)}, RSS {cur.rss:.4g} ({len(pts)} runs in the surface)")
    # the covariance about the reported run (the centre): the surface at it, plus the bias of not taking the
    # last (small) step
    pts = near(c)
    a, J, U, XtXi, dof = _surface(pts, c)
    delta = -_corrected_bread(J, U, XtXi, dof)[0] @ (J.T @ a)
    cov, parts = _surface_cov(a, J, U, XtXi, dof, np.zeros_like(c), sizes)
    cov = cov + np.outer(delta, delta)
    sur = {"cov": cov.tolist(), "s2": parts["s2"], "runs_in_surface": len(pts), "dof": int(dof),
           "design_runs": design_runs, "leverage": parts["leverage"], "data_term": parts["data_term"],
           "remaining_step": delta.tolist(), "radius": radius, "info_kept": parts["info_kept"].tolist(),
           "weakly_identified": bool(np.any(parts["info_kept"] <= MIN_INFO)),
           "meat_data": parts["meat_data"].tolist(), "meat_jitter": parts["meat_jitter"].tolist(),
           "A": parts["A"].tolist()}
    return Fit(model, cur, J, it, hist, refused, converged, msg, sizes, jitter_vector(problem), sur)


@dataclass
class Calibration:
    problem: Problem
    fit: Fit
    wall_s: float = 0.0

    def errors(self):
        return self.problem.errors(self.fit.point.results)

    def params(self, conditions=None):
        """The fitted resolved parameter set (at the dataset's mean conditions unless given). A model with
        an effect that needs the bond geometry (``softening``: a fracture-energy factor on the bond's
        snap-back minimum) is resolved on the first measured specimen's bond radii unless ``conditions``
        carry their own ``_bond``; the provenance says so."""
        conditions = dict(conditions or {})
        on_first = self.fit.model.needs_bond and "_bond" not in conditions
        if on_first:
            pr = self.problem
            ms0 = pr.ds.specimens[0]
            conditions = {**ms0.conditions, **conditions, "_bond": bond_info(ms0, pr.start, pr.settings[0])}
        p = self.fit.model.resolved(self.problem.start, self.fit.theta, conditions)
        p = dict(p)
        p["name"] = f"calibrated:{self.fit.model.string}"
        p["provenance"] = (f"asphalt-dem calibrate: {self.fit.model.string} fitted to "
                           f"{len(self.problem.ds.specimens)} measured specimens ({self.problem.ds.where}) "
                           f"from {self.problem.start.get('name', 'the start set')}"
                           + (f"; fracture energies resolved on the bond radii of specimen "
                              f"{self.problem.ds.specimens[0].specimen}" if on_first else ""))
        return p

    def uncertainty_json(self):
        """How the uncertainty was computed: the method, the covariance in fitted units (ln for factors) and,
        for the response-surface fit, its parts."""
        f = self.fit
        cov, _ = f.covariance()
        out = {"method": "response surface" if f.surrogate is not None else "finite differences",
               "covariance_fitted_units": {"names": f.model.names, "matrix": np.asarray(cov).tolist()},
               "meaning": ("stderr: one standard error of each factor (delta method from the log-space "
                           "covariance); a Gaussian posterior approximation: factor x exp(+-2 SE_ln) holds the "
                           "truth in ~95 % of fits (docs/diagnose_dem.md, Calibration)")}
        if f.surrogate is not None:
            s = f.surrogate
            out.update({k: s[k] for k in ("runs_in_surface", "dof", "design_runs", "leverage", "data_term",
                                          "remaining_step", "radius", "info_kept", "weakly_identified")})
        return out

    def to_json(self):
        f = self.fit
        sd, pub_sd, corr, s2 = f.uncertainty()
        err, per = self.errors()
        names = f.model.names
        return _finite({
            "params": self.params(),
            "factors": f.model.public(f.theta),
            "stderr": dict(zip(names, map(float, pub_sd))),
            "stderr_fitted_units": dict(zip(names, map(float, sd))),
            "log_factor": {p.name: p.log_factor for p in f.model.params},
            "correlation": {"names": names, "matrix": corr.tolist()},
            "uncertainty": self.uncertainty_json(),
            "residual_variance": s2,
            "error": err,
            "noise": self.problem.noise.to_json(),
            "specimens": per,
            "model": f.model.string,
            "iterations": f.iterations,
            "converged": f.converged,
            "message": f.message,
            "history": f.history,
            # the matched start's steps: factors, moments (mean ln peak ratio, mean ln pre-peak slope ratio), RSS
            "start_trail": getattr(self.problem, "start_trail", []),
            "refused_points": f.refused,
            "n_residuals": f.n,
            "bic": f.bic,
            "runs": dict(self.problem.runner.stats),
            "code_version": _code_json(self.problem),
            "settings": self.problem.settings,
            **({"section_settings": self.problem.section_settings}
               if any(len(x) > 1 for x in self.problem.section_settings) else {}),
            "wall_s": round(self.wall_s, 2)})


_finite = finite_json  # (one sanitiser for every result JSON: asphalt_dem.fileio)


def _code_json(problem):
    """The output JSON's ``code_version`` (:meth:`Runner.code_json`): the code the runs went through."""
    r = problem.runner
    return r.code_json(problem.test.name) if hasattr(r, "code_json") else None


def load_start(params=None, preset=None, test="itt"):
    """The start parameter set: a dict, a JSON path or a preset name (default sheng2020; a test with its own
    parameter sets, the virtual DSR's dem3d mastic P.json, reads its own: ``VirtualTest.load_start``)."""
    t = get_test(test) if isinstance(test, str) else test
    if hasattr(t, "load_start"):
        return t.load_start(params, preset)
    from dem2d.params import load_params

    if isinstance(params, dict):
        return params
    return load_params(preset=preset, path=params)


def calibrate(curves, specimens_dir=None, *, params=None, preset=None, fit=("stiffness", "strength"), runner=None,
              cache=None, scheduler=None, progress=True, specimens=None, theta0=None, max_iter=None, log=None,
              dataset=None, itt_options=None, jitter=None, method=None):
    """Fit the named factors (``fit``: effect tokens) to the measured curves; a :class:`Calibration`.

    ``curves``: ITT curve CSV path(s) (or ``dataset``: a :class:`~diagnose.dem.protocol.Dataset`);
    ``specimens_dir``: DIR/SPECIMEN.npz; ``params``: start set (dict or path; or ``preset``);
    ``runner``: a :class:`Runner` (else one is made from ``cache``/``scheduler`` and closed afterwards);
    ``max_iter``: the fit's iterations, None = its method's own (the response surface's ``SURROGATE_ITER`` steps,
    Levenberg–Marquardt's ``MAX_ITER``).
    """
    from .protocol import read_itt_curves

    t0 = time.perf_counter()
    ds = dataset if dataset is not None else read_itt_curves(curves, specimens_dir, specimens=specimens)
    test = get_test(ds.test, itt_options=itt_options)
    start = load_start(params, preset, test)
    # the test's defaults (ITT: the jitter probe and the response-surface fit; the virtual DSR, whose runs are
    # smooth in their parameters: neither, Levenberg-Marquardt)
    jitter = getattr(test, "jittery", True) if jitter is None else jitter
    method = getattr(test, "calibration_method", "surface") if method is None else method
    own = runner is None
    runner = runner or Runner(cache=cache, scheduler=scheduler, progress=progress)
    try:
        prob = Problem(ds, start, runner, test=test, log=log)
        model = prob.model(list(fit))
        th0 = model.null() if theta0 is None else np.asarray([theta0.get(n, v) for n, v in
                                                             zip(model.names, model.null())], float)
        th0, p0, _ = scaling_start(prob, model, th0, log=log)
        if jitter:
            estimate_jitter(prob, model, p0, log=log)
            p0 = rescore(prob, p0)
        if method == "surface":
            f = surrogate_fit(prob, model, th0, start=p0, log=log, desc="calibrate",
                              max_iter=SURROGATE_ITER if max_iter is None else max_iter)
        elif method == "lm":
            f = levenberg_marquardt(prob, model, th0, start=p0, max_iter=MAX_ITER if max_iter is None else max_iter,
                                    log=log, desc="calibrate")
        else:
            raise ValueError(f"unknown calibration method {method!r} (surface, lm)")
    finally:
        if own:
            runner.close()
    return Calibration(prob, f, time.perf_counter() - t0)
