"""Every convention bumpkit depends on, decided here once and documented with its source.

Other modules import these constants; tests pin each one.

Normal-map green channel
    ``opengl`` (the default): +X right, +Y towards the *top* of the image, as
    glTF 2.0 requires ("The normal vectors use the convention +X is right and
    +Y is up", glTF 2.0 spec, 3.9.3 material.normalTexture), and as Blender and
    Unity use. ``directx``: +Y towards the bottom (DirectX, Unreal, GIMP's and
    GEGL's default). Image row 0 is the top row, so in ``opengl`` a height that
    rises towards row 0 tilts the normal towards +Y (green > 0.5).

glTF texture coordinates
    glTF puts the UV origin at the top-left of the image, v pointing down
    (glTF 2.0 spec, 3.7.2.1 "the origin of the UV coordinates (0, 0) corresponds
    to the upper left corner of a texture image"). OBJ/PLY put it at the
    bottom-left, v up. bumpkit keeps UVs internally in the OBJ convention
    (v up) and flips v (v -> 1 - v) when reading or writing glTF.

Tangent handedness
    bitangent = w * cross(normal, tangent.xyz), w exactly +1 or -1 (glTF 2.0
    spec, 3.7.2.1 TANGENT). MikkTSpace run on v-up UVs gives glTF's w directly;
    on raw glTF (v-down) UVs it gives the opposite sign, which glTF-Transform
    corrects by negating w. Keeping UVs v-up internally means no negation is
    needed anywhere.

Luma
    Gray = 0.299 R + 0.587 G + 0.114 B (ITU-R BT.601 / NTSC), as the course uses.
"""

from __future__ import annotations

import numpy as np

#: Normal-map conventions: sign applied to the image-space Y component.
#: Value = +1 when green encodes "towards the top of the image".
GREEN_SIGN = {"opengl": 1.0, "directx": -1.0}
DEFAULT_CONVENTION = "opengl"
CONVENTIONS = tuple(GREEN_SIGN)

#: BT.601 luma weights used for RGB -> height and the course's gray filter.
LUMA_WEIGHTS = np.array([0.299, 0.587, 0.114], dtype=np.float32)


def gltf_uv_to_internal(uv: np.ndarray) -> np.ndarray:
    """glTF (v down) -> internal (v up) texture coordinates; the map is its own inverse."""
    out = np.array(uv, dtype=np.float32, copy=True)
    out[..., 1] = 1.0 - out[..., 1]
    return out


internal_uv_to_gltf = gltf_uv_to_internal
