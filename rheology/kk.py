"""Kramers–Kronig consistency check: can *any* linear-viscoelastic material give these data?

Every linear-viscoelastic G*(ω) is a non-negative relaxation spectrum,
G*(ω) = Ge + Σ g_i iωτ_i/(1 + iωτ_i) with Ge, g_i ≥ 0 (G′ and G″ are then Kramers–Kronig pairs).
For each isotherm of each specimen (replicates differ by specimen-to-specimen scatter, which is not
a Kramers–Kronig violation) the check fits such a free spectrum (8 modes per decade over the measured window
widened by 2 decades each side, non-negative least squares on relative G′, G″) and reports how far
the best one stays from the data: per-point |G*| deviation (%) and phase deviation (°).  Where even
a free spectrum cannot follow the data, no LVE model can, and the cause is in the data
(non-linearity, instrument compliance or inertia, a phase offset, broken superposition across
replicates) rather than in a missing model element.

It also reports the Booij–Thoone estimate δ ≈ 90° · d log|G*| / d log ω (first-order local KK
relation) per isotherm, an indicator only (it errs by a few degrees where the slope changes fast).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .timedomain import nnls_fit

from asphalt_dem.replicates import frequency_groups


@dataclass
class KKResult:
    ok: bool
    message: str
    per_temperature: list = field(default_factory=list)
    point_modulus_pct: np.ndarray | None = None
    point_phase_deg: np.ndarray | None = None
    tol_pct: float = 0.0
    tol_deg: float = 0.0
    superposition: dict | None = None

    @property
    def tts_ok(self):
        """False when the isotherms, shifted onto one master curve, are no longer one LVE material."""
        return None if self.superposition is None else bool(self.superposition["ok"])

    def __bool__(self):
        return bool(self.ok)

    def to_json(self):
        return {"ok": self.ok, "message": self.message, "tol_pct": self.tol_pct, "tol_deg": self.tol_deg,
                "per_temperature": self.per_temperature, "tts_ok": self.tts_ok,
                "superposition": self.superposition}


def free_spectrum_fit(omega, G, per_decade=8, margin=2.0):
    """Best non-negative spectrum for complex G at ``omega``: (fitted G*, taus, weights)."""
    lw = np.log10(omega)
    lo, hi = lw.min() - margin, lw.max() + margin
    tau = 1.0 / np.logspace(lo, hi, int((hi - lo) * per_decade) + 1)
    iwt = 1j * omega[:, None] * tau[None, :]
    cols = np.concatenate([np.ones((len(omega), 1)), iwt / (1.0 + iwt)], axis=1)
    c = nnls_fit(cols, G, 100)
    return cols @ c, tau, c


def booij_thoone(omega, mod, phase):
    """Mean |δ − 90°·dlog|G*|/dlogω| of an isotherm (replicates averaged), degrees."""
    inv = frequency_groups(omega)  # replicates: asphalt_dem.replicates' frequency rule
    if inv.max() < 2:
        return float("nan")
    u = np.bincount(inv, np.log10(omega)) / np.bincount(inv)
    lg = np.bincount(inv, np.log10(mod)) / np.bincount(inv)
    ph = np.bincount(inv, phase) / np.bincount(inv)
    slope = np.gradient(lg, u)
    return float(np.mean(np.abs(ph - 90.0 * slope)))


def superposition_check(sweep, tol_pct=5.0, tol_deg=1.5):
    """Time–temperature superposition test: per specimen, the isotherms are shifted by model-free
    horizontal shifts (:func:`rheology.isotherms.model_free_shifts`) and ONE free spectrum is fitted to the
    whole master curve.  Where it cannot follow the data (typically the phase: separate branches in
    the Black diagram), the material is thermorheologically complex and no LVE model with a single
    shift per temperature fits it to within the noise."""
    from .isotherms import model_free_shifts

    per, bad = [], []
    for spec in dict.fromkeys(sweep.specimen.tolist()):
        sub = sweep.subset(sweep.specimen == spec)
        temps = np.unique(sub.temperature_C)
        if temps.size < 2:
            continue
        la = model_free_shifts(sub, float(np.median(temps)))
        wr = sub.omega * 10.0 ** np.array([la[float(t)] for t in sub.temperature_C])
        G = sub.complex_modulus
        Gf, _, _ = free_spectrum_fit(wr, G, per_decade=6, margin=2.0)
        dm = np.abs(np.abs(Gf) - np.abs(G)) / np.abs(G) * 100.0
        dp = np.abs(np.degrees(np.angle(Gf) - np.angle(G)))
        worst = None
        for T in temps:
            m = sub.temperature_C == T
            rec = {"specimen": str(spec), "temperature_C": float(T), "modulus_pct": float(dm[m].mean()),
                   "phase_deg": float(dp[m].mean())}
            per.append(rec)
            if (rec["modulus_pct"] > tol_pct or rec["phase_deg"] > tol_deg) and (
                    worst is None or rec["phase_deg"] > worst["phase_deg"]):
                worst = rec
        if worst is not None:
            bad.append(worst)
    if not per:
        return None
    return {"ok": not bad, "per_temperature": per, "failing_specimens": bad, "tol_pct": tol_pct, "tol_deg": tol_deg,
            "max_phase_deg": max(p["phase_deg"] for p in per), "max_modulus_pct": max(p["modulus_pct"] for p in per)}


def kk_check(sweep, tol_pct=5.0, tol_deg=1.5, tts_tol_deg=1.0):
    """Check every isotherm of ``sweep``; ``ok`` when each mean deviation is within the tolerances.

    Also tests time–temperature superposition (``result.tts_ok``, ``result.superposition``)."""
    dev_mod = np.zeros(sweep.n)
    dev_ph = np.zeros(sweep.n)
    per, bad = [], []
    curves = dict.fromkeys(zip(sweep.temperature_C.tolist(), sweep.specimen.tolist()))
    for T, spec in curves:
        m = np.flatnonzero((sweep.temperature_C == T) & (sweep.specimen == spec))
        w = sweep.omega[m]
        G = sweep.complex_modulus[m]
        if frequency_groups(w).max() < 2:
            per.append({"temperature_C": float(T), "specimen": str(spec), "n": int(len(m)), "checked": False,
                        "reason": "fewer than 3 frequencies"})
            continue
        Gf, _, _ = free_spectrum_fit(w, G)
        dm = (np.abs(Gf) - np.abs(G)) / np.abs(G) * 100.0
        dp = np.degrees(np.angle(Gf) - np.angle(G))
        dev_mod[m], dev_ph[m] = dm, dp
        rec = {"temperature_C": float(T), "specimen": str(spec), "n": int(len(m)), "checked": True,
               "modulus_pct": float(np.mean(np.abs(dm))), "phase_deg": float(np.mean(np.abs(dp))),
               "max_phase_deg": float(np.max(np.abs(dp))),
               "booij_thoone_deg": booij_thoone(w, sweep.modulus_Pa[m], sweep.phase_deg[m])}
        rec["ok"] = rec["modulus_pct"] <= tol_pct and rec["phase_deg"] <= tol_deg
        if not rec["ok"]:
            bad.append(rec)
        per.append(rec)
    if bad:
        msg = ("not Kramers–Kronig consistent at " + ", ".join(
            f"{r['temperature_C']:g} °C, {r['specimen']} (free spectrum misses by {r['modulus_pct']:.1f} % / {r['phase_deg']:.2f}°)"
            for r in bad) + ": no linear-viscoelastic model can fit these isotherms; look for non-linearity, "
            "instrument compliance or inertia, or a phase offset before blaming the model")
    else:
        msg = "consistent: a non-negative relaxation spectrum follows every isotherm within " \
              f"{tol_pct:g} % and {tol_deg:g}°"
    sup = superposition_check(sweep, tol_pct, tts_tol_deg)
    if sup is not None:
        if sup["ok"]:
            msg += f"; the shifted isotherms form one master curve (free spectrum within {sup['max_phase_deg']:.2f}°)"
        else:
            msg += ("; time–temperature superposition is broken: one spectrum cannot follow the shifted "
                    "isotherms of " + ", ".join(f"{b['specimen']} (worst {b['temperature_C']:g} °C: "
                                                f"{b['phase_deg']:.2f}°, {b['modulus_pct']:.1f} %)"
                                                for b in sup["failing_specimens"])
                    + " — expect a phase error from any model with one shift per temperature")
    return KKResult(not bad, msg, per, dev_mod, dev_ph, tol_pct, tol_deg, sup)
