"""Fitting a composed model to a frequency sweep: objectives, multi-start least squares, errors.

Objectives (residual vectors; the fit minimises the sum of squares):

* ``default`` — Δln|G*| and Δδ (radians) per point, each point weighted so that every decade of
  (initially) reduced frequency carries the same total weight;
* ``lin2020`` — Lin et al. Eq. 3.7: relative errors of G′, G″ and δ;
* ``vignali`` — Vignali et al. Eq. 24: relative errors of G′ and G″.

Parameters move in an internal unconstrained space (:mod:`rheology.params`); scipy's
``least_squares`` (trust-region reflective, finite-difference Jacobian, ``x_scale='jac'``) runs from
the data-driven initial guess and from ``n_starts − 1`` deterministic perturbations of it (seeded).
Standard errors come from the Jacobian and the residual variance, estimated per residual block
(modulus, phase …) in a sandwich form, then mapped to natural units by the delta method.
AIC/BIC use the block-wise Gaussian likelihood: −2 ln L = Σ_b n_b ln(RSS_b / n_b).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from asphalt_dem.errors import InputError

from .model import Model, parse_model, state_of
from .isotherms import model_free_shifts

OBJECTIVES = ("default", "lin2020", "vignali")


def decade_weights(log10_w):
    """Per-point weights: each decade of frequency carries the same total weight (mean weight 1)."""
    b = np.floor(np.asarray(log10_w, float)).astype(int)
    _, inv, cnt = np.unique(b, return_inverse=True, return_counts=True)
    w = 1.0 / cnt[inv]
    return w * (len(w) / w.sum())


def residual_vector(objective, Gm, Gd, sw):
    """(residuals, block ids) of one objective; ``sw`` = sqrt of per-point weights (default only)."""
    if objective == "default":
        r1 = (np.log(np.abs(Gm)) - np.log(np.abs(Gd))) * sw
        r2 = (np.angle(Gm) - np.angle(Gd)) * sw
        return np.concatenate([r1, r2])
    if objective == "lin2020":
        r1 = (Gm.real - Gd.real) / Gd.real
        r2 = (Gm.imag - Gd.imag) / Gd.imag
        r3 = (np.angle(Gm) - np.angle(Gd)) / np.angle(Gd)
        return np.concatenate([r1, r2, r3])
    if objective == "vignali":
        return np.concatenate([(Gm.real - Gd.real) / Gd.real, (Gm.imag - Gd.imag) / Gd.imag])
    raise InputError(f"unknown objective '{objective}'", field="--objective", fix=f"use one of {', '.join(OBJECTIVES)}")


def error_measures(Gm, sweep):
    """The contract's error measures: mean |Δ|G*||/|G*| × 100 and mean |Δδ| in degrees."""
    gp = float(np.mean(np.abs(np.abs(Gm) - sweep.modulus_Pa) / sweep.modulus_Pa) * 100.0)
    ph = float(np.mean(np.abs(np.degrees(np.angle(Gm)) - sweep.phase_deg)))
    return {"G_star_pct": gp, "phase_deg": ph}


@dataclass
class FitResult:
    """The outcome of :func:`fit`; ``bool(result)`` is False when the optimiser failed.

    ``model`` is the fitted, data-bound :class:`~rheology.model.Model` (``str(result.model)`` and
    ``result.model.string`` give its text, as in the JSON's ``model``); ``theta`` its natural values."""

    model: Model
    theta: np.ndarray
    stderr_arr: np.ndarray
    z: np.ndarray
    objective: str
    residuals: np.ndarray
    jacobian: np.ndarray
    error: dict
    aic: float
    bic: float
    n_points: int
    cost: float
    success: bool
    message: str
    n_starts: int
    wall_s: float
    tref_C: float | None
    starts: list = field(default_factory=list)
    cov: np.ndarray | None = None
    fixed: dict = field(default_factory=dict)

    @property
    def param_names(self):
        return list(self.model.pset.names)

    @property
    def params(self):
        return dict(zip(self.param_names, map(float, self.theta)))

    @property
    def stderr(self):
        return dict(zip(self.param_names, map(float, self.stderr_arr)))

    def __bool__(self):
        return bool(self.success)

    def predict(self, sweep):
        """Model G* (complex, Pa) at the points of ``sweep``."""
        return self.model.complex_modulus(self.theta, sweep)

    def log_shift(self, sweep):
        """log10 of the total horizontal shift (all time effects) at each point of ``sweep``."""
        return self.model.log_shift(self.theta, state_of(sweep))

    def reduced_omega(self, sweep):
        return sweep.omega * 10.0 ** self.log_shift(sweep)

    def shift_factors(self, temperatures):
        """{T: log10 a_T} of the temperature-shift effect (tts; 0 everywhere without one)."""
        out = {}
        for i, e in enumerate(self.model.effects, 1):
            if e.temperature_shift:
                th = self.model.component(self.theta, i)
                T = np.asarray(sorted(set(map(float, temperatures))))
                la = e.log_shift(th, {"temperature_C": T, "specimen": np.array([None] * len(T)),
                                      "conditions": {}})
                return dict(zip(T.tolist(), la.tolist()))
        return {float(t): 0.0 for t in temperatures}

    def to_json(self):
        """The contract's fit JSON (extended); undefined standard errors are null."""
        se = {k: (v if math.isfinite(v) else None) for k, v in self.stderr.items()}
        return {"model": self.model.string, "params": self.params, "stderr": se, "fixed": list(self.fixed),
                "error": dict(self.error), "bic": self.bic, "aic": self.aic, "n_points": self.n_points,
                "objective": self.objective, "tref_C": self.tref_C,
                "converged": bool(self.success), "message": self.message, "n_starts": self.n_starts,
                "wall_s": self.wall_s}

    def document(self, sweep, data=()):
        """The ``fit`` command's JSON: :meth:`to_json` plus ``shift_factors`` (log10 a_T per data
        temperature), ``data`` (the files), ``test``, the data's ``kk_check``, ``noise`` (the replicate floor) and, for a dynamic-modulus
        sweep, ``error.E_star_pct`` (the same number as ``G_star_pct``)."""
        from .kk import kk_check

        out = self.to_json()
        out["shift_factors"] = {f"{T:g}": v for T, v in self.shift_factors(np.unique(sweep.temperature_C)).items()}
        out["data"] = [str(p) for p in data]
        out["test"] = sweep.test
        out["kk_check"] = kk_check(sweep).to_json()
        out["noise"] = replicate_scatter(sweep)  # the replicate floor (asphalt_dem.replicates), as diagnose and dsr
        if sweep.test == "dynmod":
            out["error"]["E_star_pct"] = out["error"]["G_star_pct"]
        return out


def _perturb(pset, theta, rng, scale=0.7):
    th = theta.copy()
    for i, p in enumerate(pset.params):
        t = p.transform.split(":")[0]
        if t == "log":
            th[i] = theta[i] * math.exp(rng.normal(0, scale))
        elif t == "none":
            th[i] = theta[i] + rng.normal(0, 0.2) * max(1.0, abs(theta[i])) * (0.0 if p.null == 0.0 and theta[i] == 0 else 1.0)
    z = pset.z(th)
    for i, p in enumerate(pset.params):
        t = p.transform.split(":")[0]
        if t in ("logit", "frac", "above"):
            z[i] += rng.normal(0, scale)
    return z


def initial_theta(model, sweep, init=None):
    """Data-driven initial natural values: model-free shifts → base guess → effect guesses."""
    pset = model.pset
    theta = pset.init().astype(float)
    ctx = {"tref_C": model.tref_C}
    if any(e.temperature_shift for e in model.effects):
        ctx["free_shifts"] = model_free_shifts(sweep, model.tref_C)
    # time effects first, so the base guess sees (approximately) reduced frequencies
    for i, e in enumerate(model.effects, 1):
        if e.kind == "time":
            for k, v in e.guess(None, None, ctx).items():
                theta[pset.index[k]] = v
    w_r = sweep.omega * 10.0 ** model.log_shift(theta, state_of(sweep))
    Gd = sweep.complex_modulus
    for k, v in model.base.guess(w_r, Gd).items():
        theta[pset.index[k]] = v
    for i, e in enumerate(model.effects, 1):
        if e.kind != "time":
            for k, v in e.guess(w_r, Gd, ctx).items():
                theta[pset.index[k]] = v
    if init is not None:
        prev = init.params if hasattr(init, "params") else dict(init)
        for k, v in prev.items():
            if k in pset.index and np.isfinite(v):
                theta[pset.index[k]] = v
    # keep every start strictly inside its bounds (an initial value, never a fitted one)
    for i, p in enumerate(pset.params):
        if p.transform.split(":")[0] in ("log", "logit") and math.isfinite(p.lo) and math.isfinite(p.hi):
            span = p.hi - p.lo
            theta[i] = min(max(theta[i], p.lo + 1e-6 * span if p.lo <= 0 else p.lo * (1 + 1e-6)), p.hi - 1e-6 * span)
        if p.transform == "log":
            theta[i] = max(theta[i], 1e-300)
    return theta, w_r


def _blocks(objective, n):
    k = {"default": 2, "lin2020": 3, "vignali": 2}[objective]
    return np.repeat(np.arange(k), n)


def standard_errors(J, r, wvec, blocks, pset, z):
    """Natural-unit standard errors and covariance from J (wrt z) and block residual variances."""
    n, p = J.shape
    e = r / wvec
    S = np.empty(n)
    for b in np.unique(blocks):
        m = blocks == b
        dof = max(m.sum() - p * m.sum() / n, 1.0)
        S[m] = wvec[m] ** 2 * np.sum(e[m] ** 2) / dof
    JtJ = J.T @ J
    try:
        A = np.linalg.pinv(JtJ, rcond=1e-13, hermitian=True)
    except np.linalg.LinAlgError:
        return np.full(p, np.nan), None
    cov_z = A @ (J.T * S) @ J @ A
    D = pset.dtheta_dz(z)
    cov = D @ cov_z @ D.T
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    # a parameter pinned at a bound of its transform (e.g. G0 of a binder → its lower bound) has no
    # defined standard error: report NaN (null in JSON) rather than a meaningless 0
    th = pset.theta(z)
    for i, p_ in enumerate(pset.params):
        if p_.pinned(z[i]) or (abs(D[i, i]) <= 1e-9 * max(abs(th[i]), 1e-300) and p_.transform.split(":")[0] != "none"):
            se[i] = np.nan
    return se, cov


def fit(sweep, model, objective="default", tref_C=None, seed=0, init=None, n_starts=4, max_nfev=None, tol=1e-6,
        fixed=None, balance=False):
    """Fit ``model`` (string or :class:`Model`) to ``sweep``; returns a :class:`FitResult`.

    ``init`` may be an earlier FitResult (or a dict): shared parameter names start from its values.
    ``n_starts``: the data-driven guess plus ``n_starts − 1`` seeded perturbations of it.
    ``fixed``: {name: value} held fixed (e.g. ``{"Gg_Pa": 1e9}``, a binder's glassy modulus that the
    data do not reach); they get no standard error and do not count in AIC/BIC.
    ``balance`` (``default`` objective only): after the multi-start, re-weigh the modulus and phase
    blocks by their residual scatter (maximum-likelihood weights of two noise levels) and refit twice.
    On the FHWA binders it lowers the phase error by ≈ 0.05° (lane04: 1.46° → 1.38°) for ≈ 0.5 s more,
    so it is off by default.
    """
    from asphalt_dem.blas import single_thread

    # overflow at extreme trial parameters is expected (a residual of inf is replaced by a large number)
    with single_thread(), np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _fit(sweep, model, objective, tref_C, seed, init, n_starts, max_nfev, tol, fixed or {}, balance)


def _fit(sweep, model, objective, tref_C, seed, init, n_starts, max_nfev, tol, fixed, balance):
    t0 = time.perf_counter()
    if objective not in OBJECTIVES:
        raise InputError(f"unknown objective '{objective}'", field="--objective",
                         fix=f"use one of {', '.join(OBJECTIVES)}")
    if isinstance(model, str):
        model = parse_model(model, sweep, tref_C=tref_C)
    else:
        model = parse_model(model.string, sweep, tref_C=tref_C if tref_C is not None else model.tref_C)
    pset = model.pset
    theta0, w_r0 = initial_theta(model, sweep, init)
    for k, v in fixed.items():
        if k not in pset.index:
            raise InputError(f"cannot fix '{k}': '{model.string}' has no such parameter", field="--fix",
                             fix=f"parameters: {', '.join(pset.names)}")
        p_ = pset.params[pset.index[k]]
        if not (p_.lo <= v <= p_.hi) or (p_.transform.split(':')[0] == "log" and v <= 0):
            raise InputError(f"fixed value {k}={v:g} is outside its range", field="--fix",
                             fix=f"give {p_.lo:g} < {k} < {p_.hi:g}")
        theta0[pset.index[k]] = v
    fix_idx = np.array(sorted(pset.index[k] for k in fixed), int)
    free = np.array([i for i in range(len(pset)) if i not in set(fix_idx.tolist())], int)
    Gd = sweep.complex_modulus
    n = sweep.n
    lw0 = np.log10(w_r0)
    if not np.all(np.isfinite(lw0)):  # initial shifts unusable: weigh decades of measured frequency
        lw0 = np.log10(sweep.omega)
    pw = decade_weights(lw0) if objective == "default" else np.ones(n)
    sw = np.sqrt(pw)
    blocks = _blocks(objective, n)
    nb = blocks.max() + 1
    wvec = np.tile(sw, nb) if objective == "default" else np.ones(n * nb)
    state = state_of(sweep)
    omega = sweep.omega
    big = 1e3
    bw = np.ones(nb)  # block weights: 1, or balanced by the blocks' residual scatter (see below)

    def fun(z):
        try:
            with np.errstate(all="ignore"):
                th = pset.theta(z)
        except OverflowError:
            return np.full(nb * n, big)
        with np.errstate(all="ignore"):
            Gm = model.evaluate(th, omega, state)
            r = residual_vector(objective, Gm, Gd, sw) * bw[blocks]
        bad = ~np.isfinite(r)
        if bad.any():
            r = np.where(bad, big, r)
        return r

    rng = np.random.default_rng(seed)
    z_full0 = pset.z(theta0)

    def fun_free(zf):
        z = z_full0.copy()
        z[free] = zf
        return fun(z)

    z0 = z_full0[free]
    starts = [z0] + [_perturb(pset, theta0, rng)[free] for _ in range(max(n_starts, 1) - 1)]
    if init is not None and n_starts > 1:
        starts = starts[: max(2, n_starts // 2)]
    nfev = max_nfev or 200 * (len(z0) + 1)
    if len(free) == 0:
        raise InputError("every parameter is fixed: nothing to fit", field="--fix", fix="fix fewer parameters")
    best, runs = None, []
    for k, zs in enumerate(starts):
        try:
            r = least_squares(fun_free, zs, method="trf", x_scale="jac", max_nfev=nfev, xtol=tol, ftol=tol, gtol=tol)
        except (ValueError, FloatingPointError) as e:  # a start outside the model's domain
            runs.append({"start": k, "cost": None, "message": str(e)})
            continue
        runs.append({"start": k, "cost": float(r.cost), "nfev": int(r.nfev)})
        if best is None or r.cost < best.cost:
            best = r
    if best is None:
        raise InputError(f"no start of '{model.string}' could be evaluated on the data", field="--model",
                         fix="check the data units or try another model")
    if balance and objective == "default":
        # weigh modulus and phase by their own residual scatter (the maximum-likelihood weights of
        # two independent noise levels): two reweighting passes, each polished from the last optimum
        for _ in range(2):
            e = best.fun / bw[blocks]
            sig = np.array([math.sqrt(max(float(np.mean(e[blocks == b] ** 2)), 1e-30)) for b in range(nb)])
            bw = sig[0] / sig
            try:
                rb = least_squares(fun_free, best.x, method="trf", x_scale="jac", max_nfev=nfev, xtol=tol,
                                   ftol=tol, gtol=tol)
                rb.success = bool(rb.success or best.success)
                best = rb
            except (ValueError, FloatingPointError):
                break
    wvec = wvec * bw[blocks]
    # polish the best start (short: a flat valley, e.g. Gg of a binder, must not eat the budget)
    try:
        pol = least_squares(fun_free, best.x, method="trf", x_scale="jac", max_nfev=8 * (len(z0) + 1),
                            xtol=1e-9, ftol=1e-9, gtol=1e-9)
        if pol.cost <= best.cost:
            pol.success = bool(pol.success or best.success)
            best = pol
    except (ValueError, FloatingPointError):
        pass
    z = z_full0.copy()
    z[free] = best.x
    theta = pset.theta(z)
    for k, v in fixed.items():  # exactly the given value (the transform round trip is ~1e-16 off)
        theta[pset.index[k]] = v
    r = best.fun
    J = np.zeros((len(r), len(z)))
    J[:, free] = best.jac
    se, cov = standard_errors(J, r, wvec, blocks, pset, z)
    se[fix_idx] = np.nan
    Gm = model.evaluate(theta, omega, state)
    err = error_measures(Gm, sweep)
    p = len(free)
    m2ll = 0.0
    nres = len(r)
    for b in range(nb):
        rb = r[blocks == b]
        m2ll += len(rb) * math.log(max(float(np.sum(rb ** 2)) / len(rb), 1e-300))
    aic = m2ll + 2 * p
    bic = m2ll + p * math.log(nres)
    return FitResult(model, theta, se, z, objective, r, J, err, float(aic), float(bic), int(n),
                     float(best.cost), bool(best.success) and bool(np.all(np.isfinite(r)) and np.max(np.abs(r)) < big),
                     str(best.message), len(starts), time.perf_counter() - t0, model.tref_C, runs, cov,
                     dict(fixed))


def replicate_scatter(sweep):
    """The replicate noise floor of a sweep (:func:`asphalt_dem.replicates.sweep_noise`, the rule diagnose and
    dsr use too): ``G_star_pct``/``phase_deg`` mean absolute, ``*_sd`` standard deviations, ``n_points``,
    ``n_groups``; None without replicates."""
    from asphalt_dem.replicates import sweep_noise

    return sweep_noise(sweep)
