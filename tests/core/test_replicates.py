"""The one replicate-grouping rule (asphalt_dem.replicates): fit, diagnose and dsr report the same noise floor
for the same measurement file, and the rule groups what it says it groups."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from asphalt_dem import replicates
from asphalt_dem.measurements import load

ROOT = Path(__file__).resolve().parents[2]
LANE = ROOT / "samples" / "data" / "fhwa-ptf-binders" / "lane01.csv"


@pytest.fixture(scope="module", params=["as measured", "every step of the rule matters"])
def one_temperature_file(request, tmp_path_factory):
    """lane01's 70 °C rows (three replicates, a measured strain_pct column): one file for all three commands.

    The second file makes each step of the rule decide something: each replicate's temperature 0.04 °C and
    frequencies 0.3 % apart (inside the tolerances: still replicates), and a copy of every row at 2.5× the
    strain with |G*| × 1.3 (a strain *series*: its own groups; a path that ignored the condition would merge
    the levels and report a scatter of ~13 %)."""
    lines = LANE.read_text().splitlines()
    head = lines[0].split(",")
    iT, iF, iS = head.index("temperature_C"), head.index("frequency_Hz"), head.index("specimen")
    iE, iG = head.index("strain_pct"), head.index("G_star_Pa")
    rows = [ln.split(",") for ln in lines[1:] if float(ln.split(",")[iT]) == 70.0]
    if request.param != "as measured":
        out = []
        for r in rows:
            k = int(r[iS][-1]) - 2  # replicate r1, r2, r3 -> -1, 0, 1
            r = list(r)
            r[iT] = f"{70.0 + 0.04 * k:g}"
            r[iF] = f"{float(r[iF]) * (1 + 0.003 * k):.7g}"
            hi = list(r)
            hi[iS] = r[iS] + "-hi"
            hi[iE] = f"{2.5 * float(r[iE]):.4g}"
            hi[iG] = f"{1.3 * float(r[iG]):.6g}"
            out += [r, hi]
        rows = out
    p = tmp_path_factory.mktemp("rep") / "lane01_70C.csv"
    p.write_text("\n".join([lines[0]] + [",".join(r) for r in rows]) + "\n")
    return p


def test_fit_diagnose_and_dsr_report_the_same_noise_floor(one_temperature_file, tmp_path):
    import rheology
    from dem3d import dsr
    from dem3d.measured import measured_sweep
    from diagnose.residuals import noise_floor

    sw = load([one_temperature_file]).sweep
    # fit: the JSON the command writes
    out = tmp_path / "fit.json"
    subprocess.run([sys.executable, "-m", "asphalt_dem", "fit", str(one_temperature_file), "--model", "burgers",
                    "--json", str(out), "--starts", "1"], check=True, cwd=ROOT, capture_output=True)
    fit_noise = json.loads(out.read_text())["noise"]
    # diagnose: the floor its JSON's "noise" is written from
    diag = noise_floor(sw).to_json()
    # dsr: compare_with_measured on the rows the command reads (a DEM sweep is not needed for the floor)
    meas = measured_sweep(one_temperature_file, "dsr")
    fm, Gm, dm = dsr.measured_curve(meas, 70.0)  # (--measured-temperature-c 70)
    pts = [{"frequency_Hz": float(f), "G_star_Pa": float(g), "phase_deg": float(d)} for f, g, d in zip(fm, Gm, dm)]
    dsr_noise = dsr.compare_with_measured({"points": pts, "analytic": pts}, meas, 70.0)["replicate_noise"]
    lib = rheology.replicate_scatter(sw)
    for key in ("G_star_pct", "phase_deg"):
        vals = [fit_noise[key], diag[key], dsr_noise[key], lib[key]]
        assert max(vals) - min(vals) <= 1e-12 * max(vals), (key, vals)
    assert fit_noise["n_points"] == diag["n_replicate_points"] == dsr_noise["n_points"]
    # the file's replicates really are scattered by a few percent (not a floor of zero by accident), and
    # the strain series of the second file stays apart (merged, its 1.3× levels would read ~13 %)
    assert 0.5 < diag["G_star_pct"] < 10 and diag["n_replicate_groups"] >= 20


def _planted(n_groups=400, n_rep=3, sd_pct=3.0, sd_deg=0.4, jitter=0.0, seed=0):
    rng = np.random.default_rng(seed)
    T = np.repeat(rng.choice([10.0, 30.0, 50.0], n_groups), n_rep)
    f = np.repeat(np.logspace(-2, 1, n_groups), n_rep)  # 1.7 % apart at 400 groups * (1 + jitter * rng.uniform(-1, 1, n_groups * n_rep))
    spec = np.tile([f"r{k}" for k in range(n_rep)], n_groups)
    g = 1e6 * np.exp(sd_pct / 100 * rng.standard_normal(T.size))
    p = 40 + sd_deg * rng.standard_normal(T.size)
    return T, f, g, p, spec


def test_planted_scatter_is_recovered_with_frequency_jitter_inside_the_tolerance():
    T, f, g, p, spec = _planted(jitter=0.002)  # replicate frequencies 0.2 % apart: same frequency
    s = replicates.noise(T, f, g, p, spec)
    assert s["n_groups"] == 400 and s["n_points"] == 1200
    assert abs(s["G_sd_pct"] - 3.0) < 0.15 and abs(s["phase_sd_deg"] - 0.4) < 0.02
    assert abs(s["G_star_pct"] - 3.0 * math.sqrt(2 / math.pi)) < 0.15


def test_no_bin_edges():
    # two frequencies 0.1 % apart that a rounding of log10 f to 2 decimals would put in different bins
    edge = 10 ** 0.005
    f = np.array([edge * 0.9995, edge * 1.0005])
    assert round(math.log10(f[0]), 2) != round(math.log10(f[1]), 2)
    assert len(set(replicates.groups([20.0, 20.0], f))) == 1


@pytest.mark.parametrize("a, b, same", [(1.0, 1.01, True), (0.0701, 0.0712, True), (1.0, 2.0, False),
                                        (50.0, 60.0, False), (0.0, 10.0, False), (0.0, 0.0, True)])
def test_conditions_jitter_joins_real_levels_split(a, b, same):
    g = replicates.groups([20.0, 20.0], [1.0, 1.0], {"c": [a, b]})
    assert (g[0] == g[1]) == same


def test_conditions_split_inside_a_frequency_not_along_the_column():
    # a measured strain that drifts along the sweep (0.07 -> 0.10 %) must not cut replicates apart,
    # and must not merge different frequencies either
    f = np.repeat(np.logspace(-1, 1, 30), 2)
    strain = np.repeat(np.linspace(0.07, 0.10, 30), 2) * np.tile([1.0, 1.012], 30)
    g = replicates.groups(np.full(60, 34.0), f, {"strain_pct": strain})
    assert len(np.unique(g)) == 30 and np.all(g[0::2] == g[1::2])


def test_one_specimen_repeats_are_not_replicates():
    T, f, g, p, spec = _planted(n_groups=20)
    assert replicates.noise(T, f, g, p, np.full(T.size, "r0")) is None
