"""The steps of ``bumpkit demo``: each runs a real bumpkit command on a bundled fixture.

Every step goes through :func:`bumpkit.cli.main` with the same arguments a user
would type, so the demo exercises exactly what the commands do.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import BumpkitError
from . import build_parser
from ..demo.course_sheet import write_course_sheet

SHEET = "textures/SheetMetal002/SheetMetal002_1K-PNG_"
#: Height units per texel that reproduce the SheetMetal002 author's own normal map
#: (fitted; tests/test_normalmap_accuracy.py measures the match).
SHEET_HEIGHT_RANGE = "16.7"


def _cli(args: list[str]) -> None:
    """Run one bumpkit command; its errors propagate as the demo's own one-line error."""

    parsed = build_parser().parse_args(args)
    if parsed.func(parsed):
        raise BumpkitError(f"demo step failed: bumpkit {' '.join(args)}")


def _force(force: bool) -> list[str]:
    return ["--force"] if force else []


def normals(fx: Path, out: Path, force: bool) -> list[Path]:
    gl, dx = out / "sheetmetal_normal_gl.png", out / "sheetmetal_normal_dx.png"
    height = str(fx / f"{SHEET}Displacement.png")
    _cli(["normals", height, "--height-range", SHEET_HEIGHT_RANGE, "-o", str(gl), *_force(force)])
    _cli(["normals", height, "--height-range", SHEET_HEIGHT_RANGE, "--convention", "directx",
          "-o", str(dx), *_force(force)])
    return [gl, dx]


def height(fx: Path, out: Path, force: bool) -> list[Path]:
    dst = out / "sheetmetal_height_from_normals.png"
    _cli(["height", str(out / "sheetmetal_normal_gl.png"), "-o", str(dst), *_force(force)])
    return [dst]


def tangents(fx: Path, out: Path, force: bool) -> list[Path]:
    dst = out / "spot.glb"
    _cli(["tangents", str(fx / "meshes/spot_triangulated.obj"), "--normal-map",
          str(out / "sheetmetal_normal_gl.png"), "-o", str(dst), *_force(force)])
    return [dst]


def unwrap(fx: Path, out: Path, force: bool) -> list[Path]:
    dst = out / "cow_unwrapped.glb"
    _cli(["unwrap", str(fx / "meshes/cow_no_uv.obj"), "-o", str(dst), *_force(force)])
    return [dst]


def render(fx: Path, out: Path, force: bool) -> list[Path]:
    # views are glTF's (front = the viewer on +Z); Spot's OBJ faces -Z, so "back" shows its face
    dst = out / "spot_render.png"
    _cli(["render", str(out / "spot.glb"), "--base", str(fx / f"{SHEET}Color.png"),
          "--size", "512", "--view", "back", "--view=-120,15", "-o", str(dst), *_force(force)])
    return [dst]


def verify(fx: Path, out: Path, force: bool) -> list[Path]:
    dst = out / "verify"
    _cli(["verify", str(out / "spot.glb"), "--height", str(fx / f"{SHEET}Displacement.png"),
          "--size", "384", "--views", "4",
          "-o", str(dst), *_force(force)])
    return [dst / "report.json", dst / "contact_sheet.png"]


def filters(fx: Path, out: Path, force: bool) -> list[Path]:
    dst = out / "sheetmetal_sobel.png"
    _cli(["filter", str(fx / f"{SHEET}Color.png"), "--op", "blur,sobel", "-o", str(dst), *_force(force)])
    return [dst]


def bake(fx: Path, out: Path, force: bool) -> list[Path]:
    dst = out / "spot_star.png"
    _cli(["bake", str(fx / "meshes/spot_triangulated.obj"), "--pattern", "star", "--size", "512",
          "-o", str(dst), *_force(force)])
    return [dst]


def course_sheet(fx: Path, out: Path, force: bool) -> list[Path]:

    return [write_course_sheet(out / "course_sheet.png", force=force)]


#: Every file the demo writes, relative to OUT_DIR: checked before the first step runs,
#: so a second run without --force refuses at once instead of stopping half-way.
OUTPUTS = (
    "sheetmetal_normal_gl.png", "sheetmetal_normal_dx.png", "sheetmetal_height_from_normals.png",
    "spot.glb", "cow_unwrapped.glb", "spot_render.png", "verify/report.json",
    "verify/contact_sheet.png", "sheetmetal_sobel.png", "spot_star.png", "course_sheet.png",
)

STEPS = (
    ("height map -> normal maps (OpenGL and DirectX)", normals),
    ("normal map -> height map", height),
    ("MikkTSpace tangents -> glTF with the normal map", tangents),
    ("xatlas UVs for a mesh without any", unwrap),
    ("headless render of the glTF", render),
    ("render verification: bump vs displaced geometry", verify),
    ("3x3 image filters", filters),
    ("procedural pattern baked over the UV atlas", bake),
    ("course contact sheet", course_sheet),
)
