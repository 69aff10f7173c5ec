"""Recipe option values: one rule for every value kind, checked against the flag typed by hand.

Each case says what a recipe value means (``true`` -> the bare flag, ``false`` -> left out,
a number or string -> ``--key=VALUE``, a list -> the flag repeated) and checks it against the
``bumpkit`` command line's own parse of the arguments a user would type: the effective option
must be the same value, and (but for ``false``) not the command's default, so the case cannot
pass by both sides falling back to it.
"""

from pathlib import Path

import pytest
from batch_helpers import make_library, tree_bytes

from bumpkit.batch.graph import OptionError
from bumpkit.cli import build_parser, main
from bumpkit.cli.batch_ops import CliOperations, recipe_argv

SRC, OUT = Path("/lib/a.png"), Path("/out/a_normal.png")
MESH, RENDER = Path("/lib/a.glb"), Path("/out/a.png")

# (op, recipe options, the flags a user types for them, the effective option checked)
KINDS = {
    "switch true": ("normals", {"invert": True}, ["--invert"], "invert"),
    "switch false": ("normals", {"invert": False}, [], "invert"),
    "value left out: true": ("normals", {"normalize": True}, ["--normalize"], "normalize"),
    "value left out: given": ("normals", {"normalize": "95,30"}, ["--normalize", "95,30"], "normalize"),
    "integer": ("normals", {"bits": 16}, ["--bits", "16"], "bits"),
    "float": ("normals", {"blur": 1.5}, ["--blur", "1.5"], "blur"),
    "negative number": ("normals", {"height-range": -4}, ["--height-range=-4"], "height_range"),
    "underscore key": ("normals", {"height_range": 2.5}, ["--height-range", "2.5"], "height_range"),
    "string": ("normals", {"kernel": "sobel"}, ["--kernel", "sobel"], "kernel"),
    "string of numbers": ("render", {"light": "-1,0,0"}, ["--light=-1,0,0"], "light"),
    "list": ("render", {"view": ["front", "-120,15"]}, ["--view", "front", "--view=-120,15"], "view"),
}


def _source_output(op):
    return (SRC, OUT) if op == "normals" else (MESH, RENDER)


def _typed(op, flags):
    """The command line's own parse of ``bumpkit OP SOURCE -o OUTPUT FLAGS``."""
    source, output = _source_output(op)
    return build_parser([op]).parse_args([op, str(source), "-o", str(output), *flags])


def _jsonable(v):
    return [_jsonable(x) for x in v] if isinstance(v, (list, tuple)) else v


@pytest.mark.parametrize("case", KINDS, ids=list(KINDS))
def test_a_recipe_value_means_what_the_typed_flag_means(case):
    op, options, flags, dest = KINDS[case]
    source, output = _source_output(op)
    prepared = CliOperations().prepare(op, source, output, options)
    typed = getattr(_typed(op, flags), dest)
    assert prepared.options[dest] == _jsonable(typed)
    default = getattr(_typed(op, []), dest)
    assert (typed == default) == (case == "switch false")
    # the task runs exactly these arguments
    assert prepared.argv == recipe_argv(op, source, output, options)
    ran, typed_all = vars(build_parser([op]).parse_args(prepared.argv)), vars(_typed(op, flags))
    assert ran.pop("func").__qualname__ == typed_all.pop("func").__qualname__ and ran == typed_all


REFUSED = {
    "table": ({"blur": {"sigma": 1}}, "blur", "option 'blur' takes a value, not a table"),
    "list for one value": ({"blur": [1, 2]}, "blur", "option 'blur' takes one value, not a list"),
    "list in a list": ({"prefilter": [["blur"]]}, "prefilter", "a list inside a list is not a value"),
    "number for a switch": ({"invert": 1}, "invert", "option 'invert' is a switch: invert = true or false, not 1"),
    "true for a value": ({"blur": True}, "blur", "option 'blur' takes a value, not true"),
    "false for a value": ({"blur": False}, "blur", "option 'blur' takes a value, not false"),
    "abbreviated name": ({"blu": 1.0}, "blu", "unknown option 'blu'; 'normals' has: "),
    "bad value": ({"blur": -2}, "blur", "argument --blur"),
    "the input": ({"inputs": "b.png"}, "inputs", "option 'inputs' is set by the step's inputs"),
    "the output": ({"output": "b.png"}, "output", "option 'output' is set by the step's output pattern"),
}


@pytest.mark.parametrize("case", REFUSED, ids=list(REFUSED))
def test_a_value_that_does_not_fit_the_flag_is_refused_naming_the_key(case):
    options, key, message = REFUSED[case]
    with pytest.raises(OptionError) as caught:
        CliOperations().prepare("normals", SRC, OUT, options)
    assert caught.value.key == key
    assert message in str(caught.value)


def test_the_unknown_option_error_lists_the_flags_by_their_names():
    with pytest.raises(OptionError) as caught:
        CliOperations().prepare("filter", SRC, OUT, {"op": "blur", "iteration": 2})
    assert caught.value.key == "iteration"
    listed = str(caught.value).split("has: ")[1].split(", ")
    assert "op" in listed and "iterations" in listed and "edge" in listed  # --op's dest is "ops"
    assert not {"output", "force", "help", "verbose"} & set(listed)


def test_normalize_true_in_a_recipe_writes_what_the_bare_flag_writes(tmp_path, capsys):
    recipe = make_library(tmp_path / "lib", n=1)
    recipe.write_text(recipe.read_text().replace("height-range = 4", "height-range = 4\nnormalize = true"))
    assert main(["batch", str(recipe)]) == 0, capsys.readouterr().err
    single = tmp_path / "single.png"
    assert main(["normals", str(recipe.parent / "src" / "a0.png"), "--blur", "0.5", "--height-range", "4",
                 "--normalize", "-o", str(single)]) == 0
    plain = tmp_path / "plain.png"
    assert main(["normals", str(recipe.parent / "src" / "a0.png"), "--blur", "0.5", "--height-range", "4",
                 "-o", str(plain)]) == 0
    made = (recipe.parent / "out" / "a0_normal.png").read_bytes()
    assert made == single.read_bytes() and made != plain.read_bytes()
    assert len(tree_bytes(recipe.parent / "out")) == 3


def test_a_recipes_limits_apply_to_its_tasks_as_to_the_command(tmp_path, capsys):
    """``max-pixels = N`` in a recipe refuses the same images ``--max-pixels N`` does (64x64 maps: 4096
    pixels), for a command that leaves the limit to the decoder (``filter``) as for one that passes it."""
    recipe = make_library(tmp_path / "lib", n=1)
    text = recipe.read_text().replace("height-range = 4", "height-range = 4\nmax-pixels = 4000", 1)
    text += '\n[[step]]\nname = "blurred"\nop = "filter"\ninputs = ["src/*.png"]\noutput = "{stem}_blur.png"\n' \
            '[step.options]\nop = "blur"\nmax-pixels = 4000\n'
    recipe.write_text(text)
    assert main(["batch", str(recipe)]) == 1
    err = capsys.readouterr().err
    limit = "64x64 = 4096 pixels, over the limit of 4000"
    for name in ("a0_normal.png", "a0_blur.png"):
        assert f"FAILED {name}" in err, err
        assert not (tmp_path / "lib" / "out" / name).exists()
    assert err.count(limit) >= 2, err
    # the command line refuses the same file with the same limit
    src = tmp_path / "lib" / "src" / "a0.png"
    assert main(["filter", str(src), "-o", str(tmp_path / "one.png"), "--op", "blur", "--max-pixels", "4000"]) == 1
    assert limit in capsys.readouterr().err
    # and at 4096 both go through
    recipe.write_text(text.replace("max-pixels = 4000", "max-pixels = 4096"))
    assert main(["batch", str(recipe)]) == 0
