"""The one exception family bumpkit raises for bad input and refused output.

The CLI turns any :class:`BumpkitError` into a single ``bumpkit: error: ...``
line on stderr and a non-zero exit status; library callers catch the class
they care about.

An error that a setting would avoid names the *library* keyword that does it
(``"...: output exists; pass force=True to overwrite"``): the library speaks in
its own terms. The CLI shows the flag of the same name instead (``use --force
to overwrite``), through :meth:`BumpkitError.hint_for`; the option and its value
travel on the exception, so neither side parses the other's wording.
"""

from __future__ import annotations


class BumpkitError(Exception):
    """Base class: the message names the input and what is wrong with it.

    Parameters
    ----------
    problem : what is wrong, naming the input.
    option : the keyword argument that would change the outcome (e.g. ``"force"``), if any.
    value : the value to give ``option`` (``True`` for a switch).
    advice : what setting it does (e.g. ``"to overwrite"``).
    """

    def __init__(self, problem: str, *, option: str | None = None, value=True, advice: str = ""):
        self.problem = problem
        self.option = option
        self.value = value
        self.advice = advice
        super().__init__(self.hint_for(None))

    def hint_for(self, how: str | None) -> str:
        """The message with the fix spelled ``how`` (e.g. ``"use --force"``), or as the keyword when None."""
        if self.option is None:
            return self.problem
        if how is None:
            how = f"pass {self.option}={self.value!r}"
        return f"{self.problem}; {how}{' ' + self.advice if self.advice else ''}"


class InputError(BumpkitError, ValueError):
    """An input file or array is missing, unreadable, corrupt or invalid."""


class OutputError(BumpkitError):
    """An output cannot be written (exists and ``force`` is not set, equals the input, no directory)."""


class RenderError(BumpkitError):
    """No OpenGL context could be created, or a shader failed to build."""


class BumpkitWarning(UserWarning):
    """Something was left out or changed, and the result is still usable (a missing texture,
    a refused file reference); the CLI prints each as one ``bumpkit: warning: ...`` line."""
