"""Contour features of an object seen from above (§4.2.4.1, items 1–8) and identification.

Works on a top-view raster of one object (a boolean mask and an RGB image, square
cells of ``cell`` metres), so the features do not depend on where the camera stood:

1. extent = contour area / area of the minimal (rotated) bounding box
2. roundness = perimeter of the circle whose area equals the convex hull's / contour perimeter
3. solidity = contour area / convex hull area
4. mean RGB of the object
5. number of direct child contours (holes)
6. Hu moment invariants (Hu, 1962), log-scaled with their sign
7. centre of area, 8. principal axes (PCA) — for the pose, not identification.

The contour is that of the bright part when the V plane (max of R, G, B) splits into
two clearly different classes (Otsu's threshold), as the reference binarised V-plane
images: the utensil on its dark foam block, the blade of the spatula. Otherwise it is
the whole footprint (placemat, bottle, cup).

Identification (§4.2.4.1): the weighted sum of feature differences to each known
object's stored features; the smallest wins if it is below a threshold.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np

from teachbot.hardware.interfaces import KnownFeatures, VisualFeatures

#: Weights of the feature differences (item numbers of §4.2.4.1) and the size cue.
WEIGHTS = {
    "extent": 1.0,
    "roundness": 2.0,
    "solidity": 1.0,
    "mean_rgb": 8.0,  # per channel, L1: reliable under the workcell's fixed light
    "child_contours": 0.5,
    "hu": 0.3,  # per invariant (the first two: the higher ones are noise at this resolution), log scale
    "size": 2.0,  # relative difference of length and width (beyond the reference: scale)
}
IDENTIFY_THRESHOLD = 2.2  # calibrated: bench vision distances, right p95 ~2.0, wrong p5 ~2.3
MIN_HOLE_AREA = 20  # cells: smaller holes are rasterisation noise


@dataclass(frozen=True)
class Footprint:
    """What the pose estimate needs: centre of area, principal axis angle, extents."""

    centre: tuple[float, float]  # raster coordinates (col, row) in cells
    axis_angle: float  # radians, principal axis in raster coordinates
    length: float  # cells along the principal axis
    width: float
    head_sign: float  # +1 if the bright part's mass lies towards +axis
    fill: float  # footprint area / (length · width): π/4 for a disc, 1 for a rectangle


def _otsu_bright(values: np.ndarray) -> tuple[np.ndarray | None, float]:
    """Bright-class mask by Otsu's threshold, if the two classes are clearly apart."""
    if values.size < 20:
        return None, 0.0
    v8 = np.clip(values * 255.0, 0, 255).astype(np.uint8).reshape(-1, 1)
    threshold, _ = cv2.threshold(v8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    bright = v8[:, 0] > threshold
    if bright.all() or not bright.any():
        return None, 0.0
    gap = float(values[bright].mean() - values[~bright].mean())
    fraction = float(bright.mean())
    if gap < 0.3 or fraction < 0.05 or fraction > 0.95:
        return None, gap
    return bright, gap


def _hull_mask(mask: np.ndarray) -> np.ndarray:
    points = cv2.findNonZero(mask.astype(np.uint8))
    hull = np.zeros(mask.shape, np.uint8)
    cv2.fillConvexPoly(hull, cv2.convexHull(points), 1)
    return hull.astype(bool)


def _is_round(mask: np.ndarray) -> bool:
    rows, cols = np.nonzero(mask)
    pts = np.column_stack([cols, rows]).astype(float)
    evals = np.linalg.eigvalsh(np.cov((pts - pts.mean(axis=0)).T))
    return bool(evals[1] < 1.3 * evals[0])


def is_round(mask: np.ndarray) -> bool:
    """Whether a footprint's convex outline is round (a bottle or a cup seen from above)."""
    return _is_round(_hull_mask(mask))


def contour_mask(mask: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    """The mask whose contour identifies the object: the bright part of elongated
    objects (a utensil on its block), the whole footprint of round ones (bottle, cup —
    the reference, too, found contours useless for them) and of uniform ones."""
    if _is_round(mask):
        return _hull_mask(mask)
    values = rgb[mask].max(axis=1)
    bright, _ = _otsu_bright(values)
    if bright is None:
        return mask
    out = np.zeros(mask.shape, np.uint8)
    rows, cols = np.nonzero(mask)
    out[rows[bright], cols[bright]] = 1
    # The top-view raster leaves one-cell gaps in a bright part seen only obliquely (rows of
    # cells that got no point of it): close them first, then open to drop single noisy cells.
    # (Opening first erased such a striped blade, and with it the head's side.)
    kernel = np.ones((3, 3), np.uint8)
    out = cv2.morphologyEx(cv2.morphologyEx(out, cv2.MORPH_CLOSE, kernel), cv2.MORPH_OPEN, kernel)
    return out.astype(bool) if out.any() else mask


def _largest_contour(mask: np.ndarray):
    """The biggest outer contour and the areas of its direct children (holes) worth counting."""
    m8 = mask.astype(np.uint8) * 255
    contours, hierarchy = cv2.findContours(m8, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None, []
    outer = [i for i in range(len(contours)) if hierarchy[0][i][3] < 0]
    best = max(outer, key=lambda i: cv2.contourArea(contours[i]))
    holes = [float(cv2.contourArea(contours[i])) for i in range(len(contours)) if hierarchy[0][i][3] == best]
    return contours[best], [a for a in holes if a >= MIN_HOLE_AREA]


def compute_features(mask: np.ndarray, rgb: np.ndarray, cell: float,
                     top: np.ndarray | None = None) -> tuple[VisualFeatures, Footprint] | None:
    """Features (items 1–6) of the object in ``mask`` and its footprint (items 7–8).

    ``top`` (optional) marks the cells of the object's upward faces; the mean colour is
    taken there, where the workcell's light falls the same way from every view."""
    if mask.sum() < 12:
        return None
    hull = _hull_mask(mask)
    round_footprint = _is_round(hull)
    if round_footprint:  # a round object's footprint is its convex outline (walls leave gaps)
        mask = hull
    shape = contour_mask(mask, rgb)
    contour, hole_areas = _largest_contour(shape)
    children = len(hole_areas)
    if contour is None or len(contour) < 5:
        return None
    area = float(cv2.contourArea(contour)) - sum(hole_areas)
    perimeter = float(cv2.arcLength(contour, True))
    hull_area = float(cv2.contourArea(cv2.convexHull(contour)))
    (_, _), (rw, rh), _ = cv2.minAreaRect(contour)
    if area <= 0 or hull_area <= 0 or perimeter <= 0 or rw * rh <= 0:
        return None
    extent = area / (rw * rh)
    roundness = 2.0 * math.sqrt(math.pi * hull_area) / perimeter
    solidity = area / hull_area
    hu = cv2.HuMoments(cv2.moments(contour)).ravel()
    hu_log = tuple(float(-math.copysign(1.0, h) * math.log10(abs(h))) if abs(h) > 1e-30 else 0.0 for h in hu)
    colour_cells = mask & top if top is not None and (mask & top).sum() >= 10 else mask
    seen = rgb[colour_cells]
    if round_footprint and len(seen) >= 8:
        # a container's rim is a ring about one cell wide with printed marks on it: how many
        # rim cells and how many mark cells the raster holds varies, so its main colour is
        # taken from the brightest quarter of the rim
        brightness = seen.max(axis=1)
        seen = seen[brightness >= np.percentile(brightness, 75)]
    mean_rgb = tuple(float(v) for v in seen.mean(axis=0))

    # items 7-8 on the whole footprint: centre of area and principal axes
    rows, cols = np.nonzero(mask)
    pts = np.column_stack([cols, rows]).astype(float)
    centre = pts.mean(axis=0)
    cov = np.cov((pts - centre).T)
    _, evecs = np.linalg.eigh(cov)
    major = evecs[:, 1]
    proj_major = (pts - centre) @ major
    proj_minor = (pts - centre) @ evecs[:, 0]
    length = float(proj_major.max() - proj_major.min() + 1)
    width = float(proj_minor.max() - proj_minor.min() + 1)
    # The head (blade, bowl, tines) is the wider bright end: compare the spread across the
    # axis of the bright cells on either side of the centre.
    srows, scols = np.nonzero(shape)
    rel = np.column_stack([scols, srows]).astype(float) - centre
    along, across = rel @ major, np.abs(rel @ evecs[:, 0])
    plus = float(np.sum(across[along > 0] ** 2))
    minus = float(np.sum(across[along < 0] ** 2))
    head_sign = 1.0 if plus >= minus else -1.0
    if shape is mask:  # no bright part: use the skew of the footprint itself
        head_sign = 1.0 if np.mean(proj_major**3) >= 0 else -1.0
    features = VisualFeatures(
        extent=float(extent), roundness=float(roundness), solidity=float(solidity), mean_rgb=mean_rgb,  # type: ignore[arg-type]
        child_contours=int(children), hu_moments=hu_log, area=float(mask.sum()) * cell * cell,
        length=length * cell, width=width * cell,
    )
    fill = float(mask.sum()) / (length * width)
    return features, Footprint((float(centre[0]), float(centre[1])), float(math.atan2(major[1], major[0])), length, width,
                               head_sign, fill)


def feature_distance(a: VisualFeatures, b: VisualFeatures, weights: Mapping[str, float] = WEIGHTS) -> float:
    """Weighted sum of the differences between corresponding features (§4.2.4.1)."""
    d = weights["extent"] * abs(a.extent - b.extent)
    d += weights["roundness"] * abs(a.roundness - b.roundness)
    d += weights["solidity"] * abs(a.solidity - b.solidity)
    d += weights["mean_rgb"] * sum(abs(x - y) for x, y in zip(a.mean_rgb, b.mean_rgb))
    d += weights["child_contours"] * abs(min(a.child_contours, 3) - min(b.child_contours, 3))
    d += weights["hu"] * sum(min(1.0, abs(x - y)) for x, y in zip(a.hu_moments[:2], b.hu_moments[:2]))
    for x, y in ((a.length, b.length), (a.width, b.width)):
        if x > 0 and y > 0:
            d += weights["size"] * abs(x - y) / max(x, y)
    return float(d)


def identify(features: VisualFeatures, known: KnownFeatures, threshold: float = IDENTIFY_THRESHOLD) -> tuple[str | None, float]:
    """The known name whose stored features are nearest, or None beyond ``threshold``."""
    best_name, best = None, float("inf")
    for name, entries in known.items():
        for entry in entries:
            stored = entry if isinstance(entry, VisualFeatures) else VisualFeatures.from_dict(entry)
            d = feature_distance(features, stored)
            if d < best:
                best_name, best = name, d
    if best > threshold:
        return None, best
    return best_name, best

