"""The one checkpoint format (dem3d.checkpoint): reused only with the same settings, by dsr and dynmod alike."""
import json

from dem3d import dynmod
from dem3d.checkpoint import FORMAT, Checkpoint, point_key

MASTIC = {"Km_Pa": 3.0e10, "Cm_Pa_s": 4.0e9, "Kk_Pa": 9.0e9, "Ck_Pa_s": 4.5e8}
SMALL = dict(size=(0.02, 0.02, 0.03), element=4e-3)


def test_a_checkpoint_is_reused_only_with_the_same_config(tmp_path):
    p = tmp_path / "c.json"
    cp = Checkpoint(p, {"a": 1, "f": [1.0, 2.0]}, light=("series",))
    cp.add(point_key(1.0), {"E": 5.0, "series": [1, 2, 3]})
    cp.add(point_key(0.01, 40.0), {"E": 6.0})
    doc = json.loads(p.read_text())
    assert doc["format"] == FORMAT and set(doc["done"]) == {"1", "0.01@40C"}
    assert "series" not in doc["done"]["1"]  # time series are not kept
    assert Checkpoint(p, {"f": [1.0, 2.0], "a": 1}, resume=True).get("1") == {"E": 5.0}  # key order: same config
    assert not Checkpoint(p, {"a": 2, "f": [1.0, 2.0]}, resume=True).done  # other settings: ignored
    assert not Checkpoint(p, {"a": 1, "f": [1.0, 2.0]}, resume=False).done  # no --resume: ignored
    p.write_text('{"config": {"a": 1, "f": [1.0, 2.0]}, "runs": []}')  # not this format: ignored
    assert not Checkpoint(p, {"a": 1, "f": [1.0, 2.0]}, resume=True).done


def test_dynmod_resume_reruns_nothing_it_finished(tmp_path):
    cp = tmp_path / "d.partial.json"
    a = dynmod.run(MASTIC, [1.0, 5.0], checkpoint=cp, **SMALL)
    assert set(json.loads(cp.read_text())["done"]) == {"1", "5"}
    b = dynmod.run(MASTIC, [1.0, 5.0], checkpoint=cp, resume=True, **SMALL)
    assert b["steps"] == 0 < a["steps"]
    assert [p["E_star_MPa"] for p in a["points"]] == [p["E_star_MPa"] for p in b["points"]]
    c = dynmod.run(MASTIC, [1.0, 5.0], checkpoint=cp, resume=True, strain=5e-5, **SMALL)  # other settings
    assert c["steps"] == a["steps"]
