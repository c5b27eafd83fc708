"""Every registered virtual test (diagnose.dem.protocol.TESTS) implements the whole VirtualTest interface, and
the commands read measurements through it (docs/dev/where-things-go.md, "A new virtual test")."""
from types import SimpleNamespace

import pytest

from diagnose.dem import protocol

METHODS = ("read", "settings", "simulate", "residuals", "errors", "noise")


@pytest.mark.parametrize("name", sorted(protocol.TESTS))
def test_each_virtual_test_implements_the_interface(name):
    cls = protocol.TESTS[name]
    assert issubclass(cls, protocol.VirtualTest) and cls.name == name and cls.measures
    missing = [m for m in METHODS if getattr(cls, m) is getattr(protocol.VirtualTest, m)]
    assert not missing, (name, missing)


def test_the_commands_read_through_the_registered_test(tmp_path, monkeypatch):
    """``calibrate`` / ``diagnose --dem NAME`` read the file with TESTS[NAME].read: a test registered beside
    itt gets its own reader called (here one that records its calls), with no change to the command."""
    from diagnose.dem import cli_calibrate

    calls = []

    class Probe(protocol.ITT):
        name = "probe"

        def read(self, paths, specimens_dir=None, **kw):
            calls.append((paths, specimens_dir))
            return protocol.read_itt_curves(paths, specimens_dir, test="itt", **kw)

    monkeypatch.setitem(protocol.TESTS, "probe", Probe)
    from dem2d.fixture import make_disc_specimen
    from asphalt_dem.specimen_io import save_specimen

    (tmp_path / "specs").mkdir()
    save_specimen(tmp_path / "specs" / "a.npz", make_disc_specimen(12.0, 0.5, seed=1, thickness_mm=50))
    p = tmp_path / "c.csv"
    p.write_text("specimen,diameter_mm,displacement_mm,load_kN\na,24,0,0\na,24,0.1,2\n")
    args = SimpleNamespace(dem="probe", rate_mm_min=None, specimens=str(tmp_path / "specs"),
                           synth_gradation=None, **{o: None for o in cli_calibrate.SYNTH_OPTIONS})
    ds, sections = cli_calibrate.read_dataset(args, [p], tmp_path / "out.json")
    assert [c[1] for c in calls] == [None, str(tmp_path / "specs")] and sections is None
    assert [ms.specimen for ms in ds.specimens] == ["a"] and ds.specimens[0].spec is not None
