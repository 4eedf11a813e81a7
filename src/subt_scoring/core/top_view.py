"""The map on the survey seen from above, small enough to live in the results JSON: the
picture `subt_score report` draws (the paper's Fig. 6, top view) without the clouds.

A raster of square cells over the survey and the map (darpa x-y), one character a cell,
each row a string (rows[0] is the highest y; a row's first character is at `origin` x):
  ' '  no point
  '.'  surveyed points only: what the map missed
  'o'  map points, all within the tolerance of the survey
  'x'  a map point farther than the tolerance (deviation)
('x' over 'o' over '.', as `plots.plot_map` paints red over blue over grey.) The cell is
as small as MIN_CELL_M allows while the longer side stays within MAX_CELLS cells.
"""

import math

import numpy as np

MAX_CELLS = 240        # cells along the longer side: a phone-wide picture, ~50 kB at most
MIN_CELL_M = 0.25      # m: finer than this only draws the survey's point spacing
EMPTY, SURVEY, INLIER, OUTLIER = ' ', '.', 'o', 'x'


def _cell_size(span_m, max_cells=MAX_CELLS):
    """The smallest of 1, 2, 2.5, 5 x 10^k m at least MIN_CELL_M with span/cell <= max_cells."""
    need = max(MIN_CELL_M, float(span_m) / max_cells)
    k = math.floor(math.log10(need))
    for base in (1.0, 2.0, 2.5, 5.0, 10.0):
        cell = base * 10.0 ** k
        if cell >= need * (1 - 1e-12):
            return float('%.6g' % cell)
    return float('%.6g' % (10.0 ** (k + 1)))


def top_view(gt_points, map_points, map_distances, tolerance, max_cells=MAX_CELLS):
    """The results' `map.top_view`: {"cell_m", "origin" [x, y] of the lowest cell's
    corner (darpa, m), "rows"} of the prepared survey (N, 3), the map (M, 3, darpa) and
    each map point's distance to the survey (M,), at `tolerance` (m). None when both
    clouds are empty."""
    g = np.asarray(gt_points, dtype=float).reshape(-1, 3)[:, :2]
    m = np.asarray(map_points, dtype=float).reshape(-1, 3)[:, :2]
    d = np.asarray(map_distances, dtype=float).reshape(-1)
    both = np.vstack([g, m])
    if not len(both):
        return None
    lo, hi = both.min(axis=0), both.max(axis=0)
    cell = _cell_size(max(hi - lo), max_cells)
    lo = np.floor(lo / cell) * cell
    nx, ny = (np.floor((hi - lo) / cell).astype(int) + 1)
    grid = np.zeros((ny, nx), dtype=np.uint8)      # 0 empty, 1 survey, 2 inlier, 3 outlier
    for points, code in ((g, 1), (m[d <= tolerance], 2), (m[d > tolerance], 3)):
        if len(points):
            i = np.clip(((points[:, 0] - lo[0]) / cell).astype(int), 0, nx - 1)
            j = np.clip(((points[:, 1] - lo[1]) / cell).astype(int), 0, ny - 1)
            np.maximum.at(grid, (j, i), code)
    chars = np.array([EMPTY, SURVEY, INLIER, OUTLIER])
    rows = [''.join(chars[grid[j]]).rstrip() for j in range(ny - 1, -1, -1)]
    return {'cell_m': cell, 'origin': [round(float(lo[0]), 6), round(float(lo[1]), 6)],
            'rows': rows}


def runs(top):
    """The top view's painted cells as horizontal runs: [(char, x, y, width, height)] in
    darpa metres, (x, y) each run's lowest corner; one rectangle each in a drawing."""
    cell, (x0, y0), rows = top['cell_m'], top['origin'], top['rows']
    out = []
    for r, row in enumerate(rows):
        y = y0 + (len(rows) - 1 - r) * cell
        start = 0
        while start < len(row):
            c = row[start]
            end = start
            while end < len(row) and row[end] == c:
                end += 1
            if c != EMPTY:
                out.append((c, x0 + start * cell, y, (end - start) * cell, cell))
            start = end
    return out
