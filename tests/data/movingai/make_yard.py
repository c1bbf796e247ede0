#!/usr/bin/env python3
"""Generates yard.map and yard.map.scen: an octile grid in the Moving AI
benchmark format and its start/goal pairs with optimal path costs.

The costs come from a plain Dijkstra written here, independent of the Rust
A* under test: 8-connected moves, straight 1, diagonal sqrt(2), a diagonal
allowed only when both cells it passes beside are passable (no corner
cutting). Deterministic: the same output on every run.

    python3 tests/data/movingai/make_yard.py          # rewrite both files
    python3 tests/data/movingai/make_yard.py --check  # exit 1 if they differ
"""

import heapq
import math
import os
import random
import sys

W = H = 49
HERE = os.path.dirname(os.path.abspath(__file__))
MAP_NAME = "yard.map"
CASES = 130
SEED = 2012


def build_grid():
    """A walled yard with pillars, bars, an L, a diagonal staircase (only
    passable where corner cutting is not needed) and narrow gates."""
    g = [["." for _ in range(W)] for _ in range(H)]

    def block(x0, y0, x1, y1, ch="T"):
        for y in range(y0, y1 + 1):
            for x in range(x0, x1 + 1):
                g[y][x] = ch

    # Outer wall, with ragged corners like a real arena's.
    block(0, 0, W - 1, 0)
    block(0, H - 1, W - 1, H - 1)
    block(0, 0, 0, H - 1)
    block(W - 1, 0, W - 1, H - 1)
    block(1, 1, 2, 2)
    block(W - 3, 1, W - 2, 1)
    block(1, H - 3, 1, H - 2)
    # Three rows of pillars (the benchmark arena's pattern, our layout).
    for y0 in (9, 21, 33):
        for x0 in (6, 18, 30, 42):
            if x0 + 3 < W - 1:
                block(x0, y0, min(x0 + 3, W - 2), y0 + 2)
    # A long bar with a one-cell gate.
    block(4, 15, 28, 15)
    g[15][16] = "."
    # An L-shaped wall on the right.
    block(36, 26, 45, 26)
    block(36, 26, 36, 31)
    # A diagonal staircase: cells touching only at corners, which a path
    # may not squeeze between.
    for i in range(8):
        g[38 + i][10 + i] = "@"
    # Water that blocks like any non-'.' cell, and some trees.
    block(24, 40, 27, 43, "W")
    for x, y in ((12, 4), (13, 5), (40, 6), (22, 28), (23, 29), (44, 44)):
        g[y][x] = "T"
    # A few 'G' cells: passable ground.
    for x, y in ((5, 5), (25, 25), (45, 40)):
        g[y][x] = "G"
    return g


def passable(g, x, y):
    return 0 <= x < W and 0 <= y < H and g[y][x] in ".G"


def dijkstra(g, start):
    """Optimal cost from start to every reachable cell."""
    dist = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        d, (x, y) = heapq.heappop(heap)
        if d > dist[(x, y)]:
            continue
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                if dx == 0 and dy == 0:
                    continue
                nx, ny = x + dx, y + dy
                if not passable(g, nx, ny):
                    continue
                if dx and dy:
                    if not (passable(g, x + dx, y) and passable(g, x, y + dy)):
                        continue
                    step = math.sqrt(2.0)
                else:
                    step = 1.0
                nd = d + step
                if nd < dist.get((nx, ny), math.inf):
                    dist[(nx, ny)] = nd
                    heapq.heappush(heap, (nd, (nx, ny)))
    return dist


def render():
    g = build_grid()
    map_text = "type octile\nheight %d\nwidth %d\nmap\n" % (H, W)
    map_text += "".join("".join(row) + "\n" for row in g)
    free = [(x, y) for y in range(H) for x in range(W) if passable(g, x, y)]
    rng = random.Random(SEED)
    lines = ["version 1"]
    # Spread over lengths like the benchmark's buckets (length // 4): a
    # quarter short, the rest anywhere.
    while len(lines) - 1 < CASES:
        s = free[rng.randrange(len(free))]
        dist = dijkstra(g, s)
        reachable = [c for c in dist if c != s]
        if not reachable:
            continue
        if len(lines) - 1 < CASES // 4:
            near = [c for c in reachable if dist[c] < 8]
            if not near:
                continue
            t = near[rng.randrange(len(near))]
        else:
            t = reachable[rng.randrange(len(reachable))]
        cost = dist[t]
        lines.append(
            "%d\t%s\t%d\t%d\t%d\t%d\t%d\t%d\t%.8f"
            % (int(cost // 4), MAP_NAME, W, H, s[0], s[1], t[0], t[1], cost)
        )
    return map_text, "\n".join(lines) + "\n"


def main():
    map_text, scen_text = render()
    files = {MAP_NAME: map_text, MAP_NAME + ".scen": scen_text}
    if "--check" in sys.argv[1:]:
        bad = []
        for name, text in files.items():
            with open(os.path.join(HERE, name), encoding="ascii") as f:
                if f.read() != text:
                    bad.append(name)
        if bad:
            print("make_yard.py: out of date: " + ", ".join(bad), file=sys.stderr)
            return 1
        print("make_yard.py: %s and its .scen match the generator" % MAP_NAME)
        return 0
    for name, text in files.items():
        with open(os.path.join(HERE, name), "w", encoding="ascii") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
