"""Objects segmented from depth and colour only (§4.2.4.1): what a real camera gives.

Input is a top-view map of the workcell (:class:`TopView`): for every square cell of the
robot frame's x–y grid the highest point any view saw there and that point's colour,
built from the back-projected depth images. Nothing here knows the simulator: no
segmentation mask, no body ids, no object poses or labels.

Steps (:func:`segment`), on a map whose one-cell gaps :func:`fill_gaps` closed:

1. The platform ("table") is the largest horizontal plane above the robot's own table:
   the most common height, refined by a least-squares plane fit on the cells near it
   (:func:`fit_platform`). Its colour is the median colour of those cells.
2. Object cells are those standing above the plane by more than ``rise``, or lying on it
   (a placemat is 4 mm thick) with a colour clearly unlike the platform's.
3. Upward faces — object cells with no neighbour more than ``depth_edge`` higher — are
   split into regions of cells at most two cells apart whose heights differ by less than
   ``surface_step``. A cell at the foot of something much higher (a side wall seen
   obliquely) is left out for now: such cells would bridge the depth edge between two
   touching objects of different heights (a cup against a block, a block on a placemat).
4. Regions are tidied (:func:`_tidy`): pieces of one rim (about as high, overlapping
   outlines, nearly meeting, or arcs of one circle) join; a region lower than a container
   and inside its outline or its rim's circle (the cup's floor, the beads in the bottle, the
   far inside wall) joins it; a fragment joins the higher region it touches (a strip of
   wall) or the surface it continues, else goes; a region whose convex outline has no
   interior is an edge, not an object.
5. A raised support is the platform's material standing above it: a region whose rim is
   table-coloured and raised is a support; its cells up to its top level (and its side
   walls) become a surface, and what stands on it is segmented again.
6. The left-out wall cells join a neighbouring region (:func:`_grow`), and a region that is
   two solid objects as high as each other meeting at a narrow neck is split
   (:func:`_split_touching`).

Two blocks lying side by side along their whole length, as high as each other and of one
colour, stay one region: nothing in depth or colour separates them.

Arrays: ``height`` (ny, nx) m, −inf where nothing was seen; ``colour`` (ny, nx, 3) in
0..1; ``labels`` (ny, nx) int, 0 for no object and 1..n for the regions; rows are y,
columns x.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


@dataclass(frozen=True)
class SegmentationConfig:
    rise: float = 0.006  # m above the platform plane: standing on it
    flat_colour: float = 0.25  # L1 RGB distance from the platform's colour of a flat object lying on it
    table_colour: float = 0.15  # L1 RGB distance within which a surface is the platform's material
    plane_band: float = 0.003  # m either side of the plane that still is the plane
    depth_edge: float = 0.012  # m: a larger height step between neighbour cells separates two surfaces
    surface_step: float = 0.005  # m: neighbour cells nearer in height than this lie on one surface
    rim_gap: float = 3.5  # cells: pieces of one rim this close, about as high, are one
    split_solidity: float = 0.8  # a region filling less of its convex outline may be two objects
    split_depth: float = 5.0  # cells: only regions this deep inside (10 mm from any edge) are split
    max_rim_radius: float = 40.0  # cells: arcs of a larger circle are not one container's rim
    support_top: float = 0.008  # m: a support's cells reach this far above its measured top level
    min_cells: int = 60  # smaller regions are fragments, not objects
    support_rim: float = 0.5  # share of a region's rim that is raised table material: a support
    robot_table_clearance: float = 0.02  # m: the platform stands at least this far above the robot's table


@dataclass(frozen=True)
class TopView:
    """The highest point seen per cell of the robot frame's x–y grid, and its colour."""

    height: np.ndarray  # (ny, nx) m, -inf unobserved
    colour: np.ndarray  # (ny, nx, 3) 0..1
    x0: float
    y0: float
    cell: float

    @property
    def observed(self) -> np.ndarray:
        return np.isfinite(self.height)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x (nx,) and y (ny,) of the cell centres."""
        ny, nx = self.height.shape
        return self.x0 + (np.arange(nx) + 0.5) * self.cell, self.y0 + (np.arange(ny) + 0.5) * self.cell


def rasterise(points: np.ndarray, colours: np.ndarray, bounds: tuple[float, float, float, float],
              cell: float) -> TopView:
    """Top-view map of ``points`` (N, 3) with ``colours`` (N, 3): the highest point per cell wins."""
    x0, x1, y0, y1 = bounds
    nx, ny = int(round((x1 - x0) / cell)), int(round((y1 - y0) / cell))
    height = np.full((ny, nx), -np.inf)
    colour = np.zeros((ny, nx, 3))
    col = np.floor((points[:, 0] - x0) / cell).astype(int)
    row = np.floor((points[:, 1] - y0) / cell).astype(int)
    inside = (col >= 0) & (col < nx) & (row >= 0) & (row < ny)
    col, row, z, rgb = col[inside], row[inside], points[inside, 2], colours[inside]
    order = np.argsort(z, kind="stable")  # later writes win: the highest point per cell remains
    height[row[order], col[order]] = z[order]
    colour[row[order], col[order]] = rgb[order]
    return TopView(height, colour, x0, y0, cell)


def fill_gaps(view: TopView) -> TopView:
    """Close the one-cell gaps the fused views leave (cells no point fell into, where the
    pixels were sparser than the cells): such a cell takes the grey closing of its 3×3
    neighbourhood (the lowest of the neighbourhood's highest points), so holes inside a
    surface fill while an object's outline does not grow; its colour is that of the
    neighbour nearest in height. Seen cells keep their values."""
    h = view.height
    closed = ndimage.grey_closing(h, size=(3, 3), mode="nearest")
    gap = ~np.isfinite(h) & np.isfinite(closed)
    if not gap.any():
        return view
    height = h.copy()
    height[gap] = closed[gap]
    colour = view.colour.copy()
    rows, cols = np.nonzero(gap)
    target = closed[gap]
    best = np.full(len(rows), np.inf)
    chosen = np.zeros((len(rows), 3))
    ny, nx = h.shape
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            r, c = np.clip(rows + dr, 0, ny - 1), np.clip(cols + dc, 0, nx - 1)
            nb = h[r, c]
            miss = np.where(np.isfinite(nb), np.abs(np.where(np.isfinite(nb), nb, 0.0) - target), np.inf)
            better = miss < best
            best[better] = miss[better]
            chosen[better] = view.colour[r[better], c[better]]
    colour[rows, cols] = chosen
    return TopView(height, colour, view.x0, view.y0, view.cell)


@dataclass(frozen=True)
class Plane:
    """z = a·x + b·y + c in the robot frame."""

    a: float
    b: float
    c: float

    def at(self, x, y):
        return self.a * x + self.b * y + self.c


def fit_platform(view: TopView, config: SegmentationConfig | None = None) -> Plane | None:
    """The platform's top plane: the most common height above the robot's own table (1 mm
    bins), then a least-squares plane through the cells near it, twice."""
    cfg = config or SegmentationConfig()
    h = view.height
    candidates = np.isfinite(h) & (h > cfg.robot_table_clearance)
    if candidates.sum() < 1000:
        return None
    values = h[candidates]
    bins = np.arange(values.min(), values.max() + 0.002, 0.001)
    if len(bins) < 2:
        mode = float(np.median(values))
    else:
        counts, edges = np.histogram(values, bins=bins)
        k = int(np.argmax(counts))
        mode = float((edges[k] + edges[k + 1]) / 2)
    xs, ys = view.cell_centres()
    gx, gy = np.meshgrid(xs, ys)
    plane = Plane(0.0, 0.0, mode)
    for band in (0.004, cfg.plane_band):
        near = candidates & (np.abs(h - plane.at(gx, gy)) < band)
        if near.sum() < 1000:
            return None
        a = np.column_stack([gx[near], gy[near], np.ones(int(near.sum()))])
        coef, *_ = np.linalg.lstsq(a, h[near], rcond=None)
        plane = Plane(*map(float, coef))
    return plane


@dataclass
class Segmentation:
    """The result of :func:`segment`; see the module docstring for the arrays."""

    plane: Plane | None
    platform_colour: np.ndarray  # (3,)
    above: np.ndarray  # (ny, nx) height above the plane, -inf unobserved
    labels: np.ndarray  # (ny, nx) 0 no object, 1..n regions
    platform: np.ndarray  # (ny, nx) bool: the connected plane region of the platform's colour
    supports: np.ndarray  # (ny, nx) bool: raised supports (the platform's material above it)

    @property
    def regions(self) -> list[int]:
        return [int(k) for k in np.unique(self.labels) if k > 0]


def _colour_distance(colour: np.ndarray, reference: np.ndarray) -> np.ndarray:
    return np.abs(colour - reference).sum(axis=-1)


def _connected(nodes: np.ndarray, height: np.ndarray, step: float, reach: int = 2) -> np.ndarray:
    """Label connected cells of ``nodes``: two cells at most ``reach`` cells apart (so a thin,
    sparsely seen rim with one-cell gaps stays whole) join when their heights differ by less
    than ``step``."""
    labels = np.zeros(nodes.shape, np.int64)
    n = int(nodes.sum())
    if n == 0:
        return labels
    ny, nx = nodes.shape
    index = np.full(nodes.shape, -1, np.int64)
    index[nodes] = np.arange(n)
    pairs_i, pairs_j = [], []
    offsets = [(dr, dc) for dr in range(0, reach + 1) for dc in range(-reach, reach + 1) if dr > 0 or dc > 0]
    for dr, dc in offsets:
        a = (slice(0, ny - dr), slice(max(0, -dc), nx - max(0, dc)))
        b = (slice(dr, ny), slice(max(0, dc), nx - max(0, -dc)))
        joined = nodes[a] & nodes[b]
        joined[joined] = np.abs(height[a][joined] - height[b][joined]) < step
        pairs_i.append(index[a][joined])
        pairs_j.append(index[b][joined])
    i, j = np.concatenate(pairs_i), np.concatenate(pairs_j)
    graph = coo_matrix((np.ones(len(i), np.int8), (i, j)), shape=(n, n))
    _, component = connected_components(graph, directed=False)
    labels[nodes] = component + 1
    return labels


def _window(box: tuple[slice, slice], shape: tuple[int, int], margin: int) -> tuple[slice, slice]:
    return (slice(max(box[0].start - margin, 0), min(box[0].stop + margin, shape[0])),
            slice(max(box[1].start - margin, 0), min(box[1].stop + margin, shape[1])))


def _gap(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance in cells between two sets of (row, col) cells."""
    from scipy.spatial import cKDTree

    return float(cKDTree(b).query(a, k=1)[0].min())


def fit_circle(rows: np.ndarray, cols: np.ndarray) -> tuple[float, float, float] | None:
    """Centre (col, row) and radius of the least-squares circle through cells (Kåsa's
    algebraic fit), in cells; None if degenerate."""
    if len(rows) < 3:
        return None
    a = np.column_stack([cols, rows, np.ones(len(rows))]).astype(float)
    b = -(cols.astype(float) ** 2 + rows.astype(float) ** 2)
    (d, e, f), *_ = np.linalg.lstsq(a, b, rcond=None)
    cc, cr = -d / 2, -e / 2
    radius_sq = cc * cc + cr * cr - f
    if radius_sq <= 0:
        return None
    return float(cc), float(cr), float(np.sqrt(radius_sq))


def _rim_circle(cells: np.ndarray, cfg: SegmentationConfig) -> tuple[float, float, float] | None:
    """The circle a thin piece ((row, col) cells) is an arc of, if it is one (a container's
    rim, seen in part)."""
    fit = fit_circle(cells[:, 0], cells[:, 1])
    if fit is None or len(cells) < 20:
        return None
    cc, cr, radius = fit
    if not 5 <= radius <= cfg.max_rim_radius:
        return None
    miss = np.abs(np.hypot(cells[:, 1] - cc, cells[:, 0] - cr) - radius)
    return fit if np.mean(miss <= 1.5) >= 0.9 else None


def _one_circle(a: np.ndarray, b: np.ndarray, cfg: SegmentationConfig) -> bool:
    """Whether two thin pieces ((row, col) cells) are arcs of one rim: one circle of a
    container's size fits both closely."""
    both = np.vstack([a, b])
    fit = fit_circle(both[:, 0], both[:, 1])
    if fit is None:
        return False
    cc, cr, radius = fit
    if not 5 <= radius <= cfg.max_rim_radius:
        return False
    miss = np.abs(np.hypot(both[:, 1] - cc, both[:, 0] - cr) - radius)
    return bool(np.mean(miss <= 2.0) >= 0.8)


def _tidy(labels: np.ndarray, height: np.ndarray, cfg: SegmentationConfig) -> np.ndarray:
    """Step 4 of the module docstring: the pieces of one rim join, insides join their
    container, fragments the surface they continue; edges go."""
    near_kernel = np.ones((5, 5), np.uint8)
    touch_kernel = np.ones((3, 3), np.uint8)
    for _ in range(6):
        boxes = ndimage.find_objects(labels)
        ids = [k + 1 for k, b in enumerate(boxes) if b is not None]
        if not ids:
            break
        cells = {k: np.argwhere(labels[boxes[k - 1]] == k) + [boxes[k - 1][0].start, boxes[k - 1][1].start] for k in ids}
        medians = {k: float(np.median(height[cells[k][:, 0], cells[k][:, 1]])) for k in ids}
        highs = {k: float(np.percentile(height[cells[k][:, 0], cells[k][:, 1]], 90)) for k in ids}
        hulls = {k: cv2.convexHull(cells[k][:, ::-1].astype(np.float32)) for k in ids}  # (col, row) points
        areas = {k: max(float(cv2.contourArea(hulls[k])), 1.0) for k in ids}
        thin = {k: not cv2.erode((labels[boxes[k - 1]] == k).astype(np.uint8), near_kernel).any() for k in ids}
        # a thin arc that is part of a circle (a container's rim): what lies inside is the circle's
        circles = {k: _rim_circle(cells[k], cfg) for k in ids if thin[k]}
        merge: dict[int, int] = {}

        def overlapping(a: int, b: int) -> bool:
            ba, bb = boxes[a - 1], boxes[b - 1]
            return not (ba[0].stop <= bb[0].start or bb[0].stop <= ba[0].start
                        or ba[1].stop <= bb[1].start or bb[1].stop <= ba[1].start)

        by_size = sorted(ids, key=lambda k: len(cells[k]))
        for k in by_size:
            if k in merge:
                continue
            target = 0
            for other in sorted(ids, key=lambda o: areas[o]):
                if other == k or other in merge or not overlapping(k, other):
                    continue
                if abs(medians[other] - medians[k]) < cfg.surface_step and len(cells[other]) >= len(cells[k]):
                    # pieces of one rim (a thin, sparsely seen wall top, cut where something
                    # touches it): their outlines overlap, or they nearly meet
                    if thin[k] or thin[other]:
                        shared, _ = cv2.intersectConvexConvex(hulls[k], hulls[other])
                        if (shared >= 0.3 * min(areas[k], areas[other]) or _gap(cells[k], cells[other]) <= cfg.rim_gap
                                or _one_circle(cells[k], cells[other], cfg)):
                            target = other
                            break
                elif highs[other] > medians[k] + cfg.depth_edge and areas[other] > areas[k]:
                    # its inside: the cup's floor, the beads in the bottle, the far inside wall
                    # below a rim seen only in part
                    sample = cells[k][:: max(1, len(cells[k]) // 200)]
                    circle = circles.get(other)
                    if circle is not None:
                        cc, cr, radius = circle
                        inside = np.hypot(sample[:, 1] - cc, sample[:, 0] - cr) <= radius + 1.0
                    else:
                        inside = np.array([cv2.pointPolygonTest(hulls[other], (float(c), float(r)), False) >= 0
                                           for r, c in sample])
                    if inside.mean() >= 0.9:
                        target = other
                        break
            if not target and len(cells[k]) < cfg.min_cells:
                # a fragment: a strip of side wall (seen obliquely, below the top it touches)
                # belongs to the highest region it touches; else it continues a surface about
                # as high within two cells (a sparsely seen rim); else it is noise
                win = _window(boxes[k - 1], labels.shape, 3)
                mine = labels[win] == k
                touching = cv2.dilate(mine.astype(np.uint8), touch_kernel).astype(bool) & ~mine
                higher = [int(o) for o in np.unique(labels[win][touching]) if o > 0 and o != k
                          and medians[int(o)] > medians[k] + cfg.surface_step]
                near = cv2.dilate(mine.astype(np.uint8), near_kernel).astype(bool) & ~mine
                fitting = [int(o) for o in np.unique(labels[win][near]) if o > 0 and o != k and o not in merge
                           and abs(medians[int(o)] - medians[k]) < cfg.depth_edge]
                if higher:
                    target = max(higher, key=lambda o: medians[o])
                elif fitting:
                    target = min(fitting, key=lambda o: abs(medians[o] - medians[k]))
                else:
                    target = -1
            if target > 0:
                final = target
                while final in merge and merge[final] > 0:  # where the target itself went
                    final = merge[final]
                if final == k:  # the target went into this region already
                    continue
            if target:
                merge[k] = target
        if not merge:
            break
        lookup = np.arange(labels.max() + 1)
        for k, target in merge.items():
            seen = {k}
            while target in merge and merge[target] > 0 and target not in seen:  # follow chains of merges
                seen.add(target)
                target = merge[target]
            lookup[k] = max(target, 0)
        labels = lookup[labels]
    # regions whose convex outline has no interior are edges or wall strips, not objects (an
    # open rim — a cup's, cut where it touches something — keeps its round outline)
    kernel = np.ones((5, 5), np.uint8)
    for k, box in enumerate(ndimage.find_objects(labels), start=1):
        if box is None:
            continue
        win = _window(box, labels.shape, 3)
        mine = labels[win] == k
        if mine.sum() < cfg.min_cells:
            labels[win][mine] = 0
            continue
        hull = np.zeros(mine.shape, np.uint8)
        cv2.fillConvexPoly(hull, cv2.convexHull(cv2.findNonZero(mine.astype(np.uint8))), 1)
        if not cv2.erode(hull, kernel).any():
            labels[win][mine] = 0
    return labels


def _grow(labels: np.ndarray, cells: np.ndarray, height: np.ndarray, step: float, wall: float,
          rounds: int = 6) -> np.ndarray:
    """Give the unlabelled ``cells`` (side walls, the edge of a surface next to something
    higher) to a neighbouring region, a few cells deep: beside a neighbour more than ``wall``
    higher, to the highest such (they are its side wall); else to the surface they continue
    (a neighbour less than ``step`` away in height, the nearest); else to a higher neighbour."""
    labels = labels.copy()
    ny, nx = labels.shape
    for _ in range(rounds):
        todo = cells & (labels == 0)
        rows, cols = np.nonzero(todo)
        if len(rows) == 0:
            break
        h = height[rows, cols]
        best = np.full(len(rows), np.inf)
        choice = np.zeros(len(rows), np.int64)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == 0 and dc == 0:
                    continue
                r, c = np.clip(rows + dr, 0, ny - 1), np.clip(cols + dc, 0, nx - 1)
                other, oh = labels[r, c], height[r, c]
                oh = np.where(np.isfinite(oh), oh, -1e3)
                diff = np.abs(oh - h)
                score = np.where(oh > h + wall, -10.0 - oh,  # the foot of a wall: the wall's top's
                                 np.where(diff < step, diff,  # the surface it continues
                                          np.where(oh > h, 2.0 - oh, np.inf)))  # else the higher side
                score[other == 0] = np.inf
                better = score < best
                best[better] = score[better]
                choice[better] = other[better]
        if not (choice > 0).any():
            break
        labels[rows, cols] = choice
    return labels


def _split_touching(labels: np.ndarray, cfg: SegmentationConfig) -> np.ndarray:
    """Split a region that is two objects as high as each other meeting at a narrow neck (two
    blocks touching at a corner): where its outline is clearly not convex, the cores of its
    distance transform (cells more than half the deepest cell's distance from the edge) that
    are large enough are the objects, and every cell goes to the nearest core."""
    out = labels.copy()
    next_label = int(labels.max()) + 1
    for k, box in enumerate(ndimage.find_objects(labels), start=1):
        if box is None:
            continue
        win = _window(box, labels.shape, 2)
        mine = labels[win] == k
        area = int(mine.sum())
        if area < 2 * cfg.min_cells:
            continue
        hull = np.zeros(mine.shape, np.uint8)
        cv2.fillConvexPoly(hull, cv2.convexHull(cv2.findNonZero(mine.astype(np.uint8))), 1)
        if area >= cfg.split_solidity * hull.sum():
            continue
        solid = ndimage.binary_fill_holes(cv2.morphologyEx(mine.astype(np.uint8), cv2.MORPH_CLOSE,
                                                           np.ones((3, 3), np.uint8)))
        depth = cv2.distanceTransform(solid.astype(np.uint8), cv2.DIST_L2, 5)
        if depth.max() < cfg.split_depth:  # thin everywhere: a rim seen in arcs, not two solid objects
            continue
        count, cores = cv2.connectedComponents((depth > 0.5 * depth.max()).astype(np.uint8), connectivity=8)
        sizes = np.bincount(cores.ravel(), minlength=count)
        keep = [c for c in range(1, count) if sizes[c] >= cfg.min_cells // 4]
        if len(keep) < 2:
            continue
        seeds = np.isin(cores, keep)
        _, (ri, ci) = ndimage.distance_transform_edt(~seeds, return_indices=True)
        nearest = cores[ri, ci]
        sub = out[win]
        for n, core in enumerate(keep):
            part = mine & (nearest == core)
            sub[part] = k if n == 0 else next_label
            next_label += 0 if n == 0 else 1
    return out


def segment(view: TopView, config: SegmentationConfig | None = None) -> Segmentation:
    """Regions of the objects standing on (or lying flat on) the platform; module docstring."""
    cfg = config or SegmentationConfig()
    shape = view.height.shape
    plane = fit_platform(view, cfg)
    if plane is None:
        empty = np.zeros(shape, bool)
        return Segmentation(None, np.zeros(3), np.full(shape, -np.inf), np.zeros(shape, np.int64), empty, empty)
    xs, ys = view.cell_centres()
    gx, gy = np.meshgrid(xs, ys)
    above = view.height - plane.at(gx, gy)
    observed = view.observed
    on_plane = observed & (np.abs(above) < cfg.plane_band)
    platform_colour = np.median(view.colour[on_plane], axis=0)
    unlike = _colour_distance(view.colour, platform_colour)
    table_material = unlike < cfg.table_colour
    nodes = observed & ((above > cfg.rise) | ((above > -cfg.plane_band) & (unlike > cfg.flat_colour)))
    # Upward faces: cells with no much higher neighbour. A cell that only a side wall's points
    # fell into, seen obliquely, lies at the foot of the top beside it, between it and whatever
    # stands next to it, and would bridge the depth edge between two touching objects (or make a
    # strip along a block's side as high as the cup against it); walls join later (_grow).
    crest = ndimage.maximum_filter(np.where(observed, view.height, -np.inf), size=3, mode="nearest")
    tops = nodes & (crest <= view.height + cfg.depth_edge)
    supports = np.zeros(shape, bool)
    raised = above > 2 * cfg.depth_edge
    erode = np.ones((3, 3), np.uint8)
    for _ in range(4):
        labels = _tidy(_connected(tops & ~supports, view.height, cfg.surface_step), view.height, cfg)
        found = False
        for k, box in enumerate(ndimage.find_objects(labels), start=1):
            if box is None:
                continue
            win = _window(box, shape, 1)
            mine = labels[win] == k
            rim = mine & ~cv2.erode(mine.astype(np.uint8), erode).astype(bool)
            rim_table = rim & table_material[win] & raised[win]
            if rim.sum() == 0 or rim_table.sum() < cfg.support_rim * rim.sum():
                continue
            level = float(np.median(view.height[win][rim_table]))
            # the support's top, and below it its walls (what is of its colour and not above it)
            support = nodes[win] & table_material[win] & (view.height[win] < level + cfg.support_top)
            # (as far in as the support's top reaches beside what stands on it: those cells, at
            # the foot of its walls, are not upward faces and are in no region yet)
            support &= cv2.dilate(mine.astype(np.uint8), np.ones((15, 15), np.uint8)).astype(bool)
            found = found or bool((support & ~supports[win]).any())
            supports[win] |= support
        if not found:
            break
    labels = _grow(labels, nodes & ~supports, view.height, cfg.surface_step, cfg.depth_edge)
    labels = _split_touching(labels, cfg)
    platform = on_plane & table_material
    count, components, stats, _ = cv2.connectedComponentsWithStats(platform.astype(np.uint8), connectivity=4)
    if count > 1:
        largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        platform = components == largest
    return Segmentation(plane, platform_colour, above, labels, platform, supports)
