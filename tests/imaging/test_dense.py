"""Dense packings: the size-prior split (imaging._dense) on packings drawn by the independent generator
(tests/imaging/indep.py) and by synth.make_mosaic, several seeds each; truth = the generator's grain ids."""
import cv2
import numpy as np
import pytest

from imaging import separate_grains
from imaging._dense import kmeans_points, size_prior_split
from imaging.synth import make_mosaic

from indep import ellipse_mosaic


def _count(lab, **kw):
    g, _, sc = separate_grains(lab, 0.1, return_scores=True, **kw)
    return int(g.max()), sc


@pytest.mark.parametrize("coverage,tol", [(0.85, 0.10), (0.88, 0.20), (0.90, 0.20)])
def test_independent_dense_packings_count(coverage, tol):
    # the targets: +-10 % up to 85 %, +-20 % at 85-90 %; three seeds held out (the defaults of
    # imaging._dense were chosen looking at seeds 1-8 only)
    for seed in (9, 10, 11):
        g, cov = ellipse_mosaic(400, 400, 34, coverage, seed=seed)
        n_true = int(g.max())
        n, sc = _count(np.where(g > 0, 2, 1).astype(np.uint8))
        assert abs(n - n_true) <= tol * n_true, (seed, n, n_true)
        assert sc["size_prior"]["used"]
        # the grains the prior made are flagged unsure (over-segmentation score), and said so
        flagged = sc["size_prior_split"][1:]
        assert np.all(sc["over_seg"][1:][flagged] >= 0.6)
        assert sc["size_prior"]["n_added_by_size_prior"] > 0


def test_size_prior_recovers_what_the_watershed_cannot():
    # at 90 % coverage the watershed alone misses more than a fifth of the grains on every seed; with the
    # size prior the miss is within the target (a planted count, not a remembered number)
    for seed in (9, 12):
        g, _ = ellipse_mosaic(400, 400, 34, 0.90, seed=seed)
        lab = np.where(g > 0, 2, 1).astype(np.uint8)
        n_true = int(g.max())
        n_off, _ = _count(lab, size_prior=False)
        n_on, _ = _count(lab)
        assert abs(n_on - n_true) < abs(n_off - n_true)
        assert abs(n_on - n_true) <= 0.20 * n_true


@pytest.mark.parametrize("seed", [1, 3])
def test_make_mosaic_dense_count(seed):
    m = make_mosaic(60.0, 0.1, 0.88, seed=seed)
    lab = np.where(m.labels >= 2, 2, m.labels).astype(np.uint8)
    n, _ = _count(lab)
    assert abs(n - m.n_grains) <= 0.10 * m.n_grains, (n, m.n_grains)


def test_size_prior_split_of_a_planted_cluster():
    # a 3 x 2 block of six equal squares with no gap between them (one blob, no saddle, no notch inside)
    # among twelve single squares of the same size: the typical area is the square's, the blob holds six
    lab = np.ones((300, 400), np.uint8)
    for k in range(12):
        r, c = 20 + 60 * (k // 6), 20 + 60 * (k % 6)
        lab[r:r + 40, c:c + 40] = 2
    lab[160:240, 60:180] = 2  # 2 rows x 3 columns of 40 px squares, touching
    lab[160:170, 100:140] = 1  # notches where the squares meet: the blob looks merged
    mask = lab == 2
    n, cc = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    under = np.zeros(n)
    area = np.bincount(cc.ravel())
    under[1:] = (area[1:] > 2 * 1600).astype(float)
    g2, m, flag, info = size_prior_split(cc.astype(np.int32), n - 1, mask, under)
    assert info["typical_grain_px"] == pytest.approx(1600)
    assert m == 12 + round((80 * 120 - 400) / 1600)
    assert int(flag.sum()) == m - 12


def test_kmeans_is_deterministic_and_balanced():
    yy, xx = np.mgrid[0:40, 0:120]
    pts = np.column_stack([xx.ravel(), yy.ravel()]).astype(float)
    c1 = kmeans_points(pts, 3)
    assert np.array_equal(c1, kmeans_points(pts, 3))
    # three equal 40 x 40 squares: centres at x = 19.5, 59.5, 99.5
    assert np.allclose(np.sort(c1[:, 0]), [19.5, 59.5, 99.5], atol=1.0)


def test_dense_photo_count_with_the_size_prior():
    # photos of the ellipse packings (indep's own texture) through the whole pipeline at 88 %: within
    # the issue's +-20 %, and nearer the truth than without the size prior (which falls 14-29 % short)
    from imaging import SegmentParams, process_image

    from indep import texture

    for seed in (10, 11):
        g, _ = ellipse_mosaic(400, 400, 34, 0.88, seed=seed)
        n_true = int(g.max())
        kw = dict(pixel_mm=0.1, disk_mm=0.1, outline="none", aggregate_tone="light")
        on = process_image(texture(g, seed=seed), **kw)
        off = process_image(texture(g, seed=seed), params=SegmentParams(size_prior=False), **kw)
        n_on, n_off = len(on.table["label"]), len(off.table["label"])
        assert abs(n_on - n_true) <= 0.20 * n_true, (seed, n_on, n_true)
        assert abs(n_on - n_true) < abs(n_off - n_true), (seed, n_on, n_off, n_true)
        sep = on.summary()["separation"]
        assert sep["n_added_by_size_prior"] > 0 and sep["n_size_prior_split"] > 0
