"""The simulated workcell: one PyBullet world per instance (§5.2.1, Figs 5-1 to 5-3).

Holds the robot table (z = 0), the A465, the platform and the objects of a
:class:`~teachbot.hardware.scene.Scene`, support blocks under raised objects and
the bottle's beads (rigid bodies; a still container and the beads in it are put to
sleep until something touches them, :meth:`Workcell.rest_still_containers`). It owns
simulated time: :meth:`advance` runs control periods (default 50 Hz) of ``substeps``
physics steps each and calls the registered controllers once per period. Headless (``p.DIRECT``) unless ``gui=True``; every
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
from teachbot.hardware.quiet import import_pybullet, silenced_fds
from teachbot.hardware.safety import start_configuration
from teachbot.hardware.scene import PLATFORM_TOP_Z, Scene, SceneObject, platform_object
from teachbot.hardware.window import WindowConfig, WorkcellWindow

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
    # Free objects and beads as plain rigid bodies (maximal coordinates): their contacts are
    # solved by the fast rigid-body solver instead of the articulated one.
    maximal_coordinates: bool = True
    # Contact points are kept up to this separation (PyBullet's default, 20 mm, makes every
    # bead's box overlap most of the others in the bottle).
    contact_breaking_threshold: float = 0.005
    # A container standing still, out of the gripper's reach, with slow beads inside it is put
    # to sleep with its beads (Bullet's own sleeping never triggers: a bead pile keeps creeping);
    # anything that touches it wakes it again. Checked every ``rest_check_periods`` control periods.
    rest_beads: bool = True
    rest_check_periods: int = 5
    rest_bead_speed: float = 0.03  # m/s
    gravity: float = -9.81
    gui: bool = False
    window: WindowConfig = WindowConfig()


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
        self.window = WorkcellWindow(p, c, shown=self.config.gui, config=self.config.window)
        with silenced_fds():
            self.window.set_up()
        p.setTimeStep(self.config.timestep, physicsClientId=c)
        p.setGravity(0, 0, self.config.gravity, physicsClientId=c)
        p.setPhysicsEngineParameter(numSolverIterations=self.config.solver_iterations,
                                    contactBreakingThreshold=self.config.contact_breaking_threshold, physicsClientId=c)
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
        self._periods = 0
        self._still_checks: dict[int, int] = {}  # container uid -> consecutive still checks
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
        self._still_checks = {}
        self.scene = scene
        has_platform = any(o.model == "platform" for o in scene.objects)
        objects = list(scene.objects)
        if not has_platform:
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
        start, verdict = start_configuration(scene.robot_start)
        if start is None:
            raise TeachbotError(f"the scene's start pose (robot_start) is not safe for the arm: {verdict.reason}.")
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
                                baseOrientation=list(rot.as_quat()),
                                useMaximalCoordinates=self.config.maximal_coordinates, physicsClientId=c)
        p.changeDynamics(uid, -1, lateralFriction=spec.friction, frictionAnchor=True,
                         spinningFriction=spec.spinning_friction,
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
            uid = p.createMultiBody(0.002, shape, visual, basePosition=pos,
                                    useMaximalCoordinates=self.config.maximal_coordinates, physicsClientId=c)
            # a little rolling resistance: else a bead rolls round a container's wall for ever
            p.changeDynamics(uid, -1, lateralFriction=0.3, rollingFriction=0.0001, spinningFriction=0.0001,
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

    def finger_touches(self, link: int) -> bool:
        """Whether the finger ``link`` touches anything but the robot itself."""
        contacts = self.p.getContactPoints(bodyA=self.robot, linkIndexA=link, physicsClientId=self.client)
        return any(cp[2] != self.robot for cp in contacts)

    def held_body(self) -> Body | None:
        """The object both fingers touch, if any."""
        for body in self.bodies:
            if not body.spec.fixed and all(self.touching(body)):
                return body
        return None

    def support_force(self, body: Body) -> float:
        """How much of ``body``'s load something other than the hand carries: the sum of the
        normal forces (N) of its contacts with the platform, supports and other objects (beads
        inside it excluded). It stands in for the drop in load a wrist force sensor reads when a
        held object touches down."""
        p, c = self.p, self.client
        beads = set(self.beads)
        return float(sum(cp[9] for cp in p.getContactPoints(bodyA=body.uid, physicsClientId=c)
                         if cp[2] != self.robot and cp[2] not in beads))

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
        self._periods += 1
        if self.beads and self.config.rest_beads and self._periods % self.config.rest_check_periods == 0:
            self.rest_still_containers()

    # ------------------------------------------------------------------ sleeping beads

    def _bead_states(self) -> tuple[np.ndarray, np.ndarray]:
        p, c = self.p, self.client
        pos = np.array([p.getBasePositionAndOrientation(u, physicsClientId=c)[0] for u in self.beads])
        vel = np.array([p.getBaseVelocity(u, physicsClientId=c)[0] for u in self.beads])
        return pos, vel

    def _inside(self, body: Body, positions: np.ndarray) -> np.ndarray:
        pose = self.object_pose(body)
        local = Rotation.from_quat(pose[3:7]).inv().apply(positions - np.asarray(pose[:3]))
        radius = body.spec.footprint[0] / 2
        return (np.hypot(local[:, 0], local[:, 1]) < radius) & (local[:, 2] > -0.005) & (local[:, 2] < body.spec.height + 0.01)

    def _untouched_and_still(self, body: Body) -> bool:
        p, c = self.p, self.client
        linear, angular = p.getBaseVelocity(body.uid, physicsClientId=c)
        if np.linalg.norm(linear) > 0.005 or np.linalg.norm(angular) > 0.05:
            return False
        return not p.getClosestPoints(self.robot, body.uid, 0.03, physicsClientId=c)

    def rest_still_containers(self) -> list[str]:
        """Put each bead container (bottle, cup) to sleep with the beads inside it when it has
        stood still, out of the robot's reach, with only slow beads in it for three checks in a
        row. Returns the models put to sleep now. Sleeping bodies keep their poses; Bullet wakes
        the group as soon as an awake body (a finger, a falling bead) touches one of them."""
        p, c = self.p, self.client
        rested: list[str] = []
        positions = velocities = None
        for body in self.bodies:
            if body.spec.model not in ("bottle", "cup"):
                continue
            linear, angular = p.getBaseVelocity(body.uid, physicsClientId=c)
            if linear == (0.0, 0.0, 0.0) and angular == (0.0, 0.0, 0.0):
                self._still_checks[body.uid] = 0  # asleep already
                continue
            if positions is None:
                positions, velocities = self._bead_states()
            inside = self._inside(body, positions)
            still = self._untouched_and_still(body) and bool(
                np.all(np.linalg.norm(velocities[inside], axis=1) < self.config.rest_bead_speed))
            count = self._still_checks.get(body.uid, 0) + 1 if still else 0
            self._still_checks[body.uid] = count
            if count >= 3:
                for index in np.flatnonzero(inside):
                    p.changeDynamics(self.beads[index], -1, activationState=p.ACTIVATION_STATE_SLEEP, physicsClientId=c)
                p.changeDynamics(body.uid, -1, activationState=p.ACTIVATION_STATE_SLEEP, physicsClientId=c)
                self._still_checks[body.uid] = 0
                rested.append(body.spec.model)
        return rested

    def asleep(self, uid: int) -> bool:
        """Whether a free body sleeps (Bullet zeroes a sleeping body's velocities)."""
        linear, angular = self.p.getBaseVelocity(uid, physicsClientId=self.client)
        return linear == (0.0, 0.0, 0.0) and angular == (0.0, 0.0, 0.0)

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
                with silenced_fds():  # the GUI's threads report their shutdown from C
                    self.p.disconnect(physicsClientId=self.client)
            except Exception:  # noqa: BLE001 - already gone
                pass
            self.client = -1
            self._tmp.cleanup()

    def __enter__(self) -> Workcell:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
