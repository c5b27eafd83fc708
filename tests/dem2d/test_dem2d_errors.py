"""Bad input and blow-ups: clear errors naming the cause and the fix."""
import copy
import math

import numpy as np
import pytest

from asphalt_dem.cli import main
from asphalt_dem.errors import InputError, SimulationError
from dem2d import params as prm
from dem2d.engine import System
from dem2d.fixture import make_disc_specimen
from dem2d.itt import run_itt
from asphalt_dem.specimen_io import save_specimen


@pytest.fixture(scope="module")
def spec():
    return make_disc_specimen(16.0, 0.5, seed=2, grain_mm=(1.0, 2.5))


def test_not_a_specimen_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "x.npz"
    bad.write_text("hello")
    assert main(["itt", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "not a specimen" in capsys.readouterr().err
    assert not (tmp_path / "o" / "summary.json").exists()


@pytest.mark.parametrize("what", ["mortar", "aggregate"])
def test_specimen_without_a_phase(spec, what):
    s = copy.deepcopy(spec)
    s.phase = np.full_like(s.phase, 2 if what == "mortar" else 1)
    with pytest.raises(InputError, match=f"no {what}(.|\n)*fix"):
        System(s, prm.load_params())


def test_time_step_above_critical(spec):
    s = System(spec, prm.load_params())
    with pytest.raises(InputError, match="above the critical") as e:
        System(spec, prm.load_params(), dt=2 * s.dt_crit)
    assert "dt_s" in str(e.value)


@pytest.mark.parametrize("value", [-1.0, float("nan"), 0.0, "soft"])
def test_bad_parameter_values_name_the_field(value, tmp_path):
    p = copy.deepcopy(prm.PRESETS["sheng2020"])
    p["classes"]["mortar"]["Cmn"] = value if not (isinstance(value, float) and math.isnan(value)) else "NaN"
    f = tmp_path / "p.json"
    import json

    f.write_text(json.dumps(p))
    with pytest.raises(InputError, match=r"classes\.mortar\.Cmn(.|\n)*fix"):
        prm.load_params(path=f)


def test_unknown_law_class_preset(tmp_path):
    with pytest.raises(InputError, match="unknown preset"):
        prm.load_params(preset="nope")
    p = {"base": "sheng2020", "classes": {"mortar": {"law": "maxwell9"}}}
    f = tmp_path / "p.json"
    import json

    f.write_text(json.dumps(p))
    with pytest.raises(InputError, match="unknown contact law"):
        prm.load_params(path=f)
    f.write_text('{"classes": {"mortar": {"law": "linear", "kn": 1, "ks": 1}}}')
    with pytest.raises(InputError, match="do not define that class"):  # the specimen needs more classes
        run_itt(make_disc_specimen(16.0, 0.5, seed=2, grain_mm=(1.0, 2.5)), None, params_path=f, progress=False)


def test_blow_up_stops_with_simulation_error_and_keeps_checkpoint(spec, tmp_path):
    # a good partial run leaves a checkpoint
    run_itt(spec, tmp_path, progress=False, pictures=False, max_steps=2000)
    ck = tmp_path / "checkpoint.npz"
    before = ck.read_bytes()
    s = System(spec, prm.load_params())
    with pytest.raises(SimulationError, match="blow-up") as e:
        run_itt(spec, tmp_path, progress=False, dt=10.0 * s.dt_crit, check_dt=False)
    assert "checkpoint" in str(e.value)
    assert ck.read_bytes() == before
    assert (tmp_path / "curve.csv").read_text().startswith("displacement_mm,load_kN")


def test_cli_bad_rate(spec, tmp_path, capsys):
    f = tmp_path / "s.npz"
    save_specimen(f, spec)
    assert main(["itt", str(f), "--out", str(tmp_path / "o"), "--rate-mm-min", "-1"]) == 2
    assert "rate" in capsys.readouterr().err
