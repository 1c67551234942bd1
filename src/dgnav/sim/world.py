"""The pybullet world of a scene: RGB-D-semantic views, 12-view panoramas, agent collision.

One :class:`World` owns one pybullet client in DIRECT mode (no window) and renders with the
CPU TinyRenderer. Views follow :mod:`dgnav.sim.conventions`: view ``k`` of a panorama looks
at ``heading + k * 30 deg`` (counter-clockwise), HFOV 90 deg, square images, camera 1.25 m up.

Depth is metric z-depth (distance along the optical axis, like Habitat's depth sensor),
float32, ``far_m`` where nothing is hit, never NaN. Semantics are per-pixel category ids of
:data:`dgnav.sim.semantics.CATEGORIES` (0 = void) and object instance ids (0 = not an object,
else ``object_id + 1``), both read from pybullet's segmentation buffer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from dgnav.errors import ConfigError
from dgnav.sim import conventions, meshes, semantics
from dgnav.sim.scene_spec import SceneSpec


@dataclass(frozen=True)
class WorldConfig:
    """Camera and agent-body settings."""

    resolution_px: int = 64
    hfov_deg: float = conventions.VIEW_HFOV_DEG
    camera_height_m: float = conventions.CAMERA_HEIGHT_M
    near_m: float = 0.05
    far_m: float = 50.0
    agent_radius_m: float = 0.1
    agent_height_m: float = 0.88
    light_direction: tuple[float, float, float] = (0.4, 0.3, 1.0)
    light_ambient: float = 0.7
    light_diffuse: float = 0.35

    def __post_init__(self):
        if not isinstance(self.resolution_px, int) or not 8 <= self.resolution_px <= 1024:
            raise ConfigError(f"WorldConfig.resolution_px must be an int in [8, 1024], got {self.resolution_px}")
        if not 0 < self.hfov_deg < 180:
            raise ConfigError(f"WorldConfig.hfov_deg must be in (0, 180), got {self.hfov_deg}")
        if not (0 < self.near_m < self.far_m and math.isfinite(self.far_m)):
            raise ConfigError("WorldConfig needs 0 < near_m < far_m < inf")
        if self.near_m >= self.agent_radius_m:
            raise ConfigError("WorldConfig.near_m must be below agent_radius_m (nearer surfaces would vanish)")
        if self.agent_radius_m <= 0 or self.agent_height_m <= 0:
            raise ConfigError("WorldConfig.agent_radius_m and agent_height_m must be positive")


@dataclass(frozen=True)
class Views:
    """Rendered views: rgb (V, H, W, 3) uint8, depth (V, H, W) float32 metres,
    category (V, H, W) uint8, instance (V, H, W) int32, headings (V,) radians."""

    rgb: np.ndarray
    depth: np.ndarray
    category: np.ndarray
    instance: np.ndarray
    headings_rad: np.ndarray


class World:
    """A scene built in its own pybullet DIRECT client."""

    def __init__(self, spec: SceneSpec, config: WorldConfig | None = None):
        self.spec = spec
        self.config = config or WorldConfig()
        self.client = p.connect(p.DIRECT)
        self._category_of: dict[int, int] = {}
        self._instance_of: dict[int, int] = {}
        self._collidable: list[int] = []
        self._build()
        size = max(self._category_of) + 2
        self._category_lut = np.zeros(size, np.uint8)  # index uid + 1 (background -1 -> 0)
        self._instance_lut = np.zeros(size, np.int32)
        for uid, cat in self._category_of.items():
            self._category_lut[uid + 1] = cat
            self._instance_lut[uid + 1] = self._instance_of.get(uid, 0)
        c = self.config
        self._projection = p.computeProjectionMatrixFOV(
            fov=self.vfov_deg, aspect=1.0, nearVal=c.near_m, farVal=c.far_m, physicsClientId=self.client)

    @property
    def vfov_deg(self) -> float:
        """Vertical field of view of the square image with HFOV ``hfov_deg``."""
        return self.config.hfov_deg  # square pixels and aspect 1: equal FOVs

    # --- building ----------------------------------------------------------------------

    def _body(self, shape: str, half_extents, rgb, position, yaw_rad=0.0, collide=True,
              category="wall", instance=0) -> int:
        vis, col = self._shapes(shape, half_extents, rgb, collide)
        orn = p.getQuaternionFromEuler((0, 0, yaw_rad))
        uid = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
                                basePosition=position, baseOrientation=orn, physicsClientId=self.client)
        self._register(uid, category, instance, collide)
        return uid

    def _shapes(self, shape, half_extents, rgb, collide):
        """(visual shape id, collision shape id or -1) of a primitive part."""
        if shape == "box":
            vis_kw = {"shapeType": p.GEOM_BOX, "halfExtents": half_extents}
            col_kw = dict(vis_kw)
        else:  # low-poly visual mesh, exact collision primitive
            r, hz = half_extents[0], half_extents[2]
            verts, idx, normals = meshes.prism(r, hz) if shape == "cylinder" else meshes.icosahedron(r)
            vis_kw = {"shapeType": p.GEOM_MESH, "vertices": verts, "indices": idx, "normals": normals}
            col_kw = ({"shapeType": p.GEOM_CYLINDER, "radius": r, "height": 2 * hz} if shape == "cylinder"
                      else {"shapeType": p.GEOM_SPHERE, "radius": r})
        vis = p.createVisualShape(rgbaColor=list(rgb) + [1.0], physicsClientId=self.client, **vis_kw)
        col = p.createCollisionShape(physicsClientId=self.client, **col_kw) if collide else -1
        return vis, col

    def _register(self, uid, category, instance, collide):
        self._category_of[uid] = semantics.CATEGORY_ID[category]
        if instance:
            self._instance_of[uid] = instance
        if collide:
            self._collidable.append(uid)

    def _build(self) -> None:
        spec, cid = self.spec, self.client
        w, d, top = spec.width_m, spec.depth_m, spec.wall_height_m
        self._body("box", (w / 2, d / 2, 0.05), semantics.CEILING_RGB, (w / 2, d / 2, top + 0.05),
                   collide=False, category="ceiling")
        for room in spec.rooms:  # rooms and corridor pieces tile the floor (overlapping only at junctions)
            r = room.rect
            self._body("box", (r.width_m / 2, r.depth_m / 2, 0.0015), room.floor_rgb,
                       (*r.center, -0.0015), collide=False, category="floor")
        for wall in spec.walls:
            r = wall.rect
            hz = (wall.z1_m - wall.z0_m) / 2
            self._body("box", (r.width_m / 2, r.depth_m / 2, hz), wall.rgb, (*r.center, wall.z0_m + hz),
                       category=wall.category)
        for obj in spec.objects:
            self._object_body(obj)
        # The agent: a collision-only cylinder (never rendered), moved by agent_collides.
        c = self.config
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=c.agent_radius_m, height=c.agent_height_m,
                                     physicsClientId=cid)
        self._agent = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=col,
                                        basePosition=(0, 0, -10), physicsClientId=cid)

    def _object_body(self, obj) -> None:
        """One multibody per object: an empty base at the object's pose, one link per part."""
        cid = self.client
        vis, col, pos = [], [], []
        for part in obj.parts:
            v, c = self._shapes(part.shape, part.half_extents, part.rgb, True)
            vis.append(v)
            col.append(c)
            pos.append(part.center)
        n = len(obj.parts)
        uid = p.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=-1,
            basePosition=(obj.position[0], obj.position[1], 0.0),
            baseOrientation=p.getQuaternionFromEuler((0, 0, obj.yaw_rad)),
            linkMasses=[0] * n, linkCollisionShapeIndices=col, linkVisualShapeIndices=vis,
            linkPositions=pos, linkOrientations=[(0, 0, 0, 1)] * n,
            linkInertialFramePositions=[(0, 0, 0)] * n, linkInertialFrameOrientations=[(0, 0, 0, 1)] * n,
            linkParentIndices=[0] * n, linkJointTypes=[p.JOINT_FIXED] * n, linkJointAxis=[(0, 0, 1)] * n,
            physicsClientId=cid)
        self._register(uid, obj.category, obj.object_id + 1, True)

    # --- rendering ---------------------------------------------------------------------

    def view_matrix(self, xy, heading_rad: float):
        eye = (float(xy[0]), float(xy[1]), self.config.camera_height_m)
        target = (eye[0] + math.cos(heading_rad), eye[1] + math.sin(heading_rad), eye[2])
        return p.computeViewMatrix(eye, target, (0, 0, 1), physicsClientId=self.client)

    def camera_image(self, view_matrix):
        """One bare ``getCameraImage`` call: (rgba (H, W, 4), depth buffer (H, W), seg (H, W))."""
        c = self.config
        n = c.resolution_px
        _, _, rgba, depth, seg = p.getCameraImage(
            n, n, view_matrix, self._projection, renderer=p.ER_TINY_RENDERER, shadow=0,
            lightDirection=c.light_direction, lightAmbientCoeff=c.light_ambient,
            lightDiffuseCoeff=c.light_diffuse, lightSpecularCoeff=0.0, physicsClientId=self.client)
        return rgba, depth, seg

    def render_views(self, xy, headings_rad) -> Views:
        """Render one view per heading at position ``xy`` (camera at ``camera_height_m``)."""
        headings = np.atleast_1d(np.asarray(headings_rad, float))
        n = self.config.resolution_px
        rgb = np.empty((len(headings), n, n, 3), np.uint8)
        buf = np.empty((len(headings), n, n), np.float32)
        seg = np.empty((len(headings), n, n), np.int32)
        for k, heading in enumerate(headings):
            rgba, depth, s = self.camera_image(self.view_matrix(xy, heading))
            rgb[k] = np.reshape(rgba, (n, n, 4))[..., :3]
            buf[k] = np.reshape(depth, (n, n))
            seg[k] = np.reshape(s, (n, n))
        near, far = self.config.near_m, self.config.far_m
        metric = far * near / (far - (far - near) * buf)  # OpenGL depth buffer -> z-depth (m)
        metric = np.nan_to_num(np.clip(metric, near, far), nan=far).astype(np.float32)
        uid = np.bitwise_and(seg, (1 << 24) - 1)  # drop link bits, keep the body id
        uid = np.where(seg < 0, -1, uid) + 1
        uid = np.clip(uid, 0, len(self._category_lut) - 1)
        return Views(rgb, metric, self._category_lut[uid], self._instance_lut[uid], headings)

    def render_view(self, xy, heading_rad: float) -> Views:
        """A single view (V = 1)."""
        return self.render_views(xy, [heading_rad])

    def render_panorama(self, xy, heading_rad: float) -> Views:
        """The 12-view panorama of an agent at ``xy`` facing ``heading_rad``."""
        return self.render_views(xy, conventions.view_headings(heading_rad))

    # --- collision ---------------------------------------------------------------------

    def agent_collides(self, xy, margin_m: float = 0.0) -> bool:
        """True if the agent cylinder standing at ``xy`` touches any wall or object."""
        c, cid = self.config, self.client
        z = 0.02 + c.agent_height_m / 2
        p.resetBasePositionAndOrientation(self._agent, (float(xy[0]), float(xy[1]), z), (0, 0, 0, 1),
                                          physicsClientId=cid)
        r = c.agent_radius_m + margin_m
        lo = (xy[0] - r, xy[1] - r, 0.02)
        hi = (xy[0] + r, xy[1] + r, 0.02 + c.agent_height_m)
        hits = p.getOverlappingObjects(lo, hi, physicsClientId=cid) or []
        for uid in sorted({h[0] for h in hits} - {self._agent}):
            if p.getClosestPoints(self._agent, uid, distance=margin_m, physicsClientId=cid):
                return True
        return False

    def close(self) -> None:
        if self.client is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
