"""Render RGB, metric depth and the per-instance label image of a `VineWorld`.

The view is that of a `CameraModel`, rendered with PyBullet's TinyRenderer (headless).

The OpenGL projection is built from the intrinsics so that pixel (x, y) of the rendered image is
the pixel (x, y) of `CameraModel.project` (pixel centres at integers). The depth buffer value d in
[0, 1] becomes the optical-frame z as z = f n / (f - (f - n) d), n and f the clip planes.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from prunebot.camera import CameraModel
from prunebot.errors import InvalidInputError
from prunebot.native_output import quiet_native_stderr
from prunebot.sim.scene import VineWorld
from prunebot.sim.vine_model import FloatArray

with quiet_native_stderr():  # PyBullet prints its build time on stderr when imported
    import pybullet as p

logger = logging.getLogger(__name__)

#: OpenCV optical frame (x right, y down, z forward) -> OpenGL eye frame (x right, y up, z back).
GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True, eq=False)
class RenderResult:
    """One rendered view.

    Attributes:
        rgb: colour image, shape (height, width, 3), uint8, RGB order.
        depth_m: z in the camera frame per pixel [m], shape (height, width), float64; 0 where
            nothing was hit within the far plane.
        instance_ids: instance id per pixel, shape (height, width), int64; 0 = not the vine.
        camera: the camera it was rendered with.

    """

    rgb: NDArray[np.uint8]
    depth_m: NDArray[np.float64]
    instance_ids: NDArray[np.int64]
    camera: CameraModel

    def mask_of(self, instance_id: int) -> NDArray[np.bool_]:
        """The visible pixels of one instance, shape (height, width)."""
        return np.asarray(self.instance_ids == instance_id)


def view_matrix(camera: CameraModel) -> FloatArray:
    """The OpenGL view matrix (base -> eye), shape (4, 4)."""
    return np.asarray(GL_FROM_CV @ camera.T_camera_base, dtype=np.float64)


def projection_matrix(camera: CameraModel, *, near_m: float, far_m: float) -> FloatArray:
    """The OpenGL projection of the intrinsics, shape (4, 4) (see the module docstring)."""
    if not 0 < near_m < far_m:
        raise InvalidInputError(f"need 0 < near < far, got {near_m}, {far_m}")
    w, h = camera.width, camera.height
    P = np.zeros((4, 4))
    P[0, 0] = 2.0 * camera.fx / w
    # TinyRenderer samples pixel column i at window x = i and image row j at window
    # y = h - 1 - j (not at the centres + 0.5): these offsets put its samples on our centres.
    P[0, 2] = 1.0 - 2.0 * camera.cx / w
    P[1, 1] = 2.0 * camera.fy / h
    P[1, 2] = (2.0 * camera.cy + 2.0) / h - 1.0
    P[2, 2] = -(far_m + near_m) / (far_m - near_m)
    P[2, 3] = -2.0 * far_m * near_m / (far_m - near_m)
    P[3, 2] = -1.0
    return P


def _column_major(M: FloatArray) -> list[float]:
    return [float(v) for v in M.T.ravel()]


def depth_from_buffer(buffer: FloatArray, *, near_m: float, far_m: float) -> FloatArray:
    """OpenGL depth buffer values in [0, 1] -> z [m]; 0 at the far plane (nothing hit)."""
    d = np.asarray(buffer, dtype=np.float64)
    z = far_m * near_m / (far_m - (far_m - near_m) * d)
    return np.where(d >= 1.0 - 1e-7, 0.0, z)


def render(world: VineWorld, camera: CameraModel) -> RenderResult:
    """Render the world through the camera (TinyRenderer, lighting from the settings)."""
    settings = world.settings
    near, far = settings.camera.near_m, settings.camera.far_m
    light_row = np.asarray(settings.render.light_direction, dtype=np.float64)
    light_base = world.T_base_row[:3, :3] @ light_row
    light_base /= np.linalg.norm(light_base)
    _, _, rgba, depth_buffer, segmentation = p.getCameraImage(
        camera.width,
        camera.height,
        viewMatrix=_column_major(view_matrix(camera)),
        projectionMatrix=_column_major(projection_matrix(camera, near_m=near, far_m=far)),
        lightDirection=light_base.tolist(),
        lightColor=[1.0, 0.97, 0.92],
        lightDistance=10.0,
        shadow=int(settings.render.shadows),
        lightAmbientCoeff=settings.render.ambient,
        lightDiffuseCoeff=settings.render.diffuse,
        lightSpecularCoeff=settings.render.specular,
        renderer=p.ER_TINY_RENDERER,
        physicsClientId=world.client,
    )
    shape = (camera.height, camera.width)
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(*shape, 4)[:, :, :3].copy()
    depth = depth_from_buffer(np.asarray(depth_buffer).reshape(shape), near_m=near, far_m=far)
    bodies = np.asarray(segmentation, dtype=np.int64).reshape(shape)
    lookup = world.bodies.instance_of_body
    table = np.zeros(max(lookup, default=0) + 2, dtype=np.int64)
    for body, instance in lookup.items():
        table[body] = instance
    valid = (bodies >= 0) & (bodies < table.size)
    ids = np.where(valid, table[np.clip(bodies, 0, table.size - 1)], 0)
    return RenderResult(rgb, depth, ids, camera)
