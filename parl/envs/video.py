"""gymnasium's RecordVideo, keeping every frame an "rgb_array_list" env renders.

    import gymnasium as gym, parl
    from parl.envs import RecordVideo
    env = RecordVideo(gym.make("parl/PegInHole-v0", action="apf", render_mode="rgb_array_list"),
                      "videos", episode_trigger=lambda e: True)

gymnasium's wrapper keeps only the last frame of each step's render() list, so a video of PA-RL
(one decision every 2 s) would get one frame per decision at 0.5 fps. This one records all of
them: the frames every 1/video_fps s of simulated time that PegInHoleGymEnv renders within a
decision, at metadata["render_fps"] (25 fps by default), for any interface. Everything else
(triggers, video_length in frames, names, render()'s history, moviepy) is gymnasium's. With an
"rgb_array" env it records what gymnasium's does: one frame per step.
"""
from __future__ import annotations

import numpy as np
from gymnasium import logger
from gymnasium.wrappers import RecordVideo as _GymRecordVideo


class RecordVideo(_GymRecordVideo):
    """gymnasium.wrappers.RecordVideo with every frame of a render() list recorded."""

    def _capture_frame(self):
        assert self.recording, "Cannot capture a frame, recording wasn't started."
        frames = self.env.render()
        if not isinstance(frames, list):
            frames = [frames]
        elif not frames:
            logger.warn("RecordVideo: render() returned no frames since the last call; none recorded")
            return
        else:
            self.render_history += frames   # what render() hands the user later, as gymnasium's does
        if not all(isinstance(f, np.ndarray) for f in frames):
            kinds = sorted({type(f).__name__ for f in frames})
            self.stop_recording()
            logger.warn(f"RecordVideo: recording stopped: render() gave {kinds}, not numpy arrays")
            return
        self.recorded_frames += frames
