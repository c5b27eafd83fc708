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


def _squares(n_single, blocks, side=40, notch=False):
    """Label image: ``n_single`` lone squares of ``side`` px and ``blocks`` (rows, cols) of touching
    squares (one piece each, no gap; ``notch`` cuts a small mortar notch where two of them meet)."""
    lab = np.ones((60 + 60 * ((n_single + 5) // 6) + 140 * len(blocks), 420), np.uint8)
    for k in range(n_single):
        r, c = 20 + 60 * (k // 6), 20 + 60 * (k % 6)
        lab[r:r + side, c:c + side] = 2
    r0 = 20 + 60 * ((n_single + 5) // 6)
    for b, (nr, nc) in enumerate(blocks):
        r = r0 + 140 * b
        lab[r:r + nr * side, 20:20 + nc * side] = 2
        if notch:
            lab[r:r + 4, 20 + side - 2:20 + side + 2] = 1
    return lab


def _pieces(lab):
    mask = lab == 2
    n, cc = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    return mask, cc.astype(np.int32), n - 1


def test_area_rule_splits_a_convex_cluster():
    # a 2 x 3 block of touching squares is one convex piece: no notch, under-segmentation score 0, so
    # only its area (6 typical areas, the singles all equal: spread 0, threshold AREA_SPLIT) says it
    # holds six; without the area rule it stays one
    from imaging._dense import AREA_SPLIT, area_split_ratio

    mask, cc, n = _pieces(_squares(12, [(2, 3)]))
    under = np.zeros(n + 1)
    g_on, m_on, flag, info = size_prior_split(cc, n, mask, under)
    assert info["typical_grain_px"] == pytest.approx(1600)
    assert info["area_split_ratio"] == pytest.approx(area_split_ratio(0.0)) == pytest.approx(AREA_SPLIT)
    assert m_on == 12 + 6 and info["n_split_by_area"] == 1 and int(flag.sum()) == 6
    _, m_off, _, info_off = size_prior_split(cc, n, mask, under, area_rule=False)
    assert m_off == 13 and info_off["n_split_by_area"] == 0
    # the six pieces are about one square each (the cuts follow the k-means cells of a rectangle)
    a = np.bincount(g_on.ravel())[1:]
    assert np.all(np.abs(a / 1600.0 - 1.0) < 0.35)


def test_area_rule_spares_large_stones_of_a_broad_gradation():
    # single stones whose log areas spread widely (s = robust sd): a piece of 3 typical areas is
    # within exp(3 s) and is kept whole; the threshold follows the spread, capped at AREA_SPLIT_MAX
    from imaging._dense import AREA_SPLIT_MAX, area_split_ratio, single_sizes

    sides = [22, 26, 30, 34, 40, 46, 54, 62]  # areas 484 ... 3844 px, median 1600
    lab = np.ones((200, 60 * len(sides) + 200), np.uint8)
    for k, s in enumerate(sides):
        lab[10:10 + s, 10 + 60 * k:10 + 60 * k + s] = 2
    c0 = 20 + 60 * len(sides)
    lab[10:10 + 40, c0:c0 + 120] = 2  # one convex piece of 3 x 1600 px
    mask, cc, n = _pieces(lab)
    under = np.zeros(n + 1)
    area = np.bincount(cc.ravel())
    a, s = single_sizes(area, under)
    t = area_split_ratio(s)
    assert t == pytest.approx(min(max(np.exp(3 * s), 2.5), AREA_SPLIT_MAX))
    assert t > 4800 / np.median(a)
    _, m, _, info = size_prior_split(cc, n, mask, under)
    assert m == n and info["n_split_by_area"] == 0


def test_typical_area_leaves_out_convex_clusters():
    # nine single squares (areas 30^2 ... 50^2 px) and four convex 3 x 3 clusters of 40 px squares that
    # look single: the clusters are beyond AREA_SPLIT x the plain median and are not samples of a stone
    from imaging._dense import single_sizes, typical_area

    area = np.r_[0, [s * s for s in range(30, 51, 2)[:9]], [9 * 1600] * 4].astype(float)
    under = np.zeros(area.size)
    a, _ = single_sizes(area, under)
    assert a.size == 9 and np.all(a < 2600)
    assert typical_area(area, under) == pytest.approx(np.median(area[1:10]))
    assert typical_area(area, under, exclude_ratio=None) > np.median(area[1:10])


def test_unsure_scores_cover_the_count_at_high_coverage():
    # at 93-96 % the mask alone leaves contacts invisible: the count is a guess, and the scores say so —
    # most grains flagged unsure, and every piece left well above the typical area scored as possibly
    # under-segmented (the area term of under_seg)
    from imaging._dense import area_under_score

    for seed in (9, 10):
        g, _ = ellipse_mosaic(400, 400, 34, 0.96, seed=seed)
        lab = np.where(g > 0, 2, 1).astype(np.uint8)
        gg, _, sc = separate_grains(lab, 0.1, return_scores=True)
        n = int(gg.max())
        unsure = (sc["over_seg"] > 0.5) | (sc["under_seg"] > 0.5)
        assert unsure[1:].mean() > 0.4
        a_typ = sc["size_prior"]["typical_grain_px"]["2"]
        t = sc["size_prior"]["area_split_ratio"]["2"]
        area = np.bincount(gg.ravel(), minlength=n + 1)
        big = (area >= 2.0 * a_typ) & (np.arange(n + 1) > 0)
        assert np.all(sc["under_seg"][big] >= area_under_score(area[big], a_typ, t) - 1e-9)
        assert np.all(sc["under_seg"][big] > 0.0)


def test_area_rule_helps_the_convex_clusters_of_full_mosaics():
    # 93 and 96 % coverage, seeds 9-12 (AREA_SPLIT and the spread rule were chosen on seeds 1-8; these
    # seeds were seen once, when the cap AREA_SPLIT_MAX was set): the area rule brings the count nearer
    # the truth on average, and makes no case worse by more than 10 % of the count
    errs_on, errs_off = [], []
    for cov in (0.93, 0.96):
        for seed in (9, 10, 11, 12):
            g, _ = ellipse_mosaic(400, 400, 34, cov, seed=seed)
            lab = np.where(g > 0, 2, 1).astype(np.uint8)
            n_true = int(g.max())
            on, _ = _count(lab)
            off, _ = _count(lab, area_rule=False)
            errs_on.append(abs(on - n_true) / n_true)
            errs_off.append(abs(off - n_true) / n_true)
            assert errs_on[-1] <= errs_off[-1] + 0.10, (cov, seed, on, off, n_true)
    assert np.mean(errs_on) < np.mean(errs_off) - 0.02


def test_broad_gradation_keeps_large_stones_whole(monkeypatch):
    # crushed-stone polygons of a wide size range (indep.polygon_mosaic, clean masks) at 86 %: the
    # single-looking pieces' log areas spread by more than SIGMA_WIDE, so pieces that look merged are not
    # split by area / typical (which cut large stones into many: +40 ... +56 % on these seeds); the count
    # is within the issue's +-20 % and nearer the truth than with the split (seeds 9 and 12, not used to
    # choose SIGMA_WIDE; seeds 9-12 were looked at once when this test was written, and all four hold)
    import imaging._dense as dense
    from indep import polygon_mosaic

    for seed in (9, 12):
        g, mask, _ = polygon_mosaic(300, 300, 0.86, seed=seed, noise=False)
        lab = np.where(mask > 0, 2, 1).astype(np.uint8)
        n_true = int(g.max())
        n_on, sc = _count(lab)
        assert sc["size_prior"]["sigma_log_area"]["2"] > dense.SIGMA_WIDE
        monkeypatch.setattr(dense, "SIGMA_WIDE", 1e9)
        n_off, _ = _count(lab)
        monkeypatch.undo()
        assert abs(n_on - n_true) <= 0.20 * n_true, (seed, n_on, n_true)
        assert abs(n_on - n_true) < abs(n_off - n_true), (seed, n_on, n_off, n_true)


def _squares_of(sides_single, sides_big, big_rows=1):
    """Label image: single squares of the given sides in one row, then squares (or rows of
    ``big_rows`` touching squares, notched where they meet) of ``sides_big``. Returns (mask, pieces,
    n, under): ``under`` 1 for the pieces of the second row (they look merged), 0 for the singles."""
    width = sum(s + 20 for s in sides_single) + sum(big_rows * s + 20 for s in sides_big) + 40
    lab = np.ones((max(sides_big + sides_single) + 40, width), np.uint8)
    c = 20
    for s in sides_single:
        lab[20:20 + s, c:c + s] = 2
        c += s + 20
    for s in sides_big:
        lab[20:20 + s, c:c + big_rows * s] = 2
        for j in range(1, big_rows):  # a flat shared edge, notched at its top end (mortar wedge)
            x = c + j * s
            for d in range(4):
                lab[20 + d, x - 4 + d:x + 4 - d] = 1
        c += big_rows * s + 20
    mask, cc, n = _pieces(lab)
    under = np.zeros(n + 1)
    under[len(sides_single) + 1:] = 1.0
    return mask, cc, n, under


def test_large_stones_that_look_merged_reveal_a_broad_gradation():
    # eight single stones of 30-44 px sides (log-area spread ~0.3: narrow) and eight large stones of
    # 70-110 px that each look merged (a neighbour's fragment, a notch: under = 1). The singles alone
    # say "one size", and area / typical cuts each large stone into 3-9 pieces; their peaks say each
    # holds one stone of its own size, the spread of singles and largest stones is broad, and none
    # is split (the behaviour of a broad gradation, SIGMA_WIDE)
    from imaging._dense import SIGMA_WIDE, SIGMA_WIDE_LARGEST

    mask, cc, n, under = _squares_of(list(range(30, 46, 2)), list(range(70, 111, 5))[:8])
    _, m_old, _, info_old = size_prior_split(cc, n, mask, under)
    _, m_new, _, info_new = size_prior_split(cc, n, mask, under, dominant_spread=True)
    assert info_new["sigma_log_area"] == info_old["sigma_log_area"] < SIGMA_WIDE
    assert m_old >= n + 8 * 2  # every large stone cut into at least three
    assert info_new["sigma_log_area_with_largest"] > SIGMA_WIDE_LARGEST
    assert m_new == n and "why_not_by_notch" in info_new


def test_typical_stones_sharing_a_flat_edge_are_still_split():
    # the same singles, and eight pieces that are rows of two or three stones of the singles' size
    # sharing flat edges (notched at one end): each piece's peak is one stone's, the spread stays
    # narrow, and the size prior cuts them as before
    from imaging._dense import SIGMA_WIDE_LARGEST

    singles = list(range(30, 46, 2))
    for rows in (2, 3):
        mask, cc, n, under = _squares_of(singles, [38, 40, 42, 38, 40, 42, 38, 40], big_rows=rows)
        _, m_old, _, _ = size_prior_split(cc, n, mask, under)
        _, m_new, _, info = size_prior_split(cc, n, mask, under, dominant_spread=True)
        assert info["sigma_log_area_with_largest"] <= SIGMA_WIDE_LARGEST
        assert m_new == m_old >= n + 8 * (rows - 1)  # every row cut, into at least its stones


@pytest.mark.parametrize("seed", [2, 3, 12])
def test_polygons_at_90_percent_are_not_cut_by_a_small_typical_area(seed):
    # crushed-stone polygons of a wide size range (indep.polygon_mosaic, clean mask) at 90 %: on seeds 2 and 3
    # (the bench's, used to find the cause; seed 12 held out, added after review: +47 -> +2 %) the
    # single-looking pieces spread by 0.33 / 0.47 only,
    # the size prior took the small stones' area as typical and cut large stones into many (+51 / +58 %);
    # with the largest stones of the merged-looking pieces in the spread the count is within +-20 %
    from indep import polygon_mosaic

    g, mask, _ = polygon_mosaic(400, 400, 0.90, seed=seed, noise=False)
    lab = np.where(mask > 0, 2, 1).astype(np.uint8)
    n_true = int(g.max())
    n_new, sc = _count(lab)
    n_old, _ = _count(lab, dominant_spread=False)
    assert n_old > 1.3 * n_true, (n_old, n_true)  # the failure this guards against
    assert abs(n_new - n_true) <= 0.20 * n_true, (n_new, n_true)
    assert "sigma_log_area_with_largest" in sc["size_prior"]


# ------------------------------------------------------------------ flush contacts (imaging._flush)

def _rect_labels(shape, rects):
    """A grain-id image of axis-aligned rectangles (r0, r1, c0, c1), ids 1.. in order."""
    g = np.zeros(shape, np.int32)
    for k, (r0, r1, c0, c1) in enumerate(rects, start=1):
        g[r0:r1, c0:c1] = k
    return g


def test_chord_split_cuts_two_flush_stones_along_their_contact():
    # two rectangles pressed flush along a face (one piece, no saddle, no line): the face's two ends are
    # notches of the piece's own outline, and the chord between them is the contact
    from imaging._flush import chord_split

    truth = _rect_labels((160, 200), [(60, 100, 40, 80), (45, 115, 80, 140)])
    piece = (truth > 0).astype(np.int32)
    g, m, n_cuts = chord_split(piece, 1, rho=5.0, min_part_peak=5.0)
    assert (m, n_cuts) == (2, 1)
    for k in (1, 2):  # each true stone is one of the two parts (the cut on the face, within a pixel)
        own = np.bincount(g[truth == k], minlength=3)[1:]
        assert own.max() >= 0.97 * (truth == k).sum()
        assert np.argmax(own) != np.argmax(np.bincount(g[truth == 3 - k], minlength=3)[1:])


def test_chord_split_frees_a_whole_stone_before_a_diagonal_through_the_middle_one():
    # three rectangles flush in a row, the middle one taller (the review's case): a diagonal through the middle
    # stone leaves two L-shaped parts, each more convex than a two-stone remainder, so ranking the cuts by the
    # less convex part halves the middle stone; the cut that frees a whole stone must win, then the next
    from imaging._grains import separate_grains

    truth = _rect_labels((200, 300), [(60, 100, 20, 70), (50, 110, 70, 130), (60, 100, 130, 180)])
    lab = np.where(truth > 0, 2, 1).astype(np.uint8)
    g, _, sc = separate_grains(lab, 0.1, method="concavity", flush="split_merge", return_scores=True,
                               size_prior=False)
    assert int(g.max()) == 3 and sc["flush"]["n_chord_cuts"] == 2
    for k in (1, 2, 3):  # each stone is (nearly) one piece of its own
        own = np.bincount(g[truth == k], minlength=4)[1:]
        assert own.max() >= 0.97 * (truth == k).sum(), (k, own)
    with pytest.raises(ValueError, match="flush"):
        separate_grains(lab, 0.1, flush="bogus")
    g1, _, s1 = separate_grains(lab, 0.1, method="concavity", flush=True, return_scores=True, size_prior=False)
    assert s1["flush"]["mode"] == "split_merge" and int(g1.max()) == 3  # True is on, as size_prior=True


def test_chord_split_leaves_a_convex_stone_and_a_sliver():
    # a single convex stone has no notch of its own: nothing to cut; a sliver (narrower than
    # CHORD_PART_PEAK median peaks) flush on a stone is not a stone of its own either
    from imaging._flush import chord_split

    one = _rect_labels((120, 120), [(20, 100, 30, 90)])
    assert chord_split(one, 1, rho=5.0)[1:] == (1, 0)
    sliver = (_rect_labels((160, 200), [(60, 100, 40, 80), (50, 110, 80, 88)]) > 0).astype(np.int32)
    assert chord_split(sliver, 1, rho=5.0, min_part_peak=5.0)[1:] == (1, 0)
    assert chord_split(sliver, 1, rho=5.0, min_part_peak=0.0)[1:] == (2, 1)  # the same cut with no size floor


def test_convex_merge_joins_a_stone_cut_across_but_not_two_stones():
    # a 40 x 90 stone cut across by a line (two pieces whose union is the convex stone: no notch of its
    # own where the line meets the mortar, the line on the distance-transform ridge) beside two
    # different stones pressed flush (their union is notched at the contact's ends)
    import cv2

    from imaging._flush import convex_merge_pairs

    g = _rect_labels((200, 260), [(30, 70, 20, 65), (30, 70, 65, 110), (110, 150, 40, 90), (95, 165, 90, 150)])
    mask = (g > 0).astype(np.uint8)
    dist = cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    g2, m2, n_merge = convex_merge_pairs(g, 4, mask, dist, rho=5.0)
    assert (m2, n_merge) == (3, 1)
    assert g2[50, 30] == g2[50, 100]  # the cut stone is one grain again
    assert g2[130, 60] != g2[130, 120]  # the two flush stones stay two


def _over_and_lost(truth, grains):
    """Pieces that are not the main piece of the stone holding most of them (a stone cut in two gives
    one), and stones that are no piece's main stone (merged into a neighbour's piece)."""
    k, n = int(truth.max()), int(grains.max())
    cnt = np.bincount(grains.ravel().astype(np.int64) * (k + 1) + truth.ravel(),
                      minlength=(n + 1) * (k + 1)).reshape(n + 1, k + 1)
    cnt[:, 0] = 0
    cnt[0] = 0
    own = cnt[1:].argmax(1)
    main = cnt.argmax(0)
    over = int(np.count_nonzero(main[own] != np.arange(1, n + 1)))
    return over, k - np.unique(own).size


def test_flush_steps_cut_fewer_polygons_across(coverage=0.75):
    # angular stones pressed flush (tests/imaging/indep.polygon_mosaic, seeds held out from the
    # development seeds 1-8): the watershed's lines cross stones beside the flush contacts; the
    # chord cuts and convex merges leave fewer pieces cut off a stone, no more stones without a
    # piece of their own, and a count nearer the truth than without them (main before branch poly2)
    from indep import polygon_mosaic

    tot = {False: np.zeros(3), "auto": np.zeros(3)}
    for seed in (9, 10, 11):
        g, mask, _ = polygon_mosaic(400, 400, coverage, seed=seed, noise=False)
        lab = np.where(mask > 0, 2, 1).astype(np.uint8)
        for fl in tot:
            gg, _, sc = separate_grains(lab, 0.1, flush=fl, return_scores=True)
            over, lost = _over_and_lost(g, gg)
            tot[fl] += (over, lost, abs(int(gg.max()) - int(g.max())))
        assert sc["flush"]["used"] and sc["flush"]["n_convex_merges"] > 0
    assert tot["auto"][0] <= 0.85 * tot[False][0], tot
    assert tot["auto"][1] <= tot[False][1], tot
    assert tot["auto"][2] < tot[False][2], tot


def test_flush_steps_hold_the_ellipse_count_at_75_percent():
    # the ellipse packings were counted within 10 % before; the merges of their over-split pieces must
    # not take that away (held-out seeds)
    for seed in (9, 10, 11):
        g, _ = ellipse_mosaic(400, 400, 34, 0.75, seed=seed)
        n, sc = _count(np.where(g > 0, 2, 1).astype(np.uint8))
        assert sc["flush"]["used"]
        assert abs(n - int(g.max())) <= 0.10 * int(g.max()), (seed, n, int(g.max()))


def test_noisy_masks_need_markers_above_the_ridge_noise():
    # crushed-stone polygons at 75 % with hand-labelling noise (edges moved by a smooth ~0.4 px field,
    # pin holes; tests/imaging/indep.py), four small seeds held out from the bench's 1-8 and 15-22: the
    # edge noise moves the distance transform's ridge, and with markers of 0.5 px dynamic a long stone
    # breaks into several pieces; with the noisy-mask markers (0.75 px) the count is the truth's within
    # 6 % summed over the seeds, where the 0.5 px markers over-count by more than 10 %
    from indep import polygon_mosaic

    err = {True: 0, False: 0}
    n_true = 0
    for seed in (9, 10, 11, 12):
        g, mask, _ = polygon_mosaic(240, 240, 0.75, seed=seed, noise=True)
        lab = np.where(mask > 0, 2, 1).astype(np.uint8)
        n_true += int(g.max())
        for nm in err:
            gg, _, sc = separate_grains(lab, 0.1, noisy_markers=nm, return_scores=True)
            err[nm] += abs(int(gg.max()) - int(g.max()))
        mc = sc["mask_clean"]
        assert mc["noisy"]["2"] and mc["h_marker_px"]["2"] == 0.5  # noisy_markers=False: the fine markers
        _, _, sc = separate_grains(lab, 0.1, return_scores=True)
        assert sc["mask_clean"]["noisy"]["2"] and sc["mask_clean"]["h_marker_px"]["2"] == 0.75
        assert sc["mask_clean"]["holes_per_stone"]["2"] >= 0.2
    assert err[False] > 0.10 * n_true, err
    assert err[True] <= 0.06 * n_true, (err, n_true)
    # the pipeline's JSON says so (segmentation.mask_clean, per phase name)
    from imaging import process_image

    res = process_image(lab, labels=True, pixel_mm=0.1, disk_mm=0.2)
    mc = res.summary()["segmentation"]["mask_clean"]
    assert mc["noisy"] == {"aggregate": True} and mc["h_marker_px"] == {"aggregate": 0.75}
    assert mc["n_holes_filled"] > 0


def test_clean_masks_keep_the_fine_markers():
    # the same packings without mask noise have no pin holes to fill: the markers stay at 0.5 px and
    # every count is the one without the noisy-mask rule
    from indep import polygon_mosaic

    for seed in (9, 10):
        g, mask, _ = polygon_mosaic(240, 240, 0.75, seed=seed, noise=False)
        lab = np.where(mask > 0, 2, 1).astype(np.uint8)
        gg, _, sc = separate_grains(lab, 0.1, return_scores=True)
        assert not sc["mask_clean"]["noisy"]["2"] and sc["mask_clean"]["h_marker_px"]["2"] == 0.5
        assert sc["mask_clean"]["holes_per_stone"]["2"] < 0.05
        assert np.array_equal(gg, separate_grains(lab, 0.1, noisy_markers=False)[0])
