"""The two task scenes of the thesis (§5-5) around the iiwa, as MJCF strings.

Dimensions live in frozen dataclasses so the task definitions, the tracker,
the tests and docs/robot-world.md all read the same numbers. Nothing in the
scenes collides with the arm (its geoms have no contacts); the car scene has
no contacts at all (joints with limits carry the end stops), the puck only
touches the obstacles, which keeps both scenes fast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taspl_sim.models.iiwa import arm_actuators_xml, arm_xml

TIMESTEP = 0.002
CAR_HEIGHT = 0.035
"""The car's centre above the track's axis; the hinge axis is at the same height, so tilting
the track does not fling the car along it (no h * theta'' term in the car's dynamics)."""


@dataclass(frozen=True)
class CarBalanceGeometry:
    """A 1 m track on a hinge, a car between end stops, a thread (or strut) to the tool.

    Track coordinates: x along the track from its centre, positive towards
    end B (the thread end); theta > 0 lifts end B. The robot-side end sits
    `near_end_x` in front of the robot base.
    """

    track_length: float = 1.0
    track_mass: float = 1.0
    counterweight: float = 0.5
    """kg at end B: keeps the thread taut (and the strut loaded) wherever the car is."""
    pivot: float = 0.0
    """Hinge position in track coordinates; the pivot-moved variant shifts it towards end A."""
    tilt_limit: float = 0.15
    """rad: the track's end stops."""
    car_mass: float = 0.2
    car_travel: float = 0.40
    """The car's end stops, m either side of the centre."""
    car_damping: float = 0.08
    """N s/m: rolling loss (time constant 2.5 s)."""
    pivot_height: float = 0.30
    near_end_x: float = 0.50
    link_length: float = 0.20
    """Thread length (pull) or strut length (push) between the tool and the track end."""
    push: bool = False
    """The robot presses end A down with a strut instead of pulling end B up with a thread."""

    @property
    def attached_end(self) -> float:
        """Track coordinate of the end the robot is tied to (B pulling, A pushing)."""
        return -0.5 * self.track_length if self.push else 0.5 * self.track_length

    @property
    def track_yaw(self) -> float:
        """World yaw of the track's +x: towards the robot when pulling, away when pushing."""
        return 0.0 if self.push else np.pi

    def track_to_world(self, x: float, z: float = 0.0) -> np.ndarray:
        """World position of track point (x, z) with the track level."""
        centre_x = self.near_end_x + 0.5 * self.track_length
        direction = np.cos(self.track_yaw)
        return np.array([centre_x + direction * x, 0.0, self.pivot_height + z])

    @property
    def level_tool_position(self) -> np.ndarray:
        """Tool position that holds the track level with the link just taut."""
        return self.track_to_world(self.attached_end) + np.array([0.0, 0.0, self.link_length])

    @property
    def lever(self) -> float:
        """Pivot to attached end, m: larger means larger tool motions per radian."""
        return abs(self.attached_end - self.pivot)


@dataclass(frozen=True)
class ObjectPullingGeometry:
    """A puck on a table, a string from the tool to the puck, two round obstacles."""

    puck_radius: float = 0.03
    puck_half_height: float = 0.012
    puck_mass: float = 0.1
    puck_damping: float = 2.0
    """N s/m: the table's drag; the puck stops within about 1.5 cm after the string goes slack.
    Viscous, not Coulomb: joint frictionloss together with the string's limit made MuJoCo's
    constraint solver diverge in tests, and viscous drag is isotropic on the two slides."""
    string_length: float = 0.25
    tool_height: float = 0.15
    """The fixed height of the tool over the table, m."""
    obstacles: tuple[tuple[float, float, float], ...] = (
        (0.4763, -0.1958, 0.04),
        (0.5836, 0.0409, 0.04),
    )
    """(x, y, radius) of each obstacle, m."""

    @property
    def string_site_height(self) -> float:
        return 2.0 * self.puck_half_height

    @property
    def reach(self) -> float:
        """Horizontal tool-to-puck distance with the string taut: the l of n(s) = [l, phi]."""
        dz = self.tool_height - self.string_site_height
        return float(np.sqrt(self.string_length**2 - dz**2))


_HEADER = """<mujoco model="{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{dt}" integrator="implicitfast" solver="{solver}"/>
  <visual><global offwidth="1280" offheight="720"/></visual>
  <default>
    <geom contype="0" conaffinity="0"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.3 0.35 0.4"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>
"""


def _wrap(name: str, world: str, tendon: str, dt: float, solver: str = "Newton") -> str:
    return (
        _HEADER.format(name=name, dt=dt, solver=solver)
        + "  <worldbody>\n"
        + '    <light pos="0 0 3" dir="0 0 -1"/>\n'
        + '    <geom name="floor" type="plane" size="3 3 0.1" material="grid"/>\n'
        + arm_xml()
        + "\n"
        + world
        + "\n  </worldbody>\n"
        + tendon
        + "\n  <actuator>\n"
        + arm_actuators_xml()
        + "\n  </actuator>\n</mujoco>\n"
    )


def car_balance_xml(g: CarBalanceGeometry, timestep: float = TIMESTEP) -> str:
    """The car-balancing scene; bodies `track` (frame at the track centre) and `car`."""
    half = 0.5 * g.track_length
    centre = g.track_to_world(0.0)
    stand_top = g.pivot_height - 0.02
    pivot_world = g.track_to_world(g.pivot)
    end = g.attached_end
    cw_x = half
    world = f"""
    <body name="stand" pos="{pivot_world[0]:.6g} 0 0">
      <geom type="box" size="0.02 0.08 {0.5 * stand_top:.6g}" pos="0 0 {0.5 * stand_top:.6g}"
            rgba="0.4 0.4 0.4 1"/>
    </body>
    <body name="track" pos="{centre[0]:.6g} {centre[1]:.6g} {centre[2] - CAR_HEIGHT:.6g}"
          euler="0 0 {g.track_yaw:.6g}">
      <joint name="track_hinge" type="hinge" axis="0 -1 0" pos="{g.pivot:.6g} 0 {CAR_HEIGHT}"
             range="{-g.tilt_limit:.6g} {g.tilt_limit:.6g}" damping="0.05"/>
      <geom type="box" size="{half:.6g} 0.04 0.01" mass="{g.track_mass}" rgba="0.7 0.7 0.75 1"/>
      <geom type="box" size="0.01 0.04 0.03" pos="{half - 0.01:.6g} 0 0.02" mass="0" rgba="0.2 0.2 0.2 1"/>
      <geom type="box" size="0.01 0.04 0.03" pos="{-half + 0.01:.6g} 0 0.02" mass="0" rgba="0.2 0.2 0.2 1"/>
      <geom type="box" size="0.03 0.03 0.03" pos="{cw_x:.6g} 0 -0.04" mass="{g.counterweight}"
            rgba="0.15 0.15 0.15 1"/>
      <site name="link_anchor" pos="{end:.6g} 0 {CAR_HEIGHT}" size="0.008"/>
      <body name="car" pos="0 0 {CAR_HEIGHT}">
        <joint name="car_slide" type="slide" axis="1 0 0" range="{-g.car_travel:.6g} {g.car_travel:.6g}"
               damping="{g.car_damping}"/>
        <geom type="box" size="0.05 0.03 0.02" mass="{g.car_mass}" rgba="0.1 0.4 0.9 1"/>
      </body>
    </body>"""
    lo, hi = (g.link_length, 10.0) if g.push else (0.0, g.link_length)
    tendon = f"""  <tendon>
    <spatial name="link" limited="true" range="{lo:.6g} {hi:.6g}" width="0.003" rgba="0.9 0.9 0.2 1">
      <site site="ee"/>
      <site site="link_anchor"/>
    </spatial>
  </tendon>"""
    return _wrap("car_balance", world, tendon, timestep)


def object_pulling_xml(g: ObjectPullingGeometry, timestep: float = TIMESTEP) -> str:
    """The object-pulling scene; bodies `puck` (slides x, y on the table) and the obstacles.

    The puck collides as a sphere and the obstacles are upright capsules: their contacts
    are analytic, where cylinder against parallel cylinder is degenerate. The PGS solver:
    MuJoCo's Newton solver diverged (NaN within a few seconds) on the string's limit
    pulling the light puck against the stiff arm servos, and CG let the string stretch."""
    obstacles = "\n".join(
        f'    <geom name="obstacle_{i}" type="capsule" size="{r:.6g} 0.04" pos="{x:.6g} {y:.6g} 0.04" '
        'contype="1" conaffinity="1" friction="0.1" rgba="0.8 0.2 0.2 1"/>'
        for i, (x, y, r) in enumerate(g.obstacles)
    )
    world = f"""
{obstacles}
    <body name="puck" pos="0 0 {g.puck_half_height:.6g}">
      <joint name="puck_x" type="slide" axis="1 0 0" damping="{g.puck_damping}"/>
      <joint name="puck_y" type="slide" axis="0 1 0" damping="{g.puck_damping}"/>
      <geom type="cylinder" size="{g.puck_radius:.6g} {g.puck_half_height:.6g}" mass="{g.puck_mass}"
            rgba="0.1 0.7 0.3 1"/>
      <geom type="sphere" size="{g.puck_radius:.6g}" mass="0" contype="1" conaffinity="1"
            friction="0.1" group="3"/>
      <site name="string_anchor" pos="0 0 {g.puck_half_height:.6g}" size="0.006"/>
    </body>"""
    tendon = f"""  <tendon>
    <spatial name="string" limited="true" range="0 {g.string_length:.6g}" width="0.002"
             rgba="0.9 0.9 0.2 1">
      <site site="ee"/>
      <site site="string_anchor"/>
    </spatial>
  </tendon>"""
    return _wrap("object_pulling", world, tendon, timestep, solver="PGS")
