"""A small end-to-end dem3d run for ``samples/demo.py``: virtual DSR sweep with pictures and VTK,
and a dynamic-modulus run with pictures, written under ``out_dir`` (about a minute of CPU).

It calls the library the ``dsr`` and ``dynmod`` commands call (no CLI import): the same JSON keys
the commands write, the same pictures.
"""
from __future__ import annotations

from pathlib import Path

from asphalt_dem.fileio import write_json

BURGERS_SHEAR = {"Km_Pa": 2.0e7, "Cm_Pa_s": 4.0e7, "Kk_Pa": 1.0e6, "Ck_Pa_s": 5.0e6}
MASTIC_TENSILE = {"Km_Pa": 3.0e10, "Cm_Pa_s": 4.0e9, "Kk_Pa": 9.0e9, "Ck_Pa_s": 4.5e8}
DSR_FREQUENCIES_HZ = (0.01, 0.1, 1.0, 10.0)
DYNMOD_FREQUENCIES_HZ = (1.0, 5.0, 10.0)


def run_demo(out_dir="out/dem3d", particle_mm=0.4, element_mm=4.0):
    """Writes dsr.json, dsr*.png, vtk/, dynmod.json, dynmod*.png; returns a one-line summary dict."""
    from . import dsr, dynmod, plots
    from .vtk import export_vtk

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "burgers.json", BURGERS_SHEAR)
    write_json(out / "mastic.json", MASTIC_TENSILE)

    d = dsr.sweep(BURGERS_SHEAR, DSR_FREQUENCIES_HZ, particle=particle_mm * 1e-3, keep_series=True)
    runs, test = d.pop("_series"), d.pop("_test")
    d["error_vs_analytic"] = dsr.error_vs_analytic(d)
    d["analytic_curve"] = dsr.analytic_curve(test.mastic, DSR_FREQUENCIES_HZ)
    plots.dsr_pictures(d, test, runs, out / "dsr.png")
    d["vtk"] = [str(p) for p in export_vtk(test.model, test.spec, out / "vtk", "dsr")]
    write_json(out / "dsr.json", d)

    size, element = dynmod.geometry(MASTIC_TENSILE, None, element_mm)
    m = dynmod.run(MASTIC_TENSILE, DYNMOD_FREQUENCIES_HZ, size=size, element=element, keep_series=True)
    runs, test = m.pop("_series"), m.pop("_test")
    plots.dynmod_pictures(m, test, runs, out / "dynmod.png")
    write_json(out / "dynmod.json", m)
    return {"dsr_error_vs_burgers": d["error_vs_analytic"], "dsr_n_particles": d["n_particles"],
            "dynmod_E_star_MPa": [p["E_star_MPa"] for p in m["points"]], "out_dir": str(out)}


if __name__ == "__main__":
    print(run_demo())
