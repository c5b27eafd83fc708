"""``asphalt-dem params NAME``: every preset printed is a valid --params file of its command; bad names."""
import json

import pytest

from asphalt_dem.cli import main
from dem2d import params as p2
from dem3d import presets as p3


def _printed(capsys, *argv):
    assert main(["params", *argv]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("name", sorted(p2.PRESETS))
def test_dem2d_preset_printed_is_a_valid_params_file(name, capsys, tmp_path):
    d = _printed(capsys, name, "--json", str(tmp_path / "p.json"))
    assert d == p2.load_params(preset=name)  # resolved: what itt runs with
    # itt --params takes the printed file back unchanged (a full "classes" object, no "base")
    assert p2.load_params(path=tmp_path / "p.json") == d
    assert json.loads((tmp_path / "p.json").read_text()) == d


def test_default_itt_parameter_set_is_sheng2020(capsys):
    """The contract: itt without --preset/--params runs sheng2020 (Sheng et al. Tables 4-5)."""
    assert p2.load_params()["name"] == "sheng2020" == p2.DEFAULT_PRESET
    assert _printed(capsys, "sheng2020") == p2.load_params()


@pytest.mark.parametrize("name", sorted(p3.PRESETS))
def test_dem3d_preset_printed_is_a_valid_params_file(name, capsys, tmp_path):
    from dem3d.presets import read_params
    from dem3d.dsr import Mastic
    from rheology.contact import gk_macro

    d = _printed(capsys, name, "--json", str(tmp_path / "p.json"))
    assert d == p3.PRESETS[name] and d["command"] in ("dsr", "dynmod")
    got = read_params(tmp_path / "p.json")  # how dsr / dynmod read --params
    if "Km_Pa" not in d:  # a paper that prints no binder: the preset says what the user must give
        assert "Km_Pa" in json.dumps(d["provenance"])
        return
    assert gk_macro(got, "p.json")["Km"] == d["Km_Pa"]
    if d["command"] == "dsr":
        assert Mastic.from_params(got, "p.json").burgers["Cm_Pa_s"] == d["Cm_Pa_s"]


def test_unknown_name_lists_the_known_ones(capsys):
    assert main(["params", "sheng2021"]) == 2
    err = capsys.readouterr().err
    assert "unknown parameter set 'sheng2021'" in err
    for name in list(p2.PRESETS) + list(p3.PRESETS):
        assert name in err
    assert main(["params", "dem3d:sheng2020"]) == 2  # a dem2d name asked of dem3d
    assert "dem2d: " in capsys.readouterr().err


def test_no_name_lists_both_registries(capsys):
    assert main(["params"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("dem2d (itt --params): ") and "dem3d (dsr/dynmod --params): " in out
    for name in list(p2.PRESETS) + list(p3.PRESETS):
        assert name in out


def test_prefix_picks_the_package(capsys):
    assert _printed(capsys, "dem2d:project2026")["name"] == "project2026"
    name = sorted(p3.PRESETS)[0]
    assert _printed(capsys, f"dem3d:{name}") == p3.PRESETS[name]
