"""The Vision Agent (§4.2.4): active exploration with the eye-in-hand camera.

Exploration (§4.2.4.1) takes the control right, moves the camera along a route of
views that together cover the platform, and at each view renders an RGB image, a
depth buffer and a segmentation mask with PyBullet's tiny renderer. Every pixel is
back-projected to the robot frame through the inverse of the camera's projection and
view matrices (depth plus the camera pose from the arm's kinematics). The points
from all views are rasterised into one top-view map (highest point per cell), so
the contour features of :mod:`teachbot.hardware.features` do not depend on the
viewpoint — the reference's contour features varied with the view (§4.2.4.1).

Of the stereo pair only the left camera is rendered: its depth buffer stands in for
stereo triangulation (the reference used the pair for depth, §4.2.4.2).

Segmentation: pixels are grouped by the renderer's segmentation mask, standing in
for the reference's binarised-contour grouping; the robot, platform, supports and
beads are background. Everything else — features, position, orientation, the
support height — is computed from the pixels and depths, never read from the
simulator's object poses.

Pose of an object: x, y = centre of area of its footprint (item 7); yaw = principal
axis (item 8), turned towards the wider bright end (blade, bowl, tines) for elongated objects,
folded into (−90°, 90°] for symmetric ones (placemat) and 0 for round ones (bottle,
cup: their printed patterns of Fig 4-9 carry no usable yaw here); z = the support
surface around the object (median height of a ring just outside the footprint).
Configurable Gaussian noise is added to the estimate (``VisionConfig.noise_position``,
``noise_yaw``). ``DetectedObject.model`` is the simulation's model label of the
segment (for records and benchmarks); the dialogue should rely on ``name``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.errors import TeachbotError
from teachbot.hardware import features as feat
from teachbot.hardware.arm import SimulatedArm
from teachbot.hardware.interfaces import (
    DetectedObject,
    ExplorationReport,
    KnownFeatures,
    VisualFeatures,
)
from teachbot.hardware.scene import PLATFORM_XY
from teachbot.hardware.workcell import Workcell


@dataclass(frozen=True)
class VisionConfig:
    width: int = 320
    height: int = 240
    fov_deg: float = 60.0  # vertical
    near: float = 0.02
    far: float = 2.5
    cell: float = 0.002  # top-view raster cell, m
    bounds: tuple[float, float, float, float] = (0.15, 1.05, -0.85, 0.85)  # x0, x1, y0, y1
    noise_position: float = 0.001  # m, standard deviation per horizontal axis
    noise_yaw: float = math.radians(0.3)
    seed: int = 0
    min_cells: int = 60  # smaller blobs are not objects
    settle: float = 0.1  # s to wait at each view before looking
    table_xy: tuple[float, float] = PLATFORM_XY  # pre-set, as in the reference
    # exploration route: (radius m, azimuth deg, height m, tilt-down deg) of the tool point
    route: tuple[tuple[float, float, float, float], ...] = (
        (0.40, -50.0, 0.45, 80.0),
        (0.36, -20.0, 0.45, 80.0),
        (0.36, 20.0, 0.45, 80.0),
        (0.40, 50.0, 0.45, 80.0),
        (0.42, 50.0, 0.52, 45.0),
        (0.42, 15.0, 0.52, 45.0),
        (0.42, -15.0, 0.52, 45.0),
        (0.42, -50.0, 0.52, 45.0),
    )


@dataclass
class _View:
    points: np.ndarray  # (N, 3) world
    colours: np.ndarray  # (N, 3) 0..1
    labels: np.ndarray  # (N,) body uid


class VisionAgent:
    """Explores the workcell through the arm's camera; implements ``Perception``."""

    NAME = "vision"

    def __init__(self, arm: SimulatedArm, config: VisionConfig | None = None) -> None:
        self.arm = arm
        self.workcell: Workcell = arm.workcell
        self.config = config or VisionConfig()
        self._rng = np.random.default_rng(self.config.seed)
        self.last_report: ExplorationReport | None = None

    # ------------------------------------------------------------------ camera

    def camera_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and rotation matrix of the left camera (looking along its x)."""
        pose = self.workcell.link_pose("camera_left")
        return np.asarray(pose[:3]), Rotation.from_quat(pose[3:]).as_matrix()

    def render(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(rgb HxWx3 0..1, depth buffer, segmentation, view matrix, projection matrix)."""
        p, c, cfg = self.workcell.p, self.workcell.client, self.config
        eye, rot = self.camera_pose()
        forward, up = rot[:, 0], rot[:, 2]
        view = p.computeViewMatrix(list(eye), list(eye + forward), list(up), physicsClientId=c)
        proj = p.computeProjectionMatrixFOV(cfg.fov_deg, cfg.width / cfg.height, cfg.near, cfg.far, physicsClientId=c)
        # a light fixed in the workcell (not on the camera), so colours do not change with the view
        _, _, rgba, depth, seg = p.getCameraImage(cfg.width, cfg.height, view, proj, renderer=p.ER_TINY_RENDERER,
                                                  lightDirection=[0.4, 0.3, 1.0], lightAmbientCoeff=0.6,
                                                  lightDiffuseCoeff=0.4, lightSpecularCoeff=0.0, shadow=0,
                                                  physicsClientId=c)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(cfg.height, cfg.width, 4)[:, :, :3] / 255.0
        depth = np.asarray(depth, dtype=float).reshape(cfg.height, cfg.width)
        seg = np.asarray(seg, dtype=np.int64).reshape(cfg.height, cfg.width)
        return rgb, depth, seg, np.asarray(view).reshape(4, 4).T, np.asarray(proj).reshape(4, 4).T

    def _view(self) -> _View:
        rgb, depth, seg, view, proj = self.render()
        cfg = self.config
        valid = depth < 0.9999
        rows, cols = np.nonzero(valid)
        x_ndc = (2.0 * (cols + 0.5) / cfg.width) - 1.0
        y_ndc = 1.0 - (2.0 * (rows + 0.5) / cfg.height)
        z_ndc = 2.0 * depth[rows, cols] - 1.0
        clip = np.column_stack([x_ndc, y_ndc, z_ndc, np.ones_like(x_ndc)])
        world = clip @ np.linalg.inv(proj @ view).T
        world = world[:, :3] / world[:, 3:4]
        return _View(world, rgb[rows, cols], seg[rows, cols] & ((1 << 24) - 1))

    # ------------------------------------------------------------------ route

    def route_poses(self) -> list[tuple[float, ...]]:
        """Tool poses of the exploration route: looking outwards and down over the platform."""
        poses = []
        for radius, azimuth, height, tilt in self.config.route:
            a = math.radians(azimuth)
            rot = Rotation.from_euler("zy", [a, math.radians(tilt)])
            poses.append((radius * math.cos(a), radius * math.sin(a), height, *rot.as_quat()))
        return poses

    # ------------------------------------------------------------------ perception

    def explore(self, known: KnownFeatures | None = None) -> ExplorationReport:
        """Active exploration (§4.2.4.1): move along the route, look, detect, identify."""
        known = known or {}
        if not self.arm.acquire(self.NAME):
            raise TeachbotError(f"I cannot look around while {self.arm.controller} controls the arm.")
        views = []
        try:
            start = self.arm.commanded_joints()
            for pose in self.route_poses():
                joints = self.arm.inverse_kinematics(pose)
                if joints is not None and self.arm.move_joints_to(self.NAME, joints):
                    self.workcell.advance(self.config.settle)
                    views.append(self._view())
            self.arm.move_joints_to(self.NAME, start)
            self.workcell.advance(0.3)  # let the arm settle where it was
        finally:
            self.arm.release(self.NAME)
        report = self._detect(views, known)
        self.last_report = report
        return report

    def look(self, known: KnownFeatures | None = None) -> ExplorationReport:
        """Detect what the camera sees from where the arm is now (no motion)."""
        return self._detect([self._view()], known or {})

    def object_under_gripper(self, known: KnownFeatures | None = None, max_distance: float = 0.08) -> DetectedObject | None:
        """The object the gripper points at: nearest to where the approach axis meets its top.

        Seen from the present pose; when the last exploration saw the same object, its
        all-round features and pose are returned (they are what identification compares)."""
        report = self.look(known)
        if not report.objects:
            return None
        pose = self.arm.pose()
        tip = np.asarray(pose[:3])
        approach = Rotation.from_quat(pose[3:]).apply([1.0, 0.0, 0.0])

        def miss(obj: DetectedObject) -> float:
            top = obj.pose[2] + obj.height
            if approach[2] < -0.2:  # pointing down: follow the axis to the object's top
                s = max(0.0, (tip[2] - top) / -approach[2])
                hit = tip + s * approach
            else:
                hit = tip
            return float(np.hypot(hit[0] - obj.pose[0], hit[1] - obj.pose[1]))

        best = min(report.objects, key=miss)
        if miss(best) > max_distance:
            return None
        # The exploration saw the object from all around; its features are the ones to learn.
        if self.last_report is not None:
            for seen in self.last_report.objects:
                if seen.model == best.model and math.dist(seen.pose[:2], best.pose[:2]) < 0.06:
                    name, distance = feat.identify(seen.features, known or {})
                    return DetectedObject(name, seen.model, seen.pose, seen.features, distance, seen.height)
        return best

    def identify(self, features: VisualFeatures, known: KnownFeatures) -> tuple[str | None, float]:
        return feat.identify(features, known)

    # ------------------------------------------------------------------ detection

    def _background(self) -> set[int]:
        wc = self.workcell
        return {wc.robot, wc.floor, *wc.scenery, *wc.beads}

    def _detect(self, views: list[_View], known: KnownFeatures) -> ExplorationReport:
        cfg = self.config
        if not views:
            return ExplorationReport([])
        x0, x1, y0, y1 = cfg.bounds
        nx, ny = int(round((x1 - x0) / cfg.cell)), int(round((y1 - y0) / cfg.cell))
        height = np.full((ny, nx), -np.inf)
        label = np.full((ny, nx), -1, dtype=np.int64)
        colour = np.zeros((ny, nx, 3))
        points = np.vstack([v.points for v in views])
        colours = np.vstack([v.colours for v in views])
        labels = np.concatenate([v.labels for v in views])
        background = self._background()
        is_robot = labels == self.workcell.robot
        points, colours, labels = points[~is_robot], colours[~is_robot], labels[~is_robot]
        col = ((points[:, 0] - x0) / cfg.cell).astype(int)
        row = ((points[:, 1] - y0) / cfg.cell).astype(int)
        inside = (col >= 0) & (col < nx) & (row >= 0) & (row < ny) & (points[:, 2] > 0.001)
        col, row, z = col[inside], row[inside], points[inside, 2]
        colours, labels = colours[inside], labels[inside]
        order = np.argsort(z)  # later writes win: the highest point per cell remains
        height[row[order], col[order]] = z[order]
        label[row[order], col[order]] = labels[order]
        colour[row[order], col[order]] = colours[order]
        import cv2

        kernel = np.ones((3, 3), np.uint8)
        objects: list[DetectedObject] = []
        uid_model = {b.uid: b.scene_object.model for b in self.workcell.bodies}
        for uid in sorted({int(u) for u in np.unique(label)} - background - {-1}):
            mask = label == uid
            if mask.sum() < cfg.min_cells:
                continue
            rows, cols = np.nonzero(mask)
            r0, r1, c0, c1 = max(rows.min() - 8, 0), min(rows.max() + 9, ny), max(cols.min() - 8, 0), min(cols.max() + 9, nx)
            sub = mask[r0:r1, c0:c1].astype(np.uint8)
            closed8 = cv2.morphologyEx(sub, cv2.MORPH_CLOSE, kernel)
            # a footprint has no holes (the inside of the cup is the cup's): fill them
            outlines, _ = cv2.findContours(closed8, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
            cv2.drawContours(closed8, outlines, -1, 1, thickness=cv2.FILLED)
            closed = closed8.astype(bool)
            sub_rgb = colour[r0:r1, c0:c1].copy()
            filled = closed & ~mask[r0:r1, c0:c1]
            if filled.any():  # give filled holes the mean colour of the object
                sub_rgb[filled] = colour[r0:r1, c0:c1][mask[r0:r1, c0:c1]].mean(axis=0)
            sub_height = height[r0:r1, c0:c1]
            # the upward faces whose colour identifies the object: a utensil and its block's
            # top; of an open container (round footprint) only the rim, since how much of its
            # shaded inside the views see varies with where it stands
            if feat.is_round(closed):
                top_z = float(np.percentile(sub_height[mask[r0:r1, c0:c1]], 99))
                upper = mask[r0:r1, c0:c1] & (sub_height >= top_z - 0.004)
            else:
                top_z = float(np.percentile(sub_height[mask[r0:r1, c0:c1]], 90))
                upper = mask[r0:r1, c0:c1] & (sub_height >= top_z - 0.008)
            result = feat.compute_features(closed, sub_rgb, cfg.cell, top=upper)
            if result is None:
                continue
            features, footprint = result
            footprint = self._rectangle(footprint, closed, label[r0:r1, c0:c1], uid, background)
            cx = x0 + (c0 + footprint.centre[0] + 0.5) * cfg.cell
            cy = y0 + (r0 + footprint.centre[1] + 0.5) * cfg.cell
            top = float(np.percentile(height[r0:r1, c0:c1][mask[r0:r1, c0:c1]], 90))
            support = self._support_height(closed, height[r0:r1, c0:c1], label[r0:r1, c0:c1], uid)
            yaw = self._yaw(features, footprint)
            cx += self._rng.normal(0.0, cfg.noise_position) if cfg.noise_position > 0 else 0.0
            cy += self._rng.normal(0.0, cfg.noise_position) if cfg.noise_position > 0 else 0.0
            if cfg.noise_yaw > 0 and yaw is not None:
                yaw += self._rng.normal(0.0, cfg.noise_yaw)
            quat = Rotation.from_euler("z", yaw or 0.0).as_quat()
            name, distance = feat.identify(features, known)
            pose = (float(cx), float(cy), float(support), *map(float, quat))
            objects.append(DetectedObject(name, uid_model.get(int(uid)), pose, features, distance, max(0.0, top - support)))
        table = self._table(height, label, known)
        if table is not None:
            objects.append(table)
        objects.sort(key=lambda o: (o.pose[1], o.pose[0]))
        return ExplorationReport(self._unique_names(objects))

    def _table(self, height: np.ndarray, label: np.ndarray, known: KnownFeatures) -> DetectedObject | None:
        """The platform ("table"): its x, y are pre-set as in the reference (Table 5-2), its
        top height is measured (the most common height of the platform's cells)."""
        platforms = [b.uid for b in self.workcell.bodies if b.scene_object.model == "platform"]
        cells = np.isin(label, platforms) & np.isfinite(height)
        if cells.sum() < 100:
            return None
        top = float(np.median(height[cells]))
        features = VisualFeatures(1.0, 0.8, 1.0, (0.06, 0.06, 0.07), 0, (0.0,) * 7, 0.0, 0.0, 0.0)
        x, y = self.config.table_xy
        name = "table" if "table" in known else None
        return DetectedObject(name, "platform", (x, y, 0.0, 0.0, 0.0, 0.0, 1.0), features, 0.0, top)

    @staticmethod
    def _unique_names(objects: list[DetectedObject]) -> list[DetectedObject]:
        """One object per name: the best match keeps it, others become unnamed."""
        best: dict[str, DetectedObject] = {}
        for obj in objects:
            if obj.name and (obj.name not in best or obj.distance < best[obj.name].distance):
                best[obj.name] = obj
        out = []
        for obj in objects:
            if obj.name and best[obj.name] is not obj:
                obj = DetectedObject(None, obj.model, obj.pose, obj.features, obj.distance, obj.height)
            out.append(obj)
        return out

    @staticmethod
    def _rectangle(footprint: feat.Footprint, closed: np.ndarray, labels: np.ndarray, uid: int,
                   background: set[int]) -> feat.Footprint:
        """A flat rectangular object (a placemat): its axis from the smallest rectangle around
        its outline, which rests on the straight edges. The principal axis of the cells
        between them tilts with any unevenness in how the views covered them: 0.2 degrees on
        average over the Lay out Table setups, against 0.06 for the rectangle's.

        Partly covered by another object (a block standing on its corner), the centre comes
        from the rectangle its uncovered outline spans too, since the centre of the visible
        area shifts toward the uncovered part."""
        import cv2

        # flat and oblong, not a utensil block (long and narrow) nor a round container
        rectangular = footprint.fill > 0.6 and 1.15 * footprint.width <= footprint.length < 2.0 * footprint.width
        if not rectangular:
            return footprint
        outline, _ = cv2.findContours(closed.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        if not outline:
            return footprint
        points = max(outline, key=cv2.contourArea).reshape(-1, 2)  # (col, row)
        others = (labels >= 0) & (labels != uid) & ~np.isin(labels, list(background))
        near = cv2.dilate(others.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
        covered = near[points[:, 1], points[:, 0]]
        partly_covered = covered.mean() >= 0.03 and (~covered).sum() >= 20
        (ccol, crow), (w, h), angle = cv2.minAreaRect(points[~covered if partly_covered else slice(None)]
                                                      .astype(np.float32))
        theta = math.radians(angle) if w >= h else math.radians(angle + 90.0)
        if not partly_covered:
            return dataclasses.replace(footprint, axis_angle=float(theta))
        return dataclasses.replace(footprint, centre=(float(ccol), float(crow)), axis_angle=float(theta),
                                   length=float(max(w, h)), width=float(min(w, h)))

    @staticmethod
    def _yaw(features: VisualFeatures, footprint: feat.Footprint) -> float | None:
        """Principal axis in the robot frame (raster columns = x, rows = y)."""
        angle = footprint.axis_angle
        round_object = footprint.length < 1.15 * footprint.width and footprint.fill < 0.88
        if round_object:
            return 0.0
        elongated = footprint.length > 2.0 * footprint.width
        if elongated:
            if footprint.head_sign < 0:
                angle += math.pi
            return (angle + math.pi) % (2 * math.pi) - math.pi
        # symmetric shapes: fold into (-90, 90]
        angle = (angle + math.pi / 2) % math.pi - math.pi / 2
        return angle if angle > -math.pi / 2 + 1e-12 else angle + math.pi

    @staticmethod
    def _support_height(mask: np.ndarray, height: np.ndarray, label: np.ndarray, uid: int) -> float:
        import cv2

        m8 = mask.astype(np.uint8)
        outer = cv2.dilate(m8, np.ones((9, 9), np.uint8)).astype(bool)
        inner = cv2.dilate(m8, np.ones((3, 3), np.uint8)).astype(bool)
        ring = outer & ~inner & (label != uid) & np.isfinite(height)
        if ring.sum() < 5:
            return 0.0
        return float(np.median(height[ring]))


#: The objects the robot can identify at the start (§6.2.1); spoon and spatula are names only.
INITIALLY_IDENTIFIABLE = ("table", "knife", "fork", "placemat", "bottle", "cup")


def reference_features(models: tuple[str, ...] = INITIALLY_IDENTIFIABLE, config: VisionConfig | None = None,
                       scene_name: str = "workcell") -> dict[str, list[dict]]:
    """Features of the initially identifiable objects, as if a teacher had named each once:
    explore the ``workcell`` scene (noise off) and keep each wanted model's features under
    its name. Used to seed the knowledge base; the result is plain JSON-ready data."""
    from dataclasses import replace

    from teachbot.hardware.scene import load_scene
    from teachbot.hardware.workcell import WorkcellConfig

    cfg = replace(config or VisionConfig(), noise_position=0.0, noise_yaw=0.0)
    with Workcell(WorkcellConfig(beads=0), load_scene(scene_name)) as cell:
        agent = VisionAgent(SimulatedArm(cell), cfg)
        report = agent.explore({})
    out: dict[str, list[dict]] = {}
    for obj in report.objects:
        name = "table" if obj.model == "platform" else obj.model
        if name in models:
            out.setdefault(name, []).append(obj.features.to_dict())
    return out


SEED_FEATURES_PATH = __import__("pathlib").Path(__file__).with_name("seed_features.json")


def seed_features() -> dict[str, list[dict]]:
    """The initially identifiable objects' features (§6.2.1) for seeding the knowledge base:
    ``teachbot/hardware/seed_features.json``, written by :func:`reference_features`."""
    import json

    try:
        data = json.loads(SEED_FEATURES_PATH.read_text(encoding="utf-8"))
        return {name: list(entries) for name, entries in data["objects"].items()}
    except (OSError, KeyError, ValueError):
        return reference_features()


def write_seed_features(path=None) -> None:
    import json

    data = {"format": "teachbot-visual-features/1", "objects": reference_features()}
    (path or SEED_FEATURES_PATH).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
