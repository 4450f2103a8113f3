"""The gymnasium face (parl.envs.gym): API compliance, registration, seeding, info, errors,
rendering in any order of env creation and videos at a fixed frame rate; parl.envs' exports."""
from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import parl  # noqa: F401  (registers parl/PegInHole-v0)
from parl.envs.factory import make_env
from parl.envs.gym import ENV_ID, PegInHoleGymEnv
from parl.interfaces import INTERFACES
from parl.tasks.peg_in_hole import TaskConfig

NAMES = sorted(INTERFACES)   # every registered interface
SHORT_KW = {"apf": {"decision_period": 0.02}}
SHORT_TASK = {"timeout": 1.0, "success_hold": 0.1}


def make_short(name, **kw):
    return gymnasium.make(ENV_ID, action=name, action_kwargs=SHORT_KW.get(name), task=dict(SHORT_TASK), **kw)


@pytest.mark.parametrize("name", NAMES)
def test_check_env(name):
    env = make_short(name)
    obs_dim, act_dim = INTERFACES[name].expected_obs_dim, INTERFACES[name].expected_action_dim
    assert env.observation_space == gymnasium.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (act_dim,), np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the only expected warnings: the observation Box is unbounded (forces are not bounded a priori)
        warnings.filterwarnings("ignore", message=r".*Box observation space (minimum|maximum) value is")
        # rendering: test_record_video, in a child process (MuJoCo fixes its GL backend when
        # imported, and this process imported it without an offscreen one)
        check_env(env.unwrapped, skip_render_check=True)
    env.close()
    env.close()   # closing twice is allowed


def test_import_parl_registers_cheaply():
    # the bare package loads nothing: gymnasium comes with parl.envs, not with the robot runtime
    subprocess.run([sys.executable, "-c", "import sys, parl; assert 'gymnasium' not in sys.modules"], check=True, timeout=60)
    heavy = ("heavy = [m for m in ('torch', 'torchrl', 'mujoco', 'numba') if m in sys.modules]; "
             "assert not heavy, heavy")
    # `import parl` is enough, whether gymnasium is imported before it, after it or through a submodule
    for imports in ("gymnasium, parl.envs", "parl, gymnasium", "gymnasium, parl", "parl, gymnasium.spaces"):
        code = f"import sys, {imports}; import gymnasium; assert 'parl/PegInHole-v0' in gymnasium.registry; {heavy}"
        subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_gym_make_after_only_import_parl():
    code = ("import gymnasium as gym, numpy as np, parl\n"
            "env = gym.make('parl/PegInHole-v0', action='tcp_vel', task={'timeout': 0.1, 'success_hold': 0.05})\n"
            "obs, info = env.reset(seed=0)\n"
            "assert obs.shape == env.observation_space.shape and 'distance' in info\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]


@pytest.mark.parametrize("name", NAMES)
def test_parl_envs_exports_make_env_and_the_policy_input_apart(name):
    from parl.envs import ObservationKeys, interface_transform, make_env as exported, observation_keys
    from parl.envs.factory import interface_transform as it
    assert exported is make_env and interface_transform is it
    env = exported(name, SHORT_KW.get(name), TaskConfig(**SHORT_TASK), seed=0)
    keys = observation_keys(env)
    assert isinstance(keys, ObservationKeys) and keys.policy == "observation"
    assert set(keys.privileged) == {"success", "distance", "goal_err_xy"}
    # every entry of the spec is named once: a new one must be classified
    named = [keys.policy, *keys.parts, *keys.state, *keys.privileged, *keys.bookkeeping]
    assert sorted(named) == sorted(env.observation_spec.keys()), (named, list(env.observation_spec.keys()))
    # the policy's input is its parts, in order: no ground truth in it
    td = env.reset()
    td = env.step(td.set("action", env.action_spec.rand()))["next"]
    import torch
    assert torch.equal(td[keys.policy], torch.cat([td[k] for k in keys.parts], dim=-1))
    assert not set(keys.parts) & set(keys.privileged)
    env.close()


def test_make_seeding_info_and_errors():
    env = gymnasium.make(ENV_ID, action="tcp_vel", task={"timeout": 0.2, "success_hold": 0.1})
    assert isinstance(env.unwrapped, PegInHoleGymEnv)
    acts = [np.array([1.0, -0.5, -1.0], np.float32), np.array([-1.0, 0.3, 0.2], np.float32)]

    def episode(seed):
        obs, info = env.reset(seed=seed)
        out = [obs]
        rews = []
        for a in acts:
            o, r, term, trunc, info = env.step(a)
            out.append(o)
            rews.append(r)
        return np.stack(out), np.array(rews), info

    o1, r1, info = episode(11)
    o2, r2, _ = episode(11)
    o3, r3, _ = episode(12)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert not np.array_equal(o1[0], o3[0]) and not np.array_equal(r1, r3)
    # same seed as the TorchRL env: the same episode
    tenv = make_env("tcp_vel", task=TaskConfig(timeout=0.2, success_hold=0.1), seed=11)
    np.testing.assert_array_equal(tenv.reset()["observation"].numpy(), o1[0])
    tenv.close()

    assert set(info) >= {"success", "distance", "sim_error"}
    assert isinstance(info["success"], bool) and isinstance(info["sim_error"], bool)
    assert isinstance(info["distance"], float) and 0.0 < info["distance"] < 0.2
    assert info["physics_steps"] == 16

    # runs to the timeout: truncated (not terminated) exactly at the end
    env.reset(seed=0)
    flags = []
    while True:
        _, _, term, trunc, info = env.step(np.zeros(3, np.float32))
        flags.append((term, trunc))
        if term or trunc:
            break
    assert flags[-1] == (False, True) and not any(any(f) for f in flags[:-1])
    assert len(flags) == int(np.ceil(0.2 / 0.016))

    # options fix the hole offset and the estimate error
    base = env.unwrapped.base_env
    obs, _ = env.reset(options={"hole_offset": (0.03, -0.02), "estimate_error": (0.001, 0.0)})
    np.testing.assert_allclose(base.sim.goal[:2] - base.sim.scene.nominal_hole_pos[:2], [0.03, -0.02])
    np.testing.assert_allclose(base.sim.goal_hat - base.sim.goal, [0.001, 0.0, 0.0])
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"hole": (0.0, 0.0)})

    # invalid actions are refused before the simulator runs
    env.reset(seed=1)
    tick = base.sim.tick
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([np.nan, 0.0, 0.0], np.float32))
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(4, np.float32))
    assert base.sim.tick == tick
    env.close()

    with pytest.raises(ValueError, match="task"):
        gymnasium.make(ENV_ID, action="tcp_vel", task={"no_such_field": 1})
    with pytest.raises(ValueError, match="action.name"):
        gymnasium.make(ENV_ID, action="nope")


RECORD = """
import sys, gymnasium, numpy as np, parl
from gymnasium.wrappers import RecordVideo
env = gymnasium.make("parl/PegInHole-v0", action="tcp_vel", task={"timeout": 0.3, "success_hold": 0.1},
                     render_mode="rgb_array", render_size=(96, 128))
assert env.metadata["render_fps"] == 62.5, env.metadata
first = None
env = RecordVideo(env, video_folder=sys.argv[1], episode_trigger=lambda e: True, disable_logger=True)
env.reset(seed=0)
frame = env.render()
assert frame.shape == (96, 128, 3) and frame.dtype == np.uint8 and frame.std() > 0
n, done = 0, False
while not done:
    _, _, term, trunc, _ = env.step(np.array([1.0, 1.0, -1.0], np.float32))
    done, n = term or trunc, n + 1
last = env.unwrapped.render()
env.close()
print(n, float(np.abs(last.astype(float) - frame.astype(float)).mean()))
"""


def test_record_video_writes_a_video_of_the_episode(tmp_path):
    import os

    from parl.sim.gl_backend import RenderUnavailable, pick_gl_backend
    try:
        gl = pick_gl_backend(for_child=True)
    except RenderUnavailable as e:
        pytest.skip(f"no offscreen GL backend on this machine: {e}")
    env = {**os.environ, "MUJOCO_GL": gl, "PYOPENGL_PLATFORM": gl}
    p = subprocess.run([sys.executable, "-c", RECORD, str(tmp_path)], env=env, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    decisions, moved = p.stdout.split()
    assert int(decisions) > 10 and float(moved) > 0.0   # the arm moved between the first and last frame
    videos = sorted(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0, list(tmp_path.iterdir())
    import imageio.v3 as iio
    frames = list(iio.imiter(videos[0]))
    assert len(frames) == int(decisions) + 1 and frames[0].shape[:2] == (96, 128)


ORDER_AND_FRAMES = """
import sys, gymnasium, numpy as np, parl
from gymnasium.utils.save_video import save_video
make = lambda **kw: gymnasium.make("parl/PegInHole-v0", action="apf", action_kwargs={"decision_period": 0.5},
                                   task={"timeout": 1.0, "success_hold": 0.1}, **kw)
# an env without rendering first: it imports MuJoCo with $MUJOCO_GL unset (GLFW: no display here)
plain = make()
acts = [np.random.default_rng(0).uniform(-1, 1, plain.action_space.shape).astype(np.float32) for _ in range(2)]
def run(env):
    out = [env.reset(seed=4)[0]]
    for a in acts:
        o, r, term, trunc, info = env.step(a)
        out.append(np.append(o, [r, term, trunc, info["physics_steps"]]))
    return out
ref = run(plain)
from parl.envs import RecordVideo   # gymnasium's, keeping every frame of each step's list
video = RecordVideo(make(render_mode="rgb_array_list", render_size=(48, 64)), sys.argv[1],
                    episode_trigger=lambda e: True, name_prefix="record")
assert video.metadata["render_fps"] == 25.0, video.metadata
got = run(video)
assert all(np.array_equal(a, b) for a, b in zip(ref, got)), "rendering changed the episode"
ticks = video.unwrapped.base_env.sim.tick
frames = video.render()
assert video.render() == [], "render() returns the frames since the last render()"
assert len(frames) == ticks // 40 + 1, (len(frames), ticks)
assert all(f.shape == (48, 64, 3) and f.dtype == np.uint8 for f in frames)
# within one decision the arm moves between frames
assert np.abs(frames[12].astype(float) - frames[1].astype(float)).mean() > 0
save_video(frames, sys.argv[1], fps=video.metadata["render_fps"], name_prefix="save")
video.close()                         # RecordVideo writes record-episode-0.mp4
# and a one-frame render env made after both
still = make(render_mode="rgb_array", render_size=(48, 64))
still.reset(seed=0)
assert still.metadata["render_fps"] == 2.0 and still.render().std() > 0
print(len(frames), ticks)
"""


def test_render_after_a_plain_env_and_frames_at_25_fps_within_decisions(tmp_path):
    """$MUJOCO_GL unset, a render env made after an env without rendering still renders (MuJoCo
    picked GLFW when the first env imported it); rgb_array_list gives frames every 40 ms of
    simulated time whatever the decision period, honestly labelled, and the same episode."""
    import os

    from parl.sim.gl_backend import RenderUnavailable, pick_gl_backend
    try:
        pick_gl_backend(for_child=True)
    except RenderUnavailable as e:
        pytest.skip(f"no offscreen GL backend on this machine: {e}")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    p = subprocess.run([sys.executable, "-c", ORDER_AND_FRAMES, str(tmp_path)], env=env, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    n, ticks = (int(v) for v in p.stdout.split())
    assert ticks == 1000 and n == 26
    import imageio.v3 as iio
    videos = sorted(tmp_path.glob("*.mp4"))
    assert [v.name for v in videos] == ["record-episode-0.mp4", "save-episode-0.mp4"], list(tmp_path.iterdir())
    for v in videos:   # gymnasium's own RecordVideo would record 3 frames (one per reset and decision)
        assert len(list(iio.imiter(v))) == n and iio.immeta(v)["fps"] == 25.0, v.name


def test_gym_steps_are_the_torchrl_env_steps():
    """The numpy stepping gives TorchRL's env.step: the same observation, reward, flags and info."""
    from torchrl.envs.utils import step_mdp
    g = make_short("vices").unwrapped
    t = make_env("vices", task=TaskConfig(**SHORT_TASK), seed=3)
    obs, _ = g.reset(seed=3)
    td = t.reset()
    assert np.array_equal(obs, td["observation"].numpy())
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = rng.uniform(-1, 1, g.action_space.shape).astype(np.float32)
        obs, r, term, trunc, info = g.step(a)
        td = t.step(td.set("action", __import__("torch").from_numpy(a.copy())))
        nxt = td["next"]
        assert np.array_equal(obs, nxt["observation"].numpy())
        assert r == nxt["reward"].item() and term == nxt["terminated"].item() and trunc == nxt["truncated"].item()
        assert info["distance"] == nxt["distance"].item() and info["physics_steps"] == nxt["physics_steps"].item()
        assert np.array_equal(info["goal_err_xy"], nxt["goal_err_xy"].numpy().astype(np.float64))
        if term or trunc:
            break
        td = step_mdp(td)
