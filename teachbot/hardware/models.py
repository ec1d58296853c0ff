"""Bodies of the workcell's objects (§5.2.1–5.2.2, Figs 5-2, 5-3; brief "Reference facts").

Every object's frame is the centre of its bottom face, z up, x along its long side
(as in :mod:`teachbot.hardware.scene`). Dimensions:

* platform ("table"): black, top 109 mm above the robot table, 0.70 × 1.50 m.
* knife, fork, spoon, spatula: a dark foam block 160 × 50 × 110 mm (grasped across
  its 50 mm) with the utensil lying on top, head towards +x; the utensils differ
  in outline and colour (steel knife with a black handle, steel fork with four tines,
  light-blue plastic spoon, orange spatula whose blade has two slots).
* placemat: 400 × 280 × 4 mm, red.
* bottle: 57 mm wide, 160 mm tall, open-mouthed so ~100 beads (4.5 mm radius) can
  pour; a black rectangle label as in Fig 4-9.
* cup: 80 mm wide, 85 mm tall, three black markers (Fig 4-9).
* box: a green tea box 100 × 70 × 60 mm — an object the robot's seed knowledge does not
  know (a distractor for the vision benchmark).
* support: a raised block under an object standing above the platform (§5.2.4).

Compound shapes stay at 16 parts or fewer (PyBullet silently drops the rest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

UTENSILS = ("knife", "fork", "spoon", "spatula")
#: objects that look the same turned by this yaw (the vision may report either frame)
YAW_PERIOD = {"placemat": math.pi}
#: round objects: any yaw describes them, the vision reports none
ROUND_MODELS = ("bottle", "cup")
BLOCK_SIZE = (0.160, 0.050, 0.110)
PLATFORM_SIZE = (0.70, 1.50)
#: Height of the platform's top surface above the robot table (Table 5-2: 109 mm).
PLATFORM_TOP_Z = 0.109
#: Platform position in x, y (Table 5-2: the table at (580, 0) mm, pre-set).
PLATFORM_XY = (0.580, 0.0)
PLATFORM_CENTRE_X_OFFSET = 0.0
PLACEMAT_SIZE = (0.400, 0.280, 0.004)
BOTTLE_RADIUS, BOTTLE_HEIGHT, BOTTLE_WALL = 0.0285, 0.160, 0.003
CUP_RADIUS, CUP_HEIGHT, CUP_WALL = 0.040, 0.085, 0.003
BOX_SIZE = (0.100, 0.070, 0.060)
BEAD_RADIUS = 0.0045

FOAM_RGBA = (0.22, 0.22, 0.25, 1.0)
PLATFORM_RGBA = (0.06, 0.06, 0.07, 1.0)
METAL_RGBA = (0.86, 0.87, 0.90, 1.0)

# Pads and held objects: PyBullet multiplies the two bodies' coefficients (brief notes).
GRIP_FRICTION = 1.0
#: Torsional friction (m) of the utensils' foam blocks, which the fingers hold over flat faces:
#: about 2/3 of the friction coefficient times the radius of a pad-sized contact patch (~15 mm).
#: The bottle keeps the default: with this much, the held bottle crept round the grip in the
#: soft pads while the wrist turned (PyBullet's torsional friction on compliant contacts), up to
#: 40 degrees, and was then put down on its rim
BLOCK_SPINNING_FRICTION = 0.01


@dataclass(frozen=True)
class Part:
    """One box or cylinder of a body, in the body frame (centre position, yaw about z)."""

    kind: str  # "box" | "cylinder" | "sphere"
    size: tuple[float, ...]  # box: half extents; cylinder: (radius, length); sphere: (radius,)
    position: tuple[float, float, float]
    yaw: float = 0.0
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    collide: bool = True


@dataclass(frozen=True)
class ModelSpec:
    """Geometry and physics of one model; ``height`` is its top above its bottom face."""

    model: str
    parts: tuple[Part, ...]
    mass: float
    height: float
    footprint: tuple[float, float]  # x, y extents for support blocks
    fixed: bool = False
    friction: float = GRIP_FRICTION
    #: torsional friction (m) of the body's contacts: PyBullet's contacts are points, and this
    #: stands for the twisting resistance of a flat contact patch
    spinning_friction: float = 0.002
    centre_of_mass: tuple[float, float, float] = (0.0, 0.0, 0.0)
    extra: dict = field(default_factory=dict)


def _box(hx, hy, hz, x, y, z, rgba, yaw=0.0, collide=True) -> Part:
    return Part("box", (hx, hy, hz), (x, y, z), yaw, rgba, collide)


def _utensil_outline(model: str, z: float) -> list[Part]:
    """Flat visual outline of the utensil lying on its block (3 mm thick)."""
    t = 0.0015
    m = METAL_RGBA
    if model == "knife":
        return [
            _box(0.045, 0.008, t, -0.050, 0.0, z, (0.04, 0.04, 0.04, 1.0), collide=False),  # black handle
            _box(0.050, 0.010, t, 0.045, 0.002, z, m, collide=False),  # blade
            _box(0.012, 0.006, t, 0.100, 0.006, z, m, collide=False),  # tip
        ]
    if model == "fork":
        parts = [
            _box(0.045, 0.008, t, -0.045, 0.0, z, m, collide=False),
            _box(0.012, 0.006, t, 0.012, 0.0, z, m, collide=False),
            _box(0.006, 0.019, t, 0.030, 0.0, z, m, collide=False),
        ]
        for k in range(4):  # 5 mm tines, 6 mm apart: the gaps survive a 2 mm raster
            parts.append(_box(0.024, 0.0025, t, 0.060, -0.0165 + k * 0.011, z, m, collide=False))
        return parts
    if model == "spoon":  # a light-blue plastic spoon
        blue = (0.45, 0.70, 0.95, 1.0)
        return [
            _box(0.050, 0.007, t, -0.035, 0.0, z, blue, collide=False),
            Part("cylinder", (0.022, 2 * t), (0.045, 0.0, z), 0.0, blue, False),
            Part("cylinder", (0.020, 2 * t), (0.060, 0.0, z), 0.0, blue, False),
        ]
    if model == "spatula":
        orange = (0.95, 0.45, 0.10, 1.0)
        # blade 70 x 46 mm with two 40 x 8 mm slots (two child contours)
        bx, hw = 0.045, 0.023
        return [
            _box(0.045, 0.008, t, -0.035, 0.0, z, (0.10, 0.10, 0.10, 1.0), collide=False),
            _box(0.035, 0.005, t, bx, -hw + 0.005, z, orange, collide=False),
            _box(0.035, 0.005, t, bx, 0.0, z, orange, collide=False),
            _box(0.035, 0.005, t, bx, hw - 0.005, z, orange, collide=False),
            _box(0.007, hw, t, bx - 0.028, 0.0, z, orange, collide=False),
            _box(0.007, hw, t, bx + 0.028, 0.0, z, orange, collide=False),
        ]
    raise ValueError(model)


def _fit_on_block(parts: list[Part], half_length: float) -> list[Part]:
    """Scale an outline along x so it lies on the block's top (the footprint stays the block's)."""
    lo = min(q.position[0] - q.size[0] for q in parts)
    hi = max(q.position[0] + q.size[0] for q in parts)
    scale, centre = 2 * half_length / (hi - lo), (hi + lo) / 2
    fitted = []
    for q in parts:
        x = (q.position[0] - centre) * scale
        if q.kind == "box":
            size = (q.size[0] * scale, *q.size[1:])
        else:  # round parts keep their shape
            size = (q.size[0] * min(1.0, scale),) + q.size[1:]
        fitted.append(Part(q.kind, size, (x, q.position[1], q.position[2]), q.yaw, q.rgba, q.collide))
    return fitted


def _ring(radius: float, height: float, wall: float, rgba, n: int = 12, bottom: float = 0.004) -> list[Part]:
    """Open-topped container: a square bottom plate (the only part touching the support: a
    single box-box contact keeps the simulation fast), a round floor on it and ``n`` wall
    boxes above it."""
    plate = radius * 0.97
    parts = [_box(plate / math.sqrt(2), plate / math.sqrt(2), bottom / 2, 0.0, 0.0, bottom / 2, rgba)]
    # A round floor over the plate, clear of the support by half a millimetre: without it the
    # corners between the square plate and the walls are grooves in which a bead rolls to and
    # fro for ever, which keeps the whole pile awake (and the simulation slow).
    lift = 0.0005
    parts.append(Part("cylinder", (radius, bottom - lift), (0.0, 0.0, (bottom + lift) / 2), 0.0, rgba, True))
    half_side = radius * math.tan(math.pi / n) + wall / 2
    wall_half_height = (height - bottom) / 2 - 0.0005
    for k in range(n):
        a = 2 * math.pi * k / n
        r = radius - wall / 2
        parts.append(_box(wall / 2, half_side, wall_half_height, r * math.cos(a), r * math.sin(a),
                          bottom + 0.001 + wall_half_height, rgba, yaw=a))
    return parts


def model_spec(model: str) -> ModelSpec:
    """The geometry of ``model``; unknown models raise ValueError."""
    if model in UTENSILS:
        bx, by, bz = BLOCK_SIZE
        parts = [_box(bx / 2, by / 2, bz / 2, 0.0, 0.0, bz / 2, FOAM_RGBA)]
        parts += _fit_on_block(_utensil_outline(model, bz + 0.0015), bx / 2 - 0.006)
        return ModelSpec(model, tuple(parts), 0.06, bz + 0.003, (bx, by), spinning_friction=BLOCK_SPINNING_FRICTION,
                         centre_of_mass=(0.0, 0.0, bz / 2))
    if model == "placemat":
        x, y, z = PLACEMAT_SIZE
        parts = (_box(x / 2, y / 2, z / 2, 0.0, 0.0, z / 2, (0.72, 0.16, 0.14, 1.0)),)
        return ModelSpec(model, parts, 0.15, z, (x, y), centre_of_mass=(0.0, 0.0, z / 2))
    if model == "bottle":
        white = (0.93, 0.93, 0.90, 1.0)
        parts = _ring(BOTTLE_RADIUS, BOTTLE_HEIGHT, BOTTLE_WALL, white)
        label = _box(0.0005, 0.012, 0.025, BOTTLE_RADIUS + 0.0006, 0.0, 0.09, (0.02, 0.02, 0.02, 1.0), collide=False)
        return ModelSpec(model, tuple(parts) + (label,), 0.12, BOTTLE_HEIGHT, (2 * BOTTLE_RADIUS,) * 2,
                         centre_of_mass=(0.0, 0.0, 0.05))
    if model == "cup":
        white = (0.95, 0.95, 0.95, 1.0)
        parts = list(_ring(CUP_RADIUS, CUP_HEIGHT, CUP_WALL, white))
        for k in range(3):
            a = 2 * math.pi * k / 3
            parts.append(Part("cylinder", (0.006, 0.001), ((CUP_RADIUS - 0.0015) * math.cos(a), (CUP_RADIUS - 0.0015) * math.sin(a), CUP_HEIGHT + 0.0005),
                              0.0, (0.02, 0.02, 0.02, 1.0), False))
        return ModelSpec(model, tuple(parts), 0.30, CUP_HEIGHT, (2 * CUP_RADIUS,) * 2, centre_of_mass=(0.0, 0.0, 0.03))
    if model == "box":
        x, y, z = BOX_SIZE
        green, lid = (0.20, 0.55, 0.30, 1.0), (0.85, 0.80, 0.35, 1.0)
        parts = (_box(x / 2, y / 2, z / 2, 0.0, 0.0, z / 2, green),
                 _box(0.030, 0.020, 0.0005, -0.015, 0.0, z + 0.0005, lid, collide=False))  # a printed label on the lid
        return ModelSpec(model, parts, 0.10, z + 0.001, (x, y), centre_of_mass=(0.0, 0.0, z / 2))
    if model == "platform":
        sx, sy = PLATFORM_SIZE
        parts = (_box(sx / 2, sy / 2, PLATFORM_TOP_Z / 2, 0.0, 0.0, PLATFORM_TOP_Z / 2, PLATFORM_RGBA),)
        return ModelSpec(model, parts, 0.0, PLATFORM_TOP_Z, (sx, sy), fixed=True)
    raise ValueError(f"unknown model '{model}'")


def support_spec(footprint: tuple[float, float], height: float) -> ModelSpec:
    """A fixed block ``height`` tall, 10 mm wider than ``footprint`` on each side."""
    x, y = footprint[0] + 0.02, footprint[1] + 0.02
    part = _box(x / 2, y / 2, height / 2, 0.0, 0.0, height / 2, PLATFORM_RGBA)
    return ModelSpec("support", (part,), 0.0, height, (x, y), fixed=True)


def known_models() -> tuple[str, ...]:
    return UTENSILS + ("placemat", "bottle", "cup", "box", "platform")
