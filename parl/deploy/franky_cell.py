"""A simulated Franka cell behind the real robot protocol: franky-sim (a libfranka-protocol server
over a MuJoCo FR3) with a parl task's tool, wrist F/T sensor and world added to its scene.

    with FrankySimCell(task=cfg) as cell:           # server on 127.0.0.1 (loopback only), 1 kHz
        robot = cell.connect(runtime.nominal_gains) # a FrankyRobot over the protocol
        cell.set_hole(top)                          # moves the block (plate); robot.move_to(cell.start_tip())

Scene. franky-sim's FR3 (its own MJCF and the pinocchio model its server compensates gravity
with) plus, from parl's scene of the task's config (as training builds it; `python -m
parl.deploy.franky_cell --policy ART` takes the config from the policy's policy.json):
  peg-in-hole: the block of the config's radial clearance, chamfer and hole depth
    (assets/peg_in_hole.xml for the paper's: the 32-piece hole block and the peg mesh), the peg
    (0.2 kg) with its tip 0.135 m along the EE z axis;
  surface following: the plate (sized for the config's path and offsets) and the probe (0.1 kg,
    spherical tip 0.115 m along the EE z axis);
each with its contact classes and the contact options (elliptic cones, impratio 5, multiccd
off), an F/T body (0.3 kg) at franky's EE frame (the hand's TCP, F_T_EE 0.1034 m) with the tool
below it and force and torque sensors on its site. Only the tool collides with the task's world
(parl's contact classes); the FR3's own geoms do not touch it. The payload is declared with
libfranka's set_load so the server's gravity compensation holds it. The task frame's origin
(hole top, plate top centre) is placed so that the episode's start tip lies below the FR3's
default pose's tool tip, at x = 0.55 m.

F/T. The sensor is read after every 1 ms step in the server's thread (a post-step callback) and
tared with parl.sim.ft_sensor.FTSensor: the same sensor semantics as training (sensor frame z
along the tool, a free hold reads ~0, pressing down +f_z), noise-free. `cell.wrench` is the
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
from dataclasses import dataclass

import mujoco
import numpy as np

from parl.config_fields import build_dataclass
from parl.deploy.franky_robot import FrankyRobot
from parl.deploy.runtime import _task_of, load_spec
from parl.deploy.safety import DeploymentSafety, speed_limits
from parl.sim.ft_sensor import FTSensor
from parl.tasks.peg_in_hole.rules import TaskConfig
from parl.tasks.peg_in_hole.scene import ASSET_PATH, PAPER, BlockGeometry
from parl.tasks.peg_in_hole.scene import scene_xml as peg_scene_xml
from parl.tasks.peg_in_hole.task import geometry
from parl.tasks.surface_following.rules import SurfaceFollowingConfig
from parl.tasks.surface_following.scene import scene_xml as surface_scene_xml

HOST = "127.0.0.1"
FT_MASS = 0.30                    # kg, the F/T body, as parl's scene
HOLE_XY = (0.55, 0.0)             # m, base frame: below the FR3's default pose's tip
DEFAULT_TIP = np.array([0.554, 0.0, 0.521])   # franky's EE in the FR3's default pose (the tool adds below)
SENSOR_FACE = 0.035               # m, the F/T body's length: the tool body starts here on the EE z axis


@dataclass(frozen=True)
class CellLayout:
    """A task as the cell builds it: parl's MJCF of its config (`scene`), the world body placed at
    the task frame's origin (`world_body`) and the contact classes it uses, the tool body whose
    children go below the F/T body and its tip site, and, relative to the origin, where an
    episode starts (`start_offset`) and the goal estimate the runtime is given (`goal_offset`)."""

    config: object
    scene: ET.Element
    world_body: str
    classes: tuple[str, ...]
    tool_body: str
    tip_site: str
    start_offset: np.ndarray
    goal_offset: np.ndarray
    goal_phrase: str              # what the goal is, for the CLI's line

    @property
    def tool_tip(self) -> tuple[float, float, float]:
        """The tool tip in franky's EE frame, m: the F/T body, then the tip site of the tool body."""
        site = next(x for x in self.scene.iter("site") if x.get("name") == self.tip_site)
        return (0.0, 0.0, round(SENSOR_FACE + float(site.get("pos").split()[2]), 9))

    def tool_inertial(self) -> tuple[float, float]:
        """(mass kg, centre of mass along the EE z axis from the sensor face, m) of the tool body."""
        body = next(b for b in self.scene.iter("body") if b.get("name") == self.tool_body)
        inertial = body.find("inertial")
        return float(inertial.get("mass")), float(inertial.get("pos").split()[2])


def _peg_layout(t: TaskConfig, g: BlockGeometry | None = None) -> CellLayout:
    g = geometry(t) if g is None else g
    scene = ET.parse(ASSET_PATH).getroot() if g == PAPER else ET.fromstring(peg_scene_xml(g))
    return CellLayout(t, scene, "hole", ("peg", "env"), "peg", "peg_tip", np.array([0.0, 0.0, t.start_height]),
                      np.array([0.0, 0.0, -t.goal_depth]), f"goal for a {t.goal_depth * 1000:g} mm deep insertion")


def _surface_layout(t: SurfaceFollowingConfig) -> CellLayout:
    scene = ET.fromstring(surface_scene_xml(t.path_length, t.offset_range))
    half = t.path_length / 2
    return CellLayout(t, scene, "plate", ("probe", "plate"), "probe", "probe_tip",
                      np.array([-half, 0.0, t.start_height]), np.array([-half, 0.0, -t.press_depth]),
                      f"goal (the path start, {t.press_depth * 1000:g} mm below the surface)")


LAYOUTS = {"peg_in_hole": (TaskConfig, _peg_layout), "surface_following": (SurfaceFollowingConfig, _surface_layout)}


def cell_layout(task) -> CellLayout:
    """The layout of a task config the cell builds (peg-in-hole's or surface following's)."""
    for cls, layout in LAYOUTS.values():
        if isinstance(task, cls):
            return layout(task)
    raise ValueError(f"task config {type(task).__name__}: the franky-sim cell builds {' and '.join(LAYOUTS)} only")


def cell_task(spec: dict):
    """The task config of a policy.json (parl.deploy.runtime.load_spec): the cell builds the world
    and the start of the task the policy was trained on. ValueError for a task it does not build."""
    name, cls_path, params, _ = _task_of(spec)
    if name not in LAYOUTS or cls_path is not None:
        raise ValueError(f"policy.json task={name!r}: the franky-sim cell builds {' and '.join(LAYOUTS)} only")
    return build_dataclass("policy.json task", LAYOUTS[name][0], params)


def add_task_scene(sim, origin, layout: CellLayout) -> None:
    """Add the layout's tool (below an F/T body on franky's EE frame, with force and torque sensors
    on its site) and world body (at `origin`) to a franky-sim MujocoSimulator scene before it
    starts (robot 0), with the contact classes and options parl's scene has."""
    src = layout.scene
    scene = sim.scene
    asset = scene.find("asset")
    for mesh in src.find("asset"):
        asset.append(copy.deepcopy(mesh))
    default = scene.find("default")
    if default is None:
        default = ET.SubElement(scene, "default")
    for cls in src.iter("default"):
        if cls.get("class") in layout.classes:
            default.append(copy.deepcopy(cls))
    opt = scene.find("option")
    if opt is None:
        opt = ET.SubElement(scene, "option")
    opt.set("cone", "elliptic")
    opt.set("impratio", "5")
    flag = opt.find("flag")
    (flag if flag is not None else ET.SubElement(opt, "flag")).set("multiccd", "disable")
    world = copy.deepcopy(src.find("worldbody").find(f"body[@name='{layout.world_body}']"))
    world.set("name", "cell_world")
    world.set("pos", " ".join(f"{v:.6f}" for v in origin))
    for g in world.iter("geom"):
        g.set("name", "cell_" + g.get("name"))
    for s in world.iter("site"):
        s.set("name", "cell_" + s.get("name"))
    sim.worldbody.append(world)
    hand = next(b for b in sim.worldbody.iter("body") if b.get("name") == "robot0_hand")
    ft = ET.SubElement(hand, "body", name="cell_ft", pos="0 0 0.1034")
    ET.SubElement(ft, "inertial", pos=f"0 0 {SENSOR_FACE / 2}", mass=str(FT_MASS), diaginertia="0.0001 0.0001 0.00015")
    ET.SubElement(ft, "geom", type="cylinder", pos=f"0 0 {SENSOR_FACE / 2}", size=f"0.035 {SENSOR_FACE / 2}",
                  contype="0", conaffinity="0", rgba="0.2 0.2 0.2 1", density="0")
    tool = ET.SubElement(ft, "body", name="cell_tool", pos=f"0 0 {SENSOR_FACE}")
    ET.SubElement(tool, "site", name="cell_ft_site", pos="0 0 0")
    body = next(b for b in src.iter("body") if b.get("name") == layout.tool_body)
    for child in body:
        if (child.tag == "site" and child.get("name") == "ft_site") or child.get("class") == "visual":
            continue          # the sensor site is the cell's own; visual-only parts are left out
        child = copy.deepcopy(child)
        if child.tag == "site":
            child.set("name", "cell_tool_tip" if child.get("name") == layout.tip_site else "cell_" + child.get("name"))
        elif child.get("name"):
            child.set("name", "cell_" + child.get("name"))
        tool.append(child)
    sensor = scene.find("sensor")
    if sensor is None:
        sensor = ET.SubElement(scene, "sensor")
    ET.SubElement(sensor, "force", name="cell_ft_force", site="cell_ft_site")
    ET.SubElement(sensor, "torque", name="cell_ft_torque", site="cell_ft_site")


TOOL = _peg_layout(TaskConfig()).tool_tip   # the peg tip in franky's EE frame: (0, 0, 0.135) m


def add_peg_and_hole(sim, hole_top, g: BlockGeometry = PAPER) -> None:
    """add_task_scene for peg-in-hole with the block `g` (the committed asset for the paper's)."""
    add_task_scene(sim, hole_top, _peg_layout(TaskConfig(), g))


class FrankySimCell:
    """franky-sim with a task's tool and world, served on loopback (module docstring). task: the
    task config whose world and start the cell has: a peg-in-hole TaskConfig (the paper's by
    default: its block) or a SurfaceFollowingConfig (its plate and probe). hole_top: where the
    task frame's origin goes (peg-in-hole: the hole top; surface following: the plate top's centre),
    default: the episode's start tip right below the FR3's default pose's tool tip. joint_friction:
    a scale of the FR3 model's joint Coulomb friction (1: as franky-sim models it; 0: none, as on
    parl's Panda -- a diagnostic)."""

    def __init__(self, hole_top=None, realtime: bool | float = True, task=None, joint_friction: float = 1.0):
        if not 0.0 <= float(joint_friction) <= 10.0:
            raise ValueError(f"joint_friction={joint_friction}: allowed: 0 to 10 (a scale of the FR3's joint friction)")
        import franky_sim
        from franky_sim.mujoco_simulator import MujocoSimulator

        self.task = task or TaskConfig()
        self.layout = cell_layout(self.task)
        self.tool = self.layout.tool_tip
        self._fs = franky_sim
        self.realtime = realtime
        self.nominal_origin = None
        self._sim = MujocoSimulator(enable_visualization=False)
        self._sim.init()
        self.robot_model = self._sim.add_robot()
        self.joint_friction = float(joint_friction)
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
        # called as hook(cell, wrench) after every 1 ms physics step, in the server's thread
        # (parl.replay.cell_trial's judge: the task's per-tick rule at training's rate)
        self.step_hooks = []

    # -- lifecycle ----------------------------------------------------------------------------
    def __enter__(self) -> "FrankySimCell":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> None:
        if self._hole_top0 is None:
            # the start tip below the FR3's default pose's EE (0.554 m, 0.521 m), at HOLE_XY
            self._hole_top0 = np.array([*HOLE_XY, DEFAULT_TIP[2] - self.tool[2]]) - self.layout.start_offset
        add_task_scene(self._sim, self._hole_top0, self.layout)
        self._server = self._fs.SimulationServer(self._sim, hostname_candidates=[HOST])
        self._server.init()          # builds and starts the MuJoCo model
        m, d = self._sim.model, self._sim.data
        self.m, self.d = m, d
        # franky-sim's FR3 MJCF gives every joint Coulomb friction (frictionloss 0.25-1.14 N m;
        # parl's Panda has none): at K = 1000 N/m it holds the tip 2-3 mm off the reference
        m.dof_frictionloss[:] *= self.joint_friction
        self._tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "cell_tool_tip")
        peg = m.body("cell_tool").id
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "cell_ft_site")
        self._hole_mocap = m.body("cell_world").mocapid[0]
        self.nominal_origin = self._hole_top0.copy()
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
        for hook in self.step_hooks:
            hook(self, w)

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
        """The tool tip in the simulation (ground truth, for checks)."""
        return self.d.site_xpos[self._tip].copy()

    @property
    def nominal_hole_top(self) -> np.ndarray:
        """Peg-in-hole's name for the task frame's nominal origin (the hole top)."""
        return self.nominal_origin

    @property
    def hole_top(self) -> np.ndarray:
        """Where the task's world body (the block, the plate) is now: its origin."""
        return np.array(self.d.mocap_pos[self._hole_mocap])

    def set_hole(self, top, quat=None) -> None:
        """Move the task's world body (block, plate) to origin `top` and, if given, orientation
        `quat` (MuJoCo's w, x, y, z; surface following's tilted plate)."""
        self.d.mocap_pos[self._hole_mocap] = np.asarray(top, float)
        if quat is not None:
            self.d.mocap_quat[self._hole_mocap] = np.asarray(quat, float)

    def tip_twist(self) -> np.ndarray:
        """(6,) the tool tip's linear and angular velocity in the base frame (ground truth)."""
        res = np.zeros(6)
        mujoco.mj_objectVelocity(self.m, self.d, mujoco.mjtObj.mjOBJ_SITE, self._tip, res, 0)
        return np.r_[res[3:], res[:3]]           # MuJoCo gives (angular, linear)

    @property
    def goal(self) -> np.ndarray:
        """The goal estimate the runtime is given for the nominal world (--goal): peg-in-hole the
        insertion goal, goal_depth below the hole top; surface following the first target, the
        path start press_depth below the plate's surface."""
        return self.nominal_origin + self.layout.goal_offset

    def start_tip(self, height: float | None = None) -> np.ndarray:
        """Where an episode starts: `height` (default the task's start height) above the nominal
        hole top or path start."""
        start = self.nominal_origin + self.layout.start_offset
        return start if height is None else start + np.array([0.0, 0.0, height - self.layout.start_offset[2]])

    def safety(self, limits: str = "cell"):
        """The owner's bounds of this cell (parl.deploy.safety): a box of +-75 mm around the nominal
        hole axis (+-75 mm beyond either end of surface following's path on x), from 25 mm below
        the hole top (plate top) to 80 mm above it; gains up to 2000 N/m and 500 N s/m, 10 mm per
        state, states at most 200 ms apart (robot clock: a real cell uses 50 ms; this one runs on
        whatever machine runs the tests, a non-RT kernel with busy cores where the server itself
        keeps ~0.4x real time and a reader can lag). Speed and lead, by `limits`:
          cell        5 cm/s and 15 mm, a cautious first cell's (the default: deploy, the CLI);
          simulation  parl's simulated cell's (parl.deploy.safety.SPEED_LIMITS: 25 cm/s, 50 mm),
                      so that a transfer trial changes the robot and nothing else. Under the cell's
                      limits an interface trained without a speed bound is slowed: VICES seed 0
                      of the peg moves at 5 cm/s instead of ~20 cm/s, on either robot."""
        v_max, l_max = speed_limits(limits)
        top = self.nominal_origin
        reach = np.array([0.075 + abs(self.layout.start_offset[0]), 0.075, 0.0])
        return DeploymentSafety(v_max=v_max, l_max=l_max, workspace_low=top - reach + [0.0, 0.0, -0.025],
                                workspace_high=top + reach + [0.0, 0.0, 0.08], k_max=np.full(3, 2000.0),
                                d_max=np.full(3, 500.0), max_tip_jump=0.01, command_timeout=0.2)

    def connect(self, nominal_gains, **kw):
        """A FrankyRobot on this cell (its F/T as the wrench source, the payload declared). The
        server takes one client: every FrankyRobot of a cell shares its one franky.Robot. The
        adapter's wall-clock watchdog defaults to 1 s here (a real cell: 50 ms; see safety()): the
        server is a Python thread of this process, so a long GIL hold (a garbage collection of a
        big heap) stalls it."""
        tool_mass, tool_com = self.layout.tool_inertial()
        mass = FT_MASS + tool_mass
        com = np.array([0.0, 0.0, 0.1034 + (FT_MASS * SENSOR_FACE / 2 + tool_mass * (SENSOR_FACE + tool_com)) / mass])
        inertia = np.diag([0.002, 0.002, 0.0002])
        # the F/T site sits on franky's EE frame unrotated: its axes are the EE frame's
        robot = FrankyRobot(HOST, tool=self.tool, nominal_gains=nominal_gains, wrench_source=self.wrench,
                            sensor_axes=kw.pop("sensor_axes", "ee"),
                            load=None if self._client is not None else (mass, com, inertia),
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


def describe(cell) -> str:
    """The cell's world in a phrase (the CLI's first line)."""
    top, t = np.round(cell.nominal_origin, 4).tolist(), cell.task
    if isinstance(t, TaskConfig):
        return (f"hole top {top} m (radial clearance {t.radial_clearance * 1000:g} mm, chamfer "
                f"{t.chamfer * 1000:g} mm)")
    return f"plate top centre {top} m (path {t.path_length * 1000:g} mm along +x, centred on it)"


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
        print(f"franky-sim cell on {HOST}: {describe(cell)}, tool {list(cell.tool)} m; {cell.layout.goal_phrase}: "
              f"{np.round(cell.goal, 4).tolist()}", flush=True)
        try:
            stop.wait(a.seconds)
        except KeyboardInterrupt:
            pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
