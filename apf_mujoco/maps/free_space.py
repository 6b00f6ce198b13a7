"""Where the robot fits on a grid, and which of those cells are connected (numba kernels).

A cell is valid when its centre keeps a clearance (in cells) from every
occupied cell, taken as a square, and from the map's border; valid cells next to
each other form 4-connected components. The random cases
(:mod:`apf_mujoco.maps.cases`) draw start and goal from one component.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _valid_cells(occupied: np.ndarray, reach: float) -> np.ndarray:
    """Free cells whose centre is at least ``reach`` cells from every occupied cell
    (as a square) and from the map's border (outside counts as occupied)."""
    rows, cols = occupied.shape
    k = int(reach + 0.5) + 1
    far = k + 1
    # vertical: cells to the nearest occupied cell in the same column (capped),
    # the border above row 0 and below the last row counting as occupied
    vert = np.empty((rows, cols), dtype=np.int32)
    for r in range(rows):
        for c in range(cols):
            if occupied[r, c]:
                vert[r, c] = 0
            else:
                vert[r, c] = min(far, r + 1 if r == 0 else vert[r - 1, c] + 1)
    below = np.empty(cols, dtype=np.int32)
    for r in range(rows - 1, -1, -1):
        for c in range(cols):
            if occupied[r, c]:
                below[c] = 0
            else:
                below[c] = min(far, 1 if r == rows - 1 else below[c] + 1)
                vert[r, c] = min(vert[r, c], below[c])
    reach2 = reach * reach
    valid = np.zeros((rows, cols), dtype=np.bool_)
    for r in range(rows):
        for c in range(cols):
            if occupied[r, c]:
                continue
            ok = True
            for dc in range(0, k + 1):
                dx = max(dc - 0.5, 0.0)
                if dx * dx >= reach2:
                    break
                for side in (-1, 1):
                    if dc == 0 and side == 1:
                        continue
                    cc = c + side * dc
                    v = 0 if cc < 0 or cc >= cols else vert[r, cc]
                    dy = max(v - 0.5, 0.0)
                    if dx * dx + dy * dy < reach2:
                        ok = False
                        break
                if not ok:
                    break
            valid[r, c] = ok
    return valid


@njit(cache=True)
def _components(valid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """4-connected components of ``valid``: ``(labels, members, first)``.

    ``labels`` is the flat grid of component labels (-1 outside ``valid``);
    ``members`` the flat indices of the valid cells grouped by label (in the
    order of a breadth-first search from the component's first cell in reading
    order), component ``k`` being ``members[first[k]:first[k + 1]]``.
    """
    rows, cols = valid.shape
    labels = np.full(rows * cols, -1, dtype=np.int32)
    members = np.empty(rows * cols, dtype=np.int32)  # the BFS queue, then the groups
    first = np.zeros(rows * cols + 1, dtype=np.int32)
    n = 0
    tail = 0
    for q0 in range(rows * cols):
        if not valid[q0 // cols, q0 % cols] or labels[q0] >= 0:
            continue
        first[n] = tail
        labels[q0] = n
        head = tail
        members[tail] = q0
        tail += 1
        while head < tail:
            q = members[head]
            head += 1
            r, c = q // cols, q % cols
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                rr, cc = r + dr, c + dc
                if 0 <= rr < rows and 0 <= cc < cols and valid[rr, cc]:
                    k = rr * cols + cc
                    if labels[k] < 0:
                        labels[k] = n
                        members[tail] = k
                        tail += 1
        n += 1
    first[n] = tail
    return labels, members[:tail].copy(), first[: n + 1].copy()
