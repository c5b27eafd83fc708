"""Dull stones (a tone only 1.5 x the mortar's, like RAP or dark rock) among bright ones are found: the
stone seed threshold (1 + seed_frac (Otsu - 1)) must stay low enough. Planted truth: a disc photo
painted here, every other stone dull."""
import cv2
import numpy as np

from imaging import process_image

from conftest import disc_photo

MORTAR, BRIGHT, DULL, VOID = 60.0, 180.0, 90.0, 14.0


def _photo():
    _, lab, stones = disc_photo(size=400, radius=180, n_stones=24, stone_r=(12, 24), seed=5, noise=0.0)
    img = np.full(lab.shape, 225.0, np.float32)
    img[lab == 1] = MORTAR
    img[lab == 4] = VOID
    yy, xx = np.mgrid[0:400, 0:400]
    discs = []
    for k, (x, y, r) in enumerate(stones):
        m = (xx - x) ** 2 + (yy - y) ** 2 <= r * r
        img[m] = DULL if k % 2 else BRIGHT
        discs.append((m, bool(k % 2), r))
    img = cv2.GaussianBlur(img, (0, 0), 0.7) + np.random.default_rng(0).normal(0, 3.0, img.shape)
    rgb = np.repeat(np.clip(img + 0.5, 0, 255).astype(np.uint8)[..., None], 3, axis=2)
    return rgb, discs


def test_dull_stones_are_found_beside_bright_ones():
    rgb, discs = _photo()
    res = process_image(rgb, diameter_mm=100.0, disk_mm=0.5)
    agg = np.isin(res.labels, (2, 3))
    assert sum(d for _, d, _ in discs) == 12
    # every planted stone, dull or bright, is aggregate except at most a 1.5 px band round its edge (the
    # blurred edge is split 45 % of the way from the mortar to the stone tone)
    for m, dull, r in discs:
        assert agg[m].mean() >= (1 - 1.5 / r) ** 2, (dull, r, agg[m].mean())
        # and mostly one grain (a fragment of a few pixels at a dull stone's edge can split off)
        ids = res.grains[m][res.grains[m] > 0]
        assert np.bincount(ids).max() >= 0.9 * ids.size
