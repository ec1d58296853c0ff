"""Segmentation of a top-view height and colour map on plain arrays: the platform plane, a
block with a cup against it (a ramp of side-wall cells between them), the cup's floor inside
its rim, a flat placemat, and a raised support of the platform's material."""

import numpy as np

from teachbot.hardware.segmentation import TopView, fit_platform, segment

CELL = 0.002
TOP = 0.109
DARK = (0.055, 0.055, 0.063)


def _map(n=220):
    height = np.full((n, n), TOP)
    colour = np.tile(np.array(DARK), (n, n, 1))
    return height, colour


def _disc(n, centre, radius):
    rows, cols = np.mgrid[0:n, 0:n]
    return np.hypot(cols - centre[0], rows - centre[1])


def test_a_cup_against_a_block_and_a_placemat_are_three_regions():
    n = 220
    height, colour = _map(n)
    height[40:65, 40:120] = TOP + 0.113  # a block, 50 x 160 mm
    colour[40:65, 40:120] = (0.2, 0.2, 0.23)
    d = _disc(n, (80, 86), 20.0)  # the cup's rim touches the block's side (row 65)
    rim = (d >= 19.0) & (d < 20.5)
    height[d < 19.0] = TOP + 0.004  # its floor
    colour[d < 19.0] = (0.6, 0.6, 0.6)
    height[rim] = TOP + 0.085
    colour[rim] = (0.9, 0.9, 0.9)
    height[65, 60:100] = np.linspace(TOP + 0.10, TOP + 0.09, 40)  # side-wall cells between them
    height[150:200, 30:100] = TOP + 0.004  # a placemat, 4 mm thick, red
    colour[150:200, 30:100] = (0.69, 0.15, 0.13)
    height[0:3, :] = -np.inf  # a strip no view saw
    view = TopView(height, colour, 0.3, -0.2, CELL)
    plane = fit_platform(view)
    assert abs(plane.c + plane.a * 0.5 + plane.b * 0.0 - TOP) < 1e-4
    seg = segment(view)
    assert len(seg.regions) == 3
    block = seg.labels[50, 80]
    cup = seg.labels[86, 80]  # the floor is the cup's
    mat = seg.labels[175, 60]
    assert len({block, cup, mat}) == 3 and 0 not in {block, cup, mat}
    assert seg.labels[86 - 20, 80] in (cup, block)  # the contact cell
    assert (seg.labels == cup).sum() > 900 and (seg.labels[40:65, 40:120] == block).mean() > 0.98
    assert seg.platform[120, 150] and not seg.platform[50, 80]


def test_a_raised_support_is_a_surface_not_an_object():
    n = 220
    height, colour = _map(n)
    height[60:100, 60:160] = TOP + 0.05  # the support, of the platform's material
    height[65:95, 65:155] = TOP + 0.05 + 0.113  # the block on it
    colour[65:95, 65:155] = (0.2, 0.2, 0.23)
    seg = segment(TopView(height, colour, 0.3, -0.2, CELL))
    assert len(seg.regions) == 1
    assert seg.supports[62, 100] and seg.labels[62, 100] == 0
    assert (seg.labels[65:95, 65:155] > 0).mean() > 0.98
