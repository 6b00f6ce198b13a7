"""The ``city`` family: blocks of buildings on an irregular street grid, kiosks and
trees along the streets, a few streets closed.

Along each axis streets and blocks alternate from border to border, a street
along each border: every street's width is drawn from ``street_width`` ((3, 6)
m), every block row's and column's from ``block_size`` (default (8, 24) m, in
worlds under 72 m ``(size / 9, size / 3)``), and the blocks are then scaled
together so the lines fill the world (blocks of different sizes: a 20 m world
holds 2 x 2 blocks or so, a 200 m one about 10 x 10). A
fraction ``closed`` (0.1) of the street segments between two crossings inside
the city is closed by a building across it -- only where the street network
stays connected. A fraction ``split`` (0.5) of the blocks not beside a closed
street is cut into two or four buildings by alleys ``alley_width`` wide
(default 3 robot widths) running from street to street; the other blocks are
one building. Each open street segment gets on average ``kiosks`` (0.5)
cylinders (radius from ``kiosk_radius``, (0.3, 0.8) m) on one side, 0.1 m off
the building line, away from the alleys' mouths and from each other, leaving a lane of at
least ``2 (robot_radius + margin) + 0.1`` beside them (so the narrowest
street, ``street_width[0]``, must hold a kiosk and that lane). Its free C-space
is one component, every street and alley passable with ``margin`` to spare:
never redrawn.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

from apf_mujoco.bench.families.family import CANDIDATES, Common, Family, random_points
from apf_mujoco.bench.families.options import MAX_SIZE, number, pair
from apf_mujoco.bench.world_generation import GenerationError
from apf_mujoco.planning.scenario import MAX_OBSTACLES, Box, Cylinder, Obstacle

__all__ = ["FAMILY", "build"]

#: Kiosks stand this far off the building line (m).
KIOSK_GAP = 0.1
#: The smallest side of a building of a split block (m).
MIN_BUILDING = 2.0

Span = tuple[float, float]
#: A street segment between two crossings: ``("v", i, j)`` on the i-th street
#: across x, along block row j; ``("h", i, j)`` on the j-th street across y,
#: along block column i.
Segment = tuple[str, int, int]


def _lines(
    rng: np.random.Generator, size: float, blocks: Span, streets: Span
) -> tuple[list[Span], list[Span]]:
    """Streets and blocks along one axis, ``street, block, ..., block, street``,
    the blocks scaled together so the lines fill ``[0, size]``."""
    ws = [float(rng.uniform(*streets))]
    bs: list[float] = []
    while sum(ws) + sum(bs) <= size:
        bs.append(float(rng.uniform(*blocks)))
        ws.append(float(rng.uniform(*streets)))
    best = None
    for k in (len(bs) - 1, len(bs)):  # the last block and street dropped, or kept
        room = size - sum(ws[: k + 1])
        if k >= 1 and room > 0.0:
            f = room / sum(bs[:k])
            if best is None or abs(np.log(f)) < abs(np.log(best[1])):
                best = (k, f)
    if best is None:
        raise GenerationError(
            f"streets of {streets[0]:g}-{streets[1]:g} m leave no room for a block in the "
            f"{size:g} m world; use a narrower street_width or a larger size"
        )
    k, f = best
    street_spans, block_spans, x = [], [], 0.0
    for i in range(k):
        street_spans.append((x, x + ws[i]))
        x += ws[i]
        block_spans.append((x, x + bs[i] * f))
        x += bs[i] * f
    street_spans.append((x, size))
    return street_spans, block_spans


def _segments(kx: int, ky: int) -> list[Segment]:
    """Every street segment of ``kx`` x ``ky`` blocks, in a fixed order."""
    vertical = [("v", i, j) for i in range(kx + 1) for j in range(ky)]
    horizontal = [("h", i, j) for j in range(ky + 1) for i in range(kx)]
    return vertical + horizontal


def _ends(seg: Segment) -> tuple[tuple[int, int], tuple[int, int]]:
    """The two crossings a segment joins."""
    kind, i, j = seg
    return ((i, j), (i, j + 1)) if kind == "v" else ((i, j), (i + 1, j))


def _connected(kx: int, ky: int, open_segments: set[Segment]) -> bool:
    """Whether the open segments join every crossing."""
    links: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for seg in open_segments:
        a, b = _ends(seg)
        links.setdefault(a, []).append(b)
        links.setdefault(b, []).append(a)
    seen, todo = {(0, 0)}, deque([(0, 0)])
    while todo:
        for nxt in links.get(todo.popleft(), ()):
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return len(seen) == (kx + 1) * (ky + 1)


def _close(rng: np.random.Generator, kx: int, ky: int, closed: float) -> set[Segment]:
    """About ``closed`` of the inner segments, closed where the network stays connected."""
    every = _segments(kx, ky)
    inner = [s for s in every if (0 < s[1] < kx if s[0] == "v" else 0 < s[2] < ky)]
    want = round(closed * len(inner))
    shut: set[Segment] = set()
    still = set(every)
    for k in rng.permutation(len(inner)):
        if len(shut) == want:
            break
        seg = inner[int(k)]
        still.discard(seg)
        if _connected(kx, ky, still):
            shut.add(seg)
        else:
            still.add(seg)
    return shut


def _split(
    rng: np.random.Generator, xs: Span, ys: Span, alley: float
) -> tuple[list[Box], list[tuple[str, float]]]:
    """A block cut into two or four buildings by alleys (those that fit), and the
    alleys as ``("x", x)`` (an alley along y at x) or ``("y", y)``."""
    fits = [axis for axis, (a, b) in (("x", xs), ("y", ys)) if b - a >= 2.0 * MIN_BUILDING + alley]
    patterns = [[a] for a in fits] + ([fits] if len(fits) == 2 else [])
    if not patterns:
        return [_box(xs, ys)], []
    cuts = patterns[int(rng.integers(len(patterns)))]
    alleys = []
    parts = {"x": [xs], "y": [ys]}
    for axis in cuts:
        a, b = xs if axis == "x" else ys
        c = float(rng.uniform(a + MIN_BUILDING + alley / 2.0, b - MIN_BUILDING - alley / 2.0))
        alleys.append((axis, c))
        parts[axis] = [(a, c - alley / 2.0), (c + alley / 2.0, b)]
    return [_box(px, py) for px in parts["x"] for py in parts["y"]], alleys


def _box(xs: Span, ys: Span) -> Box:
    return Box(((xs[0] + xs[1]) / 2.0, (ys[0] + ys[1]) / 2.0), (xs[1] - xs[0], ys[1] - ys[0]))


def _sides(i: int, j: int) -> tuple[Segment, Segment, Segment, Segment]:
    """The segments round block (i, j): left, right, bottom, top."""
    return ("v", i, j), ("v", i + 1, j), ("h", i, j), ("h", i, j + 1)


def _buildings(
    rng: np.random.Generator,
    bx: list[Span],
    by: list[Span],
    shut: set[Segment],
    split: float,
    alley: float,
) -> tuple[list[Obstacle], dict[Segment, list[Span]]]:
    """Every block's buildings, and the alleys' mouths on each segment (along it)."""
    out: list[Obstacle] = []
    mouths: dict[Segment, list[Span]] = {}
    for i, xs in enumerate(bx):
        for j, ys in enumerate(by):
            left, right, bottom, top = _sides(i, j)
            if rng.random() >= split or shut.intersection((left, right, bottom, top)):
                out.append(_box(xs, ys))
                continue
            boxes, alleys = _split(rng, xs, ys, alley)
            out.extend(boxes)
            for axis, c in alleys:
                mouth = (c - alley / 2.0, c + alley / 2.0)
                for seg in (bottom, top) if axis == "x" else (left, right):
                    mouths.setdefault(seg, []).append(mouth)
    return out, mouths


def _kiosks(
    rng: np.random.Generator,
    strip: Span,
    along: Span,
    avoid: Sequence[Span],
    mean: float,
    radius: Span,
    keep: float,
) -> list[tuple[float, float, float]]:
    """Kiosks ``(across, along, radius)`` on one side of a street segment: ``strip``
    is the street across, ``along`` the segment; ``keep`` off the alleys' mouths and
    off each other."""
    side = int(rng.integers(2))
    out: list[tuple[float, float, float]] = []
    for _ in range(min(3, int(rng.poisson(mean)))):
        for _try in range(10):
            rk = float(rng.uniform(*radius))
            lo, hi = along[0] + rk + 0.5, along[1] - rk - 0.5
            if hi <= lo:
                continue
            c = float(rng.uniform(lo, hi))
            if any(c + rk > a - keep and c - rk < b + keep for a, b in avoid):
                continue
            if any(abs(c - q) < rk + rq + keep for _, q, rq in out):
                continue
            off = KIOSK_GAP + rk
            out.append((strip[0] + off if side == 0 else strip[1] - off, c, rk))
            break
    return out


def build(
    rng: np.random.Generator,
    common: Common,
    block_size: Sequence[float] | None = None,
    street_width: Sequence[float] = (3.0, 6.0),
    split: float = 0.5,
    alley_width: float | None = None,
    closed: float = 0.1,
    kiosks: float = 0.5,
    kiosk_radius: Sequence[float] = (0.3, 0.8),
) -> tuple[list[Obstacle], np.ndarray]:
    """The city's buildings, closed streets and kiosks, and uniform candidate points."""
    size, r, m = common.size, common.robot_radius, common.margin
    lane = 2.0 * (r + m) + 0.1  # left free beside a kiosk
    if block_size is None:  # small worlds hold a few blocks too
        block_size = (min(8.0, size / 9.0), min(24.0, size / 3.0))
    blocks = pair("block_size", block_size, 0.0, MAX_SIZE)
    streets = pair("street_width", street_width, 2.0 * (r + m), size / 2.0)
    split = number("split", split, 0.0, 1.0)
    alley = 6.0 * r if alley_width is None else alley_width
    alley = number("alley_width", alley, 2.0 * (r + m), size / 4.0, lo_open=True)
    closed = number("closed", closed, 0.0, 1.0)
    kiosks = number("kiosks", kiosks, 0.0, 3.0)
    radius = pair("kiosk_radius", kiosk_radius, 0.0, size / 8.0)
    if kiosks > 0.0 and streets[0] < KIOSK_GAP + 2.0 * radius[1] + lane:
        raise GenerationError(
            f"street_width {streets[0]:g} m is too narrow for kiosks of radius {radius[1]:g} m "
            f"and a lane of {lane:g} m beside them; use a wider street_width, a smaller "
            "kiosk_radius or kiosks=0"
        )
    sx, bx = _lines(rng, size, blocks, streets)
    sy, by = _lines(rng, size, blocks, streets)
    kx, ky = len(bx), len(by)
    shut = _close(rng, kx, ky, closed)
    out, mouths = _buildings(rng, bx, by, shut, split, alley)
    for kind, i, j in sorted(shut):
        out.append(_box(sx[i], by[j]) if kind == "v" else _box(bx[i], sy[j]))
    for seg in _segments(kx, ky):
        if seg in shut:
            continue
        kind, i, j = seg
        strip, along = (sx[i], by[j]) if kind == "v" else (sy[j], bx[i])
        for across, c, rk in _kiosks(rng, strip, along, mouths.get(seg, ()), kiosks, radius, lane):
            out.append(Cylinder((across, c) if kind == "v" else (c, across), rk))
    if len(out) > MAX_OBSTACLES:
        raise GenerationError(
            f"the {size:g} m city has {len(out)} obstacles, more than {MAX_OBSTACLES} (the most "
            "a scenario holds); use a larger block_size, fewer kiosks or a smaller size"
        )
    return out, random_points(rng, size, r, CANDIDATES)


#: Obstacles per 100 m^2 with the default options: measured 0.53-2.5 on seeds 0-4 at
#: 20, 50, 100 and 200 m (7-10, 23-35, 53-86, 227-277; denser in small worlds).
FAMILY = Family("city", build, connected=True, obstacle_range=(0.5, 2.6))
