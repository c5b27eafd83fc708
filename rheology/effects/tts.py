"""Time–temperature superposition: the reduced frequency ω·a_T(T).

``tts`` / ``tts:wlf``  — WLF (Williams, Landel & Ferry 1955): log10 a_T = −C1 (T − Tref)/(C2 + T − Tref);
``tts:arrhenius``      — log10 a_T = Ea/(R ln 10)·(1/T − 1/Tref), T in kelvin;
``tts:free``           — one free log10 a_T per temperature (Tref's is 0).
Shifts are fitted jointly with the base model.  C2 is kept above Tref − Tmin (no singularity in
the data range) by its bounds and transform.  Initial values come from model-free shifting of the
isotherms (:func:`rheology.isotherms.model_free_shifts`, given by the fit as ``ctx["free_shifts"]``)
and a least-squares WLF/Arrhenius fit to them (:func:`fit_law`).
"""
import numpy as np

from ..params import Param
from ..isotherms import R, arrhenius, fit_law, wlf  # noqa: F401  (the shift laws live in rheology.isotherms)
from . import Effect, register


def temp_name(T):
    return f"logaT_{T:g}C".replace("-", "m")


@register
class TTS(Effect):
    name = "tts"
    takes_arg = True
    kind = "time"
    meaning = "time–temperature superposition: every temperature is the same material at a shifted time scale"
    needs = "at least two test temperatures (column temperature_C)"
    signature = "curves at several temperatures collapse on one master curve"
    verdict = ("curves at different temperatures are shifted copies of one master curve: time–temperature "
               "superposition was missing")
    params_from_data = True  # the reference temperature and (tts:free) the data's temperatures
    temperature_shift = True
    acts_in_frequency = True

    def __init__(self, arg=None, index=1):
        law = (arg or "wlf").lower()
        if law not in ("wlf", "arrhenius", "free"):
            raise ValueError(f"tts law '{arg}' unknown: use tts, tts:wlf, tts:arrhenius or tts:free")
        super().__init__(None if law == "wlf" else law, index)
        self.law = law

    def applicable(self, sweep):
        temps = np.unique(sweep.temperature_C)
        if temps.size < 2:
            return (f"only one test temperature ({temps[0]:g} °C) in the data; time–temperature "
                    "superposition needs at least two")
        return None

    def make_params(self, sweep, ctx):
        self.tref = ctx["tref_C"]
        self.temps = np.unique(sweep.temperature_C)
        if self.law == "wlf":
            lo = max(self.tref - self.temps.min() + 1.0, 1.0)
            return [Param("C1", 19.0, lo=0.1, hi=500.0, null=0.0, unit=""),
                    Param("C2_K", max(92.0, lo + 30.0), lo=lo, hi=5000.0, null=None, unit="K")]
        if self.law == "arrhenius":
            return [Param("Ea_J_mol", 2e5, lo=1e3, hi=2e6, null=0.0, unit="J/mol")]
        if not np.any(np.isclose(self.temps, self.tref)):
            from asphalt_dem.errors import InputError

            raise InputError(f"tts:free needs the reference temperature to be a test temperature; "
                             f"{self.tref:g} °C is not one of {', '.join(f'{t:g}' for t in self.temps)}",
                             field="--tref-C", fix="give --tref-C equal to one of the test temperatures")
        return [Param(temp_name(T), 0.0, transform="none", null=0.0, unit="log10")
                for T in self.temps if T != self.tref]

    def log_shift(self, th, state):
        T = np.asarray(state["temperature_C"], float)
        if self.law == "wlf":
            return wlf(T, self.tref, th[0], th[1])
        if self.law == "arrhenius":
            return arrhenius(T, self.tref, th[0])
        out = np.zeros_like(T)
        others = [t for t in self.temps if t != self.tref]
        for j, t in enumerate(others):
            out[T == t] = th[j]
        unknown = ~np.isin(T, self.temps)
        if unknown.any():
            # interpolate log aT between the fitted temperatures (outside: linear extrapolation)
            tt = np.asarray(self.temps, float)
            la = np.array([0.0 if t == self.tref else th[others.index(t)] for t in tt])
            out[unknown] = np.interp(T[unknown], tt, la)
        return out

    def guess(self, w, G, ctx):
        shifts = ctx.get("free_shifts")
        if shifts is None:
            return {}
        T = np.array(sorted(shifts))
        la = np.array([shifts[t] for t in T])
        if self.law == "free":
            return {temp_name(t): shifts[t] for t in T if t != self.tref}
        return fit_law(self.law, T, la, self.tref, self.params)
