"""8-connected grid Dijkstra in plain Python (heapq): the A* test oracle and benchmark reference.

Same model as ``crates/planners``: costmap ``[row, col]`` (row along +y), values 0..254 passable,
255 lethal; a move of length 1 or sqrt(2) cells into a cell of cost c costs
``length * (1 + 2.0 * c / 252)``; a diagonal needs both straight cells beside it passable.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import numpy.typing as npt

LETHAL = 255
_MOVES = [(dr, dc, math.hypot(dr, dc)) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0)]


def dijkstra_cost(
    costmap: npt.NDArray[np.uint8], start: tuple[int, int], goal: tuple[int, int], resolution: float = 0.1
) -> float | None:
    """Optimal cost in metres from cell ``start`` to cell ``goal`` ((row, col)), None if unreachable."""
    rows, cols = costmap.shape
    mult = 1.0 + 2.0 * costmap.astype(np.float64) / 252.0
    passable = costmap != LETHAL
    mult_l = mult.tolist()
    pass_l = passable.tolist()
    dist = {start: 0.0}
    heap = [(0.0, start)]
    done: set[tuple[int, int]] = set()
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) in done:
            continue
        if (r, c) == goal:
            return d * resolution
        done.add((r, c))
        for dr, dc, length in _MOVES:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols) or not pass_l[nr][nc]:
                continue
            if dr and dc and not (pass_l[nr][c] and pass_l[r][nc]):
                continue
            nd = d + length * mult_l[nr][nc]
            if nd < dist.get((nr, nc), math.inf):
                dist[(nr, nc)] = nd
                heapq.heappush(heap, (nd, (nr, nc)))
    return None


def cell_of(point: tuple[float, float], resolution: float = 0.1, origin: tuple[float, float] = (0.0, 0.0)) -> tuple[int, int]:
    """(row, col) of a point in metres."""
    return int((point[1] - origin[1]) // resolution), int((point[0] - origin[0]) // resolution)
