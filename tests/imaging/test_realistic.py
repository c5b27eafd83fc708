"""Issue #13 on the class of real images: sections drawn by tests/imaging/realistic.py (independent of
imaging.synth: angular stones of varied tone and texture, stones on the other side of the mortar
tone, sand speckle, soft voids, saw marks, vignetting, JPEG, discs cut by the frame on two sides) and
by conftest.disc_photo. Small images (0.25 mm/px) to keep the time down; the full-size table is in
bench/imaging.py (--realistic-only)."""
import cv2
import numpy as np
import pytest

from imaging import process_image
from imaging.validate import iou

from conftest import disc_photo
from realistic import otsu_iou_inside, realistic_core

PX = 0.25


@pytest.fixture(scope="module")
def cores():
    cache = {}

    def get(variant, seed=1):
        if (variant, seed) not in cache:
            c = realistic_core(variant, seed, pixel_mm=PX)
            cache[variant, seed] = c, process_image(c.image, diameter_mm=100.0, disk_mm=0.5)
        return cache[variant, seed]

    return get


def _agg_iou(res, core):
    inside = core.labels > 0
    return iou(np.isin(res.labels, (2, 3)) & inside, core.labels == 2)


def test_scan_with_black_holes_cut_on_two_sides(cores):
    # the real case, harder: a processed grey scan (dark stones on bright mortar, black
    # outside), voids as black round holes, the disc cut by the top and the left edge of the frame.
    # Before: the holes (the brightest pixels once the tones are flipped) were taken for stones.
    core, res = cores("scan-cut-corner")
    o = res.outline
    assert o.kind == "circle" and abs(res.pixel_mm - PX) / PX <= 0.02
    assert abs(o.visible_fraction - core.visible_fraction) < 0.01 and o.arc_fraction < 0.9
    assert res.segmentation["void_side"].startswith("dark holes")
    inside = core.labels > 0
    assert iou((res.labels == 4) & inside, core.labels == 4) >= 0.25        # 0 before
    deep = cv2.erode((core.labels == 2).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    assert np.mean(res.labels[deep] == 4) <= 0.02  # stone interiors are not holes
    a, ot = _agg_iou(res, core), otsu_iou_inside(core)
    assert a >= 0.72 and a >= ot + 0.1, (a, ot)
    assert np.count_nonzero(res.labels == 3) == 0 and res.summary()["rap"]["classified"] is False


def test_stones_on_the_other_side_of_the_mortar_tone(cores):
    # black basalt in a photo of light stones on dark mastic: darker than the mortar, lighter than the
    # voids. Before: called void or mortar; now found as large compact regions.
    core, res = cores("photo-black-cut-2")
    g = cv2.cvtColor(core.image, cv2.COLOR_RGB2GRAY)
    mortar = float(np.median(g[core.labels == 1]))
    n, lab = cv2.connectedComponents((core.labels == 2).astype(np.uint8), connectivity=4)
    med = np.array([np.median(g[lab == k]) if np.count_nonzero(lab == k) >= 40 else 255 for k in range(n)])
    ids = np.flatnonzero(med < 0.75 * mortar)
    dark = np.isin(lab, ids[ids > 0])
    assert dark.sum() > 500  # the precondition: such stones are there
    found = np.isin(res.labels, (2, 3))
    assert found[dark].mean() >= 0.5, found[dark].mean()
    assert res.segmentation["n_off_tone_stones"] >= 5
    assert _agg_iou(res, core) >= 0.75 and np.count_nonzero(res.labels == 3) == 0


def test_dark_mastic_on_black_cloth_outline():
    # conftest's own drawing: mortar 35 on a background of 12, noise 6 — the pixel noise hides the
    # contrast at the rim; the locally averaged background distance finds it (before: no outline)
    img, truth, _ = disc_photo(background=(12, 12, 14), mortar=35, noise=6, seed=3)
    res = process_image(img, diameter_mm=100.0, disk_mm=0.5)
    assert res.outline.kind == "circle"
    assert abs(res.pixel_mm - 100.0 / 340) / (100.0 / 340) <= 0.02
    assert iou(res.labels > 0, truth > 0) >= 0.97


def test_no_outline_message_says_what_it_saw(tmp_path, capsys):
    # a specimen as dark as its cloth, below what the outline can see: one line that names the file,
    # what was seen and the options
    from asphalt_dem.cli import main

    img, _, _ = disc_photo(background=(12, 12, 14), mortar=14, noise=2, seed=3, n_stones=0, n_voids=0)
    cv2.imwrite(str(tmp_path / "dark.png"), img[:, :, ::-1])
    rc = main(["specimen", str(tmp_path / "dark.png"), "--diameter-mm", "100", "--disk-mm", "0.5",
               "-o", str(tmp_path / "s.npz")])
    assert rc == 2
    err = capsys.readouterr().err
    assert len([ln for ln in err.strip().splitlines() if ln.strip()]) == 1
    assert "dark.png" in err and "--outline" in err and "--pixel-mm" in err
    assert "stands out" in err and "% of the image" in err and "about as dark or light" in err  # what it saw
    assert not (tmp_path / "s.npz").exists()


def test_processed_scan_cli(tmp_path):
    # issue #13's real case as described (realistic.py 'scan-processed'): a processed grey scan, dark
    # stones on bright mortar, the background masked to pure black, the disc touching the top edge of
    # a tight crop, unsharp masking, contrast stretch, darkest stones clipped nearly to black. The full
    # CLI path with --diameter-mm 100 --disk-mm 1, as the held-back test runs it. Before (main 72a0387,
    # this seed at 0.25 mm/px): IoU 0.728, under plain Otsu — the sharpening halos along the stones
    # were taken for stones lighter than the mortar, and the clipped-black stones for holes
    import json

    from asphalt_dem.cli import main

    core = realistic_core("scan-processed", 2, pixel_mm=PX)
    assert core.image.ndim == 2 and core.labels[0].any() and not core.labels[:, 0].any()  # touches the top
    f = tmp_path / "scan.png"
    cv2.imwrite(str(f), core.image)
    rc = main(["specimen", str(f), "--diameter-mm", "100", "--disk-mm", "1", "-o", str(tmp_path / "s.npz"),
               "--json", str(tmp_path / "s.json"), "--labels-out", str(tmp_path / "l.png")])
    assert rc == 0
    j = json.loads((tmp_path / "s.json").read_text())
    o = j["outline"]
    assert o["kind"] == "circle" and abs(j["pixel_mm"] - PX) / PX <= 0.02
    assert abs(o["visible_fraction"] - min(core.visible_fraction, 1.0)) < 0.01 and o["fit_residual_rel"] < 0.01
    assert j["rap"]["classified"] is False and j["n_grains_by_phase"]["rap"] == 0
    lab = cv2.imread(str(tmp_path / "l.png"), cv2.IMREAD_UNCHANGED)
    inside = core.labels > 0
    a, ot = iou(np.isin(lab, (2, 3)) & inside, core.labels == 2), otsu_iou_inside(core)
    assert a >= 0.82 and a >= ot + 0.05, (a, ot)
    # the stones clipped nearly to black are no holes (0.2 % of the stone pixels called void; 1.7 %
    # without the "as black as the round holes" test)
    assert np.mean(lab[core.labels == 2] == 4) <= 0.006


def test_dark_core_on_textured_cloth_outline(cores):
    # photo-black-cut-2 seed 5 at 0.25 mm/px: dark mastic on a black cloth whose weave and folds are
    # as far from a smooth colour as the mortar (border noise 0.058), cut at the bottom and the right.
    # Before: no outline (exit 2) — the distance from the background, averaged or not, drowns in the
    # cloth; the section's local texture (light stones in dark mortar) finds it
    core, res = cores("photo-black-cut-2", 5)
    o = res.outline
    assert o.kind == "circle" and "texture" in o.method
    # the texture window's reach beyond the rim is taken off the circle (-1.6 % in the pixel size
    # without that, -0.8 % with)
    assert abs(res.pixel_mm - PX) / PX <= 0.012
    assert abs(o.visible_fraction - core.visible_fraction) < 0.02
    assert _agg_iou(res, core) >= 0.75 and np.count_nonzero(res.labels == 3) == 0


def test_light_table_with_strong_shadow_outline(cores):
    # photo-table-cut-left seed 4 at 0.25 mm/px: a strong gradient and shadow on the table and the dark
    # disc on a fifth of the border (cut on the left). Before: "its colour scatters by 0.169" — the
    # border's median colour was no background colour and the trimmed fit took everything in; a second
    # start from the 60 % of the border closest to that colour fits the table (noise 0.037)
    core, res = cores("photo-table-cut-left", 4)
    assert res.outline.kind == "circle" and abs(res.pixel_mm - PX) / PX <= 0.02
    assert abs(res.outline.visible_fraction - core.visible_fraction) < 0.02
    assert _agg_iou(res, core) >= 0.75 and np.count_nonzero(res.labels == 3) == 0


def test_black_stones_sparkle_does_not_pierce_them():
    # photo-black-cut-2 seed 4 at full resolution (0.125 mm/px): the black basalts' sparkle (light
    # mineral grains of a few px) pierced their off-tone regions, which then fell apart in the opening.
    # Found on the 5x5 majority of the thresholded grey level: 68 % of their pixels aggregate (61 %
    # without the median, SegmentParams(off_tone_median_mm=0))
    core = realistic_core("photo-black-cut-2", 4, pixel_mm=0.125)
    ids = core.info["stone_ids"]
    black = (ids > 0) & np.isin(ids, np.flatnonzero(core.info["stone_type"] == 3))
    assert black.sum() > 20000  # the precondition: such stones are there
    res = process_image(core.image, diameter_mm=100.0, disk_mm=0.5)
    assert np.isin(res.labels, (2, 3))[black].mean() >= 0.65
    assert _agg_iou(res, core) >= 0.84 and np.count_nonzero(res.labels == 3) == 0


def test_disc_cut_by_the_frame_on_an_uneven_table_with_half_its_border_free():
    # photo-table-cut-left seed 6 at 0.125 mm/px: the disc cut by the frame leaves 55 % of the border to the
    # uneven table, under the 60 % the background test asks; from 45 % a circle that fits its arc closely (90 %
    # of its edge) is still taken (before: no outline at all)
    from imaging._outline import BORDER_SHARE, background_distance, find_outline_photo

    c = realistic_core("photo-table-cut-left", 6, pixel_mm=0.125)
    im = np.asarray(c.image, np.float32) / 255.0
    share = background_distance(im)[2]
    assert share < BORDER_SHARE  # the case: a weak border
    o, why = find_outline_photo(im)
    assert o is not None and o.kind == "circle", why
    assert abs(o.radius_px * 0.125 - 50.0) / 50.0 <= 0.02  # pixel size within 2 % from --diameter-mm 100
    assert abs(o.visible_fraction - c.visible_fraction) <= 0.02
