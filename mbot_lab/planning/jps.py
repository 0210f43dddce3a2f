"""Jump Point Search: the planner's fast path when there is no wall cost (report II.C.1).

Jump Point Search (Harabor & Grastien, AAAI 2011 / ICAPS 2014, with the no-corner-cutting rules)
is A* that expands only the cells where an optimal path may turn: from a cell it "jumps" straight
or diagonally until a cell with a forced neighbour (a side cell that only a path through this one
reaches optimally), the goal, or a wall. Its paths cost the same as the plain A*
(`mbot_lab.planning.astar.a_star`) with far fewer expansions.

A grid searched many times keeps `JumpTables`: for every cell and each of the 8 directions, where
its jump stops, computed once with numpy (`jump_table` and `diagonal_table`, proven equal to
`plain_jump_table`, a running minimum, and `plain_diagonal_table`, a walk), so that a jump is one
look-up. A grid searched once gets `JumpEvents`: where straight jumps stop, as bytes a jump scans
in C, a tenth of the tables' cost to build; its diagonal jumps walk cell by cell.

`CellSearch` is what one blocked grid keeps for `plan_cells`: its connected components (with no
corner cutting, 8-connected reachability is 4-connected reachability, ``scipy.ndimage.label``),
so that "no path" is answered at once, and the jumps. A search that is asked once
(``components=False, tables=False``) leaves the components out, an exhausted search answers
"no path" too, and scans instead of building tables.

Example:
    >>> import numpy as np
    >>> blocked = np.zeros((5, 5), bool); blocked[1:4, 2] = True
    >>> path = CellSearch(blocked).path((2, 0), (2, 4))
    >>> path[0], path[-1], len(path)
    ((2, 0), (2, 4), 7)
    >>> CellSearch(blocked, components=False, tables=False).path((2, 0), (2, 4)) == path
    True
"""

from __future__ import annotations

import heapq
import math
from itertools import repeat

import numpy as np
from scipy import ndimage

from mbot_lab.planning.grid_graph import MOVES, SQRT2, graph_path, grid_graph, octile_distance

__all__ = ["CellSearch", "JumpEvents", "JumpTables", "diagonal_table", "jump_point_search", "jump_table",
           "plain_diagonal_table", "plain_jump_table"]


class CellSearch:
    """The shortest cell paths of one blocked grid (pure distance cost, no corner cutting).

    Args:
        blocked: (rows, cols) bool, True where the robot cannot be.
        components: label the connected components first (None where not), so that a query
            between two components is answered without a search; worth it for many queries.
        tables: read the jumps from `JumpTables` (built once, one look-up per jump); without,
            from `JumpEvents`, a tenth of the cost to build and a scan per straight jump and per
            step of a diagonal one: what a query or two need. `prepare` builds the tables later.
    """

    def __init__(self, blocked: np.ndarray, components: bool = True, tables: bool = True):
        self.blocked = np.ascontiguousarray(blocked, dtype=bool)
        # connected components of the free cells
        self.labels = ndimage.label(~self.blocked)[0] if components else None
        self._jumps_kind = JumpTables if tables else JumpEvents
        self._tables: JumpTables | JumpEvents | None = None
        self._graph4 = None

    @property
    def tables(self) -> JumpTables | JumpEvents:
        """The jumps of the grid, built on the first search that needs them."""
        if self._tables is None:
            self._tables = self._jumps_kind(self.blocked)
        return self._tables

    def prepare(self) -> "CellSearch":
        """Build the `JumpTables` now (instead of scanning `JumpEvents`, if so made), for the many
        searches to come."""
        if self._jumps_kind is not JumpTables or self._tables is None:
            self._jumps_kind = JumpTables
            self._tables = JumpTables(self.blocked)
        return self

    def path(self, start, goal, diagonal: bool = True) -> list[tuple[int, int]] | None:
        """Shortest cell path from `start` to `goal` (row, col) inclusive, or None when either is
        outside the grid or blocked, or they are not connected; 4-connected when not `diagonal`."""
        rows, cols = self.blocked.shape
        for r, c in (start, goal):
            if not (0 <= r < rows and 0 <= c < cols) or self.blocked[r, c]:
                return None
        if self.labels is not None and self.labels[start[0], start[1]] != self.labels[goal[0], goal[1]]:
            return None
        start, goal = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
        if start == goal:
            return [start]
        if not diagonal:
            if self._graph4 is None:
                self._graph4 = grid_graph(~self.blocked, diagonal=False)
            return graph_path(self._graph4, cols, start, goal, unweighted=True)
        return jump_point_search(self.tables, start, goal)


def _padded(blocked: np.ndarray) -> np.ndarray:
    """(rows + 2, cols + 2) bool: `blocked` inside one ring of blocked cells, so that no step of a
    search needs a bounds check and every line of cells ends on a blocked cell."""
    rows, cols = blocked.shape
    padded = np.ones((rows + 2, cols + 2), dtype=bool)
    padded[1:-1, 1:-1] = blocked
    return padded


def _jump_points(flat: np.ndarray, free: np.ndarray, back: int, across: int) -> np.ndarray:
    """Flat bool: the cells of a padded grid (`flat` blocked, `free` its negation, C order, lines
    `across` cells apart) that are jump points of a straight move whose previous cell is at flat
    offset `back` (−1 for a move along +columns, +1 along −columns, ∓Wp along ±rows).

    A free cell c is one when a side cell s = c ± across is free and s + back is blocked. Only the
    cells inside the padding count: on the ring, c is blocked and so is never a jump point.
    """
    n = flat.size
    # open_behind[s]: s is free and the cell behind it is blocked
    open_behind = np.zeros(n, dtype=bool)
    lo, hi = max(0, -back), n - max(0, back)
    np.logical_and(free[lo:hi], flat[lo + back:hi + back], out=open_behind[lo:hi])
    forced = np.zeros(n, dtype=bool)
    np.logical_or(open_behind[:n - 2 * across], open_behind[2 * across:], out=forced[across:n - across])
    forced &= free
    return forced


class JumpTables:
    """The grid as Jump Point Search reads it, and the stop of a jump from every cell.

    The grid is padded with one ring of blocked cells so that no step needs a bounds check; cells
    are flat indices ``(row + 1) · Wp + (col + 1)`` into the padded grid. For each of the 8
    directions d, ``stop[d][c]`` is 2k + 1 when a jump from c along d stops on a jump point k
    steps away, and 2k when it dies there (the k-th cell is blocked, or the k-th diagonal step
    would cut a corner; the jump ends at k − 1): `jump_table` for the straight directions,
    `diagonal_table` for the diagonals.
    """

    def __init__(self, blocked: np.ndarray):
        padded = _padded(blocked)
        self.wp = padded.shape[1]
        # bytes index as fast as lists in the search loop and build in a memcpy.
        self.blocked_bytes = padded.tobytes()
        # the tables' own memory, indexed as Python ints (memoryview of format 'h' or 'i'): a
        # copy into lists or arrays would cost more than the few look-ups a search makes
        self.stop = {d: memoryview(table) for d, table in _stop_tables(padded).items()}

    def flat(self, cell) -> int:
        return (int(cell[0]) + 1) * self.wp + int(cell[1]) + 1

    def jumps(self, t: int):
        """(straight, diagonal) for a search to the flat cell t (see `_straight`, `_diagonal`)."""
        return _straight(self.stop, self.wp, t), _diagonal(self.stop, self.wp, t)


class JumpEvents:
    """The straight jumps of `JumpTables` without the tables: one query's worth.

    For each straight direction d, the lines of cells along d (the padded grid's rows for
    d = (0, ±1), its columns, the rows of the transposed grid, for d = (±1, 0)) laid end to end as
    bytes: 1 where a jump along d stops, a blocked cell or a jump point (`_jump_points`), else 0.
    From position i the stop is the first 1 after i along d, ``events.find(1, i + 1)`` (or
    ``events.rfind(1, 0, i)`` against the order of the bytes; memchr, in C), and

        stop[d][c] = 2k + (1 when the stop is free, a jump point),   k = |its position − i|,

    the value `JumpTables` looks up. Building these costs a few whole-grid boolean operations
    instead of the tables' integer ones; a search then pays a scan where it would look up.
    """

    def __init__(self, blocked: np.ndarray):
        padded = _padded(blocked)
        self.hp, self.wp = padded.shape
        self.blocked_bytes = padded.tobytes()
        # stop[d]: the stops along d, read as JumpTables.stop[d] is
        self.stop = {}
        for grid, forward, backward in ((padded, (0, 1), (0, -1)),
                                        (np.ascontiguousarray(padded.T), (1, 0), (-1, 0))):
            flat = grid.ravel()
            free = ~flat
            line = grid.shape[1]
            walls = grid.tobytes() if forward[0] else self.blocked_bytes
            for direction, back in ((forward, -1), (backward, 1)):
                stops = _jump_points(flat, free, back, line)
                stops |= flat
                self.stop[direction] = _Stops(stops.tobytes(), walls, self.wp, self.hp, direction)

    def flat(self, cell) -> int:
        return (int(cell[0]) + 1) * self.wp + int(cell[1]) + 1

    def jumps(self, t: int):
        """(straight, diagonal) for a search to the flat cell t (see `_straight`, `_diagonal`):
        the diagonal walk keeps the cell's positions in the bytes it scans as it goes."""
        blocked, stop, wp, hp = self.blocked_bytes, self.stop, self.wp, self.hp
        tr, tc = divmod(t, wp)

        def diagonal(node, dr, dc):
            step, side_r = dr * wp + dc, dr * wp
            down, across = stop[(dr, 0)], stop[(0, dc)]
            down_events, down_walls = down.events, down.walls
            across_events, across_walls = across.events, across.walls
            r, c = divmod(node, wp)
            to_row, to_col = (tr - r) * dr, (tc - c) * dc
            i, j = c * hp + r, node     # positions in the column bytes and in the row bytes
            i_step = dc * hp + dr
            n = 0
            cell = node
            while True:
                if blocked[cell + step] or blocked[cell + side_r] or blocked[cell + dc]:
                    return None
                cell += step
                i += i_step
                j += step
                n += 1
                if cell == t:
                    return cell, n
                if dr > 0:
                    e = down_events.find(1, i + 1)
                    k = e - i
                else:
                    e = down_events.rfind(1, 0, i)
                    k = i - e
                if not down_walls[e] or (n == to_col and 0 < to_row - n < k):
                    return cell, n
                if dc > 0:
                    e = across_events.find(1, j + 1)
                    k = e - j
                else:
                    e = across_events.rfind(1, 0, j)
                    k = j - e
                if not across_walls[e] or (n == to_row and 0 < to_col - n < k):
                    return cell, n

        return _straight(stop, wp, t), diagonal


class _Stops:
    """``stops[c]``: JumpTables.stop[d][c] of one direction d, by a scan of its event bytes.

    Args:
        events, walls: bytes of the lines along d (see `JumpEvents`): 1 where a jump stops, and
            1 where the cell is blocked.
        wp, hp: width and height of the padded grid.
        direction: d; for d = (±1, 0) the bytes are those of the transposed grid, where the flat
            cell r · wp + c sits at c · hp + r.
    """

    __slots__ = ("events", "walls", "wp", "hp", "direction")

    def __init__(self, events: bytes, walls: bytes, wp: int, hp: int, direction):
        self.events, self.walls = events, walls
        self.wp, self.hp, self.direction = wp, hp, direction

    def __getitem__(self, node: int) -> int:
        dr, dc = self.direction
        if dr:
            r, c = divmod(node, self.wp)
            node = c * self.hp + r
        if dr + dc > 0:
            e = self.events.find(1, node + 1)
        else:
            e = self.events.rfind(1, 0, node)
        return 2 * abs(e - node) + (not self.walls[e])


def _straight(stop: dict, wp: int, t: int):
    """``straight(node, dr, dc)`` of Jump Point Search towards the flat cell t on a padded grid
    `wp` wide, reading ``stop[d][node]`` (see `JumpTables`): the cell where a straight jump from
    node stops and its number of steps, or None when it dies on a wall first. The stop is the goal
    when that lies ahead before the jump ends, else the jump point where it ends."""
    tr, tc = divmod(t, wp)

    def straight(node, dr, dc):
        v = stop[(dr, dc)][node]
        k, jump = v >> 1, v & 1
        r, c = divmod(node, wp)
        if dr == 0:
            if r == tr:
                to_goal = (tc - c) * dc
                if 0 < to_goal and (to_goal <= k if jump else to_goal < k):
                    return t, to_goal
        elif c == tc:
            to_goal = (tr - r) * dr
            if 0 < to_goal and (to_goal <= k if jump else to_goal < k):
                return t, to_goal
        if jump:
            return node + k * (dr * wp + dc), k
        return None

    return straight


def _diagonal(stop: dict, wp: int, t: int):
    """``diagonal(node, dr, dc)`` of Jump Point Search towards the flat cell t, from the tables
    ``stop[d][node]`` of all 8 directions (`JumpTables`): the first cell along the diagonal that is
    the goal or from which a straight jump along (dr, 0) or (0, dc) reaches a jump point or the
    goal, and its number of steps; None when the diagonal dies (blocked, or a corner cut) first.

    ``stop[(dr, dc)][node]`` = 2m + kind gives the first cell m steps on where a straight jump
    meets a jump point (kind 1), or that the diagonal dies at step m (kind 0). Before it, only the
    steps to the goal's column and to its row can end the jump: there a straight jump along the
    column or the row may reach the goal, which the straight tables tell.
    """
    tr, tc = divmod(t, wp)

    def diagonal(node, dr, dc):
        v = stop[(dr, dc)][node]
        m, hit = v >> 1, v & 1
        last = m if hit else m - 1        # the farthest step the diagonal makes
        r, c = divmod(node, wp)
        to_row, to_col = (tr - r) * dr, (tc - c) * dc
        step = dr * wp + dc
        for n in sorted((to_row, to_col)):
            if 0 < n <= last:
                cell = node + n * step
                if cell == t:
                    return t, n
                if n == to_col and 0 < to_row - n < stop[(dr, 0)][cell] >> 1:
                    return cell, n        # the goal straight along the column
                if n == to_row and 0 < to_col - n < stop[(0, dc)][cell] >> 1:
                    return cell, n        # the goal straight along the row
        if hit:
            return node + m * step, m
        return None

    return diagonal


_TURNS = {(1, 0): 0, (0, -1): 1, (-1, 0): 2, (0, 1): 3}   # rotations that make d point along +rows


def plain_jump_table(padded: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """The JPS straight-jump table for direction (dr, dc) on a padded blocked grid (see JumpTables).

    A cell c is a jump point for a straight move along d when the move into c has a forced
    neighbour: a side cell s = c ± q (q ⟂ d) is free while the cell behind it, s − d, is blocked, so
    the diagonal that would have reached s without passing c is impossible.
    """
    # Rotate the grid so that d points along +rows: numpy scans axis 0 fastest.
    turns = _TURNS[(dr, dc)]
    g = np.ascontiguousarray(np.rot90(padded, turns))
    free = ~g
    forced = np.zeros_like(g)
    # side cells: the columns left and right; "behind": the previous row.
    forced[1:, 1:-1] = free[1:, 1:-1] & ((free[1:, :-2] & g[:-1, :-2]) | (free[1:, 2:] & g[:-1, 2:]))
    # Code each event cell as 2·row + (1 for a jump point, 0 for a blocked cell): the running
    # minimum from below then gives both the nearest event's row and its kind.
    big = np.int32(1 << 30)
    rows = np.arange(g.shape[0], dtype=np.int32)[:, None]
    codes = np.where(g, 2 * rows, np.where(forced, 2 * rows + 1, big)).astype(np.int32)
    after = np.minimum.accumulate(codes[::-1], axis=0)[::-1]
    nxt = np.full_like(after, big)
    nxt[:-1] = after[1:]          # the nearest event strictly after each row
    # 2k + kind of the nearest event k rows ahead (the padding row, never queried: 0)
    table = np.where(nxt < big, nxt - 2 * rows, 0).astype(np.int32)
    return np.rot90(table, -turns)


def jump_table(padded: np.ndarray, dr: int, dc: int, work: np.ndarray | None = None) -> np.ndarray:
    """`plain_jump_table` for the straight direction (dr, dc) (equal on every cell inside the
    padding), as a C-ordered int16 array (int32 on lines longer than 8190 cells), by `_stops`;
    `work`, a flat array of that size and type, is scratch space it may overwrite."""
    hp, wp = padded.shape
    flat = padded.ravel()
    forced = _jump_points(flat, ~flat, -(dr * wp + dc), 1 if dr else wp)
    events = forced | flat
    return _stops(events, forced, dr * wp + dc, wp if dr == 0 else hp, work).reshape(hp, wp)


def diagonal_table(padded: np.ndarray, dr: int, dc: int, down: np.ndarray | None = None,
                   across: np.ndarray | None = None, work: np.ndarray | None = None) -> np.ndarray:
    """`plain_diagonal_table` for the diagonal (dr, dc) (equal on every free cell inside the
    padding), as `jump_table` is, given (or computing) the straight tables `down` along (dr, 0) and
    `across` along (0, dc), by `_stops`."""
    hp, wp = padded.shape
    if down is None:
        down = jump_table(padded, dr, 0)
    if across is None:
        across = jump_table(padded, 0, dc)
    flat = padded.ravel()
    n = flat.size
    # enter[x]: the diagonal step into x is allowed: x free and the two cells beside the step,
    # x − dc and x − dr·Wp, free (no corner cut); every ring cell is blocked, so never entered
    enter = ~flat
    for back in (-dc, -dr * wp):
        lo, hi = max(0, -back), n - max(0, back)
        enter[lo:hi] &= ~flat[lo + back:hi + back]
    # hit[x]: a straight jump from x along (dr, 0) or (0, dc) meets a jump point (its code is odd)
    odd = np.bitwise_or(down.ravel(), across.ravel(), out=work)
    odd &= 1
    hit = odd.astype(bool)
    jump_points = enter & hit
    events = ~enter
    events |= hit
    return _stops(events, jump_points, dr * wp + dc, min(hp, wp), work).reshape(hp, wp)


def plain_diagonal_table(padded: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """The JPS diagonal-jump table for the diagonal (dr, dc) on a padded blocked grid, by walking.

    From a free cell inside the padding, step along (dr, dc) while the step is allowed (the cell
    stepped into and both cells beside the step free); the table holds 2m + 1 at the first step m
    whose cell sees a jump point straight along (dr, 0) or (0, dc) (`plain_jump_table` odd), else
    2m for the step m that is not allowed. Other cells hold 0.
    """
    down, across = plain_jump_table(padded, dr, 0), plain_jump_table(padded, 0, dc)
    rows, cols = padded.shape
    table = np.zeros((rows, cols), dtype=np.int32)
    for r in range(1, rows - 1):
        for c in range(1, cols - 1):
            if padded[r, c]:
                continue
            m, (y, x) = 0, (r, c)
            while True:
                m += 1
                if padded[y + dr, x + dc] or padded[y + dr, x] or padded[y, x + dc]:
                    table[r, c] = 2 * m
                    break
                y, x = y + dr, x + dc
                if down[y, x] & 1 or across[y, x] & 1:
                    table[r, c] = 2 * m + 1
                    break
    return table


def _stop_tables(padded: np.ndarray) -> dict:
    """{direction: its table (flat)} for the 4 straight directions (`jump_table`) and the
    4 diagonals (`diagonal_table`, which read the straight ones), sharing one scratch array."""
    work = _scratch(padded)
    out = {(dr, dc): jump_table(padded, dr, dc, work) for dr, dc in MOVES[:4]}
    for dr, dc in MOVES[4:]:
        out[(dr, dc)] = diagonal_table(padded, dr, dc, out[(dr, 0)], out[(0, dc)], work)
    return {d: table.ravel() for d, table in out.items()}


def _scratch(padded: np.ndarray) -> np.ndarray:
    """A flat integer array the size of `padded`, of the type its tables take (`_stops`)."""
    return np.empty(padded.size, dtype=np.int16 if max(padded.shape) <= 8190 else np.int32)


def _stops(events: np.ndarray, jump_points: np.ndarray, step: int, length: int,
           work: np.ndarray | None = None) -> np.ndarray:
    """Flat table of a padded grid: for each cell x, 2k + (1 if jump point) of the first event
    x + k·step, k ≥ 1, where `events` and `jump_points` are flat bool and every line along `step`
    meets an event within `length` steps (the padding ring is blocked, an event).

    By doubling: with c₀[x] = 0 for an event that is not a jump point, 1 for a jump point, NONE
    elsewhere, and c_{j+1}[x] = min(c_j[x], c_j[x + 2^j·step] + 2·2^j), c_j[x] is 2k + kind of the
    first event at x + k·step with 0 ≤ k < 2^j (NONE if none): ⌈log₂ length⌉ rounds of two
    whole-grid integer operations in place, where numpy's running minimum (``accumulate``) goes
    cell by cell at a fraction of their speed and has no form along the diagonals. Then
    table[x] = c[x + step] + 2.
    int16 holds 2k + 1 < NONE = 2^14 on lines of up to 8190 cells; longer lines take int32.
    `work` (as `_scratch`) is overwritten; every array is written in place, so that a build
    touches no more fresh memory than its tables (on a virtual machine, faulting in fresh pages
    costs as much as the arithmetic).
    """
    dtype, none = (np.int16, 1 << 14) if length <= 8190 else (np.int32, 1 << 30)
    n = events.size
    codes = np.empty(n, dtype=dtype)
    ahead = work if work is not None and work.dtype == dtype else np.empty(n, dtype=dtype)
    # c₀ = NONE off the events, else 1 for a jump point, 0 for a blocked cell
    np.copyto(codes, events)
    codes -= 1                     # −1 (all bits set) off the events, 0 on them
    codes &= none
    codes |= jump_points
    span = 1
    while span < length:
        shift = span * step
        twice = dtype(2 * span)
        # c[x] = min(c[x], c[x + shift] + 2·span): never more than NONE, so no overflow
        if shift > 0:
            np.add(codes[shift:], twice, out=ahead[:n - shift])
            np.minimum(codes[:n - shift], ahead[:n - shift], out=codes[:n - shift])
        else:
            np.add(codes[:n + shift], twice, out=ahead[-shift:])
            np.minimum(codes[-shift:], ahead[-shift:], out=codes[-shift:])
        span *= 2
    # table[x] = c[x + step] + 2, by way of `ahead`, into c's memory: c is done with
    table = codes
    if step > 0:
        np.add(codes[step:], dtype(2), out=ahead[:n - step])
        table[:n - step] = ahead[:n - step]
        table[n - step:] = 0
    else:
        np.add(codes[:n + step], dtype(2), out=ahead[-step:])
        table[-step:] = ahead[-step:]
        table[:-step] = 0
    return table


def jump_point_search(tables: JumpTables | JumpEvents, start, goal) -> list[tuple[int, int]] | None:
    """The cell path from `start` to `goal` (row, col), two connected free cells, by Jump Point
    Search with the no-corner-cutting rules; None when the search finds no path."""
    blocked = tables.blocked_bytes
    wp = tables.wp
    s = tables.flat(start)
    t = tables.flat(goal)
    tr, tc = divmod(t, wp)
    straight, diagonal_jump = tables.jumps(t)

    def h(node):
        return octile_distance(divmod(node, wp), (tr, tc))

    g_best = {s: 0.0}
    parent = {s: (-1, None)}
    closed = set()
    heap = [(h(s), 0.0, s, None)]
    while heap:
        _, g, node, direction = heapq.heappop(heap)
        if node == t:
            break
        if (node, direction) in closed or g > g_best[node] + 1e-9:
            continue
        closed.add((node, direction))
        if direction is None:
            successors = MOVES
        else:
            dr, dc = direction
            if dr and dc:
                successors = ((dr, dc), (dr, 0), (0, dc))
            else:
                successors = [direction]
                # forced neighbours: a free side cell whose cell behind is blocked.
                back = -(dr * wp + dc)
                for q in ((1, 0), (-1, 0)) if dr == 0 else ((0, 1), (0, -1)):
                    side = q[0] * wp + q[1]
                    if not blocked[node + side] and blocked[node + back + side]:
                        successors.append(q)
                        successors.append((dr + q[0], dc + q[1]))
        for dr, dc in successors:
            if dr and dc:
                found = diagonal_jump(node, dr, dc)
                cost = SQRT2
            else:
                found = straight(node, dr, dc)
                cost = 1.0
            if found is None:
                continue
            nxt, steps = found
            g2 = g + steps * cost
            if g2 < g_best.get(nxt, math.inf) - 1e-9:
                g_best[nxt] = g2
                parent[nxt] = (node, (dr, dc))
                heapq.heappush(heap, (g2 + h(nxt), g2, nxt, (dr, dc)))
            elif abs(g2 - g_best[nxt]) <= 1e-9 and (nxt, (dr, dc)) not in closed:
                # an equally short arrival from another direction has other successors: keep it.
                heapq.heappush(heap, (g2 + h(nxt), g2, nxt, (dr, dc)))
    else:
        return None
    if t not in parent:
        return None
    # Unfold the jump points into consecutive cells.
    jumps = [t]
    while parent[jumps[-1]][0] != -1:
        jumps.append(parent[jumps[-1]][0])
    jumps.reverse()
    cells = []
    for a, b in zip(jumps[:-1], jumps[1:]):
        ar, ac = divmod(a, wp)
        br, bc = divmod(b, wp)
        # a jump is straight or diagonal: each coordinate steps by −1, 0 or 1, the pairs made in C
        n = max(abs(br - ar), abs(bc - ac))
        cells.extend(zip(_steps(ar - 1, br - 1, n), _steps(ac - 1, bc - 1, n)))
    br, bc = divmod(t, wp)
    cells.append((br - 1, bc - 1))
    return cells


def _steps(a: int, b: int, n: int):
    """a, a ± 1, … : the n coordinates from a towards b (b excluded), a repeated when a = b."""
    if a == b:
        return repeat(a, n)
    return range(a, b, 1 if b > a else -1)

