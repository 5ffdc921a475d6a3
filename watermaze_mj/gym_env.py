"""``WaterMaze-v0``: the maze as a Gymnasium environment.

    import gymnasium as gym
    import watermaze_mj  # registers WaterMaze-v0
    env = gym.make("WaterMaze-v0", render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(2)

Actions: ``Discrete(5)`` (hard left, left, forward, right, hard right).
Observations: the 54 panel heights (float32, pixels) by default, or the three
camera images (``observation="images"``: uint8 (3, H, W, 3)), or both
(``"both"``: a Dict). Reward, as in the paper's TD set-up: +1 on reaching the
platform (the episode terminates), the avoidance punishment for a move that
engaged obstacle avoidance, the timeout punishment on the last allowed move
without the platform (values from the config's ``[td]`` section); truncation
after ``episode.max_moves`` moves (50). ``render()`` returns the video frame
(top-down map, trajectory, the three cameras). ``sim`` and ``camera`` choose
the fast paths as elsewhere (``camera="analytic"`` needs ``observation="vector"``).
``info`` holds the pose (x m, y m, heading rad) and ``avoided``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .config import Config
from .maze import WaterMaze, random_start

OBSERVATIONS = ("vector", "images", "both")


class WaterMazeEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, config: Config | None = None, observation: str = "vector", sim: str = "physics",
                 camera: str = "rendered", render_mode: str | None = None):
        if observation not in OBSERVATIONS:
            raise ValueError(f"unknown observation {observation!r}; choose from {', '.join(map(repr, OBSERVATIONS))}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"unknown render_mode {render_mode!r}; choose from None, 'rgb_array'")
        if camera == "analytic" and observation != "vector":
            raise ValueError("camera 'analytic' gives vectors only; use observation='vector' or camera='rendered'")
        self.cfg = config or Config.default()
        self.maze = WaterMaze(self.cfg, seed=None, sim=sim)
        self.observation_kind, self.camera, self.render_mode = observation, camera, render_mode
        cam = self.cfg.cameras
        vector = spaces.Box(0.0, float(cam.height_px), shape=(54,), dtype=np.float32)
        images = spaces.Box(0, 255, shape=(3, cam.height_px, cam.width, 3), dtype=np.uint8)
        self.observation_space = {"vector": vector, "images": images,
                                  "both": spaces.Dict({"vector": vector, "images": images})}[observation]
        self.action_space = spaces.Discrete(5)
        self._moves = 0
        self._analytic = None
        self._video = None

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        pose = (options or {}).get("pose") or random_start(self.cfg, self.np_random)
        self.maze.reset(pose=pose, observe=False)
        self._moves = 0
        self._trail_reset()
        return self._observation(), self._info(avoided=False)

    def step(self, action):
        res = self.maze.move(int(action))
        self._moves += 1
        td = self.cfg.td
        terminated = res.on_platform
        truncated = not terminated and self._moves >= self.cfg.episode.max_moves
        reward = td.reward_goal if terminated else 0.0
        reward += td.punish_avoid if res.avoided else 0.0
        reward += td.punish_timeout if truncated else 0.0
        return self._observation(), float(reward), bool(terminated), bool(truncated), self._info(res.avoided)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from .cameras import OverheadView
        from .reports.video import MAP_H, MAP_W, Caption, maze_frame

        if self._video is None:
            self._video = OverheadView(self.maze.model, MAP_W, MAP_H)
        caption = Caption(0, self._moves, None, -1, False, self.maze.on_platform, "WaterMaze-v0").text()
        return maze_frame(self.maze, self._video, self._trail, caption)

    def close(self):
        if self._video is not None:
            self._video.close()
            self._video = None
        self.maze.close()

    # ------------------------------------------------------------------ helpers
    def _trail_reset(self) -> None:
        self._trail: list[tuple[float, float]] = []

    def _vector(self, images: np.ndarray | None) -> np.ndarray:
        if self.camera == "analytic":
            if self._analytic is None:
                from .analytic import AnalyticCamera

                self._analytic = AnalyticCamera(self.cfg)
            return self._analytic.vectors(np.array([self.maze.pose]))[0]
        from perception import perceive

        return perceive(images)

    def _observation(self):
        images = None if self.camera == "analytic" else self.maze.observe().images
        if self.observation_kind == "images":
            return images
        vector = self._vector(images)
        return vector if self.observation_kind == "vector" else {"vector": vector, "images": images}

    def _info(self, avoided: bool) -> dict:
        return {"pose": np.array(self.maze.pose), "avoided": bool(avoided), "moves": self._moves}


def register() -> None:
    if "WaterMaze-v0" not in gym.registry:
        gym.register(id="WaterMaze-v0", entry_point="watermaze_mj.gym_env:WaterMazeEnv",
                     max_episode_steps=None)
