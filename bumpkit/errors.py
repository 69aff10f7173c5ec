"""The one exception family bumpkit raises for bad input and refused output.

The CLI turns any :class:`BumpkitError` into a single ``bumpkit: error: ...``
line on stderr and a non-zero exit status; library callers catch the class
they care about.
"""


class BumpkitError(Exception):
    """Base class: the message names the input and what is wrong with it."""


class InputError(BumpkitError, ValueError):
    """An input file or array is missing, unreadable, corrupt or invalid."""


class OutputError(BumpkitError):
    """An output cannot be written (exists without --force, equals the input, no directory)."""


class RenderError(BumpkitError):
    """No OpenGL context could be created, or a shader failed to build."""
