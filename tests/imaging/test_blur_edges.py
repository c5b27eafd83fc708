"""Blurred stone edges placed at the half-way level of their *local* ramp, and the dark texture of a
black stone not taken for voids (issue #13, realistic photos). Planted truth drawn here: convex
stones whose tone drifts across them (texture, light falling off over a stone), blurred like a
camera lens; a black basalt whose texture dips below the void level, beside real voids."""
import cv2
import numpy as np

from imaging import SegmentParams, process_image

MORTAR = 0.18


def _drifting_stones(seed=0, size=260):
    """Nine rotated rectangles, each with a linear tone drift of 0.35 -> 0.95 across it in its own
    direction, on a mortar of 0.18; Gaussian blur of 1 px, noise 0.01. Returns (RGB uint8, truth)."""
    rng = np.random.default_rng(seed)
    img = np.full((size, size), MORTAR, np.float32)
    truth = np.zeros((size, size), bool)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    for i in range(3):
        for j in range(3):
            cx, cy = 45 + 85 * j + rng.uniform(-5, 5), 45 + 85 * i + rng.uniform(-5, 5)
            w, h, ang = rng.uniform(40, 60), rng.uniform(30, 50), rng.uniform(0, 180)
            box = cv2.boxPoints(((cx, cy), (w, h), ang))
            m = np.zeros((size, size), np.uint8)
            cv2.fillPoly(m, [np.round(box * 16).astype(np.int32)], 1, shift=4)
            m = m.astype(bool)
            th = rng.uniform(0, 2 * np.pi)
            u = (xx - cx) * np.cos(th) + (yy - cy) * np.sin(th)
            u = (u - u[m].min()) / max(float(np.ptp(u[m])), 1.0)
            img[m] = 0.35 + 0.6 * u[m]
            truth |= m
    img = cv2.GaussianBlur(img, (0, 0), 1.0) + rng.normal(0, 0.01, img.shape).astype(np.float32)
    rgb = np.repeat(np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8)[..., None], 3, axis=2)
    return rgb, truth


def _edge_error_px(agg, truth):
    """Misclassified pixels per true edge pixel: the mean distance (px) the found edge lies off the true one."""
    edge = truth & (cv2.erode(truth.astype(np.uint8), np.ones((3, 3), np.uint8)) == 0)
    return float(np.count_nonzero(agg != truth)) / float(np.count_nonzero(edge))


def test_edges_of_stones_whose_tone_drifts_lie_at_the_local_half_way_level():
    # one level per stone (45 % of the way to its median tone) puts the edge too far in where the
    # stone is darker than its median and too far out where it is lighter; the local half-way level
    # follows the drift. A perfect edge gives 0 here; the blur (1 px) and noise alone leave ~0.1
    rgb, truth = _drifting_stones()
    kw = dict(pixel_mm=0.1, disk_mm=0.1, outline="none", aggregate_tone="light")
    res = process_image(rgb, **kw)
    err = _edge_error_px(np.isin(res.labels, (2, 3)), truth)
    old = process_image(rgb, **kw, params=SegmentParams(local_edge=False))
    err_old = _edge_error_px(np.isin(old.labels, (2, 3)), truth)
    assert err <= 0.25, (err, err_old)
    assert err <= 0.6 * err_old, (err, err_old)
    # the grains stay nine (no stone split or merged by the re-decided edge pixels)
    assert len(res.table["label"]) == 9


def _basalt_photo(seed=1, size=240):
    """A black basalt (0.36 x the mortar, just below the void threshold 0.38) whose mineral texture dips
    to 0.22 x the mortar in blobs of ~2 px (30 % of it; below the off-tone stones' 0.3 floor), among light stones; real voids (0.12 x the mortar) in the
    mortar, one touching the basalt and one touching a light stone. Returns (RGB, basalt, voids)."""
    rng = np.random.default_rng(seed)
    img = np.full((size, size), MORTAR, np.float32)
    yy, xx = np.mgrid[0:size, 0:size]
    basalt = ((xx - 120) / 42.0) ** 2 + ((yy - 120) / 34.0) ** 2 <= 1.0
    light = np.zeros((size, size), bool)
    for cx, cy, r in ((40, 40, 22), (200, 45, 20), (45, 200, 24), (195, 195, 22), (120, 30, 14)):
        light |= (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
    img[light] = 0.7
    fine = cv2.GaussianBlur(rng.standard_normal((size, size)).astype(np.float32), (0, 0), 1.2)
    fine /= fine.std()
    img[basalt] = 0.36 * MORTAR
    img[basalt & (fine > 0.5)] = 0.22 * MORTAR  # the dark minerals: ~30 % of the stone
    voids = np.zeros((size, size), bool)
    for cx, cy, r in ((120, 161, 6), (20, 120, 5), (215, 120, 6), (69, 40, 5), (150, 215, 4)):
        # (120, 161): touches the basalt's lower edge; (69, 40): touches the light stone at (40, 40)
        voids |= (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
    voids &= ~basalt & ~light
    img[voids] = 0.12 * MORTAR
    img = cv2.GaussianBlur(img, (0, 0), 0.8) + rng.normal(0, 0.006, img.shape).astype(np.float32)
    tint = np.float32([1.06, 1.0, 0.92])  # a colour photo (brownish mastic)
    rgb = np.clip(img[..., None] * tint * 255 + 0.5, 0, 255).astype(np.uint8)
    return rgb, basalt, voids


def test_black_stone_texture_is_not_void_and_real_voids_stay():
    rgb, basalt, voids = _basalt_photo()
    kw = dict(pixel_mm=0.1, disk_mm=0.1, outline="none", aggregate_tone="light")
    res = process_image(rgb, **kw)
    agg = np.isin(res.labels, (2, 3))
    inner = cv2.erode(basalt.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    # the basalt is stone but for its outermost pixel, its dark minerals included: those at its edge
    # were voids ringed by the stone (measured: 0.84 of it stone, 0.15 void, without the rule)
    assert agg[inner].mean() >= 0.97, agg[inner].mean()
    assert np.count_nonzero((res.labels == 4) & inner) <= 0.02 * np.count_nonzero(inner)
    # every real void stays a void, also the two that touch a stone (a void beside a stone is no part of it)
    n, lab = cv2.connectedComponents(voids.astype(np.uint8))
    for k in range(1, n):
        core = cv2.erode((lab == k).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
        assert (res.labels[core] == 4).mean() >= 0.9, (k, (res.labels[core] == 4).mean())
    assert res.segmentation.get("n_voids_in_stones", 0) >= 1


def test_scan_whose_darkest_stones_are_as_black_as_its_holes():
    # issue #13's processed scan (tests/imaging/realistic.py) with a gamma of 1.8 on top: its darkest
    # stones become as black as its round holes (medians 0-6 against 0 of 255), so the tone no longer
    # tells them apart; the shape does (a hole fills the ellipse of its moments, a stone is a polygon).
    # Measured: main 512ec78 0.797 on seed 1; this branch without the shape test 0.801 / 0.829
    from imaging.validate import iou
    from realistic import realistic_core

    for seed, floor in ((1, 0.83), (2, 0.87)):
        c = realistic_core("scan-processed", seed, pixel_mm=0.2)
        img = np.clip(255.0 * (c.image / 255.0) ** 1.8 + 0.5, 0, 255).astype(np.uint8)
        res = process_image(img, diameter_mm=100.0, disk_mm=1.0)
        inside = c.labels > 0
        stone = c.labels == 2
        assert iou(np.isin(res.labels, (2, 3)) & inside, stone) >= floor, seed
        # stones called holes: 10 and 8 % of the stone pixels without the shape test
        assert np.count_nonzero((res.labels == 4) & stone) <= 0.05 * np.count_nonzero(stone), seed
        assert res.segmentation["void_side"].startswith("dark holes")


def test_realistic_photo_on_cloth_beats_main():
    # the realistic colour photo on black cloth (tests/imaging/realistic.py, 0.125 mm/px, seed 1):
    # main 512ec78 0.860 aggregate IoU; this branch 0.886
    from imaging.validate import iou
    from realistic import realistic_core

    c = realistic_core("photo-black-cut-2", 1, pixel_mm=0.125)
    res = process_image(c.image, diameter_mm=100.0, disk_mm=0.3)
    inside = c.labels > 0
    assert iou(np.isin(res.labels, (2, 3)) & inside, c.labels == 2) >= 0.875
    assert np.count_nonzero(res.labels[inside] == 3) == 0  # no RAP invented
