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


def test_pin_holes_are_filled_pockets_and_slivers_are_not():
    # inside a 40 px square: round pin holes (digital disks of radius 1, 2, 3) are filled by default; a
    # sliver (2 x 14 px), a triangle (the pocket straight faces leave) and a 1 px gap are not
    m = np.zeros((90, 90), np.uint8)
    m[10:80, 10:80] = 1
    for x, y, r in ((25, 25, 1), (45, 25, 2), (65, 25, 3)):
        cv2.circle(m, (x, y), r, 0, -1)
    m[40:54, 22:24] = 0
    cv2.fillPoly(m, [np.array([[50, 42], [60, 60], [42, 58]], np.int32)], 0)
    m[70, 30] = 0
    c, info = clean_mask(m)
    assert info["n_holes_filled"] == 3
    assert c[25, 25] == 1 and c[25, 45] == 1 and c[25, 65] == 1
    assert c[45, 22] == 0 and c[55, 50] == 0 and c[70, 30] == 0
    # hole_frac=0 turns the filling off
    assert clean_mask(m, hole_frac=0.0)[1]["n_holes_filled"] == 0


def test_pocket_where_three_stones_meet_is_not_filled():
    # three disks of radius 20 whose centres are 38 px apart overlap in pairs and enclose the concave
    # triangle between them: as small as a pin hole near its centre, but its corners run out along the
    # contacts, so it stays (it is the only evidence of the three contacts)
    m = np.zeros((120, 120), np.uint8)
    for k in range(3):
        t = np.pi / 2 + 2 * np.pi * k / 3
        cv2.circle(m, (int(round(60 + 22 * np.cos(t))), int(round(60 - 22 * np.sin(t)))), 20, 1, -1)
    bg = (m == 0).astype(np.uint8)
    n, lab = cv2.connectedComponents(bg, connectivity=4)
    assert n == 3  # the outside and the pocket
    c, info = clean_mask(m)
    assert info["n_holes_filled"] == 0 and np.array_equal(c, m)


def _stones_with_pin_holes(seed=0):
    """Twelve separate 36 x 28 px stones, each with two pin holes (disks of radius 1-2 px) off its
    centre; their true count is 12."""
    rng = np.random.default_rng(seed)
    lab = np.ones((200, 400), np.uint8)
    for k in range(12):
        r, c = 20 + 90 * (k // 6), 20 + 62 * (k % 6)
        lab[r:r + 36, c:c + 28] = 2
        for dy, dx in ((10, 9), (25, 18)):
            y, x = r + dy + int(rng.integers(-2, 3)), c + dx + int(rng.integers(-2, 3))
            cv2.circle(lab, (x, y), int(rng.integers(1, 3)), 1, -1)
    return lab


def test_pin_holes_do_not_split_stones():
    # a pin hole breaks the stone's distance-transform ridge into a ring of maxima, and its rim is as
    # concave as a contact's pocket: without the filling the twelve stones are split into more pieces
    lab = _stones_with_pin_holes()
    g, _, sc = separate_grains(lab, 0.1, return_scores=True)
    assert sc["mask_clean"]["n_holes_filled"] == 24
    assert int(g.max()) == 12
    # the grains lie on the given mask: a filled hole stays mortar (grain 0)
    assert np.all(g[lab != 2] == 0)
    assert int(separate_grains(lab, 0.1, clean=False)[0].max()) > 12


def test_noisy_polygon_packing_count():
    # the independent crushed-stone packing with hand-labelling noise (pin holes, edge jitter, specks):
    # main's separation counted +54 ... +78 % here (75 % coverage, seeds 1-8), the target is +-20 %
    for seed in (3, 5):
        g, mask, _ = polygon_mosaic(300, 300, 0.75, seed=seed)
        n_true = int(g.max())
        n = int(separate_grains(np.where(mask > 0, 2, 1).astype(np.uint8), 0.1)[0].max())
        assert abs(n - n_true) <= 0.20 * n_true, (seed, n, n_true)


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


def test_full_packing_keeps_its_pockets():
    # the independent ellipse packing at 96 %: the mortar is left in many small enclosed pockets where
    # stones meet, as small as pin holes; the disk test fills at most one of them (a rule by area and
    # roundness alone filled them and took the count from -9 to -43 %)
    from indep import ellipse_mosaic

    for seed in (1, 2):
        g, _ = ellipse_mosaic(300, 300, 34, 0.96, seed=seed)
        m = (g > 0).astype(np.uint8)
        n_bg, _, st, _ = cv2.connectedComponentsWithStats(1 - m, connectivity=4)
        n_small = int(np.count_nonzero(st[1:, cv2.CC_STAT_AREA] <= 60))
        assert n_small >= 10
        assert clean_mask(m)[1]["n_holes_filled"] <= 1


def test_cleaning_is_idempotent():
    # pin holes pull the stones' half-width down; it is measured again on the filled mask, so a mask
    # cleaned once is not changed by a second cleaning (the hole and speck limits scale with it)
    _, mask, _ = polygon_mosaic(300, 300, 0.75, seed=3)
    c1, i1 = clean_mask(mask)
    c2, i2 = clean_mask(c1)
    assert i1["n_holes_filled"] > 20
    assert i2["n_holes_filled"] == 0 and i2["n_specks"] == 0
    assert np.array_equal(c1, c2)
    assert i2["half_width_px"] == pytest.approx(i1["half_width_px"])
