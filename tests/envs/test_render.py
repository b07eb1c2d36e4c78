"""The numpy-only frame rasteriser used for ``render_mode="rgb_array"``."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from tether_gym.envs.render import (
    BACKGROUND,
    INSET_BORDER,
    INSET_FRACTION,
    MAIN_FILL,
    ORBIT_COLOUR,
    PARENT_COLOUR,
    SLACK_COLOUR,
    SUBSAT_PALETTE,
    TAUT_COLOUR,
    TRAIL_COLOUR,
    render_frame,
)

SIZE = 256
CENTRE = SIZE // 2
LOCUS_PX = MAIN_FILL * SIZE / 2


def halo(m=256):
    t = np.linspace(0.0, 2.0 * np.pi, m)
    return np.stack([2.0e5 * np.cos(t), 8.0e5 * np.sin(t), 3.0e5 * np.cos(t)], axis=1)


def frame(tethers, taut=None, orbit=None, parent=None, trail=None, size=SIZE):
    tethers = np.asarray(tethers, dtype=float).reshape(-1, 3)
    taut = np.ones(len(tethers), dtype=bool) if taut is None else np.asarray(taut)
    orbit = halo() if orbit is None else orbit
    parent = orbit[0] if parent is None else parent
    return render_frame(tethers, taut, orbit, parent, trail, size=size)


def pixels_of(img, colour, rows=slice(None), cols=slice(None)):
    """(row, col) of every pixel of exactly ``colour`` inside the window."""
    sub = img[rows, cols]
    r, c = np.nonzero((sub == np.asarray(colour, dtype=np.uint8)).all(axis=-1))
    return r + (rows.start or 0), c + (cols.start or 0)


def inset_window(size=SIZE):
    side = round(INSET_FRACTION * size)
    return slice(0, side + size // 32), slice(size - side - size // 32, size)


# --------------------------------------------------------------------------
# format and layout
# --------------------------------------------------------------------------


@pytest.mark.parametrize("size", [64, 255, 256, 300, 2048])
def test_shape_and_dtype(size):
    img = frame([[100.0, 0.0, 0.0]], size=size)
    assert img.shape == (size, size, 3)
    assert img.dtype == np.uint8
    assert img.flags.c_contiguous and img.flags.writeable


def test_background_colour():
    img = frame([[100.0, 0.0, 0.0]])
    assert tuple(img[SIZE - 1, 0]) == BACKGROUND
    assert tuple(img[SIZE - 10, SIZE - 10]) == BACKGROUND


def test_parent_at_centre():
    img = frame([[100.0, 30.0, 0.0], [-50.0, 80.0, 0.0]])
    assert tuple(img[CENTRE, CENTRE]) == PARENT_COLOUR
    # a filled disc, not a single pixel
    assert (img[CENTRE - 2 : CENTRE + 3, CENTRE - 2 : CENTRE + 3] == PARENT_COLOUR).all()


def test_plus_x_is_right_and_plus_y_is_up():
    img = frame([[100.0, 0.0, 0.0], [0.0, 100.0, 0.0]])
    r0, c0 = pixels_of(img, SUBSAT_PALETTE[0])
    r1, c1 = pixels_of(img, SUBSAT_PALETTE[1])
    assert r0.size and r1.size
    # +x: right of centre, on the centre row, at the locus radius
    assert c0.mean() == pytest.approx(CENTRE + LOCUS_PX, abs=1.0)
    assert r0.mean() == pytest.approx(CENTRE, abs=1.0)
    # +y: above centre (smaller row index), on the centre column
    assert r1.mean() == pytest.approx(CENTRE - LOCUS_PX, abs=1.0)
    assert c1.mean() == pytest.approx(CENTRE, abs=1.0)


def test_scale_follows_longest_projected_tether():
    img = frame([[0.0, -200.0, 0.0], [50.0, 0.0, 0.0]])
    r0, c0 = pixels_of(img, SUBSAT_PALETTE[0])
    r1, c1 = pixels_of(img, SUBSAT_PALETTE[1])
    assert r0.mean() == pytest.approx(CENTRE + LOCUS_PX, abs=1.0)  # -y: below
    assert c1.mean() == pytest.approx(CENTRE + LOCUS_PX / 4, abs=1.0)


def test_distinct_subsatellite_colours():
    angles = np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False)
    tethers = np.stack([np.cos(angles), np.sin(angles), np.zeros(8)], axis=1) * 100.0
    img = frame(tethers)
    assert len(set(SUBSAT_PALETTE)) == len(SUBSAT_PALETTE)
    for colour in SUBSAT_PALETTE:
        assert pixels_of(img, colour)[0].size > 0
        assert colour not in (PARENT_COLOUR, SLACK_COLOUR, TAUT_COLOUR, BACKGROUND)


# --------------------------------------------------------------------------
# tethers
# --------------------------------------------------------------------------


def test_slack_tether_is_red_at_its_midpoint():
    img = frame([[100.0, 0.0, 0.0], [0.0, 100.0, 0.0]], taut=[False, True])
    mid = CENTRE, round(CENTRE + LOCUS_PX / 2)
    window = img[mid[0] - 1 : mid[0] + 2, mid[1] - 1 : mid[1] + 2]
    assert (window == SLACK_COLOUR).all(axis=-1).any()
    # the taut one is in the taut colour, not red
    mid = round(CENTRE - LOCUS_PX / 2), CENTRE
    window = img[mid[0] - 1 : mid[0] + 2, mid[1] - 1 : mid[1] + 2]
    assert (window == TAUT_COLOUR).all(axis=-1).any()
    assert not (window == SLACK_COLOUR).all(axis=-1).any()


def test_all_taut_has_no_red():
    img = frame([[100.0, 20.0, 0.0], [-60.0, 70.0, 0.0]])
    assert pixels_of(img, SLACK_COLOUR)[0].size == 0


@pytest.mark.parametrize("angle_deg", [0.0, 17.0, 45.0, 63.0, 90.0, 200.0, 311.0])
def test_tether_line_is_continuous(angle_deg):
    a = np.radians(angle_deg)
    img = frame([[np.cos(a), np.sin(a), 0.0]], taut=[False])
    red = (img == SLACK_COLOUR).all(axis=-1)
    for t in np.linspace(0.2, 0.75, 60):
        r = round(CENTRE - t * LOCUS_PX * np.sin(a))
        c = round(CENTRE + t * LOCUS_PX * np.cos(a))
        assert red[r - 1 : r + 2, c - 1 : c + 2].any(), (t, r, c)
    # 2 px across the major axis: ~2 pixels per step along it, not 1 or 4
    steps = (LOCUS_PX - 6 - 4) * max(abs(np.cos(a)), abs(np.sin(a)))  # minus disc radii
    assert 1.8 * steps < red.sum() < 2.2 * steps + 8


def test_out_of_plane_shading():
    tethers = [[100.0, 0.0, 30.0], [0.0, 100.0, -30.0], [-100.0, 0.0, 0.0]]
    img = frame(tethers)
    above = img[CENTRE, round(CENTRE + LOCUS_PX * 100 / np.hypot(100, 0))].astype(int)
    below = img[round(CENTRE - LOCUS_PX), CENTRE].astype(int)
    level = img[CENTRE, round(CENTRE - LOCUS_PX)].astype(int)
    assert (above >= np.asarray(SUBSAT_PALETTE[0])).all()
    assert above.sum() > sum(SUBSAT_PALETTE[0])
    assert (below <= np.asarray(SUBSAT_PALETTE[1])).all()
    assert below.sum() < sum(SUBSAT_PALETTE[1])
    assert tuple(level) == SUBSAT_PALETTE[2]


def test_round_off_in_z_does_not_shade():
    img = frame([[100.0, 0.0, 1e-9]])
    assert pixels_of(img, SUBSAT_PALETTE[0])[0].size > 0


# --------------------------------------------------------------------------
# orbit inset
# --------------------------------------------------------------------------


def test_inset_is_drawn():
    img = frame([[100.0, 0.0, 0.0]], trail=halo()[:40])
    rows, cols = inset_window()
    inset = img[rows, cols]
    assert (inset != BACKGROUND).any(axis=-1).mean() > 0.5
    for colour in (INSET_BORDER, ORBIT_COLOUR, TRAIL_COLOUR, PARENT_COLOUR):
        assert pixels_of(img, colour, rows, cols)[0].size > 0, colour
    # the inset stays in its corner: the rest of the top band is background
    assert (img[: SIZE // 4, : SIZE // 2] == BACKGROUND).all()


def test_inset_orientation():
    """y-z view: +y to the right, +z up."""
    orbit = halo()
    rows, cols = inset_window()
    mid_r = (rows.start + rows.stop) / 2
    mid_c = (cols.start + cols.stop) / 2

    img = frame([[100.0, 0.0, 0.0]], orbit=orbit, parent=np.array([0.0, 8.0e5, 0.0]))
    r, c = pixels_of(img, PARENT_COLOUR, rows, cols)
    assert c.mean() > mid_c + 5
    img = frame([[100.0, 0.0, 0.0]], orbit=orbit, parent=np.array([0.0, 0.0, 3.0e5]))
    r, c = pixels_of(img, PARENT_COLOUR, rows, cols)
    assert r.mean() < mid_r - 5


def test_inset_scales_to_include_far_parent():
    orbit = halo()
    img = frame([[100.0, 0.0, 0.0]], orbit=orbit, parent=np.array([0.0, -5.0e6, 0.0]))
    rows, cols = inset_window()
    assert pixels_of(img, PARENT_COLOUR, rows, cols)[0].size > 0
    assert pixels_of(img, ORBIT_COLOUR, rows, cols)[0].size > 0


# --------------------------------------------------------------------------
# degenerate inputs
# --------------------------------------------------------------------------


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return fn(*args, **kwargs)


@pytest.mark.parametrize(
    "tethers, orbit, parent, trail",
    [
        (np.zeros((3, 3)), halo(), np.zeros(3), None),  # zero-length tethers
        (np.zeros((0, 3)), halo(), np.zeros(3), None),  # no tethers
        ([[0.0, 0.0, 100.0]], halo(), np.zeros(3), None),  # along z: no projection
        ([[100.0, 0.0, 0.0]], np.zeros((1, 3)), np.zeros(3), None),  # fixed point orbit
        ([[100.0, 0.0, 0.0]], np.ones((1, 3)), np.ones(3), np.ones((5, 3))),  # all coincide
        ([[100.0, 0.0, 0.0]], np.zeros((0, 3)), np.zeros(3), None),  # no orbit
        ([[100.0, 0.0, 0.0]], halo(), np.zeros(3), np.empty((0, 3))),  # empty trail
        ([[100.0, 0.0, 0.0]], halo(), np.zeros(3), np.empty(0)),  # empty, flat
        ([[1e300, -1e300, 1e300]], halo() * 1e300, np.full(3, -1.7e308), None),  # huge
        ([[1e-300, 5e-324, 0.0]], halo() * 1e-300, np.zeros(3), halo() * 1e-310),  # tiny
        (np.ones((11, 3)), halo(512), np.zeros(3), halo(64)),  # palette wraps
    ],
)
def test_degenerate_inputs(tethers, orbit, parent, trail):
    tethers = np.asarray(tethers, dtype=float)
    taut = np.arange(len(tethers)) % 2 == 0
    img = _quiet(render_frame, tethers, taut, orbit, parent, trail, ("text", "ignored"))
    assert img.shape == (SIZE, SIZE, 3) and img.dtype == np.uint8
    assert tuple(img[CENTRE, CENTRE]) == PARENT_COLOUR


def test_zero_tethers_hide_under_the_parent():
    """Zero-length tethers put the subsatellites at the centre, under the parent."""
    np.testing.assert_array_equal(frame(np.zeros((2, 3))), frame(np.zeros((0, 3))))


def test_single_point_orbit_at_inset_centre():
    img = frame([[100.0, 0.0, 0.0]], orbit=np.zeros((1, 3)), parent=np.zeros(3))
    rows, cols = inset_window()
    r, c = pixels_of(img, PARENT_COLOUR, rows, cols)
    side = round(INSET_FRACTION * SIZE)
    margin = SIZE // 64
    assert r.mean() == pytest.approx(margin + (side - 1) / 2, abs=1.0)
    assert c.mean() == pytest.approx(SIZE - margin - (side + 1) / 2, abs=1.0)


def test_numeric_tension_flags_and_lists():
    img = render_frame(
        [[100.0, 0.0, 0.0]], [0], halo().tolist(), [0.0, 0.0, 0.0], [[0.0, 0.0, 0.0]]
    )
    assert pixels_of(img, SLACK_COLOUR)[0].size > 0


def test_deterministic_and_inputs_untouched():
    tethers = np.array([[100.0, 20.0, 5.0], [-40.0, 60.0, -5.0]])
    orbit, trail = halo(), halo()[:30]
    copies = [a.copy() for a in (tethers, orbit, trail)]
    a = frame(tethers, orbit=orbit, trail=trail)
    b = frame(tethers, orbit=orbit, trail=trail)
    np.testing.assert_array_equal(a, b)
    a[:] = 0  # the returned frame is the caller's own
    np.testing.assert_array_equal(frame(tethers, orbit=orbit, trail=trail), b)
    for arr, orig in zip((tethers, orbit, trail), copies, strict=True):
        np.testing.assert_array_equal(arr, orig)


finite = st.floats(-1e12, 1e12, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(
    tethers=hnp.arrays(float, st.tuples(st.integers(0, 8), st.just(3)), elements=finite),
    orbit=hnp.arrays(float, st.tuples(st.integers(0, 20), st.just(3)), elements=finite),
    parent=hnp.arrays(float, (3,), elements=finite),
    trail=hnp.arrays(float, st.tuples(st.integers(0, 5), st.just(3)), elements=finite),
    size=st.integers(64, 200),
)
def test_never_raises_on_finite_inputs(tethers, orbit, parent, trail, size):
    taut = np.arange(len(tethers)) % 3 != 0
    img = _quiet(render_frame, tethers, taut, orbit, parent, trail, size=size)
    assert img.shape == (size, size, 3) and img.dtype == np.uint8


# --------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------


def _args():
    return dict(
        tether_vectors_m=np.array([[100.0, 0.0, 0.0], [0.0, 50.0, 0.0]]),
        tensions_positive=np.array([True, False]),
        orbit_track_km=halo(),
        parent_position_km=np.zeros(3),
        trail_km=halo()[:10],
    )


@pytest.mark.parametrize("size", [63, 2049, 0, -256, 256.0, True, "256", None])
def test_bad_size(size):
    with pytest.raises(ValueError, match=r"size.*\[64, 2048\]"):
        render_frame(**_args(), size=size)


def test_numpy_integer_size():
    assert render_frame(**_args(), size=np.int64(128)).shape == (128, 128, 3)


@pytest.mark.parametrize(
    "name", ["tether_vectors_m", "orbit_track_km", "parent_position_km", "trail_km"]
)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input(name, bad):
    args = _args()
    args[name] = args[name].copy()
    args[name].flat[1] = bad
    with pytest.raises(ValueError, match=name):
        render_frame(**args)


def test_non_finite_tension_flags():
    args = _args()
    args["tensions_positive"] = np.array([1.0, np.nan])
    with pytest.raises(ValueError, match="tensions_positive"):
        render_frame(**args)


@pytest.mark.parametrize(
    "name, value, expected",
    [
        ("tether_vectors_m", np.zeros(3), r"\(N, 3\)"),
        ("tether_vectors_m", np.zeros((2, 2)), r"\(N, 3\)"),
        ("tensions_positive", np.array([True]), r"\(N,\)"),
        ("tensions_positive", np.array([[True, False]]), r"\(N,\)"),
        ("tensions_positive", np.array(["a", "b"]), r"\(N,\)"),
        ("orbit_track_km", np.zeros((4, 2)), r"\(M, 3\)"),
        ("orbit_track_km", np.zeros(3), r"\(M, 3\)"),
        ("parent_position_km", np.zeros((1, 3)), r"\(3,\)"),
        ("parent_position_km", np.zeros(2), r"\(3,\)"),
        ("trail_km", np.zeros((4, 2)), r"\(K, 3\)"),
        ("tether_vectors_m", [["a", "b", "c"]], r"\(N, 3\)"),
        ("trail_km", [[0.0, 1.0, 2.0], [3.0]], r"\(K, 3\)"),  # ragged
    ],
)
def test_bad_shapes(name, value, expected):
    args = _args()
    args[name] = value
    with pytest.raises(ValueError, match=rf"{name}.*{expected}"):
        render_frame(**args)


# --------------------------------------------------------------------------
# scale bar and text (issue 13: a deployment visibly grows, and the day is shown)
# --------------------------------------------------------------------------


def _bar_columns(img):
    """Columns of the scale bar: the TEXT_COLOUR pixels of its 2 px row, bottom right."""
    from tether_gym.envs.render import TEXT_COLOUR

    rows, cols = pixels_of(img, TEXT_COLOUR, slice(SIZE // 2, SIZE), slice(SIZE // 2, SIZE))
    counts = np.bincount(rows)
    bar_row = int(np.argmax(counts))  # the bar is the longest run of one row
    return cols[rows == bar_row] + SIZE // 2


@pytest.mark.parametrize("length_m, bar_m", [(500.0, 200.0), (50.0, 20.0), (1200.0, 500.0),
                                             (40e3, 20e3)])
def test_scale_bar_has_a_round_length_in_the_panel_scale(length_m, bar_m):
    """The bar is the largest 1/2/5 x 10^k m within half the longest tether, drawn at the
    main panel's scale (the longest projected tether spans MAIN_FILL of the half-width)."""
    img = frame([[length_m, 0.0, 0.0], [-length_m / 2, 0.0, 0.0]])
    cols = _bar_columns(img)
    expected_px = bar_m * LOCUS_PX / length_m
    assert cols.max() - cols.min() == pytest.approx(expected_px, abs=1.5)


def test_scale_bar_label_tells_the_size():
    """A 100 m and a 400 m formation fill the same locus (the panel auto-scales); only the
    bar's label (50 m, 200 m) tells them apart, so a deployment visibly grows."""
    short = frame([[100.0, 0.0, 0.0]])
    long = frame([[400.0, 0.0, 0.0]])
    label = (slice(SIZE - SIZE // 16, SIZE), slice(SIZE // 2, SIZE))
    assert not np.array_equal(short[label], long[label])
    np.testing.assert_array_equal(short[: SIZE - SIZE // 8], long[: SIZE - SIZE // 8])


def test_text_lines_are_written_bottom_left():
    from tether_gym.envs.render import TEXT_COLOUR

    args = ([[100.0, 0.0, 0.0]], [True], halo(), np.zeros(3), None)
    blank = render_frame(*args)
    day = render_frame(*args, text_lines=("day 120",))
    other = render_frame(*args, text_lines=("day 121",))
    bottom_left = (slice(SIZE - SIZE // 8, SIZE), slice(0, SIZE // 2))
    assert pixels_of(blank, TEXT_COLOUR, *bottom_left)[0].size == 0
    assert pixels_of(day, TEXT_COLOUR, *bottom_left)[0].size > 40
    assert not np.array_equal(day, other)  # the digits differ
    np.testing.assert_array_equal(day[: SIZE // 2], blank[: SIZE // 2])  # nothing else moved


def test_env_frames_show_the_day():
    import gymnasium as gym

    env = gym.make("TetherGym/HaloDeployment-v1", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    env.step(np.zeros(5, dtype=np.float32))
    second = env.render()
    bottom_left = (slice(SIZE - SIZE // 8, SIZE), slice(0, SIZE // 3))
    assert not np.array_equal(first[bottom_left], second[bottom_left])  # day 0 -> day 1
