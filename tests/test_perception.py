"""Tests of perception/: images -> blobs -> 18 bins per camera -> 54 features.

Fixtures (tests/fixtures/*.png, made by make_fixtures.py) carry exact,
hand-derived vectors; the rules (slivers, noise, overflow, border, order) are
tested on tiny drawn images and hand-made blobs; hypothesis states the
properties for any image.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import perception
from perception import (
    BINS_PER_COLOUR,
    COLOURS,
    DEFAULT_PARAMS,
    N_FEATURES,
    Blob,
    SegmentParams,
    classify_rgb,
    fill_bins,
    perceive,
    perceive_batch,
    segment,
)
from perception.blobs import perceive_opencv
from perception.colours import BIN_OFFSETS, COLOUR_TABLE, class_flags, class_map

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).resolve().parent / "fixtures"
EXPECTED = json.loads((FIXTURES / "expected.json").read_text())["fixtures"]
GREY = (128, 128, 128)
MATERIAL_RGB = {c.name: c.material_rgb for c in COLOUR_TABLE}
PROPERTY = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def load(name: str) -> np.ndarray:
    """A fixture as (120, 160, 3) uint8 RGB."""
    bgr = cv2.imread(str(FIXTURES / f"{name}.png"), cv2.IMREAD_COLOR)
    assert bgr is not None, name
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def lit(colour: str, gain: float = 1.0) -> tuple[int, int, int]:
    """A material colour times a gain, as uint8 RGB (clipped at 255)."""
    rgb = np.clip(np.rint(np.array(MATERIAL_RGB[colour]) * 255 * gain), 0, 255)
    return tuple(int(v) for v in rgb)


def canvas(h: int = 20, w: int = 30) -> np.ndarray:
    """A grey (h, w, 3) uint8 image to draw on."""
    return np.full((h, w, 3), GREY, np.uint8)


def bins_of(heights: dict[str, list[int]]) -> np.ndarray:
    """An 18-bin float32 vector from heights per colour, written by hand."""
    out = np.zeros(18, np.float32)
    for colour, values in heights.items():
        out[BIN_OFFSETS[colour] : BIN_OFFSETS[colour] + len(values)] = values
    return out


def make_fixtures_module():
    """tests/fixtures/make_fixtures.py imported as a module."""
    spec = importlib.util.spec_from_file_location("make_fixtures", FIXTURES / "make_fixtures.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["make_fixtures"] = module
    spec.loader.exec_module(module)
    return module


# --- fixtures: exact vectors -------------------------------------------------


def test_there_are_at_least_12_fixtures_of_160_by_120():
    assert len(EXPECTED) >= 12
    for name in EXPECTED:
        assert load(name).shape == (120, 160, 3)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_fixture_gives_its_hand_derived_bins(name):
    got = fill_bins(segment(load(name)))
    np.testing.assert_array_equal(got, np.array(EXPECTED[name]["bins"], np.float32))


def test_more_blobs_than_bins_keeps_the_largest_or_the_leftmost():
    blobs = segment(load("too_many_red"))
    assert len([b for b in blobs if b.colour == "red"]) == 5
    np.testing.assert_array_equal(fill_bins(blobs), bins_of({"red": [60, 40, 25]}))
    leftmost = EXPECTED["too_many_red"]["variants"]["overflow=leftmost"]
    np.testing.assert_array_equal(fill_bins(blobs, overflow="leftmost"), leftmost)
    np.testing.assert_array_equal(fill_bins(blobs, overflow="leftmost"), bins_of({"red": [10, 60, 10]}))


def test_min_width_drops_the_2px_edge_panel_only_when_raised():
    image = load("sliver")
    np.testing.assert_array_equal(fill_bins(segment(image)), bins_of({"green": [30], "yellow": [40], "blue": [50]}))
    narrow = fill_bins(segment(image, SegmentParams(min_width=3)))
    np.testing.assert_array_equal(narrow, EXPECTED["sliver"]["variants"]["min_width=3"])
    wide_open = fill_bins(segment(image, SegmentParams(min_width=1)))
    np.testing.assert_array_equal(wide_open, bins_of({"green": [40, 30], "yellow": [50, 40], "blue": [50]}))


def test_committed_fixtures_equal_what_the_script_makes():
    mf = make_fixtures_module()
    for case in mf.CASES:
        np.testing.assert_array_equal(mf.render(case), load(case.name), err_msg=case.name)
    assert json.loads((FIXTURES / "expected.json").read_text()) == json.loads(json.dumps(mf.expected()))


def test_single_green_blob_has_exact_bounds_area_and_centroid():
    assert segment(load("single_green")) == [Blob("green", 30, 50, 35, 85, 1000, 39.5)]
    blob = segment(load("single_green"))[0]
    assert (blob.width, blob.height) == (20, 50)


def test_touching_panels_of_two_colours_stay_two_blobs():
    got = {(b.colour, b.x0, b.x1, b.y0, b.y1) for b in segment(load("touching"))}
    assert got == {
        ("green", 30, 60, 40, 80),
        ("yellow", 60, 85, 30, 90),
        ("blue", 100, 130, 50, 70),
        ("red", 100, 130, 70, 100),
    }


def test_border_cut_blob_keeps_its_visible_height():
    blobs = {b.colour: b for b in segment(load("cut_top_bottom"))}
    assert (blobs["green"].y0, blobs["green"].height) == (0, 50)
    assert (blobs["blue"].y1, blobs["blue"].height) == (120, 45)
    assert (blobs["yellow"].y0, blobs["yellow"].y1) == (0, 120)


def test_segment_lists_blobs_left_to_right():
    blobs = segment(load("mixed"))
    keys = [(b.x0, b.cx) for b in blobs]
    assert keys == sorted(keys) and len(blobs) == 6


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_mirrored_fixture_reverses_each_colours_bins(name):
    original = fill_bins(segment(load(name)))
    mirrored = fill_bins(segment(np.ascontiguousarray(load(name)[:, ::-1])))
    for colour in COLOURS:
        start, n = BIN_OFFSETS[colour], BINS_PER_COLOUR[colour]
        values = original[start : start + n]
        filled = values[values > 0]
        np.testing.assert_array_equal(mirrored[start : start + n], np.r_[filled[::-1], values[values == 0]])


# --- rules on tiny drawn images ----------------------------------------------


def test_min_area_and_min_height_drop_specks():
    image = canvas()
    image[2:4, 2:4] = lit("green")  # 2 x 2 = 4 px: kept at min_area 4
    image[10, 10:20] = lit("green")  # 1 px high line: dropped by min_height 2
    assert [(b.x0, b.area) for b in segment(image)] == [(2, 4)]
    assert segment(image, SegmentParams(min_area=5)) == []
    assert len(segment(image, SegmentParams(min_height=1))) == 2


def test_diagonal_neighbours_join_with_8_connectivity_only():
    image = canvas()
    image[2:6, 2:6] = lit("blue")
    image[6:10, 6:10] = lit("blue")  # touches the first square at one corner
    assert [(b.x0, b.x1, b.height) for b in segment(image)] == [(2, 10, 8)]
    four = segment(image, SegmentParams(connectivity=4))
    assert [(b.x0, b.height) for b in four] == [(2, 4), (6, 4)]


def test_a_panel_colour_filling_the_frame_is_one_full_height_blob():
    image = np.full((30, 40, 3), lit("blue", 0.9), np.uint8)
    assert segment(image) == [Blob("blue", 0, 40, 0, 30, 1200, 19.5)]
    np.testing.assert_array_equal(fill_bins(segment(image)), bins_of({"blue": [30]}))


# --- fill_bins on hand-made blobs ----------------------------------------------


def blob(colour: str, x0: int, x1: int, y0: int, y1: int, area: int | None = None) -> Blob:
    """A rectangular blob (area and centroid of a full rectangle unless given)."""
    area = (x1 - x0) * (y1 - y0) if area is None else area
    return Blob(colour, x0, x1, y0, y1, area, (x0 + x1 - 1) / 2)


def test_fill_bins_orders_by_left_edge_then_centroid():
    blobs = [blob("red", 50, 60, 0, 30), blob("red", 10, 40, 0, 20), blob("red", 10, 12, 0, 10)]
    np.testing.assert_array_equal(fill_bins(blobs), bins_of({"red": [10, 20, 30]}))


def test_fill_bins_fills_each_colour_from_its_first_bin():
    blobs = [blob("yellow", 5, 9, 1, 8), blob("green", 20, 25, 0, 3), blob("blue", 0, 4, 0, 6)]
    np.testing.assert_array_equal(fill_bins(blobs), bins_of({"green": [3], "yellow": [7], "blue": [6]}))
    np.testing.assert_array_equal(fill_bins([]), np.zeros(18, np.float32))
    assert fill_bins([]).dtype == np.float32


def test_largest_overflow_breaks_area_ties_by_the_leftmost():
    blobs = [blob("red", 40 + 10 * i, 45 + 10 * i, 0, 10 + i, area=50) for i in range(4)]
    blobs.append(blob("red", 0, 5, 0, 3, area=49))
    np.testing.assert_array_equal(fill_bins(blobs), bins_of({"red": [10, 11, 12]}))


def test_fill_bins_and_params_reject_unknown_names():
    with pytest.raises(ValueError) as err:
        fill_bins([], overflow="biggest")
    assert str(err.value) == "unknown overflow rule 'biggest'; choose from 'largest', 'leftmost'"
    with pytest.raises(ValueError) as err:
        fill_bins([blob("purple", 0, 2, 0, 2)])
    assert str(err.value) == "unknown blob colour 'purple'; choose from 'green', 'yellow', 'blue', 'red'"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"min_width": 0}, "SegmentParams.min_width must be an integer >= 1, got 0"),
        ({"min_area": 2.5}, "SegmentParams.min_area must be an integer >= 1, got 2.5"),
        ({"min_height": True}, "SegmentParams.min_height must be an integer >= 1, got True"),
        ({"connectivity": 6}, "SegmentParams.connectivity must be 4 or 8, got 6"),
        ({"overflow": "first"}, "unknown overflow rule 'first'; choose from 'largest', 'leftmost'"),
    ],
)
def test_segment_params_are_validated(kwargs, message):
    with pytest.raises(ValueError) as err:
        SegmentParams(**kwargs)
    assert str(err.value) == message


# --- perceive: layout, batch, validation ---------------------------------------


def test_perceive_concatenates_left_forward_right_cameras():
    names = ("single_green", "two_blue", "cut_side")
    vec = perceive(np.stack([load(n) for n in names]))
    assert vec.shape == (N_FEATURES,) == (54,) and vec.dtype == np.float32
    np.testing.assert_array_equal(vec, np.concatenate([EXPECTED[n]["bins"] for n in names]))


def test_perceive_uses_the_given_params():
    images = np.stack([load("too_many_red"), load("sliver"), load("empty")])
    vec = perceive(images, SegmentParams(overflow="leftmost", min_width=3))
    expected = np.concatenate(
        [bins_of({"red": [10, 60, 10]}), bins_of({"green": [30], "yellow": [40]}), np.zeros(18)]
    )
    np.testing.assert_array_equal(vec, expected)


def test_perceive_batch_equals_perceive_row_by_row_across_chunks():
    names = sorted(EXPECTED)
    rng = np.random.default_rng(7)
    batch = np.stack([np.stack([load(names[i]) for i in rng.choice(len(names), 3)]) for _ in range(70)])
    got = perceive_batch(batch)
    assert got.shape == (70, 54) and got.dtype == np.float32
    np.testing.assert_array_equal(got, np.stack([perceive(images) for images in batch]))
    assert perceive_batch(np.zeros((0, 3, 120, 160, 3), np.uint8)).shape == (0, 54)


@pytest.mark.slow
def test_perceive_accepts_non_contiguous_and_read_only_arrays():
    images = np.stack([load("mixed"), load("salt"), load("shading")])
    fortran = np.asfortranarray(images)
    np.testing.assert_array_equal(perceive(fortran), perceive(images))
    padded = np.zeros((3, 120, 160, 4), np.uint8)
    padded[..., :3] = images
    np.testing.assert_array_equal(perceive(padded[..., :3]), perceive(images))
    read_only = images.copy()
    read_only.setflags(write=False)
    np.testing.assert_array_equal(perceive(read_only), perceive(images))
    from perception.runs import _label  # read-only images are copied: the labelling kernel has one signature
    assert _label.signatures and all(sig[0].mutable for sig in _label.signatures)
    assert segment(load("mixed")[:, ::-1]) == segment(np.ascontiguousarray(load("mixed")[:, ::-1]))


@pytest.mark.parametrize(
    ("call", "array", "message"),
    [
        (perceive, np.zeros((120, 160, 3)), "expected uint8 images of shape (3, H, W, 3), got float64 (120, 160, 3)"),
        (perceive, np.zeros((3, 120, 160, 3), np.float32), "expected uint8 images of shape (3, H, W, 3), got float32 (3, 120, 160, 3)"),
        (perceive, np.zeros((2, 120, 160, 3), np.uint8), "expected uint8 images of shape (3, H, W, 3), got uint8 (2, 120, 160, 3)"),
        (perceive, np.zeros((3, 120, 160, 1), np.uint8), "expected uint8 images of shape (3, H, W, 3), got uint8 (3, 120, 160, 1)"),
        (
            perceive,
            np.zeros((3, 120, 160, 4), np.uint8),
            "expected uint8 images of shape (3, H, W, 3), got uint8 (3, 120, 160, 4); drop the alpha channel with [..., :3]",
        ),
        (perceive, np.zeros((3, 0, 160, 3), np.uint8), "expected uint8 images of shape (3, H, W, 3) with H, W >= 1, got uint8 (3, 0, 160, 3)"),
        (perceive_batch, np.zeros((3, 120, 160, 3), np.uint8), "expected uint8 images of shape (n, 3, H, W, 3), got uint8 (3, 120, 160, 3)"),
        (perceive_batch, np.zeros((5, 3, 120, 160, 3), np.int64), "expected uint8 images of shape (n, 3, H, W, 3), got int64 (5, 3, 120, 160, 3)"),
        (segment, np.zeros((3, 120, 160, 3), np.uint8), "expected a uint8 image of shape (H, W, 3), got uint8 (3, 120, 160, 3)"),
        (segment, np.zeros((120, 160, 3), bool), "expected a uint8 image of shape (H, W, 3), got bool (120, 160, 3)"),
    ],
)
def test_bad_images_get_one_line_expected_vs_got(call, array, message):
    with pytest.raises(ValueError) as err:
        call(array)
    assert str(err.value) == message


# --- colours ---------------------------------------------------------------------


def test_exports_and_bin_layout():
    assert COLOURS == ("green", "yellow", "blue", "red")
    assert dict(BINS_PER_COLOUR) == {"green": 5, "yellow": 4, "blue": 6, "red": 3}
    assert dict(BIN_OFFSETS) == {"green": 0, "yellow": 5, "blue": 9, "red": 15}
    assert N_FEATURES == 54
    for name in ("perceive", "perceive_batch", "segment", "fill_bins", "COLOURS", "BINS_PER_COLOUR", "N_FEATURES"):
        assert name in perception.__all__


@pytest.mark.parametrize("colour", COLOURS)
@pytest.mark.parametrize("gain", [0.5, 0.7, 1.0, 1.3, 2.0, 3.0])
def test_lit_material_colours_stay_in_their_class(colour, gain):
    assert classify_rgb(lit(colour, gain)) == colour


@pytest.mark.parametrize("colour", COLOURS)
def test_material_rgb_as_floats_classifies(colour):
    assert classify_rgb(MATERIAL_RGB[colour]) == colour
    assert classify_rgb(np.array(MATERIAL_RGB[colour], np.float32)) == colour


@pytest.mark.parametrize(
    "rgb",
    [(0, 0, 0), (255, 255, 255), (128, 128, 128), (150, 150, 156), (40, 42, 48), (255, 128, 0), (0, 255, 255), (255, 0, 255), (30, 5, 5)],
)
def test_greys_darks_and_between_colours_are_no_class(rgb):
    assert classify_rgb(rgb) is None


@pytest.mark.parametrize(
    ("rgb", "message"),
    [
        ((0.5, 0.5), "expected an RGB colour of 3 numbers, got float64 (2,)"),
        ((1.5, 0.0, 0.0), "expected float RGB in [0, 1], got [1.5, 0.0, 0.0]"),
        ((300, 0, 0), "expected integer RGB in [0, 255], got [300, 0, 0]"),
        (("a", "b", "c"), "expected an RGB colour of 3 numbers, got <U1 (3,)"),
    ],
)
def test_classify_rgb_rejects_bad_colours(rgb, message):
    with pytest.raises(ValueError) as err:
        classify_rgb(rgb)
    assert str(err.value) == message


def inrange_flags(rgb: np.ndarray) -> np.ndarray:
    """Class bits made the plain OpenCV way: cv2.inRange per hue range."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    flags = np.zeros(rgb.shape[:2], np.uint8)
    for k, colour in enumerate(COLOUR_TABLE):
        for lo, hi in colour.inrange_bounds():
            flags[cv2.inRange(hsv, lo, hi) > 0] |= 1 << k
    return flags


@PROPERTY
@given(hnp.arrays(np.uint8, st.tuples(st.integers(1, 16), st.integers(1, 16), st.just(3))))
def test_class_flags_equal_cv2_inrange(rgb):
    flags = class_flags(cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV))
    np.testing.assert_array_equal(flags, inrange_flags(rgb))
    assert np.all(np.isin(class_map(rgb), [0, 1, 2, 3, 4]))


def test_class_flags_equal_cv2_inrange_for_every_rgb_colour():
    every = np.arange(1 << 24, dtype=">u4").view(np.uint8).reshape(4096, 4096, 4)[..., 1:]
    rgb = np.ascontiguousarray(every)  # all 2**24 colours, R major
    np.testing.assert_array_equal(class_flags(cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)), inrange_flags(rgb))


# --- properties ----------------------------------------------------------------

PALETTE = np.array([GREY, (40, 42, 48), lit("green"), lit("yellow"), lit("blue"), lit("red", 0.8)], np.uint8)
sizes = st.tuples(st.integers(1, 24), st.integers(1, 24))


@st.composite
def camera_triples(draw) -> np.ndarray:
    """(3, H, W, 3) uint8: fully random pixels, or blobby images from a palette."""
    h, w = draw(sizes)
    if draw(st.booleans()):
        return draw(hnp.arrays(np.uint8, (3, h, w, 3)))
    index = draw(hnp.arrays(np.uint8, (3, h, w), elements=st.integers(0, len(PALETTE) - 1)))
    return PALETTE[index]


def assert_valid_vector(vec: np.ndarray, height: int) -> None:
    """(54,) float32 integer heights in [0, H], each colour's non-zero bins first."""
    assert vec.shape == (54,) and vec.dtype == np.float32
    assert np.all((vec >= 0) & (vec <= height)) and np.all(vec == np.rint(vec))
    for camera in range(3):
        for colour in COLOURS:
            start = 18 * camera + BIN_OFFSETS[colour]
            filled = vec[start : start + BINS_PER_COLOUR[colour]] > 0
            assert not np.any(filled[1:] & ~filled[:-1]), "a zero bin before a filled one"


@PROPERTY
@given(camera_triples())
def test_any_image_gives_a_valid_vector_equal_to_per_camera_bins(images):
    vec = perceive(images)
    assert_valid_vector(vec, images.shape[1])
    per_camera = np.concatenate([fill_bins(segment(image)) for image in images])
    np.testing.assert_array_equal(vec, per_camera)
    np.testing.assert_array_equal(perceive_batch(np.stack([images, images[::-1]]))[0], vec)


@PROPERTY
@given(st.tuples(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255)), sizes)
def test_uniform_image_is_zero_unless_its_colour_is_a_panel_colour(rgb, size):
    """The rule (docs/perception.md): a uniform image has no blob, except that a
    panel colour filling the frame is one blob cut by every border, of height H."""
    h, w = size
    images = np.full((3, h, w, 3), rgb, np.uint8)
    expected = np.zeros(54, np.float32)
    colour = classify_rgb(rgb)
    if colour is not None and w >= 2 and h >= 2:  # else the blob is a sliver, a line or a speck
        expected[[18 * camera + BIN_OFFSETS[colour] for camera in range(3)]] = h
    np.testing.assert_array_equal(perceive(images), expected)


@st.composite
def rectangle_scenes(draw):
    """A grey image with rectangles in disjoint column spans, and the rectangles.

    Neighbours of one colour are at least one column apart (else they would be
    one blob); neighbours of different colours may touch.
    """
    h, w = draw(st.integers(4, 40)), draw(st.integers(4, 90))
    grey = draw(st.integers(0, 255))
    image = np.full((h, w, 3), grey, np.uint8)
    rects, x, previous = [], 0, None
    for _ in range(draw(st.integers(0, 12))):
        colour = draw(st.sampled_from(COLOURS))
        gap = draw(st.integers(1 if colour == previous else 0, 5))
        width = draw(st.integers(1, 10))
        if x + gap + width > w:
            break
        y0 = draw(st.integers(0, h - 1))
        y1 = draw(st.integers(y0 + 1, h))
        x0 = x + gap
        image[y0:y1, x0 : x0 + width] = lit(colour, draw(st.sampled_from([0.6, 0.8, 1.0, 1.2])))
        rects.append((colour, x0, x0 + width, y0, y1))
        x, previous = x0 + width, colour
    return image, rects


def oracle(rects: list[tuple[str, int, int, int, int]], params: SegmentParams) -> np.ndarray:
    """The 18 bins the rules give for separated rectangles, computed directly."""
    out = np.zeros(18, np.float32)
    for colour in COLOURS:
        kept = [
            r for r in rects
            if r[0] == colour and r[2] - r[1] >= params.min_width and r[4] - r[3] >= params.min_height
            and (r[2] - r[1]) * (r[4] - r[3]) >= params.min_area
        ]
        n = BINS_PER_COLOUR[colour]
        if params.overflow == "largest":
            kept = sorted(kept, key=lambda r: (-(r[2] - r[1]) * (r[4] - r[3]), r[1]))[:n]
        kept = sorted(kept, key=lambda r: r[1])[:n]
        out[BIN_OFFSETS[colour] : BIN_OFFSETS[colour] + len(kept)] = [r[4] - r[3] for r in kept]
    return out


@PROPERTY
@given(rectangle_scenes(), st.sampled_from(["largest", "leftmost"]), st.integers(1, 3))
def test_rectangles_give_their_heights_left_to_right(scene, overflow, min_width):
    image, rects = scene
    params = SegmentParams(min_width=min_width, overflow=overflow)
    np.testing.assert_array_equal(fill_bins(segment(image, params), overflow=overflow), oracle(rects, params))
    triple = np.stack([image, image[:, ::-1], np.full_like(image, GREY)])
    np.testing.assert_array_equal(perceive(triple, params)[:18], oracle(rects, params))


def test_same_image_same_vector():
    images = np.stack([load("mixed"), load("salt"), load("too_many_red")])
    np.testing.assert_array_equal(perceive(images), perceive(images.copy()))


# --- the data flow stays one way ----------------------------------------------


@pytest.mark.slow
def test_perception_imports_neither_mujoco_nor_watermaze_mj():
    code = (
        "import sys, perception, perception.colours, perception.blobs\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'watermaze_mj'))\n"
        "assert not bad, bad\n"
        "assert 'perception.sofm' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


# --------------------------------------------------------------------------- real rendered frames

RENDERED = Path(__file__).resolve().parent / "fixtures" / "rendered"
_RENDERED_TABLE = json.loads((RENDERED / "rendered.json").read_text())["fixtures"]


@pytest.mark.parametrize("name", sorted(_RENDERED_TABLE))
def test_real_rendered_frames_give_their_expected_bins(name):
    import imageio.v3 as iio

    entry = _RENDERED_TABLE[name]
    image = iio.imread(RENDERED / entry["file"])
    np.testing.assert_array_equal(fill_bins(segment(image)), np.array(entry["bins"], np.float32))


# --- the one-pass perceive equals the per-image, per-colour labelling it replaced ---

import perception_reference as reference  # noqa: E402  (tests/perception_reference.py)

ALL_PNGS = sorted(FIXTURES.glob("*.png")) + sorted(RENDERED.glob("*.png"))
PARAM_SETS = [
    SegmentParams(),
    SegmentParams(overflow="leftmost"),
    SegmentParams(connectivity=4),
    SegmentParams(min_width=1, min_height=1, min_area=1),
    SegmentParams(min_width=3, min_height=3, min_area=9, connectivity=4, overflow="leftmost"),
]


def load_png(path: Path) -> np.ndarray:
    """Any fixture PNG as (H, W, 3) uint8 RGB."""
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert bgr is not None, path
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def blob_tuples(blobs: list[Blob]) -> list[tuple]:
    return [(b.colour, b.x0, b.x1, b.y0, b.y1, b.area, b.cx) for b in blobs]


def assert_same_as_reference(images: np.ndarray, params: SegmentParams = DEFAULT_PARAMS) -> None:
    """perceive and segment give bit for bit what the old per-colour labelling gives."""
    want = reference.perceive(images, params)
    got = perceive(images, params)
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(perceive_opencv(images, params), want)  # the pipeline the kernel replaced
    for image in images:
        assert blob_tuples(segment(image, params)) == reference.segment(image, params)


def test_there_are_fixture_pngs_of_both_kinds():
    assert len(ALL_PNGS) >= 17 + 9


@pytest.mark.parametrize("params", PARAM_SETS, ids=repr)
def test_perceive_equals_the_reference_on_every_fixture_png(params):
    images = [load_png(path) for path in ALL_PNGS]
    rng = np.random.default_rng(11)
    for i, image in enumerate(images):  # each PNG in each camera slot, partners drawn at random
        for slot in range(3):
            triple = [images[j] for j in rng.choice(len(images), 3)]
            triple[slot] = image
            assert_same_as_reference(np.stack(triple), params)


@st.composite
def adversarial_triples(draw) -> np.ndarray:
    """(3, H, W, 3): palette images with many blobs, touching colours, diagonal contacts, border
    blobs; widths both multiples of 8 and not."""
    h = draw(st.integers(1, 30))
    w = draw(st.sampled_from([1, 2, 3, 7, 8, 9, 16, 23, 24, 40]))
    index = draw(hnp.arrays(np.uint8, (3, h, w), elements=st.integers(0, len(PALETTE) - 1)))
    return PALETTE[index]


param_sets = st.builds(
    SegmentParams,
    min_width=st.integers(1, 3),
    min_height=st.integers(1, 3),
    min_area=st.integers(1, 6),
    connectivity=st.sampled_from([4, 8]),
    overflow=st.sampled_from(["largest", "leftmost"]),
)


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(adversarial_triples(), param_sets)
def test_perceive_equals_the_reference_on_any_palette_image(images, params):
    assert_same_as_reference(images, params)


@pytest.mark.slow
def test_a_frame_of_single_pixel_runs_grows_the_kernels_scratch():
    """Every pixel its own run (alternating colours, 80 runs a row, more than the kernel's first guess of
    8 a row): perceive still equals the reference, under both connectivities, and again after the
    scratch grew."""
    colours = np.array([lit("green"), lit("blue")], np.uint8)
    yy, xx = np.mgrid[:120, :160]
    board = colours[(xx + yy // 2) % 2]
    stripes = colours[xx % 2]
    for params in (SegmentParams(min_width=1, min_height=1, min_area=1), SegmentParams(connectivity=4)):
        assert_same_as_reference(np.stack([board, stripes, board[::-1].copy()]), params)


def test_the_class_table_is_the_hsv_classification_of_every_colour():
    """perception/runs.py's 2**24-entry table gives each RGB colour the class bit that cv2.cvtColor and
    class_flags give it (the same functions built it; checked here on 200,000 colours drawn at random and
    on every material colour)."""
    from perception.colours import class_flags
    from perception.runs import rgb_class_table

    table = rgb_class_table()
    assert table.shape == (1 << 24,) and table.dtype == np.uint8
    rgb = np.random.default_rng(3).integers(0, 256, (400, 500, 3), dtype=np.uint8)
    rgb[0, : len(COLOURS)] = [lit(c) for c in COLOURS]
    want = class_flags(cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV))
    codes = (rgb[..., 0].astype(np.int64) << 16) | (rgb[..., 1].astype(np.int64) << 8) | rgb[..., 2]
    np.testing.assert_array_equal(table[codes], want)
    assert set(np.unique(table).tolist()) == {0, 1, 2, 4, 8}


def test_the_same_colour_across_the_boundary_of_two_frames_stays_two_blobs():
    images = np.stack([canvas(), canvas(), canvas()])
    images[0, 15:, 4:12] = lit("green")  # bottom of the left frame
    images[1, :5, 4:12] = lit("green")  # top of the forward frame: the next rows of the stacked array
    images[1, 15:, 10:20] = lit("red")
    images[2, :6, 8:22] = lit("red")
    vec = perceive(images)
    np.testing.assert_array_equal(vec[:18], bins_of({"green": [5]}))
    np.testing.assert_array_equal(vec[18:36], bins_of({"green": [5], "red": [5]}))
    np.testing.assert_array_equal(vec[36:], bins_of({"red": [6]}))
    assert_same_as_reference(images)


def test_blobs_cut_by_every_border_and_corner_are_kept():
    image = canvas(24, 32)
    image[:5, :4] = lit("green")  # top-left corner
    image[:3, 10:20] = lit("yellow")  # top edge
    image[19:, 28:] = lit("blue")  # bottom-right corner
    image[8:16, :2] = lit("red")  # left edge, 2 px wide
    image[8:12, 30:] = lit("red")  # right edge
    image[21:, 6:12] = lit("green")  # bottom edge
    images = np.stack([image, image[::-1, ::-1].copy(), np.full_like(image, lit("blue"))])
    expected = bins_of({"green": [5, 3], "yellow": [3], "blue": [5], "red": [8, 4]})
    np.testing.assert_array_equal(perceive(images)[:18], expected)
    np.testing.assert_array_equal(perceive(images)[36:], bins_of({"blue": [24]}))
    assert_same_as_reference(images)


@pytest.mark.parametrize("overflow", ["largest", "leftmost"])
def test_more_blobs_than_bins_in_every_frame_and_colour(overflow):
    rng = np.random.default_rng(5)
    images = np.stack([canvas(40, 96) for _ in range(3)])
    for frame in range(3):
        for row, colour in enumerate(COLOURS):  # 9 to 11 blobs a colour, areas with ties
            for x in range(0, 96 - 4, 9):
                height = int(rng.integers(2, 6))
                images[frame, 10 * row : 10 * row + height, x : x + int(rng.choice([2, 3]))] = lit(colour)
    assert_same_as_reference(images, SegmentParams(overflow=overflow))
    assert np.count_nonzero(perceive(images, SegmentParams(overflow=overflow))) == 54


def test_diagonal_contacts_join_within_a_colour_never_across_colours():
    image = canvas(16, 16)
    image[2:5, 2:5] = lit("blue")
    image[5:8, 5:8] = lit("blue")  # corner contact, same colour: one blob with 8-connectivity
    image[8:11, 8:11] = lit("yellow")  # corner contact, other colour: its own blob
    image[11:14, 5:8] = lit("yellow")  # corner contact with the yellow above: joins it
    images = np.stack([image, image.transpose(1, 0, 2).copy(), image[:, ::-1].copy()])
    eight = segment(image)
    assert [(b.colour, b.x0, b.x1, b.y0, b.y1) for b in eight] == [("blue", 2, 8, 2, 8), ("yellow", 5, 11, 8, 14)]
    four = segment(image, SegmentParams(connectivity=4))
    assert len(four) == 4
    for params in (SegmentParams(), SegmentParams(connectivity=4)):
        assert_same_as_reference(images, params)


def test_perceive_batch_equals_perceive_on_adversarial_poses():
    rng = np.random.default_rng(3)
    batch = PALETTE[rng.integers(0, len(PALETTE), (40, 3, 20, 24))]
    for params in PARAM_SETS:
        got = perceive_batch(batch, params)
        np.testing.assert_array_equal(got, np.stack([perceive(images, params) for images in batch]))
        np.testing.assert_array_equal(got, np.stack([reference.perceive(images, params) for images in batch]))


def test_large_images_equal_the_reference():
    """1200 x 1600 frames: areas and column sums too large to share one float64 (the two-sum path)."""
    rng = np.random.default_rng(9)
    small = PALETTE[rng.integers(0, len(PALETTE), (3, 12, 16))]
    images = np.stack([cv2.resize(image, (1600, 1200), interpolation=cv2.INTER_NEAREST) for image in small])
    assert_same_as_reference(images)
    assert np.count_nonzero(perceive(images)) > 20
