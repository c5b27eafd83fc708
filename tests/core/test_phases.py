"""The one phase table (asphalt_dem.phases) against the contract, and every package reading it."""
import numpy as np
import pytest

from asphalt_dem import PHASE_IDS, PHASES, phases

# ARCHITECTURE.md, "Phases and specimens": 0 outside, 1 mortar, 2 virgin aggregate, 3 RAP aggregate, 4 air void
CONTRACT = {0: "outside", 1: "mortar", 2: "aggregate", 3: "rap", 4: "void"}


def test_contract_ids_and_names():
    assert PHASES == CONTRACT
    assert PHASE_IDS == {v: k for k, v in CONTRACT.items()}
    assert {p.id: p.name for p in phases.TABLE if p.id in CONTRACT} == CONTRACT
    assert len({p.id for p in phases.TABLE}) == len(phases.TABLE)
    names = [n for p in phases.TABLE for n in (p.name, *p.aliases)]
    assert len(names) == len(set(names)), "a name or alias names two phases"


@pytest.mark.parametrize("key, pid", [("bitumen", 1), ("mortar", 1), ("Mastic", 1), ("limestone", 5),
                                      ("rubber", 6), (3, 3), (np.int64(2), 2), ("gravel", None), (9, None)])
def test_lookup_by_name_alias_or_id(key, pid):
    assert phases.phase_id(key) == pid


def test_3d_uses_the_table_and_bitumen_is_the_mortar_phase():
    from dem3d import specimen as sp

    assert sp.BITUMEN == phases.MORTAR == 1
    assert sp.PHASES[1] == "mortar"
    a = sp.phase_volume_fractions({"bitumen": 1.0, "limestone": 1.0})
    b = sp.phase_volume_fractions({"mortar": 1.0, 5: 1.0})
    assert a["bitumen"] == b["mortar"] == pytest.approx(2700.0 / (2700.0 + 1030.0))


def test_mortar_bearing_classes_are_those_with_a_mortar_disk():
    from dem2d.params import CLASSES, MORTAR_BEARING_CLASSES, class_of

    got = set(MORTAR_BEARING_CLASSES)
    want = {class_of(1, b, s) for b in (1, 2, 3) for s in (False, True)}
    assert got == want == {"mortar", "agg_mortar", "rap_mortar"}
    assert list(MORTAR_BEARING_CLASSES) == [c for c in CLASSES if c in want]


def test_pictures_colour_by_the_table():
    from dem2d import plots as p2
    from dem3d import plots as p3
    from imaging import _plots as pi

    for p in phases.TABLE:
        assert np.allclose(pi.PHASE_COLORS[p.id], [int(p.colour[i:i + 2], 16) / 255 for i in (1, 3, 5)])
        if p.id:
            assert p3.PHASE_COLORS[p.id] == p.colour
    assert pi.PHASE_LABELS[3] == phases.label(3)
    # dem2d draws force chains over pale tints of the same colours: lighter, same hue order
    for pid, tint in p2.PHASE_COLOURS.items():
        c = np.array(phases.BY_ID[pid].rgb)
        t = np.array([int(tint[i:i + 2], 16) / 255 for i in (1, 3, 5)])
        assert np.all(t >= c - 1e-9) and np.allclose(t, c + 0.7 * (1 - c), atol=1 / 255)
