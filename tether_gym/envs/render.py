"""Dependency-free RGB rasteriser for ``render_mode="rgb_array"``.

:func:`render_frame` draws one frame of a tethered formation as a
``(size, size, 3)`` ``uint8`` array (numpy only: no matplotlib, PIL or pygame),
suitable for :class:`gymnasium.wrappers.RecordVideo`.

Layout
------
* **Main panel** (whole frame): the formation seen from ``+z``, i.e. projected
  on the rotating Hill frame's x-y plane (the nominal spin plane, tethers at
  ``phi = 90 deg``).  ``+x`` points right and ``+y`` up (image rows grow
  downwards).  The parent is a white disc at the centre; subsatellite ``i`` is
  a disc coloured ``SUBSAT_PALETTE[i % len(SUBSAT_PALETTE)]``, drawn lighter
  when it is above the plane (``z > 0``) and darker below it.  Tethers are
  2 px lines, ``TAUT_COLOUR`` when taut and ``SLACK_COLOUR`` (red) when slack.
  The longest projected tether spans ``MAIN_FILL`` of the half-width, and a
  thin grey circle marks its locus.
* **Orbit inset** (top-right, ``INSET_FRACTION`` of the size, 1 px border):
  the reference orbit projected on the y-z plane (as seen along the
  Sun-Earth line; ``+y`` right, ``+z`` up) in grey, the recent parent trail in
  a dim blue and the parent as a small bright disc.  The view is scaled to the
  bounding box of orbit, trail and parent with a margin.

* **Scale bar** (bottom right): a bar of a round length (1, 2 or 5 x 10^k m, at most half the
  longest projected tether) with its length written under it, so a deployment visibly grows.
* **Text** (bottom left): ``text_lines`` (the env writes the mission day), in a built-in 5 x 7
  pixel font with the digits, ``a d k m n y`` and ``. , : -`` (what the frames write; other
  characters are left blank).

Everything is vectorised: each primitive computes all of its sample pixels,
clips them to a box and assigns them by fancy indexing.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

__all__ = [
    "BACKGROUND",
    "INSET_BACKGROUND",
    "INSET_BORDER",
    "LOCUS_COLOUR",
    "ORBIT_COLOUR",
    "PARENT_COLOUR",
    "SLACK_COLOUR",
    "SUBSAT_PALETTE",
    "TAUT_COLOUR",
    "TEXT_COLOUR",
    "TRAIL_COLOUR",
    "nice_length",
    "render_frame",
]

#: Frame background.
BACKGROUND: tuple[int, int, int] = (12, 14, 24)
#: Parent satellite (main panel and inset).
PARENT_COLOUR: tuple[int, int, int] = (255, 255, 255)
#: Subsatellite ``i`` uses ``SUBSAT_PALETTE[i % 8]`` (no red, no white).
SUBSAT_PALETTE: tuple[tuple[int, int, int], ...] = (
    (0, 200, 255),  # cyan
    (255, 170, 0),  # orange
    (80, 220, 100),  # green
    (200, 90, 255),  # violet
    (240, 230, 60),  # yellow
    (70, 120, 255),  # blue
    (255, 120, 190),  # pink
    (0, 210, 170),  # teal
)
#: Taut tether.
TAUT_COLOUR: tuple[int, int, int] = (190, 195, 210)
#: Slack tether.
SLACK_COLOUR: tuple[int, int, int] = (235, 40, 40)
#: Locus circle of the longest projected tether.
LOCUS_COLOUR: tuple[int, int, int] = (70, 74, 92)
#: Inset background and its 1 px border.
INSET_BACKGROUND: tuple[int, int, int] = (22, 25, 40)
INSET_BORDER: tuple[int, int, int] = (110, 115, 135)
#: Reference orbit and parent trail in the inset.
ORBIT_COLOUR: tuple[int, int, int] = (130, 134, 150)
TRAIL_COLOUR: tuple[int, int, int] = (60, 120, 180)

#: Scale bar and text.
TEXT_COLOUR: tuple[int, int, int] = (225, 228, 238)

#: Longest projected tether as a fraction of the main panel's half-width.
MAIN_FILL: float = 0.4
#: Inset side as a fraction of the frame size.
INSET_FRACTION: float = 0.3

SIZE_MIN: int = 64
SIZE_MAX: int = 2048

# A subsatellite is shaded only if sin(out-of-plane angle) exceeds this, so
# round-off around z = 0 does not make the colour flicker.
_Z_DEADBAND = 1e-3
# Relative lengths at or below this count as zero (avoids blowing up noise).
_DEGENERATE = 1e-12

_Box = tuple[int, int, int, int]  # (row0, row1, col0, col1), half-open


# --------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------


def _as_points(name: str, value: object, shape: str, empty_ok: bool = False) -> np.ndarray:
    """``value`` as a finite float ``(rows, 3)`` array; ``empty_ok``: any empty -> ``(0, 3)``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array of shape {shape}") from exc
    if empty_ok and arr.size == 0:
        return np.empty((0, 3))
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must contain only finite values")
    return arr


def _validate(
    tether_vectors_m: object,
    tensions_positive: object,
    orbit_track_km: object,
    parent_position_km: object,
    trail_km: object,
    size: object,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise ValueError(f"size must be an int in [{SIZE_MIN}, {SIZE_MAX}], got {size!r}")
    if not SIZE_MIN <= size <= SIZE_MAX:
        raise ValueError(f"size must be an int in [{SIZE_MIN}, {SIZE_MAX}], got {size}")

    tethers = _as_points("tether_vectors_m", tether_vectors_m, "(N, 3)")
    n = tethers.shape[0]

    taut = np.asarray(tensions_positive)
    if taut.shape != (n,):
        raise ValueError(f"tensions_positive must have shape (N,) = ({n},), got {taut.shape}")
    if taut.dtype != np.bool_:
        try:
            numeric = taut.astype(np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError("tensions_positive must be a boolean array of shape (N,)") from exc
        if not np.isfinite(numeric).all():
            raise ValueError("tensions_positive must contain only finite values")
        taut = numeric != 0.0

    orbit = _as_points("orbit_track_km", orbit_track_km, "(M, 3)")

    try:
        parent = np.asarray(parent_position_km, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError("parent_position_km must be a numeric array of shape (3,)") from exc
    if parent.shape != (3,):
        raise ValueError(f"parent_position_km must have shape (3,), got {parent.shape}")
    if not np.isfinite(parent).all():
        raise ValueError("parent_position_km must contain only finite values")

    if trail_km is None:
        trail = np.empty((0, 3))
    else:
        trail = _as_points("trail_km", trail_km, "(K, 3)", empty_ok=True)

    return tethers, taut, orbit, parent, trail, int(size)


# --------------------------------------------------------------------------
# primitives (pixel coordinates are (row, col) floats; boxes are half-open)
# --------------------------------------------------------------------------


def _plot(
    canvas: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    colour: tuple[int, int, int],
    box: _Box,
) -> None:
    """Set integer pixels ``(rows, cols)`` inside ``box`` to ``colour``."""
    r0, r1, c0, c1 = box
    keep = (rows >= r0) & (rows < r1) & (cols >= c0) & (cols < c1)
    canvas[rows[keep], cols[keep]] = colour


@lru_cache(maxsize=32)
def _disc_offsets(radius: int) -> tuple[np.ndarray, np.ndarray]:
    r = np.arange(-radius, radius + 1)
    dr, dc = np.meshgrid(r, r, indexing="ij")
    inside = dr**2 + dc**2 <= radius * (radius + 1)  # rounder than r**2 for small r
    dr, dc = dr[inside], dc[inside]
    dr.flags.writeable = False
    dc.flags.writeable = False
    return dr, dc


def _draw_disc(
    canvas: np.ndarray,
    centre: np.ndarray,
    radius: int,
    colour: tuple[int, int, int],
    box: _Box,
) -> None:
    """Filled disc of integer ``radius`` around the pixel nearest ``centre``."""
    dr, dc = _disc_offsets(int(radius))
    r, c = np.rint(centre).astype(np.intp)
    _plot(canvas, r + dr, c + dc, colour, box)


def _segment_samples(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer pixels along segments ``p0[s] -> p1[s]`` (both ``(S, 2)``).

    Each segment gets one sample per pixel along its major axis (Chebyshev
    length + 1), so the rasterised line is 8-connected.  Also returns, per
    sample, whether its segment is steep (more rows than columns).
    """
    d = p1 - p0
    major = np.abs(d).max(axis=1)
    n = np.ceil(major).astype(np.intp) + 1
    seg = np.repeat(np.arange(len(n)), n)
    start = np.cumsum(n) - n
    t = (np.arange(seg.size) - start[seg]) / np.maximum(n - 1, 1)[seg]
    px = np.rint(p0[seg] + t[:, None] * d[seg]).astype(np.intp)
    steep = (np.abs(d[:, 0]) > np.abs(d[:, 1]))[seg]
    return px, steep


def _draw_segments(
    canvas: np.ndarray,
    p0: np.ndarray,
    p1: np.ndarray,
    colour: tuple[int, int, int],
    box: _Box,
    thickness: int = 1,
) -> None:
    """Lines ``p0[s] -> p1[s]``, ``thickness`` px across their major axis."""
    if len(p0) == 0:
        return
    px, steep = _segment_samples(p0, p1)
    off = np.arange(thickness) - thickness // 2  # e.g. (-1, 0) for 2 px
    rows = px[:, 0, None] + np.where(steep[:, None], 0, off[None, :])
    cols = px[:, 1, None] + np.where(steep[:, None], off[None, :], 0)
    _plot(canvas, rows.ravel(), cols.ravel(), colour, box)


def _draw_polyline(
    canvas: np.ndarray,
    points: np.ndarray,
    colour: tuple[int, int, int],
    box: _Box,
    thickness: int = 1,
) -> None:
    """Open polyline through ``points`` ``(K, 2)``; a single point is a dot."""
    if len(points) == 1:
        points = np.concatenate([points, points])
    _draw_segments(canvas, points[:-1], points[1:], colour, box, thickness)


@lru_cache(maxsize=32)
def _circle_offsets(radius: float) -> tuple[np.ndarray, np.ndarray]:
    angle = np.linspace(0.0, 2.0 * np.pi, int(np.ceil(4.0 * np.pi * radius)), endpoint=False)
    dr, dc = -radius * np.sin(angle), radius * np.cos(angle)
    dr.flags.writeable = False
    dc.flags.writeable = False
    return dr, dc


def _draw_circle(
    canvas: np.ndarray,
    centre: np.ndarray,
    radius: float,
    colour: tuple[int, int, int],
    box: _Box,
) -> None:
    """1 px circle outline (two samples per pixel of circumference)."""
    if radius < 1.0:
        return
    dr, dc = _circle_offsets(float(radius))
    rows = np.rint(centre[0] + dr).astype(np.intp)
    cols = np.rint(centre[1] + dc).astype(np.intp)
    _plot(canvas, rows, cols, colour, box)


def _fill_box(canvas: np.ndarray, box: _Box, colour: tuple[int, int, int]) -> None:
    r0, r1, c0, c1 = box
    # A whole (width, 3) row per assignment: broadcasting a bare (3,) colour
    # runs numpy's inner loop 3 elements at a time, ~50x slower.
    canvas[r0:r1, c0:c1] = np.tile(np.asarray(colour, dtype=np.uint8), (c1 - c0, 1))


@lru_cache(maxsize=8)
def _blank(size: int) -> np.ndarray:
    """Read-only background with the empty inset frame, copied for each frame."""
    canvas = np.empty((size, size, 3), dtype=np.uint8)
    _fill_box(canvas, (0, size, 0, size), BACKGROUND)
    r0, r1, c0, c1 = _inset_box(size)
    _fill_box(canvas, (r0, r1, c0, c1), INSET_BORDER)
    _fill_box(canvas, (r0 + 1, r1 - 1, c0 + 1, c1 - 1), INSET_BACKGROUND)
    canvas.flags.writeable = False
    return canvas


def _shade(colour: tuple[int, int, int], sine_out_of_plane: float) -> tuple[int, int, int]:
    """Lighter above the spin plane, darker below, unchanged within the dead band."""
    c = np.asarray(colour, dtype=np.float64)
    if sine_out_of_plane > _Z_DEADBAND:
        c = c + 0.5 * (255.0 - c)
    elif sine_out_of_plane < -_Z_DEADBAND:
        c = 0.5 * c
    r, g, b = (int(v) for v in np.rint(c))
    return r, g, b


def _normalise(points: np.ndarray) -> np.ndarray:
    """Divide by the largest magnitude so later arithmetic cannot overflow."""
    scale = np.abs(points).max() if points.size else 0.0
    return points / scale if scale > 0.0 else np.zeros_like(points)


# --------------------------------------------------------------------------
# panels
# --------------------------------------------------------------------------


def _draw_main(canvas: np.ndarray, tethers: np.ndarray, taut: np.ndarray, size: int) -> None:
    box: _Box = (0, size, 0, size)
    centre = np.array([size // 2, size // 2], dtype=np.float64)
    locus_px = MAIN_FILL * size / 2.0

    v = _normalise(tethers)  # (N, 3), |components| <= 1
    length_xy = np.hypot(v[:, 0], v[:, 1])
    longest = length_xy.max() if len(v) else 0.0
    if longest > _DEGENERATE:
        scale = locus_px / longest
        _draw_circle(canvas, centre, locus_px, LOCUS_COLOUR, box)
    else:
        scale = 0.0
    ends = centre + scale * np.stack([-v[:, 1], v[:, 0]], axis=1)  # (row, col)

    starts = np.broadcast_to(centre, ends.shape)  # slack drawn over taut where they cross
    _draw_segments(canvas, starts[taut], ends[taut], TAUT_COLOUR, box, thickness=2)
    _draw_segments(canvas, starts[~taut], ends[~taut], SLACK_COLOUR, box, thickness=2)

    norm = np.sqrt((v**2).sum(axis=1))
    sub_radius = max(2, size // 64)
    for i in range(len(v)):  # in index order, so overlaps resolve deterministically
        sine = v[i, 2] / norm[i] if norm[i] > 0.0 else 0.0
        colour = _shade(SUBSAT_PALETTE[i % len(SUBSAT_PALETTE)], sine)
        _draw_disc(canvas, ends[i], sub_radius, colour, box)
    # the parent last: it stays visible when tethers have (nearly) zero length
    _draw_disc(canvas, centre, max(3, size // 40), PARENT_COLOUR, box)


def _inset_box(size: int) -> _Box:
    """Outer box of the orbit inset, border included."""
    side = max(16, round(INSET_FRACTION * size))
    margin = max(2, size // 64)
    return (margin, margin + side, size - margin - side, size - margin)


def _draw_inset(
    canvas: np.ndarray, orbit: np.ndarray, parent: np.ndarray, trail: np.ndarray, size: int
) -> None:
    outer = _inset_box(size)
    r0, r1, c0, c1 = outer
    inner: _Box = (r0 + 1, r1 - 1, c0 + 1, c1 - 1)  # frame and fill come from _blank

    side = r1 - r0
    pad = max(3, side // 10)
    half_px = (side - 1) / 2.0 - 1.0 - pad
    centre = np.array([(r0 + r1 - 1) / 2.0, (c0 + c1 - 1) / 2.0])

    yz = _normalise(np.concatenate([orbit, trail, parent[None, :]])[:, 1:])
    lo, hi = yz.min(axis=0), yz.max(axis=0)
    half_span = 0.5 * (hi - lo).max()
    scale = half_px / half_span if half_span > _DEGENERATE else 0.0
    uv = (yz - 0.5 * (lo + hi)) * scale
    px = centre + np.stack([-uv[:, 1], uv[:, 0]], axis=1)  # +y right, +z up

    m, k = len(orbit), len(trail)
    if m:
        _draw_polyline(canvas, px[:m], ORBIT_COLOUR, inner)
    if k:
        _draw_polyline(canvas, px[m : m + k], TRAIL_COLOUR, inner)
    _draw_disc(canvas, px[-1], max(1, size // 128), PARENT_COLOUR, inner)



# --------------------------------------------------------------------------
# text and scale bar
# --------------------------------------------------------------------------

# 5 x 7 glyphs, 7 rows of 5 pixels each ('#' = ink): what the frames write (the day, lengths)
_GLYPHS: dict[str, tuple[str, ...]] = {
    '0': ('.###.', '#...#', '#..##', '#.#.#', '##..#', '#...#', '.###.'),
    '1': ('..#..', '.##..', '..#..', '..#..', '..#..', '..#..', '.###.'),
    '2': ('.###.', '#...#', '....#', '...#.', '..#..', '.#...', '#####'),
    '3': ('####.', '....#', '....#', '.###.', '....#', '....#', '####.'),
    '4': ('...#.', '..##.', '.#.#.', '#..#.', '#####', '...#.', '...#.'),
    '5': ('#####', '#....', '####.', '....#', '....#', '#...#', '.###.'),
    '6': ('..##.', '.#...', '#....', '####.', '#...#', '#...#', '.###.'),
    '7': ('#####', '....#', '...#.', '..#..', '.#...', '.#...', '.#...'),
    '8': ('.###.', '#...#', '#...#', '.###.', '#...#', '#...#', '.###.'),
    '9': ('.###.', '#...#', '#...#', '.####', '....#', '...#.', '.##..'),
    'a': ('.....', '.....', '.###.', '....#', '.####', '#...#', '.####'),
    'd': ('....#', '....#', '.####', '#...#', '#...#', '#...#', '.####'),
    'y': ('.....', '.....', '#...#', '#...#', '.####', '....#', '.###.'),
    'k': ('#....', '#....', '#..#.', '#.#..', '##...', '#.#..', '#..#.'),
    'm': ('.....', '.....', '##.#.', '#.#.#', '#.#.#', '#.#.#', '#.#.#'),
    'n': ('.....', '.....', '#.##.', '##..#', '#...#', '#...#', '#...#'),
    '.': ('.....', '.....', '.....', '.....', '.....', '.##..', '.##..'),
    ',': ('.....', '.....', '.....', '.....', '.##..', '..#..', '.#...'),
    ':': ('.....', '.##..', '.##..', '.....', '.##..', '.##..', '.....'),
    '-': ('.....', '.....', '.....', '#####', '.....', '.....', '.....'),
    ' ': ('.....', '.....', '.....', '.....', '.....', '.....', '.....'),
}


@lru_cache(maxsize=256)
def _glyph(ch: str) -> np.ndarray:
    """The 7 x 5 ink mask of ``ch`` (blank for a character the font lacks)."""
    rows = _GLYPHS.get(ch, _GLYPHS.get(ch.lower(), _GLYPHS[" "]))
    return np.array([[c == "#" for c in row] for row in rows], dtype=bool)


def _draw_text(canvas: np.ndarray, text: str, row: int, col: int, scale: int,
               colour: tuple[int, int, int]) -> None:
    """``text`` with its top-left corner at (row, col), each font pixel ``scale`` px wide;
    clipped to the canvas."""
    h, w = canvas.shape[:2]
    for k, ch in enumerate(text):
        ink = np.kron(_glyph(ch), np.ones((scale, scale), dtype=bool))
        r, c = np.nonzero(ink)
        r = r + row
        c = c + col + k * 6 * scale
        keep = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        canvas[r[keep], c[keep]] = colour


def nice_length(x: float) -> float:
    """The largest 1, 2 or 5 x 10^k not above x (0 for x <= 0 or not finite): a scale bar's
    length (also the replay's)."""
    if not np.isfinite(x) or x <= 0.0:
        return 0.0
    k = np.floor(np.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**k <= x:
            return float(m * 10.0**k)
    return float(10.0**k)


def _length_label(metres: float) -> str:
    if metres >= 1000.0:
        return f"{metres / 1000.0:g} km"
    return f"{metres:g} m"


def _draw_scale_bar(canvas: np.ndarray, tethers: np.ndarray, size: int) -> None:
    """A bar of a round length in the main panel's scale, with its length under it."""
    length_xy = np.hypot(tethers[:, 0], tethers[:, 1]) if len(tethers) else np.zeros(0)
    longest = float(length_xy.max()) if length_xy.size else 0.0
    if not (np.isfinite(longest) and longest > 0.0):
        return
    px_per_m = MAIN_FILL * size / 2.0 / longest
    bar_m = nice_length(0.5 * longest)
    bar_px = bar_m * px_per_m
    if not (np.isfinite(bar_px) and bar_px >= 2.0):
        return
    scale = max(1, size // 256)
    margin = max(2, size // 32)
    row = size - margin - 9 * scale - 6
    c1 = size - margin
    c0 = int(round(c1 - bar_px))
    box: _Box = (0, size, 0, size)
    _draw_segments(canvas, np.array([[row, c0]], float), np.array([[row, c1]], float),
                   TEXT_COLOUR, box, thickness=2)
    for c in (c0, c1):
        _draw_segments(canvas, np.array([[row - 3, c]], float), np.array([[row + 3, c]], float),
                       TEXT_COLOUR, box, thickness=1)
    label = _length_label(bar_m)
    width = len(label) * 6 * scale
    _draw_text(canvas, label, row + 5, max(0, c1 - width), scale, TEXT_COLOUR)


def _draw_lines(canvas: np.ndarray, lines: Sequence[str], size: int) -> None:
    scale = max(1, size // 256)
    margin = max(2, size // 32)
    for k, line in enumerate(reversed(list(lines))):
        row = size - margin - 7 * scale - k * 9 * scale
        _draw_text(canvas, str(line), row, margin, scale, TEXT_COLOUR)


# --------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------


def render_frame(
    tether_vectors_m: np.ndarray,
    tensions_positive: np.ndarray,
    orbit_track_km: np.ndarray,
    parent_position_km: np.ndarray,
    trail_km: np.ndarray | None = None,
    text_lines: Sequence[str] = (),
    size: int = 256,
) -> np.ndarray:
    """Draw one RGB frame of the formation.

    Parameters
    ----------
    tether_vectors_m
        ``(N, 3)`` vectors parent -> subsatellite ``i`` [m], rotating Hill
        frame axes x, y, z (``N = 0`` draws the parent only).
    tensions_positive
        ``(N,)`` bool, True where tether ``i`` is taut (slack ones are red).
        Numeric arrays are accepted and read as ``value != 0``.
    orbit_track_km
        ``(M, 3)`` reference orbit positions relative to L2 [km]; ``M = 1``
        (a fixed point) is fine.
    parent_position_km
        ``(3,)`` parent position relative to L2 [km].
    trail_km
        ``(K, 3)`` recent parent positions [km], or None / empty.
    text_lines
        Short lines written at the bottom left in the built-in 5 x 7 font (the env
        passes the mission day).
    size
        Side of the square frame in pixels, an int in ``[64, 2048]``.

    Returns
    -------
    numpy.ndarray
        ``(size, size, 3)`` ``uint8`` RGB image.

    Raises
    ------
    ValueError
        On a bad shape, a non-finite value or a bad ``size``; the message names
        the offending argument.
    """
    tethers, taut, orbit, parent, trail, size = _validate(
        tether_vectors_m, tensions_positive, orbit_track_km, parent_position_km, trail_km, size
    )
    canvas = _blank(size).copy()
    _draw_main(canvas, tethers, taut, size)
    _draw_inset(canvas, orbit, parent, trail, size)
    _draw_scale_bar(canvas, tethers, size)
    _draw_lines(canvas, [str(t)[:40] for t in text_lines], size)
    return canvas
