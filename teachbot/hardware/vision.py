"""The Vision Agent (§4.2.4): active exploration with the eye-in-hand camera.

Exploration (§4.2.4.1) takes the control right, moves the camera along a route of
views that together cover the platform, and at each view renders an RGB image and a
depth buffer with PyBullet's tiny renderer — what a real camera gives; the renderer's
segmentation mask is switched off. Every pixel is back-projected to the robot frame
through the inverse of the camera's projection and view matrices (depth plus the camera
pose from the arm's own kinematics). The points from all views are rasterised into one
top-view map (highest point per cell), so the contour features of
:mod:`teachbot.hardware.features` do not depend on the viewpoint — the reference's
contour features varied with the view (§4.2.4.1).

Of the stereo pair only the left camera is rendered: its depth buffer stands in for
stereo triangulation (the reference used the pair for depth, §4.2.4.2). The robot's
own hand is in every image: whatever the camera sees within ``hand_reach`` of itself is
the gripper (its fingers end 0.165 m from the camera) and is left out.

Segmentation (:mod:`teachbot.hardware.segmentation`) uses the map's heights and colours
only: the platform plane fitted from depth, everything standing above it (or lying flat
on it in another colour), split into regions at depth edges, raised supports recognised
as the platform's material. Nothing here reads the simulator's bodies, labels or
object poses: the simulator only renders the images.

Pose of an object: x, y = centre of area of its footprint (item 7); yaw = principal
axis (item 8), turned towards the wider bright end (blade, bowl, tines) for elongated objects,
folded into (−90°, 90°] for symmetric ones (placemat: from the smallest rectangle around
its outline) and 0 for round ones (bottle, cup: their printed patterns of Fig 4-9 carry
no usable yaw here); z = the support surface around the object (median height of a ring
just outside the footprint). Configurable Gaussian noise is added to the estimate
(``VisionConfig.noise_position``, ``noise_yaw``). The platform ("table") is the fitted
plane's region: centre and axes from the smallest rectangle around its outline, its top
height from the plane; it is named like any object, by its features.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import cv2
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
from teachbot.hardware.segmentation import (
    Segmentation,
    SegmentationConfig,
    TopView,
    fill_gaps,
    fit_circle,
    rasterise,
    segment,
)
from teachbot.hardware.workcell import Workcell


#: m: an object whose top is less than this above its support is flat (a placemat)
FLAT = 0.015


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
    settle: float = 0.1  # s to wait at each view before looking
    hand_reach: float = 0.18  # m from the camera: nearer points are the robot's own gripper
    min_table_area: float = 0.2  # m²: a smaller plane region is not the platform
    segmentation: SegmentationConfig = field(default_factory=SegmentationConfig)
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
class View:
    """One camera image back-projected: points (N, 3) in the robot frame and their colours (N, 3) 0..1."""

    points: np.ndarray
    colours: np.ndarray


class VisionAgent:
    """Explores the workcell through the arm's camera; implements ``Perception``."""

    NAME = "vision"

    def __init__(self, arm: SimulatedArm, config: VisionConfig | None = None) -> None:
        self.arm = arm
        self.workcell: Workcell = arm.workcell  # renders the images; nothing else is read from it
        self.config = config or VisionConfig()
        self._rng = np.random.default_rng(self.config.seed)
        self.last_report: ExplorationReport | None = None
        #: while an exploration moves: (views looked at or tried, views on the route); None otherwise.
        #: Read without a lock by a progress display, so it is replaced, never changed in place.
        self.progress: tuple[int, int] | None = None

    # ------------------------------------------------------------------ camera

    def camera_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and rotation matrix of the left camera (looking along its x), from the arm's kinematics."""
        pose = self.workcell.link_pose("camera_left")
        return np.asarray(pose[:3]), Rotation.from_quat(pose[3:]).as_matrix()

    def render(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(rgb HxWx3 0..1, depth buffer HxW, view matrix, projection matrix): colour and depth only."""
        p, c, cfg = self.workcell.p, self.workcell.client, self.config
        eye, rot = self.camera_pose()
        forward, up = rot[:, 0], rot[:, 2]
        view = p.computeViewMatrix(list(eye), list(eye + forward), list(up), physicsClientId=c)
        proj = p.computeProjectionMatrixFOV(cfg.fov_deg, cfg.width / cfg.height, cfg.near, cfg.far, physicsClientId=c)
        # a light fixed in the workcell (not on the camera), so colours do not change with the view
        with self.workcell.window.out_of_sight():  # the --gui window's camera screen is not in the workcell
            image = p.getCameraImage(cfg.width, cfg.height, view, proj, renderer=p.ER_TINY_RENDERER,
                                     lightDirection=[0.4, 0.3, 1.0], lightAmbientCoeff=0.6,
                                     lightDiffuseCoeff=0.4, lightSpecularCoeff=0.0, shadow=0,
                                     flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=c)
        rgba, depth = image[2], image[3]
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(cfg.height, cfg.width, 4)[:, :, :3] / 255.0
        self.workcell.window.show_camera_image(rgb)  # what the robot sees, for the teacher (--gui)
        depth = np.asarray(depth, dtype=float).reshape(cfg.height, cfg.width)
        return rgb, depth, np.asarray(view).reshape(4, 4).T, np.asarray(proj).reshape(4, 4).T

    def view(self) -> View:
        """Look once from where the camera is: the image's points in the robot frame, the hand left out."""
        rgb, depth, view, proj = self.render()
        cfg = self.config
        valid = depth < 0.9999
        rows, cols = np.nonzero(valid)
        # The camera's calibration: the tiny renderer samples pixel (col, row) at normalised
        # device coordinates (2·col/W − 1, 1 − 2·(row + 1)/H), not at the pixel's centre. With
        # this mapping the platform seen from any view of the route is flat to 0.001 mm (with
        # pixel centres it tilted, up to 1.2 mm high on average, and shifted points sideways).
        x_ndc = (2.0 * cols / cfg.width) - 1.0
        y_ndc = 1.0 - (2.0 * (rows + 1.0) / cfg.height)
        z_ndc = 2.0 * depth[rows, cols] - 1.0
        clip = np.column_stack([x_ndc, y_ndc, z_ndc, np.ones_like(x_ndc)])
        world = clip @ np.linalg.inv(proj @ view).T
        world = world[:, :3] / world[:, 3:4]
        eye, _ = self.camera_pose()
        beyond_hand = np.linalg.norm(world - eye, axis=1) > cfg.hand_reach
        return View(world[beyond_hand], rgb[rows, cols][beyond_hand])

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

    def gather_views(self) -> list[View]:
        """Active exploration's motion (§4.2.4.1): move along the route and look at each view,
        then go back to where the arm was."""
        if not self.arm.acquire(self.NAME):
            raise TeachbotError(f"I cannot look around while {self.arm.controller} controls the arm.")
        views = []
        route = self.route_poses()
        self.progress = (0, len(route))
        try:
            start = self.arm.commanded_joints()
            for n, pose in enumerate(route, start=1):
                joints = self.arm.inverse_kinematics(pose)
                if joints is not None and self.arm.move_joints_to(self.NAME, joints):
                    self.workcell.advance(self.config.settle)
                    views.append(self.view())
                self.progress = (n, len(route))
            self.arm.move_joints_to(self.NAME, start)
            self.workcell.advance(0.3)  # let the arm settle where it was
        finally:
            self.arm.release(self.NAME)
            self.progress = None
        return views

    def explore(self, known: KnownFeatures | None = None) -> ExplorationReport:
        """Active exploration (§4.2.4.1): move along the route, look, detect, identify."""
        report = self.detect(self.gather_views(), known or {})
        self.last_report = report
        return report

    def look(self, known: KnownFeatures | None = None) -> ExplorationReport:
        """Detect what the camera sees from where the arm is now (no motion)."""
        return self.detect([self.view()], known or {})

    def object_under_gripper(self, known: KnownFeatures | None = None, max_distance: float = 0.08) -> DetectedObject | None:
        """The object the gripper points at: nearest to where the approach axis meets its top.

        Seen from the present pose; when the last exploration saw the same object (the one
        standing at the same place, of about the same size), its all-round features and pose
        are returned (they are what identification compares)."""
        report = self.look(known)
        candidates = [o for o in report.objects if o.features.area < self.config.min_table_area]
        if not candidates:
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

        best = min(candidates, key=miss)
        if miss(best) > max_distance:
            return None
        # The exploration saw the object from all around; its features are the ones to learn.
        if self.last_report is not None:
            same = [seen for seen in self.last_report.objects
                    if math.dist(seen.pose[:2], best.pose[:2]) < 0.03 and _similar_size(seen.features, best.features)]
            if same:
                seen = min(same, key=lambda o: math.dist(o.pose[:2], best.pose[:2]))
                name, distance = feat.identify(seen.features, known or {})
                return DetectedObject(name, seen.pose, seen.features, distance, seen.height)
        return best

    def identify(self, features: VisualFeatures, known: KnownFeatures) -> tuple[str | None, float]:
        return feat.identify(features, known)

    # ------------------------------------------------------------------ detection

    def top_view(self, views: list[View]) -> TopView:
        """The views fused into one top-view map (highest point per cell), one-cell gaps closed."""
        points = np.vstack([v.points for v in views])
        colours = np.vstack([v.colours for v in views])
        return fill_gaps(rasterise(points, colours, self.config.bounds, self.config.cell))

    def detect(self, views: list[View], known: KnownFeatures) -> ExplorationReport:
        """Segment, measure and name the objects the ``views`` show."""
        if not views:
            return ExplorationReport([])
        cfg = self.config
        top_view = self.top_view(views)
        seg = segment(top_view, cfg.segmentation)
        height, colour, labels = top_view.height, top_view.colour, seg.labels
        ny, nx = labels.shape
        x0, y0 = top_view.x0, top_view.y0
        kernel = np.ones((3, 3), np.uint8)
        objects: list[DetectedObject] = []
        # what an object can stand on: the platform, a support, or a flat object (a placemat)
        flat_regions = [k for k in seg.regions if np.percentile(seg.above[labels == k], 90) < FLAT]
        surfaces = (labels == 0) | np.isin(labels, flat_regions)
        for region in seg.regions:
            mask = labels == region
            rows, cols = np.nonzero(mask)
            r0, r1, c0, c1 = max(rows.min() - 20, 0), min(rows.max() + 21, ny), max(cols.min() - 20, 0), min(cols.max() + 21, nx)
            sub_mask = mask[r0:r1, c0:c1]
            sub_labels = labels[r0:r1, c0:c1]
            closed8 = cv2.morphologyEx(sub_mask.astype(np.uint8), cv2.MORPH_CLOSE, kernel)
            # a footprint has no holes (the inside of the cup is the cup's): fill them
            outlines, _ = cv2.findContours(closed8, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
            cv2.drawContours(closed8, outlines, -1, 1, thickness=cv2.FILLED)
            closed = closed8.astype(bool)
            sub_rgb = colour[r0:r1, c0:c1].copy()
            filled = closed & ~sub_mask
            if filled.any():  # give filled holes the mean colour of the object
                sub_rgb[filled] = colour[r0:r1, c0:c1][sub_mask].mean(axis=0)
            sub_height = height[r0:r1, c0:c1]
            # the upward faces whose colour identifies the object: a utensil and its block's
            # top; of an open container (round footprint) only the rim, since how much of its
            # shaded inside the views see varies with where it stands
            rim_z = float(np.percentile(sub_height[sub_mask], 99))
            rim = sub_mask & (sub_height >= rim_z - 0.004)
            # a round container's footprint is the disc its rim spans, also where the views saw
            # only part of the rim (the far side hidden behind the bottle)
            disc = self._rim_disc(rim, closed)
            if disc is not None:
                closed = disc
            if disc is not None or feat.is_round(closed):
                upper = rim
            else:
                top_z = float(np.percentile(sub_height[sub_mask], 90))
                upper = sub_mask & (sub_height >= top_z - 0.008)
            result = feat.compute_features(closed, sub_rgb, cfg.cell, top=upper)
            if result is None:
                continue
            features, footprint = result
            # where its outline borders another object or what no view saw (the hidden side of a
            # block standing on it), the outline is not its own edge
            top = float(np.percentile(sub_height[sub_mask], 90))
            support = self._support_height(closed, sub_height, surfaces[r0:r1, c0:c1] & (sub_labels != region))
            if not math.isfinite(support):
                support = float(seg.plane.at(x0 + (cols.mean() + 0.5) * cfg.cell, y0 + (rows.mean() + 0.5) * cfg.cell))
            flat = top - support < FLAT  # something may stand on it and cover part of its outline
            footprint = self._rectangle(footprint, closed, self._hidden(sub_labels, sub_height, region) if flat
                                        else np.zeros_like(closed))
            cx = x0 + (c0 + footprint.centre[0] + 0.5) * cfg.cell
            cy = y0 + (r0 + footprint.centre[1] + 0.5) * cfg.cell
            yaw = self._yaw(features, footprint)
            cx += self._rng.normal(0.0, cfg.noise_position) if cfg.noise_position > 0 else 0.0
            cy += self._rng.normal(0.0, cfg.noise_position) if cfg.noise_position > 0 else 0.0
            if cfg.noise_yaw > 0 and yaw is not None:
                yaw += self._rng.normal(0.0, cfg.noise_yaw)
            quat = Rotation.from_euler("z", yaw or 0.0).as_quat()
            name, distance = feat.identify(features, known)
            pose = (float(cx), float(cy), float(support), *map(float, quat))
            objects.append(DetectedObject(name, pose, features, distance, max(0.0, top - support)))
        table = self._table(top_view, seg, known)
        if table is not None:
            objects.append(table)
        objects.sort(key=lambda o: (o.pose[1], o.pose[0]))
        return ExplorationReport(self._unique_names(objects))

    def _table(self, top_view: TopView, seg: Segmentation, known: KnownFeatures) -> DetectedObject | None:
        """The platform ("table"): the fitted plane's region of the platform's colour, its holes
        (where objects stand) filled. Centre and axes from the smallest rectangle around its
        outline — the x axis is the one nearer the direction from the robot to the platform —
        its top from the plane, its bottom from the robot's table seen beside it."""
        cfg = self.config
        if seg.plane is None or seg.platform.sum() * cfg.cell**2 < cfg.min_table_area:
            return None
        mask = seg.platform.astype(np.uint8)
        outlines, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        outline = max(outlines, key=cv2.contourArea)
        filled = np.zeros_like(mask)
        cv2.drawContours(filled, [outline], -1, 1, thickness=cv2.FILLED)
        (ccol, crow), (w, h), angle = cv2.minAreaRect(outline.reshape(-1, 2).astype(np.float32))
        cx = top_view.x0 + (ccol + 0.5) * cfg.cell
        cy = top_view.y0 + (crow + 0.5) * cfg.cell
        towards = math.atan2(cy, cx)  # from the robot's base to the platform
        axes = [math.radians(angle), math.radians(angle + 90.0)]
        yaw = min(axes, key=lambda a: abs((a - towards + math.pi / 2) % math.pi - math.pi / 2))
        yaw = (yaw - towards + math.pi / 2) % math.pi - math.pi / 2 + towards
        top = float(seg.plane.at(cx, cy))
        below = np.isfinite(top_view.height) & (seg.above < -0.05)
        bottom = float(np.median(top_view.height[below])) if below.sum() >= 100 else 0.0
        # its contour features on a raster four times coarser: it is a large plain rectangle
        rows, cols = np.nonzero(filled)
        coarse = filled[rows.min():rows.max() + 1:4, cols.min():cols.max() + 1:4].astype(bool)
        rgb = np.broadcast_to(seg.platform_colour, (*coarse.shape, 3))
        result = feat.compute_features(coarse, rgb, 4 * cfg.cell)
        if result is None:
            return None
        features, _ = result
        name, distance = feat.identify(features, known)
        quat = Rotation.from_euler("z", yaw).as_quat()
        return DetectedObject(name, (cx, cy, bottom, *map(float, quat)), features, distance, top - bottom)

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
                obj = dataclasses.replace(obj, name=None)
            out.append(obj)
        return out

    @staticmethod
    def _rectangle(footprint: feat.Footprint, closed: np.ndarray, others: np.ndarray) -> feat.Footprint:
        """A flat rectangular object (a placemat): its axis from the smallest rectangle around
        its outline, which rests on the straight edges. The principal axis of the cells
        between them tilts with any unevenness in how the views covered them: 0.2 degrees on
        average over the Lay out Table setups, against 0.06 for the rectangle's.

        Partly covered by another object or hidden behind one (``others``: the cells of the
        other regions and the cells no view saw; a block standing on its corner), the centre
        comes from the rectangle its uncovered outline spans too, since the centre of the
        visible area shifts toward the uncovered part."""
        outline, _ = cv2.findContours(closed.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        if not outline:
            return footprint
        points = max(outline, key=cv2.contourArea).reshape(-1, 2)  # (col, row)
        # flat and oblong, not a utensil block (long and narrow) nor a round container; judged
        # by the smallest rectangle around it (a notch where a block stands turns the principal axes)
        _, (rw, rh), _ = cv2.minAreaRect(points.astype(np.float32))
        long_side, short_side = max(rw, rh), min(rw, rh)
        rectangular = (short_side > 0 and closed.sum() > 0.6 * rw * rh
                       and 1.15 * short_side <= long_side < 2.0 * short_side)
        if not rectangular:
            return footprint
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
    def _hidden(labels: np.ndarray, height: np.ndarray, region: int) -> np.ndarray:
        """Cells where ``region``'s own edge cannot be seen: other objects' cells, and the
        patches no view saw that touch another object (the far side of a block standing on it)."""
        others = (labels > 0) & (labels != region)
        count, patches = cv2.connectedComponents((~np.isfinite(height)).astype(np.uint8), connectivity=8)
        if count > 1:
            touching = np.unique(patches[cv2.dilate(others.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)])
            others |= np.isin(patches, touching[touching > 0])
        return others

    @staticmethod
    def _rim_disc(rim: np.ndarray, outline: np.ndarray) -> np.ndarray | None:
        """The disc through the rim cells of a round object (a least-squares circle), if the
        fit is sound: at least a quarter turn of rim, most cells within 2 cells of the circle, a
        radius no larger than the object's outline allows by more than a few cells."""
        rows, cols = np.nonzero(rim)
        if len(rows) < 20:
            return None
        fit = fit_circle(rows, cols)
        if fit is None:
            return None
        cc, cr, radius = fit
        distance = np.hypot(cols - cc, rows - cr)
        turn = np.sort(np.arctan2(rows - cr, cols - cc))
        spread = float(2 * math.pi - np.max(np.diff(np.concatenate([turn, turn[:1] + 2 * math.pi]))))
        orows, ocols = np.nonzero(outline)
        half_extent = max(np.ptp(orows), np.ptp(ocols)) / 2 + 1
        if (np.median(np.abs(distance - radius)) > 1.5 or np.mean(np.abs(distance - radius) <= 2.0) < 0.8
                or spread < 0.5 * math.pi or radius > half_extent + 6 or radius < 3):
            return None
        grid_r, grid_c = np.mgrid[0:rim.shape[0], 0:rim.shape[1]]
        disc = np.hypot(grid_c - cc, grid_r - cr) <= radius + 0.5
        return disc if disc.sum() >= 12 else None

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
    def _support_height(mask: np.ndarray, height: np.ndarray, surfaces: np.ndarray) -> float:
        """The surface the object stands on: the most common height (2 mm bins, then the median
        of the cells near it) of a ring just outside its footprint, on ``surfaces`` (the
        platform, a support, a placemat it may stand on)."""
        m8 = mask.astype(np.uint8)
        outer = cv2.dilate(m8, np.ones((9, 9), np.uint8)).astype(bool)
        inner = cv2.dilate(m8, np.ones((3, 3), np.uint8)).astype(bool)
        ring = outer & ~inner & surfaces & np.isfinite(height)
        if ring.sum() < 5:  # hemmed in by other objects: look further out
            ring = cv2.dilate(m8, np.ones((41, 41), np.uint8)).astype(bool) & ~inner & surfaces & np.isfinite(height)
        if ring.sum() < 5:
            return float("nan")
        values = height[ring]
        bins = np.floor(values / 0.002).astype(int)
        ids, counts = np.unique(bins, return_counts=True)
        level = (ids[np.argmax(counts)] + 0.5) * 0.002
        return float(np.median(values[np.abs(values - level) <= 0.002]))


def _similar_size(a: VisualFeatures, b: VisualFeatures, tolerance: float = 0.3) -> bool:
    """Whether two footprints are about as long and as wide (one object seen twice)."""
    return all(abs(x - y) <= tolerance * max(x, y) for x, y in ((a.length, b.length), (a.width, b.width)) if x > 0 and y > 0)


#: The objects the robot can identify at the start (§6.2.1); spoon and spatula are names only.
INITIALLY_IDENTIFIABLE = ("table", "knife", "fork", "placemat", "bottle", "cup")


SEED_FEATURES_PATH = __import__("pathlib").Path(__file__).with_name("seed_features.json")


def seed_features() -> dict[str, list[dict]]:
    """The initially identifiable objects' features (§6.2.1) for seeding the knowledge base:
    ``teachbot/hardware/seed_features.json``, written by
    :func:`teachbot.hardware.calibration.write_seed_features` (the calibration tool)."""
    import json

    try:
        data = json.loads(SEED_FEATURES_PATH.read_text(encoding="utf-8"))
        return {name: list(entries) for name, entries in data["objects"].items()}
    except (OSError, KeyError, ValueError):
        raise TeachbotError(f"{SEED_FEATURES_PATH} is missing or damaged; `python -m teachbot.hardware.calibration` "
                            "writes it again.") from None
