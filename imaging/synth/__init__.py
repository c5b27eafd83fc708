"""Synthetic asphalt cross-sections with exact truth: the image pipeline's test bench.

A section is built in four steps:

1. :func:`sample_grains` draws random convex polygons (5-10 vertices, elongation like crushed stone)
   from a gradation, so that the *area* share of each sieve class equals its share of the coarse
   aggregate (Delesse: area fraction in a section = volume fraction in the body).
2. :func:`deposit` packs them by gravity deposition in a 2D rigid-body simulation (pymunk): the grains
   are laid, well mixed, on a skyline in a box wider than the specimen, fall and settle, are shaken,
   settle again and relax. During packing each grain is inflated by a factor (its mortar shell); the
   drawn grain is the polygon shrunk back about its centroid (with a rough, chipped outline inside its
   convex shape), so drawn grains stay apart where the shells touch, and the aggregate area fraction
   comes out like that of a dense mix (about 45-60 %) instead of the ~88 % of a bare packing. A share
   ``contact_pct`` of the grains is packed slightly *under* size instead: two such neighbours share a
   contact face when drawn (stone-on-stone contacts for the grain separation to resolve).
3. The section window (a circle of ``diameter_mm`` or a full-frame rectangle; by default the most
   representative of a grid of windows) cuts the packing; :func:`rasterize` draws the grains into an
   id image, then RAP grains and air voids are chosen so their area shares match ``rap_pct`` and
   ``void_pct``.
4. :func:`render` paints a photo-like RGB image: dark-grey sandy mortar, light stone aggregates with
   texture and grain-to-grain variation, RAP aggregates with a dark aged-binder rim and a duller stone,
   very dark voids, a distinct background, a smooth lighting gradient, blur and sensor noise.

The label images are the truth; the photo is only derived from them.

Truth gradation (:func:`grain_gradation`): each grain's size is its equivalent-circle diameter
``d = sqrt(4 A / pi)`` (A = its pixel area × pixel_mm²); the percent passing a sieve is the area of the
grains with ``d`` below the sieve over the area of all visible grains. The input gradation restricted to
the visible sizes (:func:`visible_gradation`) is the same curve rescaled to 0-100 % between
``min_grain_mm`` and the top size; the generator draws equivalent diameters from that curve, so the two
agree up to sampling, the cut at the outline, and the final area-fraction correction.

Examples
--------
>>> sec = make_section(diameter_mm=60.0, pixel_mm=0.2, rap_pct=30.0, seed=1)
>>> sec.image.shape[2], int(sec.labels.max()) <= 4
(3, True)
"""
from .shapes import (  # noqa: F401
    AC16_DENSE, AGGREGATE, MAX_GRAINS, MORTAR, OUTSIDE, RAP, SIEVES_MM, VOID, _check_gradation,
    _passing_at, _poly_area_centroid, expected_grain_count, grain_gradation, grain_sizes_mm,
    random_convex_polygon, rough_outline, sample_grains, visible_gradation, world_polygons
)
from .deposit import _column_profile, _mixed_order, _surface_height, deposit, overlap_fraction  # noqa: F401
from .render import (  # noqa: F401
    _SHIFT, _assign_rap, _boundary_distance_mm, _count_touching, _fill, _keep_largest_piece,
    _place_voids, _smooth_noise, rasterize, render
)
from .section import (  # noqa: F401
    Section, _check_positive, _choose_window, _compact, cut_by_frame, make_mosaic, make_section,
    scan_like, with_background
)
