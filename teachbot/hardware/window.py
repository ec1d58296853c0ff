"""The PyBullet window of a ``--gui`` workcell: what the teacher watches.

It frames the workcell from the teacher's side (standing across the platform from the arm, on the
robot frame's +X side, looking back at the arm), hides PyBullet's own panels, draws the frames and
names of the objects an exploration found and the task path a run follows, and shows what the
eye-in-hand camera sees on a screen standing behind the arm (PyBullet's own preview panel comes
only with all the other panels, and stays blank under a software renderer). The screen is a
texture on a quad without collision shape; the robot's camera never sees it (:meth:`WorkcellWindow.
out_of_sight`). Without a window (``p.DIRECT``) nothing is drawn; what would be drawn is still
computed (:func:`object_frame_lines`, :func:`path_lines`, :func:`screen_corners`), so it can be
checked headless.
"""

from __future__ import annotations

import contextlib
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.image as plt
import numpy as np
from scipy.spatial.transform import Rotation

Line = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]  # from, to, rgb

AXIS_COLOURS = ((0.9, 0.1, 0.1), (0.1, 0.75, 0.1), (0.1, 0.2, 0.9))  # x red, y green, z blue
PATH_COLOUR = (1.0, 0.55, 0.0)


@dataclass(frozen=True)
class WindowConfig:
    """The window's camera (PyBullet's debug-visualizer yaw/pitch in degrees, distance in m, target
    in the robot frame) and what it shows."""

    camera_distance: float = 1.2
    camera_yaw: float = 90.0  # looking along -X: from the teacher's side of the platform towards the arm
    camera_pitch: float = -40.0
    camera_target: tuple[float, float, float] = (0.45, 0.0, 0.12)
    show_panels: bool = False  # PyBullet's parameter and preview panels
    frame_length: float = 0.1  # m, axes drawn at each detected object
    max_path_segments: int = 300
    #: the camera screen: its centre (robot frame, m; behind the arm, beside the teacher's view of it),
    #: width and height (m) and texture size (pixels); None hides it
    screen_centre: tuple[float, float, float] | None = (-0.05, -0.5, 0.55)
    screen_size: tuple[float, float] = (0.4, 0.3)
    screen_pixels: tuple[int, int] = (320, 240)


def camera_eye(config: WindowConfig) -> np.ndarray:
    """Where the window's camera is (robot frame, m), from its yaw, pitch, distance and target."""
    yaw, pitch = np.radians(config.camera_yaw), np.radians(config.camera_pitch)
    # PyBullet's convention: yaw 0 looks along +Y, yaw 90 along -X; negative pitch looks down.
    forward = np.array([-np.sin(yaw) * np.cos(pitch), np.cos(yaw) * np.cos(pitch), np.sin(pitch)])
    return np.asarray(config.camera_target, float) - config.camera_distance * forward


def object_frame_lines(poses: Sequence[Sequence[float]], length: float) -> list[Line]:
    """Three axis lines (x red, y green, z blue) of ``length`` m at each pose (x, y, z, qx, qy, qz, qw)."""
    lines: list[Line] = []
    for pose in poses:
        origin = np.asarray(pose[:3], float)
        axes = Rotation.from_quat(pose[3:7]).as_matrix().T  # rows: the frame's x, y, z axes
        for axis, colour in zip(axes, AXIS_COLOURS):
            lines.append((tuple(origin), tuple(origin + length * axis), colour))
    return lines


def screen_corners(config: WindowConfig) -> np.ndarray:
    """The camera screen's corners (4, 3) in the robot frame — bottom left, bottom right, top right,
    top left as the teacher's camera sees them — upright and turned to face that camera."""
    centre = np.asarray(config.screen_centre, float)
    towards = camera_eye(config) - centre
    towards[2] = 0.0
    towards /= np.linalg.norm(towards)
    right = np.cross(-towards, [0.0, 0.0, 1.0])  # the viewer's right, looking back along -towards
    half_w, half_h = config.screen_size[0] / 2, config.screen_size[1] / 2
    up = np.array([0.0, 0.0, 1.0])
    return np.array([centre - half_w * right - half_h * up, centre + half_w * right - half_h * up,
                     centre + half_w * right + half_h * up, centre - half_w * right + half_h * up])


def path_lines(positions: np.ndarray, max_segments: int) -> list[Line]:
    """The task path (positions (N, 3), m) as at most ``max_segments`` connected segments."""
    positions = np.asarray(positions, float)
    if len(positions) < 2:
        return []
    keep = np.unique(np.linspace(0, len(positions) - 1, min(len(positions), max_segments + 1)).round().astype(int))
    points = positions[keep]
    return [(tuple(a), tuple(b), PATH_COLOUR) for a, b in zip(points[:-1], points[1:])]


class WorkcellWindow:
    """Draws into the PyBullet window of one workcell (``p`` and ``client`` are its connection)."""

    def __init__(self, p, client: int, shown: bool, config: WindowConfig | None = None) -> None:
        self.p, self.client, self.shown = p, client, shown
        self.config = config or WindowConfig()
        self._frames: list[int] = []
        self._path: list[int] = []
        self._screen: tuple[int, int] | None = None  # (body, texture) once a camera image was shown
        self._folder: tempfile.TemporaryDirectory | None = None  # holds the screen's texture file

    def set_up(self) -> None:
        """Panels hidden, no shadows (their first rendering prints the renderer's name from C), the
        camera on the teacher's side."""
        if not self.shown:
            return
        p, c, cfg = self.p, self.client, self.config
        p.configureDebugVisualizer(p.COV_ENABLE_GUI, 1 if cfg.show_panels else 0, physicsClientId=c)
        p.configureDebugVisualizer(p.COV_ENABLE_SHADOWS, 0, physicsClientId=c)
        for preview in (p.COV_ENABLE_DEPTH_BUFFER_PREVIEW, p.COV_ENABLE_SEGMENTATION_MARK_PREVIEW):
            p.configureDebugVisualizer(preview, 0, physicsClientId=c)
        p.resetDebugVisualizerCamera(cfg.camera_distance, cfg.camera_yaw, cfg.camera_pitch, list(cfg.camera_target),
                                     physicsClientId=c)

    def show_objects(self, objects: Sequence) -> None:
        """The frames and names of the objects an exploration found (``DetectedObject``s). Each frame is
        drawn on the object's top (its orientation, its position lifted by its ``height``), where the
        object does not hide it."""
        if not self.shown:
            return
        self._remove(self._frames)
        p, c = self.p, self.client
        tops = [(o.pose[0], o.pose[1], o.pose[2] + o.height, *o.pose[3:]) for o in objects]
        for line in object_frame_lines(tops, self.config.frame_length):
            self._frames.append(p.addUserDebugLine(*line, lineWidth=4, physicsClientId=c))
        for n, (o, top) in enumerate(zip(objects, tops)):  # neighbours' names at alternating heights
            where = [top[0], top[1], top[2] + self.config.frame_length + 0.02 + 0.05 * (n % 2)]
            self._frames.append(p.addUserDebugText(o.name or "(unnamed)", where, textColorRGB=[1.0, 0.85, 0.2],
                                                   textSize=1.2, physicsClientId=c))

    def show_path(self, positions: np.ndarray) -> None:
        """The task path a run is about to follow."""
        if not self.shown:
            return
        self._remove(self._path)
        for line in path_lines(positions, self.config.max_path_segments):
            self._path.append(self.p.addUserDebugLine(*line, lineWidth=2, physicsClientId=self.client))

    def show_camera_image(self, rgb: np.ndarray) -> None:
        """What the eye-in-hand camera saw, ``rgb`` (H, W, 3) in 0..1, on the camera screen."""
        if not self.shown or self.config.screen_centre is None:
            return
        width, height = self.config.screen_pixels
        rows = np.linspace(0, rgb.shape[0] - 1, height).round().astype(int)
        cols = np.linspace(0, rgb.shape[1] - 1, width).round().astype(int)
        pixels = (np.clip(rgb[rows][:, cols], 0.0, 1.0) * 255).round().astype(np.uint8)
        if self._screen is None:
            self._screen = self._make_screen()
        self.p.changeTexture(self._screen[1], pixels.reshape(-1).tolist(), width, height, physicsClientId=self.client)

    @contextlib.contextmanager
    def out_of_sight(self) -> Iterator[None]:
        """The camera screen moved away for as long as the robot's own camera takes an image."""
        if self._screen is None:
            yield
            return
        body, p, c = self._screen[0], self.p, self.client
        where = p.getBasePositionAndOrientation(body, physicsClientId=c)
        p.resetBasePositionAndOrientation(body, [0.0, 0.0, -100.0], where[1], physicsClientId=c)
        try:
            yield
        finally:
            p.resetBasePositionAndOrientation(body, where[0], where[1], physicsClientId=c)

    def _make_screen(self) -> tuple[int, int]:
        p, c = self.p, self.client
        width, height = self.config.screen_pixels
        # PyBullet makes textures from files only, and its window reads the file again when it draws
        self._folder = tempfile.TemporaryDirectory(prefix="teachbot-screen-")
        blank = Path(self._folder.name) / "screen.png"
        plt.imsave(blank, np.zeros((height, width, 3)))
        texture = p.loadTexture(str(blank), physicsClientId=c)
        corners = screen_corners(self.config)
        centre = corners.mean(axis=0)
        # both faces, so the image reads the right way round from the teacher's side
        shape = p.createVisualShape(p.GEOM_MESH, vertices=(corners - centre).tolist(),
                                    indices=[0, 1, 2, 0, 2, 3, 0, 2, 1, 0, 3, 2],
                                    uvs=[[0, 0], [1, 0], [1, 1], [0, 1]], physicsClientId=c)  # row 0 on top
        body = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=shape,
                                 basePosition=centre.tolist(), physicsClientId=c)
        p.changeVisualShape(body, -1, textureUniqueId=texture, rgbaColor=[1, 1, 1, 1], specularColor=[0, 0, 0],
                            physicsClientId=c)
        return body, texture

    def _remove(self, items: list[int]) -> None:
        for item in items:
            if item >= 0:
                self.p.removeUserDebugItem(item, physicsClientId=self.client)
        items.clear()
