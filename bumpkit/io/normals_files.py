"""Height-map file -> normal-map file: what ``bumpkit normals`` does for each input.

Read -> compute -> write, as :func:`bumpkit.bake.files.bake_files` is for a bake: the
height is read from the image (one channel or luma, integer images rescaled to
[0, 1]), optionally pre-filtered, the strength optionally chosen by the
percentile/tilt rule, the map encoded and written with its record
(:mod:`bumpkit.io.mapmeta`). What the command prints comes back as a
:class:`NormalsFileResult`: the figures, not the sentences.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..maps.filters import apply_filters
from ..maps.normalmap import (
    DEFAULT_BITS,
    DEFAULT_CHANNEL,
    NORMAL_MAP_SHARE,
    NormalMapOptions,
    decode_normals,
    height_from_image,
    height_to_normal_map,
    normal_map_share,
    normalizing_strength,
)
from .images import JPEG_SUFFIXES, read_image, write_image
from .mapmeta import record_metadata
from .outputs import check_output


@dataclasses.dataclass(frozen=True)
class NormalsFileResult:
    """What :func:`normals_files` did.

    Attributes
    ----------
    source, output : Path
    input_shape : (H, W) or (H, W, C) of the decoded input; ``input_dtype`` its sample type
    options : NormalMapOptions
        The options the map was made with (with the chosen strength under ``normalize``).
    normalize : (percentile, tilt_deg) or None
        The rule that chose the strength, when one did.
    max_tilt_deg : float
        Largest angle of a stored normal from +Z, from the encoded texels.
    jpeg_error_deg : (mean, max) or None
        For a JPEG output: the angles between the normals it stores and the exact ones.
    warnings : list of str
        One line each: what the computation warned about, and an input that looks like a
        normal map rather than a height.
    seconds : float
    """

    source: Path
    output: Path
    input_shape: tuple
    input_dtype: np.dtype
    bits: int
    alpha: bool
    options: NormalMapOptions
    normalize: tuple[float, float] | None
    max_tilt_deg: float
    jpeg_error_deg: tuple[float, float] | None
    warnings: list[str]
    seconds: float


def _height01(image: np.ndarray, channel: str, src: Path) -> np.ndarray:
    try:
        height = height_from_image(image, channel=channel)
    except InputError as exc:
        raise InputError(f"{src}: {exc}") from None
    if height.dtype.kind == "f" and image.dtype.kind != "f":  # luma of 8/16-bit: [0, 1]
        height = np.divide(height, np.float32(np.iinfo(image.dtype).max), out=height)  # its own array
    return height


def normals_files(src, dst, options: NormalMapOptions | None = None, *, bits: int = DEFAULT_BITS,
                  alpha: bool = False, channel: str = DEFAULT_CHANNEL, prefilter=None,
                  normalize: tuple[float, float] | None = None, max_pixels: int | None = None,
                  strict: bool = False, force: bool = False) -> NormalsFileResult:
    """Read the height map ``src``, write its normal map to ``dst`` (with its record).

    Parameters
    ----------
    src, dst : paths. ``dst``'s suffix picks the format (:func:`bumpkit.io.images.write_image`).
    options : NormalMapOptions (default: the defaults)
    bits : 8, 16 or 32 (float)
    alpha : store the height in the alpha channel
    channel : which channel of an RGB(A) input holds the height (``luma`` or one channel)
    prefilter : names of :data:`~bumpkit.maps.normalmap_options.PREFILTER_OPS`, run in order
        on the [0, 1] height
    normalize : (percentile, tilt_deg), optional: choose the strength so that the percentile's
        slope tilts by tilt_deg (:func:`~bumpkit.maps.normalmap.normalizing_strength`);
        replaces ``options.strength``
    max_pixels : refuse larger inputs (checked from the header)
    strict : an input that looks like a normal map (:func:`~bumpkit.maps.normalmap.normal_map_share`)
        is an InputError instead of a warning
    force : overwrite ``dst``

    Returns
    -------
    NormalsFileResult
    """
    t0 = time.perf_counter()
    src, dst = Path(src), Path(dst)
    options = NormalMapOptions() if options is None else options
    check_output(dst, force=force, inputs=[src])  # fail before the work, not after
    image = read_image(src, max_pixels=max_pixels)
    notes = []
    share = normal_map_share(image)
    if share >= NORMAL_MAP_SHARE:
        what = (f"looks like a normal map, not a height map ({share:.0%} of its texels decode to unit "
                "vectors facing +Z)")
        if strict:
            raise InputError(f"{src}: {what}")
        notes.append(f"{what}; its normals are made from the {channel} of its colours")
    height = _height01(image, channel, src)
    input_shape, input_dtype = image.shape, image.dtype
    del image  # the decoded image is not needed past the height: less peak memory
    if prefilter:
        if height.dtype.kind != "f":  # keep full precision through the filters: [0, 1] float
            height = height.astype(np.float32) / np.float32(np.iinfo(height.dtype).max)
        height = apply_filters(height, list(prefilter), iterations=1, edge=options.edge, name=str(src))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if normalize is not None:
                percentile, tilt = normalize
                strength = normalizing_strength(height, percentile=percentile, tilt_deg=tilt, kernel=options.kernel,
                                                height_range=options.height_range, texel_size=options.texel_size,
                                                texture_size=options.texture_size, edge=options.edge,
                                                blur=options.blur)
                options = dataclasses.replace(options, strength=strength)
            texels = height_to_normal_map(height, options, bits=bits, alpha=alpha)
        except InputError as exc:
            raise InputError(f"{src}: {exc}") from None
    notes = [str(w.message) for w in caught] + notes
    del height
    maxval = 1.0 if bits == 32 else float((1 << bits) - 1)
    tilt_deg = float(np.degrees(np.arccos(np.clip(float(texels[:, :, 2].min()) * 2 / maxval - 1, -1, 1))))
    record = options.to_record(width=texels.shape[1], height=texels.shape[0], channel=channel,
                               prefilter=prefilter, alpha="height" if alpha else "none")
    write_image(dst, texels, force=force, inputs=[src], metadata=record_metadata(record))
    jpeg = None
    if dst.suffix.lower() in JPEG_SUFFIXES:  # lossy: measure what was lost
        exact, stored = decode_normals(texels), decode_normals(read_image(dst))
        angle = np.degrees(np.arccos(np.clip(np.sum(exact * stored, axis=-1), -1.0, 1.0)))
        jpeg = (float(angle.mean()), float(angle.max()))
    return NormalsFileResult(source=src, output=dst, input_shape=tuple(input_shape), input_dtype=input_dtype,
                             bits=bits, alpha=alpha, options=options, normalize=normalize,
                             max_tilt_deg=tilt_deg, jpeg_error_deg=jpeg, warnings=notes,
                             seconds=time.perf_counter() - t0)
