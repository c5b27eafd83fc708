"""Mask noise before the separation (imaging._clean) and the independent polygon packings
(tests/imaging/indep.polygon_mosaic) it was found on."""
import cv2
import numpy as np
import pytest

from imaging import separate_grains
from imaging._clean import clean_mask, typical_half_width

from indep import polygon_mosaic


def _stones_and_specks(n_specks=20, seed=0):
    """Twelve 30 px squares on a mortar frame, and ``n_specks`` specks (radius-1 disks, 5 px) between them."""
    rng = np.random.default_rng(seed)
    lab = np.ones((260, 400), np.uint8)
    for k in range(12):
        r, c = 20 + 80 * (k // 6), 20 + 62 * (k % 6)
        lab[r:r + 30, c:c + 30] = 2
    placed = 0
    while placed < n_specks:
        x, y = int(rng.integers(3, 397)), int(rng.integers(3, 257))
        if (lab[y - 3:y + 4, x - 3:x + 4] == 1).all():
            cv2.circle(lab, (x, y), 1, 2, -1)
            placed += 1
    return lab


def test_specks_are_not_grains():
    # the stones' half-width is 15 px (the squares' distance-transform peak; the specks, more in number
    # but not in area, do not pull it down), so a speck of 5 px is far
    # below pi (0.15 w)^2 = 16 px: the twenty specks are dropped, the twelve stones kept; without the
    # cleaning every speck above the 4 px minimum area is a grain
    lab = _stones_and_specks()
    assert typical_half_width(lab == 2) == pytest.approx(15.0, abs=0.6)
    g, _, sc = separate_grains(lab, 0.1, return_scores=True)
    assert int(g.max()) == 12
    assert sc["mask_clean"]["n_specks"] == 20
    assert int(separate_grains(lab, 0.1, clean=False)[0].max()) == 32
    # a speck stays its phase (grain 0): the grains lie on the given mask, the label image is not changed
    assert np.all(g[lab != 2] == 0)


def test_small_stones_are_not_specks():
    # a stone of 8 x 8 px among 30 px stones is above pi (0.15 w)^2 and stays a grain
    lab = _stones_and_specks(n_specks=0)
    lab[200:208, 380:388] = 2
    assert int(separate_grains(lab, 0.1)[0].max()) == 13


def test_hole_filling_is_off_by_default_and_round_only():
    # a round pin hole (r 2 px) and a sliver (2 x 14 px) inside a 40 px square: by default no hole is
    # filled (a pocket of mortar where stones meet looks the same); asked to, only the round one
    m = np.zeros((80, 80), np.uint8)
    m[20:60, 20:60] = 1
    cv2.circle(m, (32, 40), 2, 0, -1)
    m[28:42, 50:52] = 0
    c0, i0 = clean_mask(m)
    assert i0["n_holes_filled"] == 0 and np.array_equal(c0, m)
    c1, i1 = clean_mask(m, hole_frac=0.3)
    assert i1["n_holes_filled"] == 1
    assert c1[40, 32] == 1 and c1[34, 50] == 0 and c1[34, 51] == 0


def test_polygon_mosaic_truth():
    # the generator's own claims: the coverage asked, one 4-connected piece per stone, a wide size
    # range, elongated stones, straight faces (convex stones: solidity near 1), and noise that changes
    # the mask near the edges only
    g, mask, cov = polygon_mosaic(300, 300, 0.90, seed=5)
    n = int(g.max())
    assert abs(cov - 0.90) < 0.01 and n >= 25
    area = np.bincount(g.ravel())[1:]
    assert area.max() / area.min() > 10
    sol, asp = [], []
    for i in range(1, n + 1):
        m = (g == i).astype(np.uint8)
        assert cv2.connectedComponents(m, connectivity=4)[0] == 2
        cnt, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        sol.append(area[i - 1] / max(cv2.contourArea(cv2.convexHull(cnt[0])), 1.0))
        (_, _), (w, h), _ = cv2.minAreaRect(cnt[0])
        asp.append(max(w, h) / max(min(w, h), 1.0))
    assert np.median(sol) > 0.95 and np.median(asp) > 1.4
    differ = mask != (g > 0)
    assert 0.002 < differ.mean() < 0.05
    inner = cv2.erode((g > 0).astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
    assert differ[inner].mean() < 0.01  # inside the stones only the pin holes
