"""The iiwa 7 R800 as MJCF: simple capsules, the public kinematics, position servos.

Link masses follow the public iiwa 7 description (23.9 kg in all with the
base). The links are gravity-compensated (`gravcomp="1"`), as the KUKA
controller itself compensates gravity, so the position servos only see the
thread and string loads and track commands with no droop. Armature stands in
for the gearboxes' reflected inertia and keeps the stiff servos stable at 2 ms.
"""

from __future__ import annotations

import numpy as np

from taspl_core.robot.iiwa import (
    FLANGE_OFFSET,
    JOINT_AXES,
    JOINT_LIMITS,
    JOINT_NAMES,
    JOINT_OFFSETS,
    TOOL_LENGTH,
)

LINK_MASSES = (3.4, 3.4, 2.2, 2.2, 2.1, 1.2, 0.5)
"""Moving links A1..A7 in kg; the fixed base (8.85 kg) and the tool (0.05 kg) make up 23.9 kg."""

LINK_RADII = (0.07, 0.07, 0.06, 0.06, 0.055, 0.05, 0.04)

ARMATURE = (0.4, 0.4, 0.2, 0.2, 0.1, 0.1, 0.05)

ARM_ACTUATOR_GAINS = (
    (4000.0, 150.0),
    (4000.0, 150.0),
    (2000.0, 60.0),
    (2000.0, 60.0),
    (800.0, 20.0),
    (800.0, 20.0),
    (300.0, 8.0),
)
"""(kp N m/rad, kv N m s/rad) of each joint's position servo."""


def _fmt(v: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(f"{float(x):.6g}" for x in v)


def arm_xml(base: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> str:
    """The arm's body tree for <worldbody>: base, seven links, the flange, the `ee` site and
    a massless `tool` body at the same point (what a mocap marker on the tool would track)."""
    lines = [
        f'<body name="lbr_link_0" pos="{_fmt(base)}">',
        '  <geom type="cylinder" size="0.09 0.075" pos="0 0 0.075" mass="8.85" rgba="0.3 0.3 0.3 1"/>',
    ]
    depth = 1
    for i in range(7):
        nxt = JOINT_OFFSETS[i + 1] if i < 6 else FLANGE_OFFSET
        pad = "  " * depth
        lines.append(
            f'{pad}<body name="lbr_link_{i + 1}" pos="{_fmt(JOINT_OFFSETS[i])}" gravcomp="1">'
        )
        lines.append(
            f'{pad}  <joint name="{JOINT_NAMES[i]}" axis="{_fmt(JOINT_AXES[i])}" '
            f'range="{-JOINT_LIMITS[i]:.6g} {JOINT_LIMITS[i]:.6g}" armature="{ARMATURE[i]}" damping="0.5"/>'
        )
        rgba = "1 0.45 0 1" if i % 2 else "0.85 0.85 0.85 1"
        lines.append(
            f'{pad}  <geom type="capsule" fromto="0 0 0 {_fmt(nxt)}" size="{LINK_RADII[i]}" '
            f'mass="{LINK_MASSES[i]}" rgba="{rgba}"/>'
        )
        depth += 1
    pad = "  " * depth
    tool = _fmt(np.array([0.0, 0.0, TOOL_LENGTH]))
    lines += [
        f'{pad}<body name="lbr_flange" pos="{_fmt(FLANGE_OFFSET)}" gravcomp="1">',
        f'{pad}  <geom type="cylinder" fromto="0 0 0 {tool}" size="0.012" mass="0.05" rgba="0.2 0.2 0.2 1"/>',
        f'{pad}  <site name="ee" pos="{tool}" size="0.01" rgba="1 0 0 1"/>',
        f'{pad}  <body name="tool" pos="{tool}"/>',
        f"{pad}</body>",
    ]
    for d in range(depth - 1, -1, -1):
        lines.append("  " * d + "</body>")
    return "\n".join(lines)


def arm_actuators_xml() -> str:
    """One position servo per joint, its control range the joint range."""
    return "\n".join(
        f'<position name="{n}_pos" joint="{n}" kp="{kp}" kv="{kv}" ctrlrange="{-lim:.6g} {lim:.6g}"/>'
        for n, lim, (kp, kv) in zip(JOINT_NAMES, JOINT_LIMITS, ARM_ACTUATOR_GAINS, strict=True)
    )
