"""The course contact sheet: every technique tile is there, labelled, and written safely."""

import pytest

from bumpkit.errors import OutputError

from render_helpers_course import gl_context


@pytest.fixture(scope="module")
def sheet(tmp_path_factory):
    from bumpkit.demo.course_sheet import write_course_sheet

    gl_context()
    out = tmp_path_factory.mktemp("sheet") / "course.png"
    return write_course_sheet(out, tile=64)


def test_sheet_layout_and_tiles(sheet):
    from bumpkit.demo.course_sheet import GAP, LABEL_HEIGHT
    from bumpkit.io.images import read_image

    img = read_image(sheet)
    rows, cols, tile = 5, 7, 64
    assert img.shape[0] == rows * (tile + LABEL_HEIGHT + GAP) + GAP
    title_w = img.shape[1] - cols * (tile + GAP) - GAP
    n_tiles = 0
    for r in range(rows):
        y = GAP + r * (tile + LABEL_HEIGHT + GAP)
        for c in range(cols):
            x = title_w + GAP + c * (tile + GAP)
            cell = img[y:y + tile, x:x + tile].astype(int)
            if (cell == 255).all():
                continue  # a row with fewer techniques
            n_tiles += 1
            assert cell.std() > 5, f"tile {r},{c} is flat"
            label = img[y + tile:y + tile + LABEL_HEIGHT, x:x + tile]
            assert (label < 100).any(), f"tile {r},{c} has no label"
    # 4 colour + 7 filters + 7 cel + 7 procedural + 6 special maps
    assert n_tiles == 31


def test_sheet_is_not_overwritten_without_force(sheet):
    from bumpkit.demo.course_sheet import write_course_sheet

    before = sheet.read_bytes()
    with pytest.raises(OutputError, match="pass force=True"):
        write_course_sheet(sheet, tile=64)
    assert sheet.read_bytes() == before
