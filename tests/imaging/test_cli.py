"""``asphalt-dem specimen`` in-process: the contract's options and JSON keys; bad input writes nothing."""
import json

import cv2
import numpy as np
import pytest

from asphalt_dem.cli import main
from imaging import load_specimen, read_labels


def _run(*argv):
    return main(["specimen", *map(str, argv)])


def test_photo_to_specimen_with_all_outputs(tmp_path, photo_file, photo):
    out = tmp_path / "s.npz"
    rc = _run(photo_file, "--diameter-mm", 100, "--disk-mm", 0.4, "-o", out, "--labels-out", tmp_path / "lab.png",
              "--plot", tmp_path / "p.png", "--json", tmp_path / "s.json")
    assert rc == 0
    s = json.loads((tmp_path / "s.json").read_text())
    for k in ("n_disks", "area_fraction", "gradation", "n_grains"):
        assert k in s
    assert set(s["n_disks"]) == {"mortar", "aggregate", "rap", "void"} == set(s["area_fraction"])
    assert s["pixel_size_from"].startswith("--diameter-mm")
    assert all(float(k) > 0 and 0 <= v <= 100 for k, v in s["gradation"].items())
    spec = load_specimen(out)
    assert sum(s["n_disks"].values()) == spec.n
    assert spec.image_sha256 and spec.image_path.endswith("disc.png")
    # the phase labels written are the input's size and agree with the truth of the drawn disc
    lab = read_labels(tmp_path / "lab.png")
    truth = photo[1]
    assert lab.shape == truth.shape
    assert np.mean(lab[truth > 0] == truth[truth > 0]) > 0.97
    # 14 drawn stones, none touching
    assert s["n_grains"] == 14
    for name in ("p.png", "p_overlay.png", "p_grains.png", "p_disks.png", "p_gradation.png"):
        assert (tmp_path / name).stat().st_size > 1000


def test_labels_roundtrip(tmp_path, photo_file):
    _run(photo_file, "--pixel-mm", 0.25, "--disk-mm", 0.5, "-o", tmp_path / "a.npz",
         "--labels-out", tmp_path / "lab.png", "--json", tmp_path / "a.json")
    rc = _run(tmp_path / "lab.png", "--labels", "--pixel-mm", 0.25, "--disk-mm", 0.5, "-o", tmp_path / "b.npz",
              "--json", tmp_path / "b.json")
    assert rc == 0
    a, b = load_specimen(tmp_path / "a.npz"), load_specimen(tmp_path / "b.npz")
    # the label image re-read gives the same disks, phases and grain sizes
    assert np.array_equal(a.phase, b.phase) and np.allclose(a.x_mm, b.x_mm)
    ja, jb = (json.loads((tmp_path / f).read_text()) for f in ("a.json", "b.json"))
    assert ja["n_disks"] == jb["n_disks"] and ja["gradation"] == jb["gradation"]


def test_inverted_image_and_rap_mask(tmp_path, photo):
    img, truth, stones = photo
    inv = tmp_path / "inv.tif"
    cv2.imwrite(str(inv), (65535 - img.astype(np.uint16) * 257)[:, :, ::-1])   # 16-bit, inverted
    mask = np.zeros(truth.shape, np.uint8)
    x, y, r = stones[0]
    cv2.circle(mask, (int(round(x)), int(round(y))), int(r), 255, -1)
    cv2.imwrite(str(tmp_path / "rap.png"), mask)
    for tone in ("dark", "auto"):
        rc = _run(inv, "--pixel-mm", 0.25, "--disk-mm", 0.5, "-o", tmp_path / f"{tone}.npz", "--aggregate-tone", tone,
                  "--rap-mask", tmp_path / "rap.png", "--json", tmp_path / f"{tone}.json",
                  "--labels-out", tmp_path / f"{tone}.png")
        assert rc == 0
        s = json.loads((tmp_path / f"{tone}.json").read_text())
        assert s["n_grains_by_phase"] == {"aggregate": 13, "rap": 1}
        lab = read_labels(tmp_path / f"{tone}.png")
        assert np.mean(lab[truth == 2] >= 2) > 0.97 and np.mean(lab[mask > 0] == 3) > 0.9
    # auto recognised the inverted image (the bright phase is the connected matrix)
    s_auto = json.loads((tmp_path / "auto.json").read_text())
    assert s_auto["segmentation"]["aggregate_tone"].startswith("dark")


def _no_outputs(tmp_path, names=("s.npz", "s.json", "lab.png", "p.png")):
    return not any((tmp_path / n).exists() for n in names)


def _bad(tmp_path, capsys, image, *extra):
    rc = _run(image, *extra, "-o", tmp_path / "s.npz", "--json", tmp_path / "s.json",
              "--labels-out", tmp_path / "lab.png", "--plot", tmp_path / "p.png")
    err = capsys.readouterr().err
    assert rc == 2, err
    assert _no_outputs(tmp_path)
    assert "fix:" in err
    return err


def test_bad_files(tmp_path, capsys):
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    assert "empty.png" in _bad(tmp_path, capsys, empty, "--pixel-mm", 0.1, "--disk-mm", 0.5)
    txt = tmp_path / "readme.jpg"
    txt.write_text("not an image")
    assert "not a readable image" in _bad(tmp_path, capsys, txt, "--pixel-mm", 0.1, "--disk-mm", 0.5)
    assert "no such file" in _bad(tmp_path, capsys, tmp_path / "nope.png", "--pixel-mm", 0.1, "--disk-mm", 0.5)


def test_no_circle(tmp_path, capsys):
    img = np.full((300, 300, 3), 225, np.uint8)
    img[50:250, 30:270] = 60
    img[90:140, 60:120] = 180
    p = tmp_path / "slab.png"
    cv2.imwrite(str(p), img)
    err = _bad(tmp_path, capsys, p, "--diameter-mm", 100, "--disk-mm", 0.5)
    assert "no circular specimen outline" in err and "slab.png" in err


def test_one_phase(tmp_path, capsys):
    img = np.full((300, 300, 3), 225, np.uint8)
    cv2.circle(img, (150, 150), 120, (60, 60, 60), -1)
    p = tmp_path / "blank.png"
    cv2.imwrite(str(p), img)
    err = _bad(tmp_path, capsys, p, "--diameter-mm", 100, "--disk-mm", 0.5)
    assert "one phase" in err or "uniform" in err
    lab = np.ones((100, 100), np.uint8)
    cv2.imwrite(str(tmp_path / "mortar.png"), lab)
    assert "one phase" in _bad(tmp_path, capsys, tmp_path / "mortar.png", "--labels", "--pixel-mm", 0.1,
                               "--disk-mm", 0.5)


def test_bad_disk_sizes(tmp_path, capsys, photo_file):
    err = _bad(tmp_path, capsys, photo_file, "--pixel-mm", 0.25, "--disk-mm", 10)
    assert "larger than the median grain" in err
    err = _bad(tmp_path, capsys, photo_file, "--pixel-mm", 0.25, "--disk-mm", 0.0003)
    assert "more than 10,000,000" in err
    err = _bad(tmp_path, capsys, photo_file, "--pixel-mm", -1, "--disk-mm", 0.5)
    assert "positive" in err
    err = _bad(tmp_path, capsys, photo_file, "--pixel-mm", 20, "--disk-mm", 5)   # a 7 m "core"
    assert "makes the specimen" in err and "--pixel-mm" in err


@pytest.mark.parametrize("flag", [["--labels"], []])
def test_labels_flag_on_a_photo(tmp_path, capsys, photo_file, flag):
    if flag:
        err = _bad(tmp_path, capsys, photo_file, *flag, "--pixel-mm", 0.25, "--disk-mm", 0.5)
        assert "--labels" in err
    else:
        assert _run(photo_file, "--pixel-mm", 0.25, "--disk-mm", 0.5, "-o", tmp_path / "s.npz") == 0


def test_options_lattice_assign_thickness_and_determinism(tmp_path, photo_file):
    args = [photo_file, "--pixel-mm", 0.25, "--disk-mm", 0.5, "--lattice", "square", "--assign", "majority",
            "--thickness-mm", 62.5]
    assert _run(*args, "-o", tmp_path / "a.npz") == 0
    assert _run(*args, "-o", tmp_path / "b.npz") == 0
    a, b = load_specimen(tmp_path / "a.npz"), load_specimen(tmp_path / "b.npz")
    assert a.thickness_mm == 62.5 and str(a.extra["lattice"]) == "square" and str(a.extra["assign"]) == "majority"
    for k, v in a.arrays().items():  # the same input gives the same specimen, bit for bit
        assert v.tobytes() == b.arrays()[k].tobytes(), k
    # square lattice: neighbours 2R apart along x and y
    xs = np.unique(np.round(a.x_mm, 9))
    assert np.allclose(np.diff(xs), 1.0)


def test_rap_mask_of_wrong_size(tmp_path, capsys, photo_file):
    cv2.imwrite(str(tmp_path / "m.png"), np.zeros((50, 60), np.uint8))
    err = _bad(tmp_path, capsys, photo_file, "--pixel-mm", 0.25, "--disk-mm", 0.5, "--rap-mask", tmp_path / "m.png")
    assert "same size" in err and "m.png" in err


def _two_stones_touching(photo):
    """The conftest photo with two equal, same-tone squares sharing a whole edge (a contact no image
    rule can see: their union is one rectangle) drawn into empty mortar; returns image and truth."""
    img, truth, stones = photo
    img, truth = img.copy(), truth.copy()
    yy, xx = np.mgrid[0:truth.shape[0], 0:truth.shape[1]]
    for r0 in range(60, 330, 10):  # a free place for a 24 x 48 px rectangle
        for c0 in range(60, 300, 10):
            if np.all(truth[r0 - 6:r0 + 30, c0 - 6:c0 + 54] == 1):
                img[r0:r0 + 24, c0:c0 + 48] = 175
                truth[r0:r0 + 24, c0:c0 + 48] = 2
                return img, truth, (r0, c0)
    raise AssertionError("no room")


def test_corrected_labels_loop(tmp_path):
    # 1. photo -> specimen, phase labels and grain ids written; 2. the user draws a 1-px mortar line
    # between two stones the pipeline merged; 3. the corrected label image goes back with --labels
    from conftest import disc_photo

    img, truth, (r0, c0) = _two_stones_touching(disc_photo())
    photo = tmp_path / "core.png"
    cv2.imwrite(str(photo), img[:, :, ::-1])
    assert _run(photo, "--diameter-mm", 100, "--disk-mm", 0.4, "-o", tmp_path / "a.npz", "--labels-out",
                tmp_path / "L.png", "--grains-out", tmp_path / "G.png", "--json", tmp_path / "a.json") == 0
    a = json.loads((tmp_path / "a.json").read_text())
    assert a["n_grains"] == 15  # 14 round stones + the two squares taken as one rectangle
    g = cv2.imread(str(tmp_path / "G.png"), cv2.IMREAD_UNCHANGED)
    assert g.dtype == np.uint16 and int(g.max()) == 15 and g[r0 + 12, c0 + 10] == g[r0 + 12, c0 + 38]
    lab = read_labels(tmp_path / "L.png")
    lab[r0:r0 + 24, c0 + 24] = 1  # the fix: one column of mortar between the squares
    cv2.imwrite(str(tmp_path / "L_fixed.png"), lab)
    assert _run(tmp_path / "L_fixed.png", "--labels", "--pixel-mm", a["pixel_mm"], "--disk-mm", 0.4,
                "-o", tmp_path / "b.npz", "--json", tmp_path / "b.json", "--grains-out", tmp_path / "G2.png") == 0
    b = json.loads((tmp_path / "b.json").read_text())
    assert b["n_grains"] == 16
    # or the grain ids fixed instead: give the right square its own id, keep the label image
    g2 = g.copy()
    right = np.zeros(g.shape, bool)
    right[r0 - 3:r0 + 27, c0 + 24:c0 + 51] = True
    g2[right & (g == g[r0 + 12, c0 + 38])] = 999
    cv2.imwrite(str(tmp_path / "G_fixed.png"), g2)
    assert _run(tmp_path / "L.png", "--labels", "--grains", tmp_path / "G_fixed.png", "--pixel-mm",
                a["pixel_mm"], "--disk-mm", 0.4, "-o", tmp_path / "c.npz", "--json", tmp_path / "c.json") == 0
    c = json.loads((tmp_path / "c.json").read_text())
    assert c["n_grains"] == 16 and c["segmentation"]["separation"] == "grain-id image (--grains)"
    spec = load_specimen(tmp_path / "c.npz")
    assert len(np.unique(spec.grain[spec.grain > 0])) == 16


def test_outline_options(tmp_path, photo_file, photo):
    img, truth, _ = photo
    base = [photo_file, "--pixel-mm", 0.25, "--disk-mm", 0.5]
    for opt, kind in (("auto", "circle"), ("circle", "circle"), ("none", "frame"), ("rect", "rect")):
        assert _run(*base, "--outline", opt, "-o", tmp_path / f"{opt}.npz", "--json", tmp_path / f"{opt}.json") == 0
        s = json.loads((tmp_path / f"{opt}.json").read_text())
        assert s["outline"]["kind"] == kind, (opt, s["outline"])
        for k in ("visible_fraction", "fit_residual_px", "arc_fraction", "method"):
            assert k in s["outline"]
    # a mask of the disc, with --diameter-mm: pixel size from the mask's circle
    m = (truth > 0).astype(np.uint8) * 255
    cv2.imwrite(str(tmp_path / "mask.png"), m)
    assert _run(photo_file, "--diameter-mm", 100, "--disk-mm", 0.5, "--outline", tmp_path / "mask.png",
                "-o", tmp_path / "m.npz", "--json", tmp_path / "m.json") == 0
    s = json.loads((tmp_path / "m.json").read_text())
    assert s["outline"]["kind"] == "circle" and abs(s["pixel_mm"] - 100 / 340) / (100 / 340) < 0.01
    # --rap none and auto are accepted and reported
    assert _run(*base, "--rap", "none", "-o", tmp_path / "r.npz", "--json", tmp_path / "r.json") == 0
    assert json.loads((tmp_path / "r.json").read_text())["rap"]["mode"] == "none"


def test_bad_outline_mask_and_grains(tmp_path, capsys, photo_file):
    cv2.imwrite(str(tmp_path / "small.png"), np.full((50, 60), 255, np.uint8))
    err = _bad(tmp_path, capsys, photo_file, "--pixel-mm", 0.25, "--disk-mm", 0.5, "--outline", tmp_path / "small.png")
    assert "small.png" in err and "same size" in err and "--outline" in err
    # a label image and a grain image with ids on mortar
    lab = np.ones((200, 200), np.uint8)
    lab[50:100, 50:100] = 2
    cv2.imwrite(str(tmp_path / "L.png"), lab)
    g = np.zeros((200, 200), np.uint16)
    g[50:100, 50:100] = 1
    g[150:160, 150:160] = 7
    cv2.imwrite(str(tmp_path / "G.png"), g)
    err = _bad(tmp_path, capsys, tmp_path / "L.png", "--labels", "--grains", tmp_path / "G.png", "--pixel-mm", 0.1,
               "--disk-mm", 0.2)
    assert "G.png" in err and "[7]" in err and "aggregate" in err
    assert len([ln for ln in err.strip().splitlines() if ln.strip()]) == 1
    # a label image with ids that are not phases
    lab[0:10, 0:10] = 9
    cv2.imwrite(str(tmp_path / "L9.png"), lab)
    err = _bad(tmp_path, capsys, tmp_path / "L9.png", "--labels", "--pixel-mm", 0.1, "--disk-mm", 0.2)
    assert "L9.png" in err and "[9]" in err and "--labels-out" in err


def test_no_outline_names_what_it_saw_and_the_option(tmp_path, capsys):
    # textured noise everywhere: no background, no disc; --diameter-mm cannot work
    rng = np.random.default_rng(0)
    img = (rng.random((300, 300, 3)) * 255).astype(np.uint8)
    cv2.imwrite(str(tmp_path / "noise.png"), img)
    err = _bad(tmp_path, capsys, tmp_path / "noise.png", "--diameter-mm", 100, "--disk-mm", 0.5)
    assert "noise.png" in err and "border" in err and "--outline" in err and "--pixel-mm" in err
    assert "scatters" in err and "only 100 %" not in err  # says what it saw: a border that is not one colour
    assert len([ln for ln in err.strip().splitlines() if ln.strip()]) == 1
    # a uniform image: a border of one colour but nothing standing out from it
    cv2.imwrite(str(tmp_path / "grey.png"), np.full((300, 300, 3), 128, np.uint8))
    err = _bad(tmp_path, capsys, tmp_path / "grey.png", "--diameter-mm", 100, "--disk-mm", 0.5)
    assert "grey.png" in err and "--outline" in err
    assert len([ln for ln in err.strip().splitlines() if ln.strip()]) == 1
    # --outline circle where there is none names the other options
    err = _bad(tmp_path, capsys, tmp_path / "noise.png", "--pixel-mm", 0.1, "--outline", "circle", "--disk-mm", 0.5)
    assert "noise.png" in err and "--outline auto, none or MASK.png" in err


def test_per_grain_scores_in_the_json_of_a_dense_mask(tmp_path):
    # a full mosaic (96 %, independent ellipse generator) as a label image: the JSON carries every
    # grain's over-/under-segmentation score under the grain ids of --grains-out, consistent with its
    # summary; the grains the size prior made are flagged unsure, large pieces carry the area term
    import sys

    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
    from indep import ellipse_mosaic

    g, _ = ellipse_mosaic(400, 400, 34, 0.96, seed=10)
    cv2.imwrite(str(tmp_path / "m.png"), np.where(g > 0, 2, 1).astype(np.uint8))
    assert _run(tmp_path / "m.png", "--labels", "--pixel-mm", 0.1, "--disk-mm", 0.3, "-o", tmp_path / "m.npz",
                "--json", tmp_path / "m.json", "--grains-out", tmp_path / "G.png") == 0
    s = json.loads((tmp_path / "m.json").read_text())
    sep = s["separation"]
    pg = sep["per_grain"]
    ids = cv2.imread(str(tmp_path / "G.png"), cv2.IMREAD_UNCHANGED)
    assert pg["label"] == sorted(int(i) for i in np.unique(ids) if i > 0) and len(pg["label"]) == s["n_grains"]
    o, u, f = (np.asarray(pg[k]) for k in ("over_seg_score", "under_seg_score", "size_prior_split"))
    assert np.all((o >= 0) & (o <= 1)) and np.all((u >= 0) & (u <= 1))
    assert sep["n_unsure_over"] == int((o > 0.5).sum()) and sep["n_unsure_under"] == int((u > 0.5).sum())
    assert f.sum() == sep["n_size_prior_split"] > 0 and np.all(o[f] >= 0.6)
    assert sep["n_split_by_area"] > 0 and sep["area_split_ratio"]["aggregate"] >= 2.5
    a_typ = sep["typical_grain_mm2"]["aggregate"] / 0.01  # px
    area = np.bincount(ids.ravel())[np.asarray(pg["label"])]
    assert np.all(u[area >= 2.0 * a_typ] > 0)
