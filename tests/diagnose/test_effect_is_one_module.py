"""A new effect is one class and one registry entry: the parser, the fit, the time domain and diagnose
learn everything about it from the class (nothing outside rheology/effects/ names an effect)."""
import numpy as np
import pytest

import rheology
from rheology import effects as E
from rheology import timedomain as td
from rheology.effects import Effect
from rheology.params import Param
from rheology.synthetic import grid_sweep
from diagnose import library
from diagnose.synthetic import make_sweep
from diagnose.verdict import _effect_sentence


class ParallelMaxwell(Effect):
    """A Maxwell arm in parallel: G* += Gp·iωτp/(1 + iωτp) (defined here, registered by the test)."""

    name = "pmaxwell"
    kind = "parallel"
    meaning = "a Maxwell arm in parallel"
    needs = "a frequency sweep"
    signature = "extra stiffness above 1/τp"
    verdict = "a test sentence about a parallel Maxwell arm"
    acts_in_frequency = True

    def make_params(self, sweep, ctx):
        s = self.suffix
        return [Param(f"Gp{s}_Pa", 1e4, null=0.0, unit="Pa"), Param(f"taup{s}_s", 1e-3, null=None, unit="s")]

    def modulus_s(self, s, th, state):
        return th[0] * s * th[1] / (1.0 + s * th[1])


class ReadsStrain(Effect):
    """A vertical factor of strain that declares itself the same as stiffening:strain_pct and reads a column."""

    name = "strainsoft"
    kind = "vertical"
    meaning = "softening with strain (test)"
    needs = "strain_pct"
    signature = "modulus falls with strain"
    column = "strain_pct"
    duplicates = ("stiffening:strain_pct",)

    def make_params(self, sweep, ctx):
        return [Param("k_1_pct", 0.0, transform="none", null=0.0, unit="1/%")]

    def log_factor(self, th, state):
        return -th[0] * np.asarray(state["conditions"]["strain_pct"], float)


@pytest.fixture
def registered(monkeypatch):
    E.known()  # load the library's own modules first
    for cls in (ParallelMaxwell, ReadsStrain):
        monkeypatch.setitem(E.EFFECTS, cls.name, cls)
    return E.EFFECTS


def test_a_new_effect_is_parsed_evaluated_and_offered(registered):
    sw, _ = make_sweep((), seed=0)
    m = rheology.parse_model("burgers+tts+pmaxwell", sw)
    assert m.param_names[-2:] == ["Gp_Pa", "taup_s"]
    # its closed form, through the composed model
    th = np.array([1e6, 1e3, 1e5, 1e2, 12.0, 130.0, 2e4, 1e-2])
    g = grid_sweep(temperatures_C=(m.tref_C,), omega=np.logspace(-2, 3, 7))
    base = rheology.parse_model("burgers").base.complex_modulus(g.omega, th[:4])
    iwt = 1j * g.omega * th[7]
    np.testing.assert_allclose(m.complex_modulus(th, g), base + th[6] * iwt / (1 + iwt), rtol=1e-12)
    toks, _ = library.candidates("burgers+tts", sw)
    assert "pmaxwell" in toks
    # not repeatable (the default): not offered again once in the model ...
    assert "pmaxwell" not in library.candidates("burgers+tts+pmaxwell", sw)[0]
    # ... unless the class says one more of it is one more element
    ParallelMaxwell.repeatable = True
    try:
        assert "pmaxwell" in library.candidates("burgers+tts+pmaxwell", sw)[0]
    finally:
        del ParallelMaxwell.repeatable
    assert _effect_sentence("pmaxwell", None) == "a test sentence about a parallel Maxwell arm"
    assert library.meta(library.instance("pmaxwell"), "acts_in_frequency", False)


def test_duplicates_and_column_come_from_the_effect_class(registered, monkeypatch):
    sw, _ = make_sweep(["nonlinear"], seed=0)
    toks, skipped = library.candidates("burgers+tts", sw)
    dup = {s["effect"]: s["reason"] for s in skipped}
    # two classes (nonlinear, strainsoft) declare stiffening:strain_pct: it is skipped, named after one of them
    assert "stiffening:strain_pct" not in toks and "stiffening:strain_pct" in dup
    assert "the same vertical factor as" in dup["stiffening:strain_pct"]
    # the time domain fills the column the effect reads from the class, not from its name
    m = rheology.parse_model("burgers+strainsoft")
    st = td.one_state(m)
    assert list(st["conditions"]) == ["strain_pct"]
    # without the registry's own nonlinear the duplicate rule comes from the new class alone
    monkeypatch.delitem(registered, "nonlinear")
    _, skipped = library.candidates("burgers+tts", sw)
    assert any(s["effect"] == "stiffening:strain_pct" and "'strainsoft'" in s["reason"] for s in skipped)


def test_library_effects_carry_their_facts():
    assert [n for n in E.known() if E.get(n).repeatable] == ["kelvin"]
    assert library.duplicated() == {"stiffening:strain_pct": "nonlinear"}
    assert library.specimen_effect() == "specimen"
    assert [n for n in E.known() if E.get(n).temperature_shift] == ["tts"]
    for n in E.known():
        e = library.instance(n + (":rap_pct" if E.get(n).takes_column else ""))
        assert e.verdict_text(), n
