"""The simulated workcell: one PyBullet world per instance (§5.2.1, Figs 5-1 to 5-3).

Holds the robot table (z = 0), the A465, the platform and the objects of a
:class:`~teachbot.hardware.scene.Scene`, support blocks under raised objects and
the bottle's beads. It owns simulated time: :meth:`advance` runs control periods
(default 50 Hz) of ``substeps`` physics steps each and calls the registered
controllers once per period. Headless (``p.DIRECT``) unless ``gui=True``; every
PyBullet call carries this instance's client id, so several workcells coexist.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.errors import TeachbotError
from teachbot.hardware import a465, models
from teachbot.hardware import kinematics as kin
from teachbot.hardware.quiet import import_pybullet, silenced_fds
from teachbot.hardware.scene import PLATFORM_TOP_Z, Scene, SceneObject

Controller = Callable[[float], None]


@dataclass
class Body:
    """An object body of the current scene."""

    uid: int
    scene_object: SceneObject
    spec: models.ModelSpec


@dataclass(frozen=True)
class WorkcellConfig:
    timestep: float = 1.0 / 250.0
    substeps: int = 5  # physics steps per control period (50 Hz)
    beads: int = 100
    solver_iterations: int = 15
    gravity: float = -9.81
    gui: bool = False


class Workcell:
    """A PyBullet world with the arm and a scene's objects."""

    def __init__(self, config: WorkcellConfig | None = None, scene: Scene | None = None) -> None:
        self.config = config or WorkcellConfig()
        self.p = import_pybullet()
        p = self.p
        with silenced_fds():
            self.client = p.connect(p.GUI if self.config.gui else p.DIRECT)
        if self.client < 0:
            raise TeachbotError("the simulator could not start.")
        c = self.client
        p.setTimeStep(self.config.timestep, physicsClientId=c)
        p.setGravity(0, 0, self.config.gravity, physicsClientId=c)
        p.setPhysicsEngineParameter(numSolverIterations=self.config.solver_iterations, physicsClientId=c)
        self._tmp = tempfile.TemporaryDirectory(prefix="teachbot-urdf-")
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        self.floor = p.createMultiBody(0, plane, physicsClientId=c)
        urdf = a465.write_urdf(self._tmp.name)
        with silenced_fds():
            self.robot = p.loadURDF(str(urdf), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        self.links = {p.getJointInfo(self.robot, i, physicsClientId=c)[12].decode(): i
                      for i in range(p.getNumJoints(self.robot, physicsClientId=c))}
        self.arm_joints = [self.links[n] for n in a465.ARM_LINKS]
        self.finger_joints = [self.links["finger_left"], self.links["finger_right"]]
        for link in self.finger_joints:
            p.changeDynamics(self.robot, link, lateralFriction=models.GRIP_FRICTION, frictionAnchor=True,
                             spinningFriction=0.002, physicsClientId=c)
        self.time = 0.0
        self.bodies: list[Body] = []
        self.scenery: list[int] = []  # platform and supports
        self.beads: list[int] = []
        self.controllers: list[Controller] = []
        self._substep_hooks: list[Callable[[], None]] = []
        self._load_hooks: list[Callable[[], None]] = []
        self.scene: Scene | None = None
        if scene is not None:
            self.load(scene)

    # ------------------------------------------------------------------ scene

    def load(self, scene: Scene) -> None:
        """Replace the objects with ``scene``'s and put the arm at its start pose."""
        p, c = self.p, self.client
        with silenced_fds():
            for uid in sorted({b.uid for b in self.bodies} | set(self.scenery) | set(self.beads)):
                p.removeBody(uid, physicsClientId=c)
        self.bodies, self.scenery, self.beads = [], [], []
        self.scene = scene
        has_platform = any(o.model == "platform" for o in scene.objects)
        objects = list(scene.objects)
        if not has_platform:
            from teachbot.hardware.scene import platform_object

            objects.insert(0, platform_object())
        for obj in objects:
            try:
                spec = models.model_spec(obj.model)
            except ValueError:
                raise TeachbotError(f"the scene holds a '{obj.model}', which the workcell does not know.") from None
            uid = self._create(spec, obj.pose)
            if spec.model == "platform":
                self.scenery.append(uid)
                self.bodies.append(Body(uid, obj, spec))
                continue
            self.bodies.append(Body(uid, obj, spec))
            raise_by = obj.pose[2] - PLATFORM_TOP_Z
            if raise_by > 0.003:
                support = models.support_spec(spec.footprint, raise_by)
                pose = (obj.pose[0], obj.pose[1], PLATFORM_TOP_Z, *obj.pose[3:])
                self.scenery.append(self._create(support, pose))
        bottle = self.body("bottle")
        if bottle is not None and self.config.beads > 0:
            self._fill_beads(bottle, self.config.beads)
        start = kin.inverse_kinematics(scene.robot_start, near=(0.0, 0.3, 1.2, 0.0, 0.4, 0.0))
        if start is None:
            raise TeachbotError("the arm cannot reach the scene's start pose.")
        self.reset_arm(start)
        if self.beads:
            self.settle(0.6)
        for hook in self._load_hooks:
            hook()

    def add_load_hook(self, hook: Callable[[], None]) -> None:
        """``hook()`` runs after every :meth:`load` (the arm agent resynchronises its command)."""
        self._load_hooks.append(hook)

    def _create(self, spec: models.ModelSpec, pose) -> int:
        p, c = self.p, self.client
        kinds = {"box": p.GEOM_BOX, "cylinder": p.GEOM_CYLINDER, "sphere": p.GEOM_SPHERE}
        com = np.asarray(spec.centre_of_mass)

        def arrays(parts):
            shape, half, radius, length, pos, orn, rgba = [], [], [], [], [], [], []
            for part in parts:
                shape.append(kinds[part.kind])
                half.append(list(part.size) if part.kind == "box" else [0, 0, 0])
                radius.append(part.size[0] if part.kind != "box" else 0.0)
                length.append(part.size[1] if part.kind == "cylinder" else 0.0)
                pos.append(list(np.asarray(part.position) - com))
                orn.append(list(Rotation.from_euler("z", part.yaw).as_quat()))
                rgba.append(list(part.rgba))
            return shape, half, radius, length, pos, orn, rgba

        collide = [q for q in spec.parts if q.collide][:16]
        shape, half, radius, length, pos, orn, _ = arrays(collide)
        col = p.createCollisionShapeArray(shapeTypes=shape, halfExtents=half, radii=radius, lengths=length,
                                          collisionFramePositions=pos, collisionFrameOrientations=orn, physicsClientId=c)
        shape, half, radius, length, pos, orn, rgba = arrays(spec.parts[:16])
        vis = p.createVisualShapeArray(shapeTypes=shape, halfExtents=half, radii=radius, lengths=length,
                                       visualFramePositions=pos, visualFrameOrientations=orn, rgbaColors=rgba,
                                       physicsClientId=c)
        rot = Rotation.from_quat(pose[3:7])
        centre = np.asarray(pose[:3]) + rot.apply(com)
        uid = p.createMultiBody(0.0 if spec.fixed else spec.mass, col, vis, basePosition=list(centre),
                                baseOrientation=list(rot.as_quat()), physicsClientId=c)
        p.changeDynamics(uid, -1, lateralFriction=spec.friction, frictionAnchor=True, spinningFriction=0.002,
                         rollingFriction=0.0, physicsClientId=c)
        if not spec.fixed:  # resting objects sleep until touched: ~3x faster stepping
            p.changeDynamics(uid, -1, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING, physicsClientId=c)
        return uid

    def _fill_beads(self, bottle: Body, count: int) -> None:
        p, c = self.p, self.client
        r = models.BEAD_RADIUS
        shape = p.createCollisionShape(p.GEOM_SPHERE, radius=r, physicsClientId=c)
        visual = p.createVisualShape(p.GEOM_SPHERE, radius=r, rgbaColor=[0.15, 0.35, 0.85, 1], physicsClientId=c)
        inner = models.BOTTLE_RADIUS - models.BOTTLE_WALL - r - 0.001
        spacing = 2 * r + 0.0008
        layer = [(x, y) for x in np.arange(-inner, inner + 1e-9, spacing) for y in np.arange(-inner, inner + 1e-9, spacing)
                 if x * x + y * y <= inner * inner]
        base = np.asarray(bottle.scene_object.pose[:3])
        positions = []
        level = 0
        while len(positions) < count:
            z = 0.004 + r + 0.001 + level * spacing
            for x, y in layer:
                if len(positions) < count:
                    positions.append([base[0] + x + (level % 2) * 0.0004, base[1] + y, base[2] + z])
            level += 1
        for pos in positions:
            uid = p.createMultiBody(0.002, shape, visual, basePosition=pos, physicsClientId=c)
            p.changeDynamics(uid, -1, lateralFriction=0.3, rollingFriction=0.0, spinningFriction=0.0,
                             activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING, physicsClientId=c)
            self.beads.append(uid)

    # ------------------------------------------------------------------ arm state

    def reset_arm(self, joints) -> None:
        """Place the arm at ``joints`` (scene set-up only; motion goes through the arm agent)."""
        p, c = self.p, self.client
        for j, q in zip(self.arm_joints, joints):
            p.resetJointState(self.robot, j, float(q), 0.0, physicsClientId=c)
        for j in self.finger_joints:
            p.resetJointState(self.robot, j, 0.0, 0.0, physicsClientId=c)
        p.setJointMotorControlArray(self.robot, self.arm_joints, p.POSITION_CONTROL, targetPositions=list(joints),
                                    forces=[800, 800, 500, 120, 120, 60], physicsClientId=c)
        p.setJointMotorControlArray(self.robot, self.finger_joints, p.POSITION_CONTROL, targetPositions=[0, 0],
                                    forces=[20, 20], physicsClientId=c)

    def joint_positions(self) -> np.ndarray:
        states = self.p.getJointStates(self.robot, self.arm_joints, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def finger_positions(self) -> np.ndarray:
        states = self.p.getJointStates(self.robot, self.finger_joints, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def link_pose(self, name: str) -> tuple[float, ...]:
        state = self.p.getLinkState(self.robot, self.links[name], computeForwardKinematics=True,
                                    physicsClientId=self.client)
        return (*state[4], *state[5])

    # ------------------------------------------------------------------ objects

    def body(self, name_or_model: str) -> Body | None:
        for b in self.bodies:
            if b.scene_object.name == name_or_model:
                return b
        for b in self.bodies:
            if b.scene_object.model == name_or_model:
                return b
        return None

    def object_pose(self, body: Body) -> tuple[float, ...]:
        """Ground-truth pose of ``body``'s frame (bottom centre): for tests and benchmarks only."""
        pos, orn = self.p.getBasePositionAndOrientation(body.uid, physicsClientId=self.client)
        rot = Rotation.from_quat(orn)
        frame = np.asarray(pos) - rot.apply(body.spec.centre_of_mass)
        return (*map(float, frame), *map(float, orn))

    def touching(self, body: Body) -> tuple[bool, bool]:
        """Whether the left and the right finger touch ``body``."""
        p, c = self.p, self.client
        left = bool(p.getContactPoints(self.robot, body.uid, self.links["finger_left"], -1, physicsClientId=c))
        right = bool(p.getContactPoints(self.robot, body.uid, self.links["finger_right"], -1, physicsClientId=c))
        return left, right

    def beads_in(self, model: str = "cup") -> int:
        """Beads inside the ``model`` body's cylinder (the pour's measure)."""
        target = self.body(model)
        if target is None:
            return 0
        pose = self.object_pose(target)
        rot = Rotation.from_quat(pose[3:7])
        radius = target.spec.footprint[0] / 2
        count = 0
        for uid in self.beads:
            pos, _ = self.p.getBasePositionAndOrientation(uid, physicsClientId=self.client)
            local = rot.inv().apply(np.asarray(pos) - np.asarray(pose[:3]))
            if math.hypot(local[0], local[1]) < radius and -0.005 < local[2] < target.spec.height + 0.01:
                count += 1
        return count

    # ------------------------------------------------------------------ time

    @property
    def control_period(self) -> float:
        return self.config.timestep * self.config.substeps

    def add_controller(self, controller: Controller, first: bool = False) -> None:
        """``controller(t)`` runs at the start of every control period, in order of registration
        (``first`` puts it before the others: command sources run before the arm's motion control)."""
        if first:
            self.controllers.insert(0, controller)
        else:
            self.controllers.append(controller)

    def step_period(self) -> None:
        for controller in list(self.controllers):
            controller(self.time)
        for _ in range(self.config.substeps):
            for hook in self._substep_hooks:
                hook()
            self.p.stepSimulation(physicsClientId=self.client)
            self.time += self.config.timestep

    def add_substep_hook(self, hook: Callable[[], None]) -> None:
        """``hook()`` runs before every physics step (the arm's joint interpolation)."""
        self._substep_hooks.append(hook)

    def advance(self, seconds: float) -> None:
        periods = max(0, int(round(seconds / self.control_period)))
        for _ in range(periods):
            self.step_period()

    def settle(self, seconds: float) -> None:
        """Let the objects come to rest (physics only; the time still counts)."""
        steps = int(round(seconds / self.config.timestep))
        for _ in range(steps):
            self.p.stepSimulation(physicsClientId=self.client)
            self.time += self.config.timestep

    def close(self) -> None:
        if self.client >= 0:
            try:
                self.p.disconnect(physicsClientId=self.client)
            except Exception:  # noqa: BLE001 - already gone
                pass
            self.client = -1
            self._tmp.cleanup()

    def __enter__(self) -> Workcell:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
