"""An undeclared camera mounting, seen in a memory's consecutive-key geometry (method.md section 1).

Between two keys on a straight stretch the robot moves along its heading, so the translation
direction seen from the first key (the current epipole e_c of key i against key i + 1) is the
robot's forward axis in the camera frame. For a level camera that is the optical axis; for one
pitched down by p and yawed left by y (``Rz(y) Ry(p) R_LEVEL``) it is
``(sin y, -sin p cos y, cos p cos y)``: a constant vertical component, which the planar
estimator cannot represent. :func:`undeclared_mount` measures it with the general (eight-point)
estimator on the key pairs that barely turn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from visnav_cli.memory.visual_memory import VisualMemory
from visnav_cli.vision.perception import Frontend

#: Key pairs that turn more than this are left out (a chord on a bend is not the heading).
STRAIGHT_TURN_RAD = math.radians(2.0)
#: A median pitch or yaw at least this far from zero is reported.
REPORT_DEG = 2.0
#: Straight key pairs needed for a verdict.
MIN_PAIRS = 5


@dataclass(frozen=True)
class MountEstimate:
    """The mounting the keys suggest: ``pitch_deg`` (down), ``yaw_deg`` (left), from ``n_pairs``
    straight key pairs (medians; ``spread_deg`` the median absolute deviation of the pitch)."""

    pitch_deg: float
    yaw_deg: float
    n_pairs: int
    spread_deg: float

    @property
    def mount_text(self) -> str:
        """The ``--mount ROLL,PITCH,YAW`` value (roll is not observable from translations)."""
        return f"0,{round(self.pitch_deg, 1) + 0.0:g},{round(self.yaw_deg, 1) + 0.0:g}"


def estimate_mount(memory: VisualMemory, rng: np.random.Generator) -> MountEstimate | None:
    """The pitch and yaw of the forward axis in the memory's camera frame over its straight
    consecutive key pairs; None with fewer than :data:`MIN_PAIRS` of them."""
    frontend = Frontend(memory.camera, replace(memory.frontend, estimator="eight-point"))
    pitch, yaw = [], []
    for key, ahead in zip(memory.keys, memory.keys[1:]):
        e = frontend.relate(key.view, ahead.view, rng).epipolar
        if e is None or e.e_c[2] <= 0:
            continue
        turn = math.acos(max(-1.0, min(1.0, (float(np.trace(e.R_cur_from_target)) - 1.0) / 2.0)))
        if turn > STRAIGHT_TURN_RAD:
            continue
        x, y, z = (float(v) for v in e.e_c / np.linalg.norm(e.e_c))  # (sin y, -sin p cos y, cos p cos y)
        pitch.append(math.degrees(math.atan2(-y, z)))
        yaw.append(math.degrees(math.asin(max(-1.0, min(1.0, x)))))
    if len(pitch) < MIN_PAIRS:
        return None
    p = float(np.median(pitch))
    return MountEstimate(p, float(np.median(yaw)), len(pitch), float(np.median(np.abs(np.subtract(pitch, p)))))


def undeclared_mount(memory: VisualMemory, rng: np.random.Generator) -> MountEstimate | None:
    """:func:`estimate_mount` when it is :data:`REPORT_DEG` or more off level in pitch or yaw and
    steadier than that (its spread below its pitch or yaw), else None."""
    found = estimate_mount(memory, rng)
    if found is None:
        return None
    off = max(abs(found.pitch_deg), abs(found.yaw_deg))
    return found if off >= REPORT_DEG and found.spread_deg < off else None
