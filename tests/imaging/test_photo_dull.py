"""Issue #13 on realistic photos, what branch photo3 changed: dull stones that the seeds catch only in
pieces, black stones of low contrast ringed by mortar (told from the dark mortar necks between stones
and from a smooth dip of the mortar's tone), and the review notes (SegmentParams checked; the sand-bump
step in mm and kept off the off-tone stones; the tone_split=False path reads the stones' coverage).
Planted truth drawn here, stones-bright scale (mortar 1) unless said."""
import cv2
import numpy as np
import pytest

from asphalt_dem.errors import InputError
from imaging import SegmentParams, segment
from imaging._segment import _drop_sand_bumps, _dull_stones, _off_tone_stones

PX = 0.125


def _hexagon(cx, cy, r, size):
    ang = np.linspace(0, 2 * np.pi, 7)[:-1] + 0.3
    m = np.zeros(size, np.uint8)
    cv2.fillPoly(m, [np.round(np.column_stack([cx + r * np.cos(ang), cy + r * np.sin(ang)]) * 16).astype(np.int32)],
                 1, shift=4)
    return m > 0


def _finish(g, seed=0):
    g = cv2.GaussianBlur(g.astype(np.float32), (0, 0), 1.0)
    return g + np.random.default_rng(seed).normal(0, 0.02, g.shape).astype(np.float32)


def test_low_contrast_black_stone_ringed_by_mortar_is_a_stone():
    # a black stone at 0.76 of the mortar (the realistic photos' basalts reach 0.79) alone in the mortar,
    # with a step edge: above the contrast cut 0.72, so main dropped it as a darker mortar patch; its
    # outline runs through mortar only, so off_tone_isolated_contrast 0.78 keeps it
    size = (200, 200)
    truth = _hexagon(100, 100, 18, size)
    g = _finish(np.where(truth, 0.76, 1.0))
    mask, none = np.ones(size, bool), np.zeros(size, bool)
    found, n = _off_tone_stones(g, mask, none, none, PX, SegmentParams())
    assert n == 1 and np.count_nonzero(found & truth) >= 0.8 * truth.sum()  # (the local edges come later)
    assert np.count_nonzero(found & ~truth) <= 0.05 * truth.sum()
    # the rule is what finds it (main's behaviour: the isolated rescue off)
    assert _off_tone_stones(g, mask, none, none, PX, SegmentParams(off_tone_isolated_contrast=0.0))[1] == 0


def test_dark_mortar_neck_between_stones_and_a_smooth_dip_stay_mortar():
    # about the same tone (0.74; 0.77 of the ring round it) between two stones (a mortar neck darkened
    # beside them: on the realistic photos the false off-tone regions ran along stones; 88 % of its
    # outline within 3 px of them), and a smooth Gaussian dip of the mortar to 0.40
    # (sigma 12 px; its median 0.76 of the ring round it, but no step edge: gradient / contrast at its
    # outline 0.12 against 0.18 for the stone above, blurred by 1 px) on its own: neither is rescued
    size = (220, 280)
    a = np.zeros(size, bool)
    a[40:180, 30:100] = True
    b = np.zeros(size, bool)
    b[40:180, 124:194] = True
    neck = np.zeros(size, bool)
    neck[40:180, 100:124] = True
    yy, xx = np.mgrid[0:size[0], 0:size[1]].astype(np.float32)
    dip = 1.0 - 0.60 * np.exp(-((xx - 235) ** 2 + (yy - 110) ** 2) / (2 * 12.0 ** 2))
    g = _finish(np.where(a | b, 1.3, np.where(neck, 0.74, dip)))
    mask = np.ones(size, bool)
    stone = (a | b)
    found, n = _off_tone_stones(g, mask, stone, np.zeros(size, bool), PX, SegmentParams())
    assert not found[neck].any(), n
    assert not found[:, 205:].any(), n
    # the preconditions: the neck is rescued if a stone-lined outline did not count (share 1), and the
    # dip if no step edge were asked for
    f1, _ = _off_tone_stones(g, mask, stone, np.zeros(size, bool), PX, SegmentParams(off_tone_isolated_share=1.0))
    assert f1[neck].mean() > 0.5
    f2, _ = _off_tone_stones(g, mask, stone, np.zeros(size, bool), PX, SegmentParams(off_tone_isolated_step=0.0))
    assert f2[:, 205:].any()


def _dull_scene(seed=3):
    """A photo (grey, mortar 0.20): eight bright stones (0.60), one dull stone (0.28, 1.36 x the mortar
    here, below the seed level 1 + 0.6 (Otsu - 1) = 1.42) with granite speckle, and sand grains of the dull tone (radius 2-4 px
    = 0.25-0.5 mm) in the mortar. Returns (image, specimen mask, dull stone truth, sand truth)."""
    rng = np.random.default_rng(seed)
    size = (320, 320)
    img = np.full(size, 0.20, np.float32)
    bright = np.zeros(size, bool)
    for cx, cy in [(50, 50), (160, 45), (270, 55), (50, 270), (160, 275), (270, 265), (45, 160), (275, 160)]:
        bright |= _hexagon(cx, cy, 22, size)
    dull = _hexagon(160, 160, 26, size)
    sand = np.zeros(size, np.uint8)
    for x, y in [(105, 110), (215, 105), (110, 215), (215, 215), (100, 160), (225, 160)]:
        cv2.circle(sand, (x, y), int(rng.integers(2, 5)), 1, -1)
    sand = sand > 0
    speck = cv2.GaussianBlur(rng.normal(0, 1, size).astype(np.float32), (0, 0), 1.2)
    speck /= speck.std()
    img = np.where(bright, 0.60, img)
    img = np.where(dull, 0.28 - np.where(speck > 1.2, 0.07, 0.0) + 0.01 * speck, img)
    img = np.where(sand, 0.28, img)
    img = cv2.GaussianBlur(img, (0, 0), 1.0) + rng.normal(0, 0.006, size).astype(np.float32)
    return np.clip(img, 0, 1), np.ones(size, bool), dull, sand


def test_dull_textured_stone_is_found_and_sand_of_its_tone_is_not():
    img, mask, dull, sand = _dull_scene()
    lab, info = segment(img, PX, mask, aggregate_tone="light")
    agg = np.isin(lab, (2, 3))
    assert agg[dull].mean() >= 0.85, agg[dull].mean()
    assert agg[sand].mean() <= 0.1
    assert info["n_dull_stones"] >= 1
    # main's behaviour (no dull-stone step): no seed in the stone, it is mortar
    lab0, _ = segment(img, PX, mask, aggregate_tone="light", params=SegmentParams(dull_ratio=0))
    assert np.isin(lab0, (2, 3))[dull].mean() <= 0.6


def test_dull_step_opening_keeps_the_sand_out():
    # sand grains of the dull tone: single grains of the largest size (radius 4.5 px = 0.56 mm, 1 mm2) are
    # below dull_mm2; a chain of ten touching grains (radius 3 px = 0.375 mm, about 4 mm2 in all) is large
    # enough but narrower than the 0.5 mm (4 px) opening, which takes it
    size = (160, 160)
    sand = np.zeros(size, np.uint8)
    for x, y in [(40, 120), (120, 120), (120, 40)]:
        cv2.circle(sand, (x, y), 4, 1, -1)
    for k in range(10):
        cv2.circle(sand, (20 + 5 * k, 40), 3, 1, -1)
    g = _finish(np.where(sand > 0, 1.4, 1.0))
    none = np.zeros(size, bool)
    assert _dull_stones(g, np.ones(size, bool), none, none, PX, SegmentParams())[1] == 0
    assert _dull_stones(g, np.ones(size, bool), none, none, PX, SegmentParams(dull_open_mm=0.2))[1] >= 1


@pytest.mark.parametrize("kw, field", [
    ({"void_ratio": -0.1}, "void_ratio"), ({"edge_frac": 1.5}, "edge_frac"), ({"open_mm": float("nan")}, "open_mm"),
    ({"median_px": 2.5}, "median_px"), ({"separation": "watershed"}, "separation"), ({"size_prior": "yes"}, "size_prior"),
    ({"dull_ratio": 0.9}, "dull_ratio"), ({"local_edge_conf_px": (4.0, 2.0)}, "local_edge_conf_px"),
    ({"off_tone_local_edge": "mean"}, "off_tone_local_edge"), ({"min_stone_mm2": -1}, "min_stone_mm2"),
    ({"dull_ratio": 1e7}, "dull_ratio"), ({"local_edge_sigma_px": 0.0}, "local_edge_sigma_px"),
    ({"local_edge_conf_px": ("a", "b")}, "local_edge_conf_px"),
])
def test_segment_params_are_checked(kw, field):
    with pytest.raises(InputError) as e:
        SegmentParams(**kw)
    assert f"SegmentParams.{field}" in str(e.value) and "fix:" in str(e.value)


def test_sand_bump_step_acts_at_a_quarter_mm_per_pixel():
    # the review's 1.1 mm grain of another tone stuck to a stone, at 0.25 mm/px: the opening's radius is
    # 2.4 px and the thickness test's erosion is 0.25 mm = 1 px (main: 2 px, which left nothing: the step
    # never acted from ~0.24 mm/px)
    px = 0.25
    sq = np.zeros((60, 60), np.uint8)
    sq[17:42, 15:40] = 1
    grain = np.zeros((60, 60), np.uint8)
    cv2.circle(grain, (int(41.5 * 16), 30 * 16), int(2.25 * 16), 1, -1, shift=4)  # 1.1 mm across
    grain &= 1 - sq
    stone = (sq | grain) > 0
    g = np.where(sq > 0, 3.0, np.where(grain > 0, 1.8, 1.0)).astype(np.float32)
    p = SegmentParams()
    out = _drop_sand_bumps(stone, g, p.sand_bump_mm / px, np.ones(stone.shape, bool), p, pixel_mm=px)
    assert not out[(grain > 0)].any()
    assert np.count_nonzero(out & (sq > 0)) >= sq.sum() - 2
    # the same with main's width of 2 px (0.5 mm here): the grain stays whole
    p2 = SegmentParams(sand_bump_width_mm=0.5)
    out2 = _drop_sand_bumps(stone, g, p.sand_bump_mm / px, np.ones(stone.shape, bool), p2, pixel_mm=px)
    assert out2[grain > 0].all()


def test_sand_bump_regrowth_leaves_an_off_tone_stone_alone():
    # a bright stone (3.0) with a grain (1.8) stuck to its side, and a black stone (0.5, found by the
    # off-tone step: `keep`) touching the grain: the bump's two-step regrowth takes stone pixels closer
    # to its tone than to the bright stone's — the black stone's pixels are closer, but are not the
    # bright stone's to give
    size = (120, 140)
    sq = np.zeros(size, np.uint8)
    sq[35:85, 30:80] = 1
    grain = np.zeros(size, np.uint8)
    cv2.circle(grain, (84, 60), 4, 1, -1)
    grain &= 1 - sq
    black = np.zeros(size, np.uint8)
    black[62:92, 86:116] = 1          # its corner against the grain, its body away from it
    black &= 1 - grain
    stone = (sq | grain | black) > 0
    g = np.where(sq > 0, 3.0, np.where(grain > 0, 1.8, np.where(black > 0, 0.5, 1.0))).astype(np.float32)
    p = SegmentParams()
    out = _drop_sand_bumps(stone, g, p.sand_bump_mm / PX, np.ones(size, bool), p, keep=black > 0, pixel_mm=PX)
    assert out[black > 0].all()
    assert not out[grain > 0].any()


def test_tone_split_off_reads_the_stones_coverage():
    # tone_split=False separates the stones with separate_grains on a label image; main gave it the
    # stones alone, which reads coverage 1: the size prior ran on a photo whose stones cover a third
    img, mask, _, _ = _dull_scene()
    from imaging._flush import FLUSH_COVERAGE

    _, info = segment(img, PX, mask, aggregate_tone="light", params=SegmentParams(tone_split=False, separation="concavity"))
    assert info["grain_scores"]["size_prior"]["used"] is False
    # separate_grains' own coverage rules see the stones' share (about 0.1 here, below FLUSH_COVERAGE):
    # the flush-contact steps run as on a mask of that coverage (a coverage of 1 turned them off)
    assert info["grain_scores"]["flush"]["used"] is True


def test_dull_levels_follow_the_images_contrast():
    # a lighter patch of the mortar (1.18 x its level, 8 mm2, a step edge) is no dull stone; raise the
    # photo's grey levels to the power 1.8 (a tone curve) and it is 1.35 x the mortar, above the fixed
    # dull_ratio 1.25 — but the stone/mortar split rose with it, and so do the dull levels
    # (dull_ref_split). With the levels fixed (dull_ref_split=0, main's form of the rule) it is taken
    size = (240, 240)
    img = np.full(size, 0.20, np.float32)
    bright = np.zeros(size, bool)
    for cx, cy in [(45, 45), (120, 40), (195, 45), (45, 195), (120, 200), (195, 195)]:
        bright |= _hexagon(cx, cy, 20, size)
    patch = _hexagon(120, 120, 17, size)
    img = np.where(bright, 0.60, np.where(patch, 0.20 * 1.18, img))
    img = cv2.GaussianBlur(img, (0, 0), 1.0) + np.random.default_rng(1).normal(0, 0.004, size).astype(np.float32)
    mask = np.ones(size, bool)
    for gamma in (1.0, 1.8):
        lab, _ = segment(np.clip(img, 0, 1) ** gamma, PX, mask, aggregate_tone="light")
        assert np.isin(lab, (2, 3))[patch].mean() < 0.1, gamma
        assert np.isin(lab, (2, 3))[bright].mean() > 0.9
    lab, _ = segment(np.clip(img, 0, 1) ** 1.8, PX, mask, aggregate_tone="light", params=SegmentParams(dull_ref_split=0))
    assert np.isin(lab, (2, 3))[patch].mean() > 0.5


def test_numpy_numbers_are_accepted_as_parameters():
    SegmentParams(concavity=np.float32(0.5), open_mm=np.float64(0.3), median_px=np.int64(3))


def test_the_isolated_rescue_reads_neither_a_voids_rim_nor_the_specimens_edge_nor_a_coarse_pixels_dip():
    # found in review: three dark mortar patches the isolated rule took for stones (main: none).
    # (1) a void's darker rim: its outline runs along the void, not through mortar
    n = 200
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float32)
    r = np.hypot(xx - 100, yy - 100)
    g = _finish(np.where(r < 14, 0.15, np.where(r < 30, 0.76, 1.0)))
    ones, none = np.ones(g.shape, bool), np.zeros(g.shape, bool)
    assert _off_tone_stones(g, ones, none, r < 15, PX, SegmentParams())[1] == 0
    # (2) a smooth dip at the specimen's edge, g = 1 outside it (as segment sets it): the false step there
    n = 220
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float32)
    mask = np.hypot(xx - 110, yy - 110) < 100
    g = _finish(1.0 - 0.60 * np.exp(-((xx - 110) ** 2 + (yy - 205) ** 2) / (2 * 12.0 ** 2)))
    g[~mask] = 1.0
    none = np.zeros(g.shape, bool)
    assert _off_tone_stones(g, mask, none, none, PX, SegmentParams())[1] == 0
    # (3) a dip of 1.5 mm sigma at 0.25 mm/px: its per-pixel step is twice that at 0.125 mm/px
    n = 110
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float32)
    g = _finish(1.0 - 0.60 * np.exp(-((xx - 55) ** 2 + (yy - 55) ** 2) / (2 * 6.0 ** 2)))
    ones, none = np.ones(g.shape, bool), np.zeros(g.shape, bool)
    assert _off_tone_stones(g, ones, none, none, 0.25, SegmentParams())[1] == 0
    # the black stone of the first test is still rescued at 0.125 mm/px beside the specimen's centre
    size = (200, 200)
    truth = _hexagon(100, 100, 18, size)
    g = _finish(np.where(truth, 0.76, 1.0))
    mask = np.hypot(*np.mgrid[0:200, 0:200].astype(np.float32) - 100) < 95
    g[~mask] = 1.0
    assert _off_tone_stones(g, mask, np.zeros(size, bool), np.zeros(size, bool), PX, SegmentParams())[1] == 1
