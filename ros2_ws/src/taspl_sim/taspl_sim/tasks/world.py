"""A task's MuJoCo world driven by the shared Cartesian step logic.

`TaskWorld` is what both the Gymnasium environment and the `sim` node hold:
the model and data, the arm's joint indices, and the `CartesianStepper`
that turns one action (an index into the task's steps, or a box action of its
continuous steps: `continuous`) into a joint command. `true_dynamics` is the
TrueDynamics hook: it steps copies of the live state, never the live one.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import mujoco
import numpy as np

from taspl_core.robot import JOINT_NAMES, NOMINAL_Q, CartesianStepper
from taspl_core.robot.steps import step_deltas
from taspl_sim.tasks.base import RobotTask

SPEED_MARGIN = 0.1
"""The command guard allows 10 % over the joint speed limits: the controller's own budget
(speed_limits x speed_scale per period) passes with rounding and clock jitter to spare."""


class TaskWorld:
    """One task's physics at `model.opt.timestep`, advanced a control period at a time."""

    def __init__(
        self, task: RobotTask, control_period: float = 0.05, continuous: bool = False
    ) -> None:
        self.task = task
        self.continuous = continuous
        self.model = mujoco.MjModel.from_xml_string(task.xml)
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)
        task.bind(self.model)
        self.substeps = max(1, round(control_period / self.model.opt.timestep))
        self.control_period = self.substeps * self.model.opt.timestep
        # The command guard's period: the controller's own, even where whole physics steps
        # round this world's below it (a lockstep command is one period either way).
        self.command_period = max(control_period, self.control_period)
        self.arm_qpos = np.array([self.model.joint(n).qposadr[0] for n in JOINT_NAMES])
        self.arm_dof = np.array([self.model.joint(n).dofadr[0] for n in JOINT_NAMES])
        self.stepper = CartesianStepper(task.workspace, self.control_period)
        self.ee_site = int(self.model.site("ee").id)
        self.lower = self.stepper.kin.lower
        self.upper = self.stepper.kin.upper
        self.speed_limits = self.stepper.kin.speed_limits
        self._command = NOMINAL_Q.copy()  # the guard's reference: the last command applied
        self._command_time: float | None = None

    def switched(self, task: RobotTask) -> TaskWorld:
        """This world as it is now in `task`'s geometry (a variant switched mid-episode, no
        reset): every joint both scenes share keeps its position and velocity, the clock runs
        on, and where the new geometry holds the objects elsewhere (`task.holding_tool`) the
        arm is moved there at once, as a person would rebuild the cell around it."""
        new = TaskWorld(task, self.command_period, self.continuous)
        for i in range(self.model.njnt):
            name = self.model.joint(i).name
            try:
                joint = new.model.joint(name)
            except KeyError:
                continue
            here = self.data.joint(i)
            start_q, start_v = int(joint.qposadr[0]), int(joint.dofadr[0])
            new.data.qpos[start_q : start_q + here.qpos.size] = here.qpos
            new.data.qvel[start_v : start_v + here.qvel.size] = here.qvel
        new.data.time = self.data.time
        q = new.joint_positions()
        tool = task.holding_tool(self.state())
        if tool is not None:
            q = new._place_arm(new.data, tool, q)
        new.data.ctrl[:] = q
        new.stepper.reset(q)
        new._command, new._command_time = q.copy(), self._command_time
        mujoco.mj_forward(new.model, new.data)
        return new

    @property
    def time(self) -> float:
        return float(self.data.time)

    def reset(self, rng: np.random.Generator) -> np.ndarray:
        """A randomised start (the task decides), the arm still at its start pose; returns s.

        The stepper restarts from the joints alone, as the cartesian_controller does from
        /joint_states, so this env and the ROS loop take the same steps."""
        mujoco.mj_resetData(self.model, self.data)
        tool = self.task.start(rng, self.model, self.data)
        q = self._place_arm(self.data, tool, NOMINAL_Q)
        self.stepper.reset(q)
        self._command, self._command_time = q.copy(), None
        mujoco.mj_forward(self.model, self.data)
        return self.state()

    def _place_arm(self, data: mujoco.MjData, tool: np.ndarray, seed: np.ndarray) -> np.ndarray:
        """Put the arm, at rest, where IK (no speed limit) puts the tool at `tool`."""
        q = self.stepper.ik.solve(self.task.workspace.clamp(tool), seed, axis=self.stepper.axis).q
        data.qpos[self.arm_qpos] = q
        data.qvel[self.arm_dof] = 0.0
        data.ctrl[:] = q
        return q

    def state(self) -> np.ndarray:
        return self.task.state(self.model, self.data)

    @property
    def diverged(self) -> bool:
        """NaN or inf in the simulation: it must not run on."""
        return not (np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all())

    def tool_position(self) -> np.ndarray:
        """Where the end effector (site `ee`) is now, world frame."""
        return self.data.site_xpos[self.ee_site].copy()

    def joint_positions(self) -> np.ndarray:
        return self.data.qpos[self.arm_qpos].copy()

    def joint_velocities(self) -> np.ndarray:
        return self.data.qvel[self.arm_dof].copy()

    def command_is_valid(self, q: np.ndarray, now: float | None = None) -> str | None:
        """None if q is a usable joint command, else why not: the real driver's command
        guard (lbr_fri_ros2_stack: position limits, and the joint speed a command implies
        against the URDF limits), so a stray publisher cannot move the simulated arm faster
        than the real one would let it.

        A command may move each joint by at most its speed limit for a control period
        (+SPEED_MARGIN) from the last command or from where the joint is; `now` (the
        simulated time it arrived, real-time mode) scales that to the time since the last
        command. In lockstep (`now` None) each command is one period of the world.
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (len(JOINT_NAMES),):
            return f"expected {len(JOINT_NAMES)} joint positions, got {q.size}"
        if not np.all(np.isfinite(q)):
            return "NaN or inf in the joint command"
        if np.any(q < self.lower) or np.any(q > self.upper):
            return "joint command beyond the joint limits"
        dt = self.command_period
        if now is not None and self._command_time is not None:
            dt = min(dt, max(now - self._command_time, 0.0))
        step = np.minimum(np.abs(q - self._command), np.abs(q - self.joint_positions()))
        allowed = self.speed_limits * dt * (1.0 + SPEED_MARGIN) + 1e-9
        if np.any(step > allowed):
            i = int(np.argmax(step / allowed))
            speed = np.degrees(step[i] / max(dt, 1e-9))
            limit = np.degrees(self.speed_limits[i])
            return f"{JOINT_NAMES[i]} at {speed:.0f} deg/s, over its {limit:.0f} deg/s limit"
        return None

    def apply(self, q: np.ndarray, now: float | None = None) -> None:
        """Set the servos' targets; callers validate first (command_is_valid)."""
        self.data.ctrl[:] = q
        self._command, self._command_time = np.asarray(q, dtype=float).copy(), now

    def advance(
        self,
        substeps: int | None = None,
        every: Callable[[], None] | None = None,
        phase: Callable[[], bool] | None = None,
    ) -> None:
        """mj_step `substeps` times (default: one control period); after each step for which
        `phase()` is true (default: every step), call `every()`.

        mj_step leaves body poses at the start of the step; they are recomputed for the new
        qpos (mj_kinematics) before `every` and at the end, so poses and qpos always agree.
        """
        for _ in range(self.substeps if substeps is None else substeps):
            mujoco.mj_step(self.model, self.data)
            if every is not None and (phase is None or phase()):
                mujoco.mj_kinematics(self.model, self.data)
                every()
        mujoco.mj_kinematics(self.model, self.data)

    def action_set(self) -> np.ndarray:
        """The task's discrete steps as this world takes them: indices, or box actions."""
        n = len(self.task.actions)
        return self.task.steps.action(self.task.actions) if self.continuous else np.arange(n)

    def step_action(self, action: int | np.ndarray) -> np.ndarray:
        """One control tick: the action through the stepper, then a control period of physics."""
        self.apply(self.stepper.step(step_deltas(self.task, action, self.continuous)[0]).q)
        self.advance()
        return self.state()

    def true_dynamics(self, s: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Batched (s, a) -> s' from copies of the live world (the arm as it is now, unless the
        task's state fixes the tool position, as the puck's does)."""
        s = np.atleast_2d(np.asarray(s, dtype=float))
        deltas = np.broadcast_to(step_deltas(self.task, a, self.continuous), (len(s), 3))
        out = np.empty_like(s)
        scratch = self._scratch
        for k in range(len(s)):
            mujoco.mj_copyData(scratch, self.model, self.data)
            stepper = copy.copy(self.stepper)
            tool = self.task.set_state(self.model, scratch, s[k])
            if tool is not None and np.linalg.norm(tool[:2] - self.tool_position()[:2]) > 1e-3:
                q = self._place_arm(scratch, tool, stepper.q)
                stepper.reset(q, target=tool)
            scratch.ctrl[:] = stepper.step(deltas[k]).q
            for _ in range(self.substeps):
                mujoco.mj_step(self.model, scratch)
            mujoco.mj_kinematics(self.model, scratch)
            out[k] = self.task.state(self.model, scratch)
        return out
