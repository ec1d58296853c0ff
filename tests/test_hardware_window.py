"""The --gui window: its camera on the teacher's side, what it draws, and no C output in the terminal.

No test needs a display: the camera is checked against PyBullet's own view matrix, the drawings
are computed as lines, and the set-up calls are checked on a recorder of PyBullet calls."""

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pybullet as p

from teachbot.hardware.models import PLATFORM_SIZE, PLATFORM_TOP_Z, PLATFORM_XY
from teachbot.hardware.window import (
    AXIS_COLOURS,
    WindowConfig,
    WorkcellWindow,
    camera_eye,
    object_frame_lines,
    path_lines,
    screen_corners,
)


def test_the_camera_stands_on_the_teachers_side_and_looks_at_the_platform():
    cfg = WindowConfig()
    view = np.array(p.computeViewMatrixFromYawPitchRoll(list(cfg.camera_target), cfg.camera_distance,
                                                        cfg.camera_yaw, cfg.camera_pitch, 0, 2)).reshape(4, 4).T
    eye = -view[:3, :3].T @ view[:3, 3]  # PyBullet's own camera position
    assert np.allclose(camera_eye(cfg), eye, atol=1e-6)
    far_edge = PLATFORM_XY[0] + PLATFORM_SIZE[0] / 2
    assert eye[0] > far_edge and abs(eye[1]) < 0.05 and eye[2] > PLATFORM_TOP_Z + 0.3  # across from the arm, above
    tx, ty, _ = cfg.camera_target
    assert abs(tx - PLATFORM_XY[0]) < PLATFORM_SIZE[0] / 2 and abs(ty) < PLATFORM_SIZE[1] / 2
    assert np.linalg.norm(eye - np.array(cfg.camera_target)) < 2.0  # not the default 5 m away


def test_object_frames_are_the_objects_axes():
    quarter = (0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4))  # 90° about z
    lines = object_frame_lines([(0.6, 0.2, 0.1, *quarter)], 0.1)
    assert len(lines) == 3
    (o1, x_end, x_rgb), (_, y_end, _), (_, z_end, z_rgb) = lines
    assert np.allclose(o1, (0.6, 0.2, 0.1))
    assert np.allclose(x_end, (0.6, 0.3, 0.1)) and np.allclose(y_end, (0.5, 0.2, 0.1))  # x along world +y
    assert np.allclose(z_end, (0.6, 0.2, 0.2)) and x_rgb == AXIS_COLOURS[0] and z_rgb == AXIS_COLOURS[2]


def test_the_task_path_is_drawn_end_to_end_in_few_segments():
    positions = np.column_stack([np.linspace(0.3, 0.7, 1001), np.zeros(1001), np.full(1001, 0.2)])
    lines = path_lines(positions, 300)
    assert len(lines) <= 300
    assert np.allclose(lines[0][0], positions[0]) and np.allclose(lines[-1][1], positions[-1])
    assert all(np.allclose(a[1], b[0]) for a, b in zip(lines, lines[1:]))  # connected
    assert path_lines(positions[:1], 300) == []


class _Recorder:
    """Records PyBullet calls (no display here); constants are PyBullet's own."""

    def __init__(self):
        self.calls = []

    def __getattr__(self, name):
        if name.isupper():
            return getattr(p, name)
        return lambda *args, **kwargs: self.calls.append((name, args, kwargs)) or len(self.calls)


def test_a_shown_window_hides_the_panels_and_places_the_camera():
    rec = _Recorder()
    WorkcellWindow(rec, 0, shown=True).set_up()
    configured = {args[0]: args[1] for name, args, _ in rec.calls if name == "configureDebugVisualizer"}
    assert configured[p.COV_ENABLE_GUI] == 0 and configured[p.COV_ENABLE_SHADOWS] == 0
    camera = [args for name, args, _ in rec.calls if name == "resetDebugVisualizerCamera"]
    cfg = WindowConfig()
    assert camera == [(cfg.camera_distance, cfg.camera_yaw, cfg.camera_pitch, list(cfg.camera_target))]
    rec.calls.clear()
    WorkcellWindow(rec, 0, shown=False).set_up()  # headless: nothing is asked of PyBullet
    assert rec.calls == []


def test_drawings_replace_the_previous_ones():
    class Obj:
        def __init__(self, name, x):
            self.name, self.pose, self.height = name, (x, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0), 0.02

    rec = _Recorder()
    window = WorkcellWindow(rec, 0, shown=True)
    window.show_objects([Obj("knife", 0.6), Obj(None, 0.7)])
    lines = [args for name, args, _ in rec.calls if name == "addUserDebugLine"]
    texts = [args[0] for name, args, _ in rec.calls if name == "addUserDebugText"]
    assert len(lines) == 6 and texts == ["knife", "(unnamed)"]
    assert np.allclose(lines[0][0], (0.6, 0.0, 0.12))  # on the object's top
    window.show_objects([Obj("fork", 0.5)])
    removed = [args[0] for name, args, _ in rec.calls if name == "removeUserDebugItem"]
    assert len(removed) == 8  # the six axes and two names drawn before
    window.show_path(np.array([[0.3, 0.0, 0.2], [0.4, 0.0, 0.2], [0.5, 0.1, 0.2]]))
    assert sum(1 for name, *_ in rec.calls if name == "addUserDebugLine") == 6 + 3 + 2


def test_a_gui_session_keeps_c_output_off_the_terminal_but_not_pythons():
    script = textwrap.dedent("""
        import os, sys
        from teachbot.hardware.quiet import divert_c_output
        divert_c_output()
        os.write(1, b"from C on 1\\n"); os.write(2, b"from C on 2\\n")
        print("from Python"); print("warning from Python", file=sys.stderr)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60,
                          cwd=Path(__file__).resolve().parents[1])
    assert done.returncode == 0, done.stderr
    assert done.stdout == "from Python\n" and done.stderr == "warning from Python\n"


def test_the_camera_screen_stands_outside_the_platform_facing_the_teachers_camera():
    cfg = WindowConfig()
    corners = screen_corners(cfg)
    centre, eye = corners.mean(axis=0), camera_eye(cfg)
    normal = np.cross(corners[1] - corners[0], corners[3] - corners[0])
    assert np.dot(normal, eye - centre) > 0  # its front to the teacher
    assert np.allclose(corners[3] - corners[0], [0, 0, cfg.screen_size[1]])  # upright
    assert np.isclose(np.linalg.norm(corners[1] - corners[0]), cfg.screen_size[0])
    low_x = PLATFORM_XY[0] - PLATFORM_SIZE[0] / 2
    assert np.all(corners[:, 0] < low_x)  # behind the platform's near edge: never in the arm's work
    forward = np.asarray(cfg.camera_target) - eye
    angle = np.degrees(np.arccos(np.dot(forward, centre - eye) / np.linalg.norm(forward) / np.linalg.norm(centre - eye)))
    assert angle < 35  # within the window's view (seen in a screenshot of the window under Xvfb)


def _look(client, eye, at):
    view = p.computeViewMatrix(list(eye), list(at), [0, 0, 1], physicsClientId=client)
    proj = p.computeProjectionMatrixFOV(30, 4 / 3, 0.05, 5, physicsClientId=client)
    image = p.getCameraImage(160, 120, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=client)
    return np.asarray(image[2], dtype=np.uint8).reshape(120, 160, 4)[:, :, :3].astype(int)


def test_the_camera_screen_is_in_the_workcell_except_while_the_robots_camera_looks():
    client = p.connect(p.DIRECT)  # the screen is a body the tiny renderer sees too (its texture: black)
    try:
        cfg = WindowConfig()
        window = WorkcellWindow(p, client, shown=True, config=cfg)
        window.show_camera_image(np.ones((240, 320, 3)))
        eye, centre = camera_eye(cfg), screen_corners(cfg).mean(axis=0)
        dark = lambda image: int((image.sum(axis=2) < 60).sum())  # noqa: E731 - the screen against the sky
        shown = dark(_look(client, eye, centre))
        assert shown > 500
        with window.out_of_sight():  # as VisionAgent.render takes an image
            assert dark(_look(client, eye, centre)) == 0
        assert dark(_look(client, eye, centre)) == shown  # back where it was
        body = window._screen[0]
        assert p.getCollisionShapeData(body, -1, physicsClientId=client) == ()  # nothing can touch it
    finally:
        p.disconnect(client)


def test_the_camera_image_goes_to_the_screen_row_by_row_at_the_screens_size():
    rec = _Recorder()
    cfg = WindowConfig(screen_pixels=(4, 3))
    window = WorkcellWindow(rec, 0, shown=True, config=cfg)
    image = np.zeros((6, 8, 3))
    image[:2] = (1.0, 0.0, 0.0)  # the top third red
    window.show_camera_image(image)
    (args, kwargs), = [(a, k) for name, a, k in rec.calls if name == "changeTexture"]
    pixels = np.array(args[1]).reshape(3, 4, 3)
    assert args[2:] == (4, 3) and (pixels[0] == (255, 0, 0)).all() and (pixels[1:] == 0).all()
    shape, = [k for name, a, k in rec.calls if name == "createVisualShape"]
    corners = np.array(shape["vertices"])
    assert [corners[i][2] > 0 for i in range(4)] == [False, False, True, True]
    assert [uv[1] for uv in shape["uvs"]] == [0, 0, 1, 1]  # the texture's first row at the top (GUI renderer)


def test_a_headless_window_makes_no_screen():
    rec = _Recorder()
    window = WorkcellWindow(rec, 0, shown=False)
    window.show_camera_image(np.zeros((4, 4, 3)))
    with window.out_of_sight():
        pass
    assert rec.calls == []
