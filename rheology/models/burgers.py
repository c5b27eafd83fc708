"""Burgers model: a Maxwell spring Km and dashpot Cm in series with one Kelvin element (Kk ‖ Ck).

J*(ω) = 1/Km + 1/(iω Cm) + 1/(Kk + iω Ck).
Creep: J(t) = 1/Km + t/Cm + (1 − exp(−t Kk/Ck))/Kk.
Relaxation (Findley, Lai & Onaran 1976, §5.4): from σ + p1 σ̇ + p2 σ̈ = q1 ε̇ + q2 ε̈ with
p1 = Cm/Km + Cm/Kk + Ck/Kk, p2 = Cm Ck/(Km Kk), q1 = Cm, q2 = Cm Ck/Kk,
G(t) = [(q1 − q2 r1) e^{−r1 t} − (q1 − q2 r2) e^{−r2 t}] / A, A = √(p1² − 4 p2), r1,2 = (p1 ∓ A)/(2 p2).
Used by Vignali et al. (mastics, DSR) and Lin et al. for DEM contact calibration.
"""
import numpy as np

from ..params import Param
from . import BaseModel, data_summary, register
from .kelvin import gk_creep, gk_modulus_s


def burgers_modulus_s(s, Km, Cm, Kk, Ck):
    """G(s) = 1/(1/Km + 1/(s·Cm) + 1/(Kk + s·Ck)) (s = iω: the complex modulus): the generalized Kelvin
    family's closed form with one element (:func:`rheology.models.kelvin.gk_modulus_s`), for this model and
    the Burgers contact laws of both DEMs (:func:`rheology.discrete.burgers_complex_stiffness`)."""
    return gk_modulus_s(s, Km, Cm, Kk, Ck)


def burgers_creep(t, Km, Cm, Kk, Ck):
    """J(t) = 1/Km + t/Cm + (1 − exp(−t·Kk/Ck))/Kk (:func:`rheology.models.kelvin.gk_creep` with one element;
    model and contact laws, :func:`rheology.discrete.burgers_creep`)."""
    return gk_creep(t, Km, Cm, Kk, Ck)


def burgers_storage_loss(omega, Km, Cm, Kk, Ck):
    """G′(ω), G″(ω) in real arithmetic (the form of Vignali et al. 2016, Eq. 23):
    J′ = 1/Km + Kk/(Kk² + ω²Ck²), J″ = 1/(ωCm) + ωCk/(Kk² + ω²Ck²), G′ = J′/(J′² + J″²), G″ = J″/(J′² + J″²)."""
    w = np.asarray(omega, float)
    d = Kk * Kk + w * w * Ck * Ck
    J1 = 1.0 / Km + Kk / d
    J2 = 1.0 / (w * Cm) + w * Ck / d
    den = J1 * J1 + J2 * J2
    return J1 / den, J2 / den


def burgers_relaxation(t, Km, Cm, Kk, Ck):
    p1 = Cm / Km + Cm / Kk + Ck / Kk
    p2 = Cm * Ck / (Km * Kk)
    q1, q2 = Cm, Cm * Ck / Kk
    A = np.sqrt(p1 * p1 - 4 * p2)
    r1, r2 = (p1 - A) / (2 * p2), (p1 + A) / (2 * p2)
    t = np.asarray(t, float)
    return ((q1 - q2 * r1) * np.exp(-r1 * t) - (q1 - q2 * r2) * np.exp(-r2 * t)) / A


@register
class Burgers(BaseModel):
    name = "burgers"
    meaning = "Maxwell spring and dashpot in series with one Kelvin element"

    def make_params(self):
        return [Param("Km_Pa", 1e6, unit="Pa", doc="Maxwell spring (instantaneous modulus)"),
                Param("Cm_Pa_s", 1e4, unit="Pa·s", doc="Maxwell dashpot (steady-flow viscosity)"),
                Param("Kk_Pa", 1e5, unit="Pa", doc="Kelvin spring"),
                Param("Ck_Pa_s", 1e3, unit="Pa·s", doc="Kelvin dashpot")]

    def modulus_s(self, s, th):
        return burgers_modulus_s(s, *th)

    def creep(self, t, th):
        return burgers_creep(t, *th)

    def relaxation(self, t, th):
        return burgers_relaxation(t, *th)

    def guess(self, w, G):
        d = data_summary(w, G)
        Km = 2.0 * d["gmax"]
        Kk = d["gmin"] * 3.0 + 0.3 * np.sqrt(d["gmax"] * d["gmin"])
        return {"Km_Pa": Km, "Cm_Pa_s": d["eta"], "Kk_Pa": Kk, "Ck_Pa_s": Kk / d["wcross"]}
