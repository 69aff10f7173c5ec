"""Cameras: view and projection matrices, named views, framing a mesh.

Matrices are numpy (4, 4) float32 in the usual column-vector convention
(``clip = proj @ view @ model @ p``); :func:`set_uniform` transposes them into
GL's column-major layout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: named view -> (azimuth, elevation) in degrees; azimuth 0 looks from +Z, 90 from +X
NAMED_VIEWS = {
    "front": (0.0, 0.0), "back": (180.0, 0.0), "right": (90.0, 0.0), "left": (-90.0, 0.0),
    "top": (0.0, 89.9), "bottom": (0.0, -89.9), "iso": (45.0, 30.0),
}
DEFAULT_FOV_DEG = 30.0


@dataclass(frozen=True)
class Camera:
    """view, proj: (4, 4) float32; position: (3,) float32 world-space eye point."""

    view: np.ndarray
    proj: np.ndarray
    position: np.ndarray
    name: str = "view"


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    eye, target, up = (np.asarray(v, np.float64) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-9:  # looking along up: pick another up
        s = np.cross(f, (0.0, 0.0, 1.0) if abs(f[2]) < 0.9 else (1.0, 0.0, 0.0))
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m.astype(np.float32)


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    f = 1.0 / np.tan(np.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = f / aspect, f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m.astype(np.float32)


def orthographic(left, right, bottom, top, near, far) -> np.ndarray:
    m = np.eye(4)
    m[0, 0], m[1, 1], m[2, 2] = 2 / (right - left), 2 / (top - bottom), -2 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    return m.astype(np.float32)


def parse_view(text: str) -> tuple[float, float]:
    """A named view (front, back, left, right, top, bottom, iso) or ``AZ,EL`` in degrees."""
    key = text.strip().lower()
    if key in NAMED_VIEWS:
        return NAMED_VIEWS[key]
    try:
        az, el = (float(p) for p in key.split(","))
    except ValueError:
        raise InputError(f"view {text!r}: expected one of {', '.join(NAMED_VIEWS)} or AZ,EL in degrees") from None
    if not (np.isfinite(az) and np.isfinite(el) and -90.0 <= el <= 90.0):
        raise InputError(f"view {text!r}: elevation must be in [-90, 90] degrees")
    return az, float(np.clip(el, -89.9, 89.9))


def direction_from_angles(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Unit vector from the origin towards a viewer at (azimuth, elevation)."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    return np.array([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)], np.float32)


def frame_bounds(bounds: np.ndarray, azimuth_deg: float, elevation_deg: float, aspect: float, *,
                 fov_y_deg: float = DEFAULT_FOV_DEG, margin: float = 1.05, name: str = "view") -> Camera:
    """A perspective camera at (azimuth, elevation) whose frustum holds all 8 corners of a box.

    bounds : (2, 3) min/max corners. The distance is the smallest at which every corner
    projects inside the frame (times ``margin``), so flat objects seen face-on fill it.
    """
    lo, hi = np.asarray(bounds, np.float64)
    center = (lo + hi) / 2.0
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6)
    toward = direction_from_angles(azimuth_deg, elevation_deg).astype(np.float64)
    basis = look_at(center + toward, center)[:3, :3].astype(np.float64)  # rows: right, up, -forward
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    q = corners - center
    tan_y = np.tan(np.radians(fov_y_deg) / 2.0) / margin
    tan_x = tan_y * aspect
    along = q @ toward
    need = np.maximum(along + np.abs(q @ basis[0]) / tan_x, along + np.abs(q @ basis[1]) / tan_y)
    distance = max(float(need.max()), radius * 1e-3 + float(along.max()))
    eye = center + toward * distance
    view = look_at(eye, center)
    near = max(distance - radius * 1.5, distance * 1e-3)
    proj = perspective(fov_y_deg, aspect, near, distance + radius * 1.5)
    return Camera(view, proj, eye.astype(np.float32), name)


def orbit_views(n: int, elevation_deg: float = 20.0) -> list[tuple[float, float]]:
    """``n`` (azimuth, elevation) pairs evenly around the object, elevation alternating sign."""
    return [(360.0 * i / n + 30.0, elevation_deg if i % 2 == 0 else -elevation_deg / 2) for i in range(n)]


def set_uniform(program, name: str, value) -> None:
    """Write a uniform if the program uses it (the compiler drops unused ones)."""
    member = program.get(name, None)
    if member is None:
        return
    a = np.asarray(value)
    if a.ndim == 2:  # numpy row-major -> GL column-major
        member.write(np.ascontiguousarray(a.T, dtype=np.float32).tobytes())
    elif a.ndim == 1:
        member.value = tuple(float(x) for x in a)
    elif isinstance(value, (bool, np.bool_)):
        member.value = int(value)
    else:
        member.value = value
