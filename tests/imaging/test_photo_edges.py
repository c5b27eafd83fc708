"""Issue #13 on realistic photos, the errors left after the local edges (branch photo): stones darker
than the mortar told from darker patches of the mortar, sand grains stuck to a stone's outline. Planted
truth drawn here (a stone with a step edge beside a smooth dark dip of the mortar; a square stone
with a round grain of another tone stuck to its side; a black triangle's corners), and one realistic
photo at full resolution."""
import cv2
import numpy as np

from imaging import SegmentParams, process_image
from imaging._segment import _drop_sand_bumps, _off_tone_stones

PX = 0.125


def _dip_and_black_stone(seed=0, size=240):
    """Stones-bright scale (mortar 1): a hexagonal stone of 0.55 (radius 16 px) with a step edge, and a
    Gaussian dip of the mortar to 0.68 (sigma 9 px: below 0.8 over about 8 mm2) — the mortar's tone
    drifting, or light not quite flat; blur 1 px, noise 0.02. Returns (g, truth of the stone)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    g = np.ones((size, size), np.float32)
    g -= 0.32 * np.exp(-((xx - 60) ** 2 + (yy - 60) ** 2) / (2 * 9.0 ** 2))
    ang = np.linspace(0, 2 * np.pi, 7)[:-1] + 0.3
    hexa = np.column_stack([170 + 16 * np.cos(ang), 170 + 16 * np.sin(ang)])
    stone = np.zeros((size, size), np.uint8)
    cv2.fillPoly(stone, [np.round(hexa * 16).astype(np.int32)], 1, shift=4)
    g = np.where(stone > 0, 0.55, g).astype(np.float32)
    g = cv2.GaussianBlur(g, (0, 0), 1.0) + rng.normal(0, 0.02, g.shape).astype(np.float32)
    return g, stone > 0


def test_a_darker_patch_of_the_mortar_is_no_off_tone_stone():
    # the mortar's tone drifts (a dip to 0.68 of its level, as dark as a black basalt's lighter
    # pixels; its median about 0.75 of the mortar ring around it, the stone's 0.55: the test compares
    # those medians with off_tone_contrast 0.72, it does not look for the step). Before (no contrast test,
    # off_tone_contrast=0): the patch was a stone too (measured: 2-4 % of the union of the realistic
    # photos' aggregate came from such patches)
    g, truth = _dip_and_black_stone()
    mask = np.ones(g.shape, bool)
    none = np.zeros(g.shape, bool)
    found, n = _off_tone_stones(g, mask, none, none, PX, SegmentParams())
    assert n == 1
    assert np.count_nonzero(found & truth) >= 0.9 * np.count_nonzero(truth)
    patch = np.zeros(g.shape, bool)
    cv2.circle(patch.view(np.uint8), (60, 60), 20, 1, -1)
    assert not found[patch].any()
    # the precondition: without the test the patch is found (it is dark and large enough)
    found0, n0 = _off_tone_stones(g, mask, none, none, PX, SegmentParams(off_tone_contrast=0))
    assert n0 == 2 and found0[patch].any()


def _square_with_grain(grain_tone, size=120):
    """A 50 x 50 px stone of tone 3.0 (mortar 1) with a round grain (radius 4.5 px, 1.1 mm) stuck to the
    middle of its right side; returns (stone mask, tone image, truth of the square)."""
    sq = np.zeros((size, size), np.uint8)
    sq[35:85, 30:80] = 1
    grain = np.zeros((size, size), np.uint8)
    cv2.circle(grain, (83, 60), 4, 1, -1)
    grain &= 1 - sq
    g = np.where(sq > 0, 3.0, np.where(grain > 0, grain_tone, 1.0)).astype(np.float32)
    return (sq | grain) > 0, g, sq > 0


def test_sand_grain_of_its_own_tone_stuck_to_a_stone_is_mortar():
    mask = np.ones((120, 120), bool)
    p = SegmentParams()
    stone, g, sq = _square_with_grain(1.8)
    out = _drop_sand_bumps(stone, g, p.sand_bump_mm / PX, mask, p)
    assert not out[~sq].any()                   # the grain went back to the mortar
    assert np.count_nonzero(out & sq) == np.count_nonzero(sq)  # the square, corners included, stays
    # a grain of the stone's own tone is the stone's (a bump of the outline that nothing tells apart)
    stone2, g2, _ = _square_with_grain(3.0)
    assert np.array_equal(_drop_sand_bumps(stone2, g2, p.sand_bump_mm / PX, mask, p), stone2)
    # a small stone the opening would take whole stays
    small = np.zeros((120, 120), bool)
    small[50:58, 50:62] = True
    assert np.array_equal(_drop_sand_bumps(small, np.where(small, 3.0, 1.0).astype(np.float32),
                                           p.sand_bump_mm / PX, mask, p), small)


def test_realistic_photo_on_cloth_full_resolution_floor():
    # the realistic colour photo on black cloth (tests/imaging/realistic.py, 0.125 mm/px, seed 3):
    # main 66096e7 0.890 aggregate IoU inside the true disc; this branch 0.911 (the darker mortar
    # patches no longer off-tone stones, the black stones' corners regrown and their edges placed
    # locally, sand bumps off; each alone is not enough for 0.90 on this image)
    from imaging.validate import iou
    from realistic import realistic_core

    c = realistic_core("photo-black-cut-2", 3, pixel_mm=PX)
    res = process_image(c.image, diameter_mm=100.0, disk_mm=0.3)
    inside = c.labels > 0
    assert iou(np.isin(res.labels, (2, 3)) & inside, c.labels == 2) >= 0.90
    assert np.count_nonzero(res.labels[inside] == 3) == 0  # no RAP invented


def test_black_stone_keeps_its_corners():
    # a black stone (0.5 of the mortar) shaped as a triangle with three ~60 deg corners: the 0.35 mm
    # opening that keeps films and void rims out takes its corners off; regrown into the dark pixels
    # (off_tone_regrow_mm) they come back. Measured: 10 stone pixels missed against 28 with the plain
    # opening (off_tone_regrow_mm=0)
    rng = np.random.default_rng(0)
    tri = np.array([[30, 120], [130, 120], [80, 40]], np.float32)
    m = np.zeros((160, 160), np.uint8)
    cv2.fillPoly(m, [np.round(tri * 16).astype(np.int32)], 1, shift=4)
    g = cv2.GaussianBlur(np.where(m > 0, 0.5, 1.0).astype(np.float32), (0, 0), 1.0)
    g = g + rng.normal(0, 0.02, g.shape).astype(np.float32)
    mask, none, truth = np.ones(g.shape, bool), np.zeros(g.shape, bool), m > 0
    missed = {}
    for rg in (0.25, 0.0):
        found, n = _off_tone_stones(g, mask, none, none, PX, SegmentParams(off_tone_regrow_mm=rg))
        assert n == 1
        missed[rg] = int(np.count_nonzero(truth & ~found))
        assert np.count_nonzero(found & ~truth) <= 0.03 * truth.sum()  # it does not leak
    assert missed[0.0] >= 20                      # the precondition: the opening cuts the corners
    assert missed[0.25] <= 0.5 * missed[0.0], missed
