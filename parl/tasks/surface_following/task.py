"""SurfaceFollowingTask: slide a probe along a path across an uncertain plate with the normal force
in a band (rules.py: config, reward; kernel.py: the per-tick rule; scene.py: plate and probe).

Episode: the plate moves by U(-offset_range, offset_range) on x and y, by U(-height_range,
height_range) in height and tilts by U(-tilt_range, tilt_range) about its y axis; the path
estimate has a N(0, goal_estimate_std) x-y error and assumes the nominal height and no tilt.
`reset(path_offset=, estimate_error=, height_offset=, tilt=)` fixes any of them (m, m, m, rad).

The robot-state observation is peg-in-hole's (goal_rel to the moving target, wrench, tcp_vel),
so every interface runs unchanged; what success needs beyond reaching a point is in the kernel.
The target moves with the progress along the estimated path (target_from = "estimate"), a rule
the robot runtime repeats from the robot's state (target.py: SurfaceFollowingObserver), so the
task's policies export; under target_from = "true_path" (older configs) they do not.
"""
from __future__ import annotations

import numpy as np

from parl.evaluation.phases import PhaseBounds, touch_index
from parl.evaluation.registry import Metric
from parl.tasks.base import Task, register
from parl.tasks.peg_in_hole.rules import STATE_OBSERVATIONS, write_state_observation
from parl.tasks.surface_following import kernel as K
from parl.tasks.surface_following import rules
from parl.tasks.surface_following.rules import SurfaceFollowingConfig
from parl.tasks.surface_following.scene import PLATE_TOP, scene_xml
from parl.tasks.surface_following.target import SurfaceFollowingObserver

EPISODE_SHAPES = {"path_offset": (2,), "estimate_error": (2,), "height_offset": (), "tilt": ()}

# The evaluation columns this task adds (eval.csv; channels from SurfaceFollowingTask.episode_record).
METRICS = (
    Metric("path_progress", "Path covered in contact", "1", "higher",
           "progress along the path in contact at the end / path length", ("path_progress",),
           lambda c, dt: c["path_progress"], motion=False, when_present=True),
    Metric("band_path_fraction", "Covered path in the force band", "1", "higher",
           "path covered with the normal force in the band / path covered (0 without contact)",
           ("band_path_fraction",), lambda c, dt: c["band_path_fraction"], motion=False, when_present=True),
    Metric("band_time_fraction", "Time in the force band after first contact", "1", "higher",
           "ticks with the normal force in the band / ticks since first contact (0 without contact)",
           ("band_time_fraction",), lambda c, dt: c["band_time_fraction"], motion=False, when_present=True),
)


def _tilted(tilt: float) -> tuple[np.ndarray, np.ndarray]:
    """(path direction, surface normal) of a plate tilted by `tilt` about its y axis."""
    c, s = np.cos(tilt), np.sin(tilt)
    return np.array([c, 0.0, -s]), np.array([s, 0.0, c])


@register
class SurfaceFollowingTask(Task):
    name = "surface_following"
    config_cls = SurfaceFollowingConfig
    tip_site = "probe_tip"
    tool_body = "probe"
    state_observations = STATE_OBSERVATIONS
    kernel = K.following_kernel
    metrics = METRICS
    observer = SurfaceFollowingObserver
    reward_at_rest = "none"   # potential and progress differences: a probe at rest earns nothing

    def __init__(self, cfg: SurfaceFollowingConfig | None = None):
        super().__init__(cfg)
        c = self.cfg
        self.kernel_params = np.zeros(K.N_PARAMS)
        self.kernel_state = np.zeros(K.N_STATE, dtype=np.int64)
        # the kernel moves both targets along the path: goal / goal_hat are views of its parameters
        self.goal = self.kernel_params[K.GOAL:K.GOAL + 3]
        self.goal_hat = self.kernel_params[K.GOAL_HAT:K.GOAL_HAT + 3]
        self.kernel_params[K.LENGTH:K.FRACTION + 1] = (c.path_length, c.lookahead, c.press_depth, c.track_tol,
                                                       c.contact_force, c.force_low, c.force_high, c.force_abort,
                                                       c.end_tol, c.band_fraction)
        self.kernel_params[K.FROM_ESTIMATE] = float(c.target_from == "estimate")
        self.kernel_params[K.ZONE] = c.contact_zone
        self.plate_top = PLATE_TOP.copy()
        self.plate_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._mocap = -1
        self._rewarded = np.zeros(3)      # (approach potential, progress, band) at the last reward

    # -- scene ------------------------------------------------------------------------------------
    def scene_xml(self) -> str:
        return scene_xml(self.cfg.path_length, self.cfg.offset_range)

    def bind(self, scene) -> dict[str, int]:
        self._mocap = int(scene.model.body("plate").mocapid[0])
        self.kernel_params[K.HOLD] = int(round(self.cfg.success_hold / scene.dt))
        return {"plate_mocap": self._mocap, "plate_geom": scene.model.geom("plate").id,
                "probe_geom": scene.model.geom("probe").id}

    def nominal_path_start(self) -> np.ndarray:
        return PLATE_TOP - np.array([self.cfg.path_length / 2, 0.0, 0.0])

    def start_tip(self, scene) -> np.ndarray:
        return self.nominal_path_start() + np.array([0.0, 0.0, self.cfg.start_height])

    def workspace(self, scene) -> tuple[np.ndarray, np.ndarray]:
        c = self.cfg
        reach = np.array([c.path_length / 2 + c.offset_range + c.workspace_margin, c.offset_range + c.workspace_margin])
        lowest = c.height_range + np.sin(c.tilt_range) * c.path_length / 2
        low = np.r_[PLATE_TOP[:2] - reach, PLATE_TOP[2] - lowest - c.workspace_below]
        high = np.r_[PLATE_TOP[:2] + reach, PLATE_TOP[2] + c.start_height + c.workspace_above_start]
        return low, high

    # -- episode ----------------------------------------------------------------------------------
    def check_episode(self, episode: dict) -> dict:
        unknown = sorted(set(episode) - set(EPISODE_SHAPES))
        if unknown:
            raise TypeError(f"surface_following reset: unknown argument(s) {unknown}; allowed: {', '.join(EPISODE_SHAPES)}")
        out = {}
        for k, shape in EPISODE_SHAPES.items():
            v = episode.get(k)
            if v is not None:
                v = np.asarray(v, dtype=np.float64)
                if v.shape != shape or not np.all(np.isfinite(v)):
                    what = "2 finite values (x, y) in metres" if shape else ("a finite angle, rad" if k == "tilt"
                                                                             else "a finite length, m")
                    raise ValueError(f"reset {k}={v.tolist()}: allowed: {what}")
            out[k] = v
        return out

    def reset(self, rng: np.random.Generator, scene, path_offset=None, estimate_error=None, height_offset=None,
              tilt=None) -> None:
        """Draws from rng in this order: offset, estimate error, height, tilt (each only if not given)."""
        c = self.cfg
        frozen = c.frozen_noise
        if path_offset is None:
            path_offset = np.zeros(2) if frozen else rng.uniform(-c.offset_range, c.offset_range, size=2)
        if estimate_error is None:
            estimate_error = np.zeros(2) if frozen else rng.normal(0.0, c.goal_estimate_std, size=2)
        if height_offset is None:
            height_offset = 0.0 if frozen else rng.uniform(-c.height_range, c.height_range)
        if tilt is None:
            tilt = 0.0 if frozen else rng.uniform(-c.tilt_range, c.tilt_range)
        tilt = float(tilt)
        self.plate_top = PLATE_TOP + np.array([path_offset[0], path_offset[1], float(height_offset)])
        # MuJoCo's quaternion (w, x, y, z) of a rotation by `tilt` about y: the path direction
        # (cos, 0, -sin) descends for a positive tilt
        self.plate_quat = np.array([np.cos(tilt / 2), 0.0, np.sin(tilt / 2), 0.0])
        scene.data.mocap_pos[self._mocap] = self.plate_top
        scene.data.mocap_quat[self._mocap] = self.plate_quat
        u, n = _tilted(tilt)
        P = self.kernel_params
        P[K.P0:K.P0 + 3] = self.plate_top - u * c.path_length / 2
        P[K.U:K.U + 3], P[K.N:K.N + 3] = u, n
        est_top = PLATE_TOP + np.array([path_offset[0] + estimate_error[0], path_offset[1] + estimate_error[1], 0.0])
        P[K.P0_HAT:K.P0_HAT + 3] = est_top - np.array([c.path_length / 2, 0.0, 0.0])
        P[K.U_HAT:K.U_HAT + 3], P[K.N_HAT:K.N_HAT + 3] = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
        # the targets before first contact: the path start, press_depth below each surface
        self.goal[:] = P[K.P0:K.P0 + 3] - c.press_depth * n
        self.goal_hat[:] = P[K.P0_HAT:K.P0_HAT + 3] - np.array([0.0, 0.0, c.press_depth])
        self._rewarded[:] = (-self._approach_distance(self.start_tip(scene)), 0.0, 0.0)

    # -- progress, as the kernel keeps it ---------------------------------------------------------
    @property
    def progress(self) -> float:
        """Path covered in contact so far, m."""
        return self.kernel_state[K.PROGRESS] / K.NM

    @property
    def band_progress(self) -> float:
        """The part of it covered with the normal force in the band, m."""
        return self.kernel_state[K.BAND] / K.NM

    @property
    def touched(self) -> bool:
        return bool(self.kernel_state[K.TOUCHED])

    def _approach_distance(self, tip: np.ndarray) -> float:
        return float(np.linalg.norm(tip - self.goal)) / self.cfg.start_height

    # -- reward, observations --------------------------------------------------------------------
    def reward(self, tip: np.ndarray, success: bool) -> float:
        shaped = not self.touched if self.cfg.approach_until == "touch" else self.kernel_state[K.PROGRESS] == 0
        potential = -self._approach_distance(tip) if shaped else 0.0
        now = np.array([potential, self.progress, self.band_progress])
        gain = now - self._rewarded
        self._rewarded[:] = now
        return rules.reward(gain[0], gain[1], gain[2], self.cfg.path_length, success, self.cfg)

    def make_observer(self):
        # under true_path the target follows what only the simulator knows: no robot-side observer
        return super().make_observer() if self.cfg.target_from == "estimate" else None

    no_observer_reason = ("its target advanced along the true path (env.task.target_from=true_path), which no "
                          "robot measures; retrain with env.task.target_from=estimate")

    def write_state_observation(self, out: np.ndarray, sim, obs_scale, v_scale: float) -> None:
        # written here for both target rules (the observer exists under "estimate" only): peg-in-
        # hole's layout with the moving target the kernel writes in place, the noise drawn in the
        # default's order (wrench, then goal)
        w = sim.observe_wrench()
        g = self.goal_hat - sim.tip_pos
        noise = self.goal_noise(sim)
        g = g if noise is None else g + noise
        write_state_observation(out, g, w, sim.tip_vel, obs_scale, v_scale)

    def episode_record(self) -> dict:
        s, L = self.kernel_state, self.cfg.path_length
        return {"path_progress": self.progress / L,
                "band_path_fraction": self.band_progress / self.progress if s[K.PROGRESS] else 0.0,
                "band_time_fraction": s[K.TICKS_BAND] / s[K.TICKS_TOUCHED] if s[K.TICKS_TOUCHED] else 0.0}

    def view_point(self) -> np.ndarray:
        return self.plate_top

    # -- export (policy.json) ----------------------------------------------------------------------
    frame_description = "the nominal centre of the plate's top face (the path's midpoint)"

    @property
    def frame_origin(self) -> np.ndarray:
        return PLATE_TOP

    def export_reference(self) -> dict:
        c = self.cfg
        return {"path_length": c.path_length, "press_depth": c.press_depth, "lookahead": c.lookahead,
                "goal": "goal = the path point min(progress + lookahead, path_length) from the path start "
                        "(the start itself before first contact), press_depth below the surface",
                "sim_nominal_plate_top": PLATE_TOP}

    # -- evaluation protocol -----------------------------------------------------------------------
    def grid_episode(self, offset_m: np.ndarray) -> dict:
        return {"path_offset": offset_m}

    phases = {"approach": "free-space motion until the first contact", "following": "from the first contact on"}

    def phase_bounds(self, traj: dict) -> PhaseBounds:
        """Approach until the touch (parl.evaluation.phases.touch_index), then following: the
        landing on the plate and the slide along the path are the episode after it."""
        n = len(traj["t"])
        touch = touch_index(traj)
        start = n if touch is None else touch
        return PhaseBounds(events={"touch": touch}, phases={"approach": slice(0, start), "following": slice(start, n)})

    @classmethod
    def check_eval_grid(cls, cfg: SurfaceFollowingConfig, grid_mm) -> None:
        if max(abs(x) for x in grid_mm) > 1000 * cfg.offset_range + 1e-9:
            raise ValueError(f"eval.grid_mm={list(grid_mm)}: offsets must lie within the training range "
                             f"+-{1000 * cfg.offset_range} mm (env.task.offset_range)")
