"""A simulated Franka cell behind the real robot protocol: franky-sim (a libfranka-protocol server
over a MuJoCo FR3) with parl's peg, wrist F/T sensor and hole block added to its scene.

    with FrankySimCell(task=cfg) as cell:           # server on 127.0.0.1 (loopback only), 1 kHz
        robot = cell.connect(runtime)               # a FrankyRobot over the protocol
        cell.reset(hole_offset=(0.005, 0.0))        # moves the block; robot.move_to(cell.start_tip)

Scene. franky-sim's FR3 (its own MJCF and the pinocchio model its server compensates gravity
with) plus, from parl's scene (the block of the task config's radial clearance, chamfer and hole
depth, as training builds it: assets/peg_in_hole.xml for the paper's; `python -m
parl.deploy.franky_cell --policy ART` takes the config from the policy's policy.json): the peg mesh and
the 32-piece hole block with their contact classes and the contact options (elliptic cones,
impratio 5, multiccd off), an F/T body (0.3 kg) at franky's EE frame (the hand's TCP, F_T_EE
0.1034 m) with the peg (0.2 kg) below it, force and torque sensors on its site, and the peg tip
site 0.135 m along the EE z axis (the tool transform). Only the peg collides with the block (parl's
contact classes); the FR3's own geoms do not touch it. The payload (0.5 kg) is declared with
libfranka's set_load so the server's gravity compensation holds it.

F/T. The sensor is read after every 1 ms step in the server's thread (a post-step callback) and
tared with parl.sim.ft_sensor.FTSensor: the same sensor semantics as training (sensor frame z
along the peg, a free hold reads ~0, pressing down +f_z), noise-free. `cell.wrench` is the
FrankyRobot's wrench_source. (franky-sim reports no external-wrench estimate: its
K_F_ext_hat_K is always 0.)

Faults (for tests): `stop_server()` closes the server mid-episode, `pause(s)` stops the 1 kHz
loop for s seconds (states arrive late), `reflex()` makes the server report robot mode Reflex
with cartesian_reflex set (libfranka then aborts the motion as it does on a real arm).

Network: the server binds 127.0.0.1 only.
"""
from __future__ import annotations

import argparse
import copy
import json
import signal
import sys
import threading
import time
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from parl.config_fields import build_dataclass
from parl.deploy.franky_robot import FrankyRobot
from parl.deploy.runtime import _task_of, load_spec
from parl.deploy.safety import DeploymentSafety
from parl.sim.ft_sensor import FTSensor
from parl.tasks.peg_in_hole.rules import TaskConfig
from parl.tasks.peg_in_hole.scene import ASSET_PATH, PAPER, BlockGeometry, scene_xml
from parl.tasks.peg_in_hole.task import geometry

HOST = "127.0.0.1"
TOOL = (0.0, 0.0, 0.135)          # peg tip in franky's EE frame: F/T body 0.035 m + peg 0.1 m
FT_MASS, PEG_MASS = 0.30, 0.20    # kg, as parl's scene
HOLE_XY = (0.55, 0.0)             # m, base frame: below the FR3's default pose's tip


def _parl_scene(g: BlockGeometry = PAPER):
    """parl's MJCF with the block `g` (the committed asset for the paper's)."""
    return ET.parse(ASSET_PATH).getroot() if g == PAPER else ET.fromstring(scene_xml(g))


def cell_task(spec: dict) -> TaskConfig:
    """The peg-in-hole config of a policy.json (parl.deploy.runtime.load_spec): the cell builds
    the block and the start of the task the policy was trained on. ValueError for another task."""
    name, cls_path, params, _ = _task_of(spec)
    if name != "peg_in_hole" or cls_path is not None:
        raise ValueError(f"policy.json task={name!r}: the franky-sim cell builds peg-in-hole's block only")
    return build_dataclass("policy.json task", TaskConfig, params)


def add_peg_and_hole(sim, hole_top, g: BlockGeometry = PAPER) -> None:
    """Add parl's peg (on franky's EE frame), F/T sensor and hole block `g` to a franky-sim
    MujocoSimulator scene before it starts (robot 0)."""
    src = _parl_scene(g)
    scene = sim.scene
    asset = scene.find("asset")
    for mesh in src.find("asset"):
        asset.append(copy.deepcopy(mesh))
    default = scene.find("default")
    if default is None:
        default = ET.SubElement(scene, "default")
    for cls in src.find("default"):
        if cls.get("class") in ("peg", "env"):
            default.append(copy.deepcopy(cls))
    opt = scene.find("option")
    if opt is None:
        opt = ET.SubElement(scene, "option")
    opt.set("cone", "elliptic")
    opt.set("impratio", "5")
    flag = opt.find("flag")
    (flag if flag is not None else ET.SubElement(opt, "flag")).set("multiccd", "disable")
    hole = copy.deepcopy(src.find("worldbody").find("body[@name='hole']"))
    hole.set("name", "cell_hole")
    hole.set("pos", " ".join(f"{v:.6f}" for v in hole_top))
    for g in hole.iter("geom"):
        g.set("name", "cell_" + g.get("name"))
    for s in hole.iter("site"):
        s.set("name", "cell_hole_top")
    sim.worldbody.append(hole)
    hand = next(b for b in sim.worldbody.iter("body") if b.get("name") == "robot0_hand")
    ft = ET.SubElement(hand, "body", name="cell_ft", pos="0 0 0.1034")
    ET.SubElement(ft, "inertial", pos="0 0 0.0175", mass=str(FT_MASS), diaginertia="0.0001 0.0001 0.00015")
    ET.SubElement(ft, "geom", type="cylinder", pos="0 0 0.0175", size="0.035 0.0175", contype="0",
                  conaffinity="0", rgba="0.2 0.2 0.2 1", density="0")
    peg = ET.SubElement(ft, "body", name="cell_peg", pos="0 0 0.035")
    ET.SubElement(peg, "site", name="cell_ft_site", pos="0 0 0")
    ET.SubElement(peg, "inertial", pos="0 0 0.05", mass=str(PEG_MASS), diaginertia="0.00017 0.00017 0.00001")
    ET.SubElement(peg, "geom", name="cell_peg", attrib={"class": "peg"}, type="mesh", mesh="peg")
    ET.SubElement(peg, "site", name="cell_peg_tip", pos="0 0 0.1")
    sensor = scene.find("sensor")
    if sensor is None:
        sensor = ET.SubElement(scene, "sensor")
    ET.SubElement(sensor, "force", name="cell_ft_force", site="cell_ft_site")
    ET.SubElement(sensor, "torque", name="cell_ft_torque", site="cell_ft_site")


class FrankySimCell:
    """franky-sim with parl's peg and hole, served on loopback (module docstring). task: the
    peg-in-hole TaskConfig whose block and start height the cell has (the paper's by default)."""

    def __init__(self, hole_top=None, realtime: bool | float = True, task: TaskConfig | None = None):
        import franky_sim
        from franky_sim.mujoco_simulator import MujocoSimulator

        self.task = task or TaskConfig()
        self.geometry = geometry(self.task)
        self._fs = franky_sim
        self.realtime = realtime
        self.nominal_hole_top = None
        self._sim = MujocoSimulator(enable_visualization=False)
        self._sim.init()
        self.robot_model = self._sim.add_robot()
        self._hole_top0 = None if hole_top is None else np.asarray(hole_top, float)
        self._server = None
        self._lock = threading.Lock()
        self._wrench = np.zeros(6)
        self._reflex = False
        self._reflex_pending = False
        self._paused_until = 0.0
        self.steps = 0
        self.sent_at = [(-1, 0.0)] * 4096
        self._client = None

    # -- lifecycle ----------------------------------------------------------------------------
    def __enter__(self) -> "FrankySimCell":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> None:
        if self._hole_top0 is None:
            # the tip of the FR3's default pose (EE 0.554 m, 0.521 m) minus the start height
            self._hole_top0 = np.array([*HOLE_XY, 0.521 - TOOL[2] - self.task.start_height])
        add_peg_and_hole(self._sim, self._hole_top0, self.geometry)
        self._server = self._fs.SimulationServer(self._sim, hostname_candidates=[HOST])
        self._server.init()          # builds and starts the MuJoCo model
        m, d = self._sim.model, self._sim.data
        self.m, self.d = m, d
        self._tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "cell_peg_tip")
        peg = m.body("cell_peg").id
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "cell_ft_site")
        self._hole_mocap = m.body("cell_hole").mocapid[0]
        self.nominal_hole_top = self._hole_top0.copy()
        self.sensor = FTSensor(d, site, int(m.sensor_adr[m.sensor("cell_ft_force").id]),
                               int(m.sensor_adr[m.sensor("cell_ft_torque").id]),
                               float(m.body_subtreemass[peg]), np.array(m.body_ipos[peg]) - np.array(m.site_pos[site]),
                               m.opt.gravity, 0.0, 0.0)
        self._install_fault_hooks()
        self._sim.register_post_step_callback(self._after_step)
        self._thread = threading.Thread(target=self._loop, name="franky-sim", daemon=True)
        self._running = True
        self._thread.start()

    def _after_step(self, sim) -> None:
        w = self.sensor.read()
        with self._lock:
            self._wrench[:] = w
        self.steps += 1

    def _loop(self) -> None:
        srv = self._server
        rs = srv.robot_servers[0]
        while self._running:
            if time.perf_counter() < self._paused_until:
                time.sleep(5e-4)
                continue
            if self._reflex_pending:
                self._abort_by_reflex(rs)
            srv.run_once(self.realtime)
            # wall time at which each state (libfranka's time = message id, ms) left the server
            mid = getattr(rs, "_FrankaServer__message_id", 0) - 1
            if mid >= 0:
                self.sent_at[mid % len(self.sent_at)] = (mid, time.perf_counter())

    def _install_fault_hooks(self) -> None:
        """Wrap the robot server's state so reflex() can make it report a reflex."""
        from franky_sim.franka_robot_protocol import RobotMode

        cell = self
        rs = self._server.robot_servers[0]
        base = type(rs)

        class _FaultableServer(base):
            @property
            def robot_state(self):
                s = base.robot_state.fget(self)
                if cell._reflex:
                    errs = tuple(i == cell._reflex_index for i in range(len(s.errors)))
                    s = s.replace(robot_mode=RobotMode.kReflex, errors=errs, reflex_reason=errs)
                return s

        rs.__class__ = _FaultableServer

    def close(self) -> None:
        self._running = False
        if getattr(self, "_thread", None) is not None:
            self._thread.join(timeout=5)
        if self._server is not None:
            try:
                self._server.cleanup()
            except Exception:   # noqa: BLE001 - already stopped (stop_server)
                pass
            self._server = None
        try:
            self._sim.cleanup()
        except RuntimeError:
            pass

    # -- the cell -----------------------------------------------------------------------------
    def wrench(self) -> np.ndarray:
        """The F/T sensor's tared wrench after the latest step (FrankyRobot.wrench_source)."""
        with self._lock:
            return self._wrench.copy()

    def state_age(self, robot_time: float) -> float | None:
        """Seconds since the server sent the state stamped robot_time (None if not recorded)."""
        mid = int(round(robot_time * 1000))
        k, t = self.sent_at[mid % len(self.sent_at)]
        return time.perf_counter() - t if k == mid else None

    def tip_pos(self) -> np.ndarray:
        """The peg tip in the simulation (ground truth, for checks)."""
        return self.d.site_xpos[self._tip].copy()

    @property
    def hole_top(self) -> np.ndarray:
        return np.array(self.d.mocap_pos[self._hole_mocap])

    def set_hole(self, top) -> None:
        self.d.mocap_pos[self._hole_mocap] = np.asarray(top, float)

    def start_tip(self, height: float | None = None) -> np.ndarray:
        """Where an episode starts: `height` above the nominal hole top (the task's start height)."""
        h = self.task.start_height if height is None else height
        return self.nominal_hole_top + np.array([0.0, 0.0, h])

    def safety(self):
        """The owner's bounds of this cell (parl.deploy.safety): a box of +-75 mm around the nominal
        hole axis, from 25 mm below the hole top to 80 mm above it; 5 cm/s, 15 mm lead, gains up
        to 2000 N/m and 500 N s/m, 10 mm per state, states at most 200 ms apart (robot clock:
        a real cell uses 50 ms; this one runs on whatever machine runs the tests, a non-RT kernel
        with busy cores where the server itself keeps ~0.4x real time and a reader can lag)."""
        top = self.nominal_hole_top
        return DeploymentSafety(v_max=0.05, l_max=0.015, workspace_low=top + [-0.075, -0.075, -0.025],
                                workspace_high=top + [0.075, 0.075, 0.08], k_max=np.full(3, 2000.0),
                                d_max=np.full(3, 500.0), max_tip_jump=0.01, command_timeout=0.2)

    def connect(self, nominal_gains, **kw):
        """A FrankyRobot on this cell (its F/T as the wrench source, the payload declared). The
        server takes one client: every FrankyRobot of a cell shares its one franky.Robot. The
        adapter's wall-clock watchdog defaults to 1 s here (a real cell: 50 ms; see safety()): the
        server is a Python thread of this process, so a long GIL hold (a garbage collection of a
        big heap) stalls it."""
        com = np.array([0.0, 0.0, 0.1034 + (FT_MASS * 0.0175 + PEG_MASS * 0.085) / (FT_MASS + PEG_MASS)])
        inertia = np.diag([0.002, 0.002, 0.0002])
        robot = FrankyRobot(HOST, tool=TOOL, nominal_gains=nominal_gains, wrench_source=self.wrench,
                            load=None if self._client is not None else (FT_MASS + PEG_MASS, com, inertia),
                            robot=kw.pop("robot", None) or self._client,
                            state_timeout=kw.pop("state_timeout", 1.0), **kw)
        self._client = robot.robot
        return robot

    # -- faults -------------------------------------------------------------------------------
    def stop_server(self) -> None:
        """The server goes away mid-episode (sockets closed, no more states)."""
        self._running = False
        self._thread.join(timeout=5)
        self._server.cleanup()
        self._server = None

    def pause(self, seconds: float) -> None:
        """The 1 kHz loop stops for `seconds`: no states, no control, then it resumes."""
        self._paused_until = time.perf_counter() + float(seconds)

    def reflex(self, index: int = 7) -> None:
        """What a Franka does on a reflex: the running motion is answered "aborted by reflex"
        over TCP, the arm holds, and the state reports robot mode Reflex with error flag `index`
        set (libfranka then raises in the client's control loop); index 7 is libfranka's
        cartesian_reflex. Done in the server's thread."""
        self._reflex_index = int(index)
        self._reflex_pending = True

    def _abort_by_reflex(self, rs) -> None:
        from franky_sim.franka_robot_protocol import BaseCommand, MoveStatus, RobotCommand

        self._reflex_pending = False
        self._reflex = True
        motion = rs.current_motion_id
        rs.stop_motion(send_preemption_signal=False)
        if motion:
            BaseCommand.send_response(rs._tcp_socket, RobotCommand.kMove, motion, MoveStatus.kReflexAborted)
            rs.reset_current_motion_id()


def main(argv=None) -> int:
    """Serve the cell on 127.0.0.1 until interrupted (what `python -m parl.deploy --host 127.0.0.1`
    connects to). Over this path the wrench is franky-sim's external-wrench estimate, always 0:
    the simulated F/T sensor is read in-process only (FrankySimCell.connect)."""
    ap = argparse.ArgumentParser(prog="python -m parl.deploy.franky_cell", description=main.__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=None, help="stop after this long (default: until Ctrl-C)")
    ap.add_argument("--safety-out", default=None, help="write this cell's safety config (JSON) here")
    ap.add_argument("--policy", default=None, metavar="ART",
                    help="an exported policy dir: the cell gets the block and start of its task (default: the paper's)")
    a = ap.parse_args(argv)
    task = None
    if a.policy:
        try:
            task = cell_task(load_spec(a.policy))
        except (OSError, ValueError) as e:   # no policy.json, not one, another task, a field out of range
            print(f"parl.deploy.franky_cell: {e}", file=sys.stderr)
            return 2
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    with FrankySimCell(task=task) as cell:
        if a.safety_out:
            with open(a.safety_out, "w") as f:
                json.dump(cell.safety().to_dict(), f, indent=2)
        top, t = cell.nominal_hole_top, cell.task
        print(f"franky-sim cell on {HOST}: hole top {np.round(top, 4).tolist()} m (radial clearance "
              f"{t.radial_clearance * 1000:g} mm, chamfer {t.chamfer * 1000:g} mm), tool {list(TOOL)} m; goal for a "
              f"{t.goal_depth * 1000:g} mm deep insertion: {np.round(top - [0, 0, t.goal_depth], 4).tolist()}", flush=True)
        try:
            stop.wait(a.seconds)
        except KeyboardInterrupt:
            pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
