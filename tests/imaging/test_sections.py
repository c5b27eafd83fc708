"""Gradation → disk specimen (imaging.sections): the specimen carries the gradation's coarse fraction, records
its seed, and is reused. Self-made gradations."""
import json

import pytest

from asphalt_dem.errors import InputError

# two self-made gradations (percent passing), a dense 12.5 mm mix and a stone-matrix-like gap grading
DENSE = {19.0: 100.0, 12.5: 98.0, 9.5: 88.0, 4.75: 60.0, 2.36: 38.0, 0.6: 18.0, 0.075: 6.0}
GAP = {19.0: 100.0, 12.5: 90.0, 9.5: 62.0, 4.75: 26.0, 2.36: 19.0, 0.6: 14.0, 0.075: 9.0}
SMALL = dict(diameter_mm=60.0, thickness_mm=50.0, disk_mm=0.6, pixel_mm=0.2, void_pct=4.0)


def _csv(tmp_path):
    p = tmp_path / "grad.csv"
    lines = ["sieve_mm,dense_pct_passing,gap_pct_passing"]
    for s in sorted(DENSE, reverse=True):
        lines.append(f"{s},{DENSE[s]},{GAP[s]}")
    p.write_text("\n".join(lines) + "\n")
    return p


def test_read_gradation_file_column(tmp_path):
    from imaging.sections import read_gradation

    p = _csv(tmp_path)
    g, src = read_gradation(f"{p}:gap_pct_passing")
    assert g == {k: GAP[k] for k in sorted(GAP)} and src.endswith(":gap_pct_passing")
    with pytest.raises(InputError, match="which one"):
        read_gradation(str(p))
    with pytest.raises(InputError, match="no column 'lane9'"):
        read_gradation(f"{p}:lane9")


@pytest.fixture(scope="module")
def two_specimens(tmp_path_factory):
    from imaging.sections import synth_specimens

    out = tmp_path_factory.mktemp("sections")
    d = synth_specimens(DENSE, [5], out / "dense", prefix="dense", **SMALL)
    g = synth_specimens(GAP, [5], out / "gap", prefix="gap", **SMALL)
    return out, d[0], g[0]


def test_gradation_to_specimen_reproduces_coarse_fraction(two_specimens):
    """The aggregate disks carry the gradation's share retained on 2.36 mm, and the grains' own (disk-area)
    gradation its share retained on 4.75 mm, for a dense and a gap grading that differ by 30 points."""
    from imaging.sections import coarse_fraction
    from asphalt_dem.specimen_io import load_specimen

    for path, grad in ((two_specimens[1], DENSE), (two_specimens[2], GAP)):
        sp = load_specimen(path)
        assert 1500 < sp.n < 3500
        cf = coarse_fraction(sp, grad)
        r = cf["retained_pct"]
        assert abs(r["specimen"] - r["gradation"]) < 5.0, (path.name, r)
        c = cf["coarse_retained_pct"]["4.75"]
        assert abs(c["specimen"] - c["gradation"]) < 10.0, (path.name, c)
    # the gap grading asks for more coarse area (0.84 × 81 % = 68 %) than make_section's default rule gives
    # (capped at 65 %, i.e. 77 % retained): the section gets the gradation's share, within 2 points
    r = coarse_fraction(load_specimen(two_specimens[2]), GAP)["retained_pct"]
    assert abs(r["specimen"] - r["gradation"]) < 2.0, r
    # the two are told apart (the bound above is well inside their difference)
    a = coarse_fraction(load_specimen(two_specimens[2]), GAP)["coarse_retained_pct"]["4.75"]["specimen"]
    b = coarse_fraction(load_specimen(two_specimens[1]), DENSE)["coarse_retained_pct"]["4.75"]["specimen"]
    assert a - b > 15.0


def test_sections_record_their_seed_and_are_reused(two_specimens):
    from imaging.sections import synth_specimens
    from asphalt_dem.specimen_io import load_specimen

    out, dense, _ = two_specimens
    man = json.loads((out / "dense" / "sections.json").read_text())
    assert man["dense-s5"]["seed"] == 5
    sp = load_specimen(dense)
    assert int(sp.extra["synth_seed"]) == 5
    assert json.loads(str(sp.extra["synth_gradation_json"]))["4.75"] == DENSE[4.75]
    t0 = dense.stat().st_mtime_ns
    synth_specimens(DENSE, [5], out / "dense", prefix="dense", **SMALL)
    assert dense.stat().st_mtime_ns == t0  # same gradation, seed and options: the file is kept
