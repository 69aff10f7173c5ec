"""Options shared by every command that reads a mesh file."""

from __future__ import annotations


def add_external_uris(parser) -> None:
    """``--allow-external-uris``: let the mesh refer to files outside its folder."""
    parser.add_argument("--allow-external-uris", action="store_true",
                        help="read buffers, images, material libraries and textures the mesh names outside "
                             "its own folder (absolute paths, '..', links pointing out); refused by default")
