"""The DEM report's ladder picture (diagnose/dem/report.py): the y range holds every point and scatter line (a
curve scatter at the top of the data had sat on the frame), and a step whose backward check dropped an earlier
effect is marked at the next point, where the model is the one left."""
from __future__ import annotations

from types import SimpleNamespace as NS

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from diagnose.dem.report import ladder_ylim, mark_drops  # noqa: E402


def test_ylim_holds_the_largest_value_with_a_margin_and_starts_at_zero():
    fig, ax = plt.subplots()
    ladder_ylim(ax, [12.9, 20.7, 8.3, 21.52, float("nan"), None])
    lo, hi = ax.get_ylim()
    assert lo == 0.0 and hi > 21.52 * 1.1
    ladder_ylim(ax, [])
    assert ax.get_ylim() == (0.0, 1.0)
    plt.close(fig)


def test_a_drop_is_marked_at_the_point_after_its_step_and_only_there():
    steps = [NS(drop_tests=[]),
             NS(drop_tests=[{"effect": "interface:rap", "dropped": True}, {"effect": "friction", "dropped": False,
                                                                            "retest": True}]),
             NS(drop_tests=[])]
    d = NS(steps=steps)
    fig, ax = plt.subplots()
    mark_drops(ax, d, lambda i: [12.9, 11.0, 4.4][i])
    texts = [t for t in ax.texts]
    assert len(texts) == 1 and "−interface:rap" in texts[0].get_text() and "friction" not in texts[0].get_text()
    assert texts[0].xy == (2, 4.4)
    plt.close(fig)
