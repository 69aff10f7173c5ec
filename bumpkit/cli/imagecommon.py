"""What the image commands share: output names and summaries.

Option choices and defaults are the library's own constants (bumpkit.maps.normalmap,
bumpkit.io.images, bumpkit.conventions), imported, never repeated.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import OutputError
from ..io.images import EIGHT_BIT_SUFFIXES

SUFFIX = {8: ".png", 16: ".png", 32: ".exr"}
#: the output names each bit depth may have
ACCEPTED_SUFFIXES = {8: (".png", ".tif", ".tiff", *EIGHT_BIT_SUFFIXES), 16: (".png", ".tif", ".tiff"),
                     32: (".exr", ".tif", ".tiff")}



def output_paths(inputs: list[str], output: str | None, tag: str, suffix: str, bits: int) -> list[Path]:
    def derived(src: Path, folder: Path) -> Path:
        stem = src.stem
        if tag == "_height" and stem.endswith("_normal"):
            stem = stem[: -len("_normal")]
        return folder / f"{stem}{tag}{suffix}"

    srcs = [Path(s) for s in inputs]
    if output is None:
        return distinct_outputs([derived(s, s.parent) for s in srcs])
    out = Path(output)
    if out.is_dir() or output.endswith(("/", "\\")):
        if not out.is_dir():
            raise OutputError(f"{out}: output directory does not exist")
        return distinct_outputs([derived(s, out) for s in srcs])
    if len(srcs) > 1:
        raise OutputError(f"{out}: with several inputs, -o must be an existing directory")
    given = out.suffix.lower()
    if given not in ACCEPTED_SUFFIXES[bits]:
        if given == ".exr":
            want = "--bits 32 for .exr"
        elif given in ACCEPTED_SUFFIXES[8]:
            raise OutputError(f"{out}: {given} holds 8-bit samples and this output is {bits}-bit; "
                              f"use a {suffix} or .tif name")
        else:
            want = f"a {' or '.join(dict.fromkeys(s for s in ACCEPTED_SUFFIXES[bits] if s != '.tiff'))} name"
        raise OutputError(f"{out}: this output is written as {suffix}; use {want}")
    return [out]


def distinct_outputs(outputs: list[Path]) -> list[Path]:
    seen = set()
    for out in outputs:
        key = out.resolve()
        if key in seen:
            raise OutputError(f"{out}: two inputs would write this same output; give them different names")
        seen.add(key)
    return outputs


def describe_image(shape, dtype) -> str:
    """``1024x512 16-bit RGB``: an image of ``shape`` (H, W) or (H, W, C) and sample type ``dtype``."""
    import numpy as np

    kind = {1: "gray", 2: "gray+alpha", 3: "RGB", 4: "RGBA"}[1 if len(shape) == 2 else shape[2]]
    depth = {np.dtype(np.uint8): "8-bit", np.dtype(np.uint16): "16-bit"}.get(np.dtype(dtype), "float")
    return f"{shape[1]}x{shape[0]} {depth} {kind}"
