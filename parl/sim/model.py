"""Compiles a scene's MJCF once, caches the robot's ids by name and finds the start posture.

Task-agnostic: the MJCF comes from the task (parl.tasks.base.Task.scene_xml, built on
parl.sim.robot_scene), which also names the tool-tip site and the tool body the F/T sensor
carries; the task's own ids are added to `ids` by its bind()."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np

HOME_Q = np.array([0.0, 0.0, 0.0, -1.5708, 0.0, 1.5708, -0.7853])
TORQUE_LIMITS = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
NJ = 7


class Scene:
    """The compiled model plus one MjData; everything addressed by name once, here.

    ids: tip (the tool-tip site the controller drives), ft_site, ft_force_adr, ft_torque_adr,
    tool_contact_adr (the net contact force on the tool, parl.sim.robot_scene), sensor_subtree_body,
    tool_body, plus whatever the task's bind() adds."""

    def __init__(self, xml: str, tip_site: str, tool_body: str, timestep: float | None = None):
        self.model = mujoco.MjModel.from_xml_string(xml)
        if timestep is not None:
            self.model.opt.timestep = timestep
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.ids = SimpleNamespace(
            tip=m.site(tip_site).id,
            ft_site=m.site("ft_site").id,
            ft_force_adr=int(m.sensor_adr[m.sensor("ft_force").id]),
            ft_torque_adr=int(m.sensor_adr[m.sensor("ft_torque").id]),
            tool_contact_adr=int(m.sensor_adr[m.sensor("tool_contact").id]),
            sensor_subtree_body=m.body("ft_sensor").id,
            tool_body=m.body(tool_body).id,
        )
        self.torque_limits = TORQUE_LIMITS.copy()
        # Mass below the F/T site (the tool only): that is what the sensor carries.
        self.payload_mass = float(m.body_subtreemass[self.ids.tool_body])
        # Payload centre of mass in the sensor-site frame (constant: the tool is rigid).
        self.payload_com = np.array(m.body_ipos[self.ids.tool_body]) - np.array(m.site_pos[self.ids.ft_site])

    @classmethod
    def from_file(cls, path: str | Path, tip_site: str, tool_body: str, timestep: float | None = None) -> "Scene":
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"scene file not found: {path}")
        return cls(path.read_text(), tip_site, tool_body, timestep)

    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep)

    def tip_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.site_xpos[self.ids.tip].copy(), self.data.site_xmat[self.ids.tip].reshape(3, 3).copy()

    def solve_start_posture(self, tip_target: np.ndarray, rot_target: np.ndarray | None = None,
                            q0: np.ndarray = HOME_Q, iters: int = 300) -> np.ndarray:
        """Damped least-squares IK for the tool-tip site (position + orientation), from q0.

        Used once per scene to find the joint posture whose tool tip sits at the start pose with
        the tool's orientation at q0 (vertical for the Panda's home posture); it does not touch
        the live MjData.
        """
        m = self.model
        d = mujoco.MjData(m)
        d.qpos[:NJ] = q0
        mujoco.mj_forward(m, d)
        sid = self.ids.tip
        if rot_target is None:
            rot_target = d.site_xmat[sid].reshape(3, 3).copy()
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        err = np.zeros(6)
        for _ in range(iters):
            mujoco.mj_forward(m, d)
            err[:3] = tip_target - d.site_xpos[sid]
            err[3:] = orientation_error(rot_target, d.site_xmat[sid].reshape(3, 3))
            if np.linalg.norm(err) < 1e-9:
                break
            mujoco.mj_jacSite(m, d, jacp, jacr, sid)
            jac = np.vstack([jacp, jacr])[:, :NJ]
            dq = jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(6), err)
            d.qpos[:NJ] += dq
            d.qpos[:NJ] = np.clip(d.qpos[:NJ], m.jnt_range[:NJ, 0], m.jnt_range[:NJ, 1])
        if np.linalg.norm(err) > 1e-6:
            raise RuntimeError(f"start pose {tip_target} unreachable (IK residual {np.linalg.norm(err):.2e})")
        return d.qpos[:NJ].copy()


def orientation_error(rot_des: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Rotation-vector-like error (world frame) that turns rot towards rot_des.

    0.5 * sum_i r_i x rd_i, exact for small angles and sign-correct up to 180 deg; written out by
    element because np.cross costs tens of microseconds per call in the 1 kHz loop.
    """
    e = np.zeros(3)
    for i in range(3):
        a0, a1, a2 = rot[0, i], rot[1, i], rot[2, i]
        b0, b1, b2 = rot_des[0, i], rot_des[1, i], rot_des[2, i]
        e[0] += a1 * b2 - a2 * b1
        e[1] += a2 * b0 - a0 * b2
        e[2] += a0 * b1 - a1 * b0
    return 0.5 * e
