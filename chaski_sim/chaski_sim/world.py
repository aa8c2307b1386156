"""The two-arm Barrett workcell in PyBullet: layout, bodies, grasps and the end-of-run world check.

Everything is in one DIRECT-mode physics client per :class:`World` (no display needed). Arms are
position-controlled and collide with nothing (a grasp is a fixed constraint between the hand's
tool point and the ball, and the hand-over needs both hands at one point); balls collide with the
table, the bins and each other, and fall into a bin when released above it.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from chaski_core.errors import ChaskiError

__all__ = [
    "DT",
    "BALL_RADIUS",
    "ArmLayout",
    "Layout",
    "World",
    "quiet_fds",
    "urdf_path",
    "pb",
]

DT = 1.0 / 240.0  # physics step (s)
BALL_RADIUS = 0.03
BIN_HALF = 0.13  # a ball whose centre is this close to a bin's centre (x and y) and low is in it
ARM_JOINTS = 7
# Elbow-up rest posture the IK pulls towards (j1 is replaced by the direction of the target).
REST = (0.0, 0.6, 0.0, 1.9, 0.0, 0.6, 0.0)
HOME_OFFSET = (0.40, 0.0, 0.30)
# The left arm's hand-over posture (tool at the meeting point, hand pointing at the right arm);
# the right arm's is its mirror image.
HANDOVER_POSE = (0.24, 1.54, -1.54, 2.46, 0.05, -0.65, -0.07)  # home tool point relative to the base, in front of the arm


def urdf_path(name: str) -> Path:
    """A URDF shipped with the package (also installed to share/chaski_sim/urdf)."""
    path = Path(__file__).with_name("urdf") / name
    if not path.is_file():
        raise ChaskiError(f"chaski_sim: missing model file {path}")
    return path


@contextmanager
def quiet_fds() -> Iterator[None]:
    """Send file descriptors 1 and 2 to /dev/null: PyBullet's C code prints there directly."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


with quiet_fds():
    import pybullet as pb
    import pybullet_data
    from pybullet_utils.bullet_client import BulletClient


Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ArmLayout:
    """Where one arm stands and where its own things are (x forward, y to the left, z up; metres)."""

    name: str
    base: tuple[float, float]
    bin: tuple[float, float]
    striped: tuple[float, float]  # the striped ball's place in the arm's private area
    stand: tuple[float, float]  # where pick_striped sets it down, ready to hand over
    side: float  # +1 for the arm on the left (+y), -1 on the right
    colour: tuple[float, float, float, float]


@dataclass(frozen=True)
class Layout:
    """The workcell: two arms facing +x side by side, four shared ball locations between them."""

    arms: Mapping[str, ArmLayout]
    locations: Mapping[int, tuple[float, float]]
    meet: Vec3  # the hand-over point, midway between the arms

    @staticmethod
    def for_agents(agents: Sequence[str]) -> Layout:
        """The paper's workcell with the plan's first agent as the left arm and its second as the right."""
        if len(agents) != 2:
            raise ChaskiError(f"the Barrett workcell has two arms; the plan has {len(agents)} agents {list(agents)}")
        left, right = agents
        arms = {
            left: ArmLayout(left, (0.0, 0.35), (-0.12, 0.78), (0.42, 0.74), (0.26, 0.56), 1.0, (0.55, 0.70, 0.95, 1)),
            right: ArmLayout(right, (0.0, -0.35), (-0.12, -0.78), (0.42, -0.74), (0.26, -0.56), -1.0, (0.98, 0.68, 0.40, 1)),
        }
        # Locations 1 and 2 are nearer the left arm, 3 and 4 nearer the right one.
        locations = {1: (0.40, 0.17), 2: (0.55, 0.06), 3: (0.55, -0.06), 4: (0.40, -0.17)}
        return Layout(arms, locations, (0.40, 0.0, 0.35))

    def owner_arm(self, ball: str) -> str | None:
        """The arm whose private area a striped ball comes from (None for a shared ball)."""
        return ball.removeprefix("striped_") if ball.startswith("striped_") else None


@dataclass
class Arm:
    """One arm's body in the world."""

    layout: ArmLayout
    body: int
    joints: list[int]
    tool: int
    lower: list[float]
    upper: list[float]
    held: str | None = None
    constraint: int | None = None
    targets: list[float] = field(default_factory=list)


class World:
    """The physics of the workcell: bodies, the clock of simulated time, grasps and the world check."""

    def __init__(self, layout: Layout) -> None:
        self.layout = layout
        with quiet_fds():
            self.p: Any = BulletClient(connection_mode=pb.DIRECT)
            self.p.setAdditionalSearchPath(pybullet_data.getDataPath())
            self.p.setGravity(0, 0, -9.81)
            self.p.setTimeStep(DT)
            self.plane = self.p.loadURDF("plane.urdf")
            self.arms: dict[str, Arm] = {name: self._load_arm(a) for name, a in layout.arms.items()}
            self.kin: Any = BulletClient(connection_mode=pb.DIRECT)
            self.kin_bodies = {
                name: int(self.kin.loadURDF(str(urdf_path("wam7.urdf")), [*a.base, 0.0], useFixedBase=True))
                for name, a in layout.arms.items()
            }
            self.bins = {name: self._load_bin(a) for name, a in layout.arms.items()}
            self.balls: dict[str, int] = {}
            for k, (x, y) in sorted(layout.locations.items()):
                self.balls[f"ball{k}"] = self.p.loadURDF(str(urdf_path("ball.urdf")), [x, y, BALL_RADIUS])
            for name, a in layout.arms.items():
                self.balls[f"striped_{name}"] = self.p.loadURDF(str(urdf_path("striped_ball.urdf")), [*a.striped, BALL_RADIUS])
        for body in self.balls.values():
            self.p.changeDynamics(body, -1, rollingFriction=0.002, spinningFriction=0.002, lateralFriction=0.8)
        self.steps = 0
        self.home: dict[str, list[float]] = {}
        for arm in self.arms.values():
            q = self.solve_ik(arm.layout.name, self.home_point(arm.layout.name), down=True)
            self.reset_joints(arm.layout.name, q)
            self.home[arm.layout.name] = q
        self.initial = {name: self.ball_position(name) for name in self.balls}

    # -- building -------------------------------------------------------------------------------

    def _load_arm(self, a: ArmLayout) -> Arm:
        body = self.p.loadURDF(str(urdf_path("wam7.urdf")), [*a.base, 0.0], useFixedBase=True)
        joints, lower, upper, tool = [], [], [], -1
        for j in range(self.p.getNumJoints(body)):
            info = self.p.getJointInfo(body, j)
            if info[2] == pb.JOINT_REVOLUTE:
                joints.append(j)
                lower.append(info[8])
                upper.append(info[9])
            if info[12].decode() == "tool":
                tool = j
        # Arms collide with nothing: grasps are constraints and the hand-over puts both hands at one point.
        for link in range(-1, self.p.getNumJoints(body)):
            self.p.setCollisionFilterGroupMask(body, link, 0, 0)
        shell = {1, 4, 2, 6}  # shoulder_yaw, forearm, upper_arm, wrist_pitch carry the arm's colour
        for link in range(self.p.getNumJoints(body)):
            if link in shell:
                self.p.changeVisualShape(body, link, rgbaColor=list(a.colour))
        arm = Arm(a, body, joints, tool, lower, upper)
        return arm

    def _load_bin(self, a: ArmLayout) -> int:
        return int(self.p.loadURDF("tray/traybox.urdf", [*a.bin, 0.0], globalScaling=0.5, useFixedBase=True))

    # -- state ----------------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated seconds since the world was built."""
        return self.steps * DT

    def step(self) -> None:
        self.p.stepSimulation()
        self.steps += 1

    def home_point(self, arm: str) -> Vec3:
        a = self.layout.arms[arm]
        return (a.base[0] + HOME_OFFSET[0], a.base[1] + HOME_OFFSET[1], HOME_OFFSET[2])

    def joint_positions(self, arm: str) -> list[float]:
        a = self.arms[arm]
        return [s[0] for s in self.p.getJointStates(a.body, a.joints)]

    def joint_names(self, arm: str) -> list[str]:
        """Joint names prefixed with the arm's name (``left_j1``...), as on /joint_states."""
        a = self.arms[arm]
        return [f"{arm}_{self.p.getJointInfo(a.body, j)[1].decode()}" for j in a.joints]

    def tool_position(self, arm: str) -> Vec3:
        a = self.arms[arm]
        pos = self.p.getLinkState(a.body, a.tool, computeForwardKinematics=True)[4]
        return (float(pos[0]), float(pos[1]), float(pos[2]))

    def ball_position(self, ball: str) -> Vec3:
        pos = self.p.getBasePositionAndOrientation(self.balls[ball])[0]
        return (float(pos[0]), float(pos[1]), float(pos[2]))

    def reset_joints(self, arm: str, q: Sequence[float]) -> None:
        a = self.arms[arm]
        for j, v in zip(a.joints, q, strict=True):
            self.p.resetJointState(a.body, j, v)
        self.command(arm, q)

    def command(self, arm: str, q: Sequence[float]) -> None:
        """Position-control targets for the arm's seven joints."""
        a = self.arms[arm]
        a.targets = list(q)
        self.p.setJointMotorControlArray(
            a.body,
            a.joints,
            pb.POSITION_CONTROL,
            targetPositions=list(q),
            forces=[200.0, 200.0, 100.0, 100.0, 30.0, 30.0, 10.0],
            positionGains=[0.3] * ARM_JOINTS,
            velocityGains=[1.0] * ARM_JOINTS,
        )

    def solve_ik(
        self, arm: str, point: Vec3, down: bool = True, toward_y: float = 0.0, seed: Sequence[float] | None = None
    ) -> list[float]:
        """Joint angles putting the tool point at ``point``: hand pointing down (its yaw along the
        shoulder's direction) or, with ``down=False``, horizontal and pointing along ``toward_y``.

        Solved on a kinematic copy of the arm (its own physics client, so the simulated arm is not
        disturbed), seeded with ``seed`` or the arm's current targets, a few damped least-squares rounds."""
        a = self.arms[arm]
        bx, by = a.layout.base
        heading = math.atan2(point[1] - by, point[0] - bx)
        if down:
            orn = self.kin.getQuaternionFromEuler([0.0, math.pi, heading])
        else:
            # z along +-y, then half a turn about it: the wrist then needs no twist (j5, j7 near 0)
            side = math.copysign(1.0, toward_y)
            point_y = self.kin.getQuaternionFromEuler([-side * math.pi / 2, 0.0, 0.0])
            roll = self.kin.getQuaternionFromAxisAngle([0.0, side, 0.0], math.pi)
            orn = self.kin.multiplyTransforms([0, 0, 0], roll, [0, 0, 0], point_y)[1]
        body = self.kin_bodies[arm]
        start = list(seed) if seed is not None else list(a.targets) if a.targets else [heading, *REST[1:]]
        for j, v in zip(a.joints, start, strict=True):
            self.kin.resetJointState(body, j, v)
        q: Sequence[float] = start
        for _ in range(3):
            q = self.kin.calculateInverseKinematics(body, a.tool, list(point), orn, maxNumIterations=40, residualThreshold=1e-5)
            for j, v in zip(a.joints, q, strict=True):
                self.kin.resetJointState(body, j, v)
        return [min(max(v, lo), u) for v, lo, u in zip(q[:ARM_JOINTS], a.lower, a.upper, strict=True)]

    def handover_seed(self, arm: str) -> list[float]:
        """A standard posture with the hand horizontal towards the other arm: the seed for hand-over IK."""
        side = self.layout.arms[arm].side
        return [side * v if i in (0, 2, 4, 6) else v for i, v in enumerate(HANDOVER_POSE)]

    def ik_error(self, arm: str, q: Sequence[float], point: Vec3) -> float:
        """How far the tool point of the kinematic copy is from ``point`` at joint angles ``q``."""
        body, a = self.kin_bodies[arm], self.arms[arm]
        for j, v in zip(a.joints, q, strict=True):
            self.kin.resetJointState(body, j, v)
        return math.dist(self.kin.getLinkState(body, a.tool, computeForwardKinematics=True)[4], point)

    # -- grasps ---------------------------------------------------------------------------------

    def grasp(self, arm: str, ball: str, reach: float = 0.03) -> str | None:
        """Fix ``ball`` to the arm's tool point if it is within ``reach``; else say why not."""
        a = self.arms[arm]
        if a.held is not None:
            return f"{arm} already holds {a.held}"
        holder = self.holder(ball)
        if holder is not None:
            return f"{ball} is held by {holder}"
        gap = math.dist(self.tool_position(arm), self.ball_position(ball))
        if gap > reach:
            return f"{arm} missed {ball}: its hand is {gap:.3f} m from it (reach {reach} m)"
        self._attach(a, ball)
        return None

    def release(self, arm: str) -> str | None:
        a = self.arms[arm]
        if a.held is None or a.constraint is None:
            return f"{arm} holds nothing to release"
        self.p.removeConstraint(a.constraint)
        a.held, a.constraint = None, None
        return None

    def transfer(self, giver: str, taker: str, reach: float = 0.04) -> str | None:
        """Move the giver's grasp to the taker's hand: both tool points must meet within ``reach``."""
        g, t = self.arms[giver], self.arms[taker]
        if g.held is None:
            return f"hand-over: {giver} holds no ball to give"
        if t.held is not None:
            return f"hand-over: {taker} already holds {t.held}"
        gap = math.dist(self.tool_position(giver), self.tool_position(taker))
        if gap > reach:
            return f"hand-over: the hands of {giver} and {taker} are {gap:.3f} m apart (reach {reach} m)"
        ball = g.held
        self.release(giver)
        self._attach(t, ball)
        return None

    def _attach(self, a: Arm, ball: str) -> None:
        cid = self.p.createConstraint(a.body, a.tool, self.balls[ball], -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 0])
        self.p.changeConstraint(cid, maxForce=60.0)
        a.held, a.constraint = ball, cid

    def holder(self, ball: str) -> str | None:
        return next((name for name, a in self.arms.items() if a.held == ball), None)

    def bin_of(self, ball: str) -> str | None:
        """The arm whose bin holds the ball, if it lies in one (and no hand holds it)."""
        if self.holder(ball) is not None:
            return None
        x, y, z = self.ball_position(ball)
        for name, a in self.layout.arms.items():
            bx, by = a.bin
            if abs(x - bx) < BIN_HALF and abs(y - by) < BIN_HALF and z < 0.12:
                return name
        return None

    def capture(self) -> tuple[dict[str, list[float]], dict[str, tuple[Any, Any]]]:
        """The arms' joint angles and the balls' poses (cheap: recorded during a run, drawn after it)."""
        arms = {name: self.joint_positions(name) for name in self.arms}
        balls = {name: self.p.getBasePositionAndOrientation(body) for name, body in self.balls.items()}
        return arms, balls

    def restore(self, state: tuple[dict[str, list[float]], dict[str, tuple[Any, Any]]]) -> None:
        """Put arms and balls where ``capture`` saw them (for drawing only: physics is not stepped)."""
        arms, balls = state
        for name, q in arms.items():
            a = self.arms[name]
            for j, v in zip(a.joints, q, strict=True):
                self.p.resetJointState(a.body, j, v)
        for name, (pos, orn) in balls.items():
            self.p.resetBasePositionAndOrientation(self.balls[name], pos, orn)

    # -- the world check ------------------------------------------------------------------------

    def world_check(self, removed_by: Mapping[str, str] | None = None) -> dict[str, Any]:
        """Every shared ball in a bin (the bin of the arm that removed it, when ``removed_by`` says
        which), and each striped ball handed over: in the other arm's bin. Returns ``{"ok", "details"}``."""
        details: dict[str, Any] = {}
        problems: list[str] = []
        for ball in self.balls:
            pos = self.ball_position(ball)
            place = self.bin_of(ball)
            holder = self.holder(ball)
            entry: dict[str, Any] = {"position": [round(v, 3) for v in pos], "bin": place, "held_by": holder}
            owner = self.layout.owner_arm(ball)
            if owner is None:
                expected = (removed_by or {}).get(ball)
                if place is None:
                    problems.append(f"{ball} is not in a bin (at {entry['position']}{', held by ' + holder if holder else ''})")
                elif expected is not None and place != expected:
                    problems.append(f"{ball} is in the bin of {place}, but {expected} removed it")
            else:
                others = [n for n in self.layout.arms if n != owner]
                if place not in others:
                    where = f"the bin of {place}" if place else f"{entry['position']}"
                    problems.append(f"{ball} was not handed over: it is at {where}, not in the bin of {others[0]}")
            details[ball] = entry
        return {"ok": not problems, "problems": problems, "details": details}

    def close(self) -> None:
        if self.p is not None:
            with quiet_fds():
                self.p.disconnect()
                self.kin.disconnect()
            self.p = None
