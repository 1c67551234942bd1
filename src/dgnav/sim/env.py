"""NavEnv: the VLN-CE action space on a generated house, as a ``gymnasium.Env``.

Actions (VLN-CE order): 0 STOP, 1 MOVE_FORWARD (0.25 m), 2 TURN_LEFT (15 deg),
3 TURN_RIGHT (15 deg). Sliding is off: a forward step whose straight segment leaves the
navigable space leaves the agent where it was and counts a collision. The observation is
the 12-view panorama (:mod:`dgnav.sim.conventions` gives the view order) and the pose
``[x, y, heading_rad]``. An episode ends on STOP (terminated) or at the step cap (truncated).

The reward is the decrease of the geodesic distance to the goal (0 without a goal); the
imitation learners in dgnav do not use it.

For controllers that execute many atomic actions between observations, :meth:`NavEnv.act`
moves the agent without rendering and :meth:`NavEnv.observe` renders on demand;
``step`` is ``act`` followed by ``observe``, and :meth:`NavEnv.begin` is ``reset`` without its info.

``panorama_cache=N`` keeps the last N panoramas, keyed by scene and the exact pose (the bits of x,
y and heading). Rendering a static house is deterministic, so a pose seen again returns copies of
the same arrays without rendering: a Stage A path's second rollout repeats its first until the
first deviation (23 % of quick's recorded panoramas).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dgnav.errors import ConfigError, SceneError
from dgnav.sim import conventions, semantics
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.scene_spec import SceneSpec
from dgnav.sim.world import World, WorldConfig

STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT = 0, 1, 2, 3
ACTION_NAMES = ("STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT")


@dataclass(frozen=True)
class EnvConfig:
    forward_step_m: float = 0.25
    turn_angle_deg: float = 15.0
    max_steps: int = 500
    world: WorldConfig = field(default_factory=WorldConfig)

    def __post_init__(self):
        if self.forward_step_m <= 0:
            raise ConfigError(f"EnvConfig.forward_step_m must be positive, got {self.forward_step_m}")
        if not 0 < self.turn_angle_deg <= 180:
            raise ConfigError(f"EnvConfig.turn_angle_deg must be in (0, 180], got {self.turn_angle_deg}")
        if self.max_steps < 1:
            raise ConfigError(f"EnvConfig.max_steps must be >= 1, got {self.max_steps}")

    @property
    def agent_radius_m(self) -> float:
        return self.world.agent_radius_m


@dataclass(frozen=True)
class NavTask:
    """Where an episode starts and (optionally) where it should end, in the floor frame."""

    scene_id: str
    start_xy: tuple[float, float]
    start_heading_rad: float
    goal_xy: tuple[float, float] | None = None
    episode_id: str | None = None


class NavEnv(gym.Env):
    """Continuous-environment navigation in one or more generated houses."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, scenes: SceneSpec | Mapping[str, SceneSpec], config: EnvConfig | None = None,
                 render_mode: str | None = None, panorama_cache: int = 0):
        self.config = config or EnvConfig()
        if panorama_cache < 0:
            raise ConfigError(f"NavEnv panorama_cache must be >= 0, got {panorama_cache}")
        self.panorama_cache = panorama_cache
        self._panoramas: OrderedDict[tuple, dict[str, np.ndarray]] = OrderedDict()  # pose key -> rgb, depth, semantic
        self.panoramas_rendered = 0
        self.scenes = {scenes.scene_id: scenes} if isinstance(scenes, SceneSpec) else dict(scenes)
        if not self.scenes:
            raise ConfigError("NavEnv needs at least one scene")
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"NavEnv render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        n, far = self.config.world.resolution_px, self.config.world.far_m
        v = conventions.NUM_VIEWS
        self.action_space = spaces.Discrete(4)
        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (v, n, n, 3), np.uint8),
            "depth": spaces.Box(0.0, far, (v, n, n), np.float32),
            "semantic": spaces.Box(0, len(semantics.CATEGORIES) - 1, (v, n, n), np.uint8),
            "pose": spaces.Box(np.array([0.0, 0.0, -math.pi], np.float32),
                               np.array([max(sc.width_m for sc in self.scenes.values()),
                                         max(sc.depth_m for sc in self.scenes.values()), math.pi],
                                        np.float32)),
        })
        self._navmeshes: dict[str, NavMesh] = {}
        self._world: World | None = None
        self.task: NavTask | None = None
        self.position = np.zeros(2)
        self.heading_rad = 0.0
        self.steps = 0
        self.collisions = 0
        self.trajectory: list[np.ndarray] = []
        self.done = True

    # --- scenes ------------------------------------------------------------------------

    def navmesh(self, scene_id: str | None = None) -> NavMesh:
        if scene_id is None:
            if self.task is None:
                raise RuntimeError("NavEnv has no current scene before reset()")
            scene_id = self.task.scene_id
        if scene_id not in self.scenes:
            raise SceneError(f"unknown scene_id {scene_id!r} (have {sorted(self.scenes)[:5]}...)")
        if scene_id not in self._navmeshes:
            self._navmeshes[scene_id] = NavMesh.from_scene(self.scenes[scene_id], self.config.agent_radius_m)
        return self._navmeshes[scene_id]

    @property
    def world(self) -> World:
        """The pybullet world of the current scene (built lazily, one at a time)."""
        if self._world is None or self._world.spec.scene_id != self.task.scene_id:
            if self._world is not None:
                self._world.close()
            self._world = World(self.scenes[self.task.scene_id], self.config.world)
        return self._world

    # --- gymnasium API -----------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        return self.begin((options or {}).get("episode")), self._info(collided=False)

    def begin(self, episode=None) -> dict[str, np.ndarray]:
        """Start an episode (a :class:`NavTask`, anything with ``to_task()``, or None for a random
        start) and return its first observation: :meth:`reset` without the info, whose distance to
        the goal costs a fast-marching field that an agent not told the goal does not need."""
        if episode is None:
            task = self._random_task()
        elif isinstance(episode, NavTask):
            task = episode
        else:
            task = episode.to_task()  # e.g. dgnav.data.episode.Episode
        navmesh = self.navmesh(task.scene_id)
        if not navmesh.is_navigable(task.start_xy):
            raise SceneError(f"episode {task.episode_id}: start {list(task.start_xy)} is not navigable "
                             f"in scene {task.scene_id}")
        if task.goal_xy is not None and not (
                navmesh.is_navigable(task.goal_xy)
                and navmesh.component_of(task.goal_xy) == navmesh.component_of(task.start_xy)):
            raise SceneError(f"episode {task.episode_id}: goal {list(task.goal_xy)} is not navigable or "
                             f"not reachable from the start in scene {task.scene_id}")
        self.task = task
        self.position = np.asarray(task.start_xy, float).copy()
        self.heading_rad = conventions.wrap_angle(task.start_heading_rad)
        self.steps = self.collisions = 0
        self.trajectory = [self.position.copy()]
        self.done = False
        return self.observe()

    def step(self, action):
        before = self.distance_to_goal()
        collided, terminated, truncated = self.act(action)
        after = self.distance_to_goal()
        reward = 0.0 if self.task.goal_xy is None else float(before - after)
        return self.observe(), reward, terminated, truncated, self._info(collided, after)

    def render(self):
        if self.task is None:
            raise RuntimeError("NavEnv.render called before reset()")
        if self.render_mode == "rgb_array":
            return self.world.render_view(self.position, self.heading_rad).rgb[0]
        return None

    def close(self):
        if self._world is not None:
            self._world.close()
            self._world = None

    # --- low-level path (no rendering) -------------------------------------------------

    def act(self, action) -> tuple[bool, bool, bool]:
        """Execute one atomic action without rendering: (collided, terminated, truncated)."""
        if self.done:
            raise RuntimeError("NavEnv.act called on a finished episode; call reset() first")
        action = int(np.asarray(action).reshape(-1)[0]) if np.ndim(action) else int(action)
        if not 0 <= action < 4:
            raise ValueError(f"NavEnv action must be 0..3, got {action}")
        self.steps += 1
        collided = False
        if action == MOVE_FORWARD:
            target = self.position + self.config.forward_step_m * conventions.forward_vector(self.heading_rad)
            if self.navmesh().segment_navigable(self.position, target):
                self.position = target
                self.trajectory.append(target.copy())
            else:
                collided = True
                self.collisions += 1
        elif action in (TURN_LEFT, TURN_RIGHT):
            sign = 1.0 if action == TURN_LEFT else -1.0
            self.heading_rad = conventions.wrap_angle(
                self.heading_rad + sign * math.radians(self.config.turn_angle_deg))
        terminated = action == STOP
        truncated = not terminated and self.steps >= self.config.max_steps
        self.done = terminated or truncated
        return collided, terminated, truncated

    def observe(self) -> dict[str, np.ndarray]:
        """Render the panorama at the current pose (or copy it from the panorama cache)."""
        pose = np.array([self.position[0], self.position[1], self.heading_rad], np.float32)
        key = (self.task.scene_id, np.asarray(self.position, float).tobytes(), float(self.heading_rad))
        images = self._panoramas.get(key) if self.panorama_cache else None
        if images is None:
            views = self.world.render_panorama(self.position, self.heading_rad)
            self.panoramas_rendered += 1
            images = {"rgb": views.rgb, "depth": views.depth, "semantic": views.category}
            if not self.panorama_cache:
                return images | {"pose": pose}
            self._panoramas[key] = images
            if len(self._panoramas) > self.panorama_cache:
                self._panoramas.popitem(last=False)
        else:
            self._panoramas.move_to_end(key)
        return {k: v.copy() for k, v in images.items()} | {"pose": pose}  # copies: the cache stays as rendered

    def distance_to_goal(self) -> float:
        """Geodesic distance to the goal (fast-marching estimate, exact in line of sight)."""
        if self.task is None or self.task.goal_xy is None:
            return math.inf
        return self.navmesh().distance_to_goal(self.position, self.task.goal_xy)

    # --- helpers -----------------------------------------------------------------------

    def _random_task(self) -> NavTask:
        scene_ids = sorted(self.scenes)
        scene_id = scene_ids[int(self.np_random.integers(len(scene_ids)))]
        start = self.navmesh(scene_id).sample_navigable(self.np_random)[0]
        heading = float(self.np_random.uniform(-math.pi, math.pi))
        return NavTask(scene_id, (float(start[0]), float(start[1])), heading)

    def _info(self, collided: bool, distance_to_goal: float | None = None) -> dict:
        if distance_to_goal is None:
            distance_to_goal = self.distance_to_goal()
        return {"position": self.position.copy(), "heading_rad": self.heading_rad, "steps": self.steps,
                "collisions": self.collisions, "collided": collided,
                "distance_to_goal": distance_to_goal, "episode_id": self.task.episode_id}
