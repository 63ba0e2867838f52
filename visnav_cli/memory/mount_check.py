"""An undeclared camera mounting, seen in a memory's consecutive-key geometry (method.md section 1).

Between two keys on a straight stretch the robot moves along its heading, so the translation
direction seen from the first key (the current epipole e_c of key i against key i + 1) is the
robot's forward axis in the camera frame. For a level camera that is the optical axis; for one
pitched down by p and yawed left by y (``Rz(y) Ry(p) R_LEVEL``) it is
``(sin y, -sin p cos y, cos p cos y)``: a constant vertical component, which the planar
estimator cannot represent. :func:`undeclared_mount` measures it with the general (eight-point)
estimator on the key pairs that barely turn.

A roll r turns that axis about the optical axis, and shows in the pairs that turn: the robot
turns about its vertical, which in the camera frame is ``(-sin r cos p, -cos r cos p, -sin p)``,
the axis of the rotation between the two keys. The roll of the bends' axes (their median)
turns the straights' axes back before their pitch and yaw are read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from visnav_cli.frames import rotation_angle_rad
from visnav_cli.memory.visual_memory import VisualMemory
from visnav_cli.vision.perception import Frontend

#: Key pairs that turn more than this are left out (a chord on a bend is not the heading).
STRAIGHT_TURN_RAD = math.radians(2.0)
#: A median pitch or yaw at least this far from zero is reported.
REPORT_DEG = 2.0
#: Straight key pairs needed for a verdict.
MIN_PAIRS = 5
#: Key pairs that turn at least this much show the roll (their rotation axis is the vertical) ...
TURNING_RAD = math.radians(5.0)
#: ... and this many of them give it (fewer: the roll is unknown, NaN, and taken as 0). A pair
#: counts where the teach run's odometry turns as much too (when the memory has it), and where
#: its axis is within MAX_ROLL_RAD of the camera's vertical: a poor pair's rotation is not a turn.
MIN_TURNING_PAIRS = 3
MAX_ROLL_RAD = math.radians(30.0)


@dataclass(frozen=True)
class MountEstimate:
    """The mounting the keys suggest: ``pitch_deg`` (down), ``yaw_deg`` (left), from ``n_pairs``
    straight key pairs (medians; ``spread_deg`` the median absolute deviation of the pitch), and
    ``roll_deg`` from ``n_turning`` pairs that turn (NaN without enough of them)."""

    pitch_deg: float
    yaw_deg: float
    n_pairs: int
    spread_deg: float
    roll_deg: float = math.nan
    n_turning: int = 0

    @property
    def roll_or_zero_deg(self) -> float:
        return self.roll_deg if math.isfinite(self.roll_deg) else 0.0

    @property
    def mount_text(self) -> str:
        """The ``--mount ROLL,PITCH,YAW`` value (roll 0 where no bend showed it)."""
        return ",".join(f"{round(v, 1) + 0.0:g}" for v in (self.roll_or_zero_deg, self.pitch_deg, self.yaw_deg))


def estimate_mount(memory: VisualMemory, rng: np.random.Generator) -> MountEstimate | None:
    """The roll of the memory's camera from its consecutive key pairs that turn, and the pitch
    and yaw of the forward axis (turned back by that roll) over its straight ones; None with
    fewer than :data:`MIN_PAIRS` straight pairs."""
    frontend = Frontend(memory.camera, replace(memory.frontend, estimator="eight-point"))
    odom = memory.poses("odom")
    n_pairs = len(memory.keys) - 1
    odom_turns = np.abs(np.angle(np.exp(1j * np.diff(odom[:, 2])))) if odom is not None else np.full(n_pairs, np.inf)
    forward, rolls = [], []
    for key, ahead, odom_turn in zip(memory.keys, memory.keys[1:], odom_turns):
        e = frontend.relate(key.view, ahead.view, rng).epipolar
        if e is None or e.e_c[2] <= 0:
            continue
        r, turn = e.R_cur_from_target, rotation_angle_rad(e.R_cur_from_target)
        if turn <= STRAIGHT_TURN_RAD:
            forward.append(e.e_c / np.linalg.norm(e.e_c))
        elif turn >= TURNING_RAD and odom_turn >= TURNING_RAD:
            # the rotation's axis, +-(-sin r cos p, -cos r cos p, -sin p): up is -y
            axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
            axis *= -1.0 if axis[1] > 0 else 1.0
            roll = math.atan2(-float(axis[0]), -float(axis[1]))
            if abs(roll) <= MAX_ROLL_RAD:
                rolls.append(roll)
    if len(forward) < MIN_PAIRS:
        return None
    roll = float(np.median(rolls)) if len(rolls) >= MIN_TURNING_PAIRS else math.nan
    c, s = (math.cos(roll), math.sin(roll)) if math.isfinite(roll) else (1.0, 0.0)
    pitch, yaw = [], []
    for x, y, z in forward:  # turned back by the roll: (sin y, -sin p cos y, cos p cos y)
        x, y = c * x - s * y, s * x + c * y
        pitch.append(math.degrees(math.atan2(-y, z)))
        yaw.append(math.degrees(math.asin(max(-1.0, min(1.0, x)))))
    p = float(np.median(pitch))
    spread = float(np.median(np.abs(np.subtract(pitch, p))))
    return MountEstimate(p, float(np.median(yaw)), len(pitch), spread, math.degrees(roll), len(rolls))


def undeclared_mount(memory: VisualMemory, rng: np.random.Generator) -> MountEstimate | None:
    """:func:`estimate_mount` when it is :data:`REPORT_DEG` or more off level in roll, pitch or
    yaw and steadier than that (its pitch's spread below the largest), else None."""
    found = estimate_mount(memory, rng)
    if found is None:
        return None
    off = max(abs(found.roll_or_zero_deg), abs(found.pitch_deg), abs(found.yaw_deg))
    return found if off >= REPORT_DEG and found.spread_deg < off else None
