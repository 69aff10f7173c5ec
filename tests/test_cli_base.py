"""The CLI shell: version, help, error reporting without tracebacks, cheap import."""

import subprocess
import sys

import pytest

import bumpkit
from bumpkit.cli import main


def test_version(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert bumpkit.__version__ in capsys.readouterr().out


def test_unknown_command_is_one_line_error():
    proc = subprocess.run([sys.executable, "-m", "bumpkit", "no-such-command"],
                          capture_output=True, text=True)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().startswith("bumpkit")


def test_import_is_cheap():
    code = ("import sys, bumpkit; heavy = [m for m in ('moderngl', 'trimesh', 'xatlas', 'scipy') "
            "if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == ""


@pytest.mark.parametrize("argv", [
    ["normals", "h.png", "--strength", "nan"],
    ["height", "n.png", "--bits", "8"],
    ["render", "m.obj", "-o", "x.png", "--msaa", "two"],
    ["verify", "m.obj", "--height", "h.png", "--threshold", "inf"],
    ["filter", "i.png", "--op", "blur", "-o", "x.png", "--iterations", "0"],
    ["bake", "m.obj", "-o", "x.png", "--size", "-5"],
    ["demo", "out", "--no-such-flag"],
])
def test_usage_errors_are_one_bumpkit_error_line(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("bumpkit: error: ") and "Traceback" not in err


def test_negative_vectors_are_values_not_options():
    # argparse alone takes "-1,0,0" for an unknown option and refuses it
    from bumpkit.cli import build_parser

    args = build_parser().parse_args(["render", "m.obj", "-o", "x.png", "--light", "-1,0.5,0.5",
                                      "--view", "-90,20", "--emissive-factor", "1e-3,-0,0"])
    assert args.light == "-1,0.5,0.5" and args.view == ["-90,20"] and args.emissive_factor == "1e-3,-0,0"
    args = build_parser().parse_args(["render", "m.obj", "-o", "x.png", "--light", "-1e-3,-2,0"])
    assert args.light == "-1e-3,-2,0"
    with pytest.raises(SystemExit):  # options still are options
        build_parser().parse_args(["render", "m.obj", "-o", "x.png", "--light", "-f"])


def test_unexpected_failure_is_still_one_line(monkeypatch, capsys):
    import bumpkit.cli as cli

    def broken(args):
        raise KeyError("boom")

    parser = cli.build_parser()
    real_parse = parser.parse_args

    def parse(argv):
        ns = real_parse(argv)
        ns.func = broken
        return ns

    monkeypatch.setattr(parser, "parse_args", parse)
    monkeypatch.setattr(cli, "build_parser", lambda argv=None: parser)
    assert cli.main(["filter", "x.png", "--op", "blur", "-o", "y.png"]) == 70
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("bumpkit: error: internal error: KeyError")


def test_command_table_matches_the_registered_parsers():
    """COMMANDS (used to build only the invoked command's parser) names every command
    the modules register; the module named after a command registers it and nothing else."""
    import argparse

    import bumpkit.cli as cli

    def commands(parser):
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        return set(sub.choices)

    full = commands(cli.build_parser())
    assert full == set(cli.COMMANDS)
    for command in cli.COMMANDS:
        assert commands(cli.build_parser(["-v", command, "--help"])) == {command}
    assert commands(cli.build_parser(["--help"])) == full
    assert commands(cli.build_parser(["no-such-command"])) == full


def _parsed(argv):
    import bumpkit.cli as cli

    return vars(cli.build_parser(argv).parse_args(argv))


def _keyword_defaults(function):
    """A function's keyword defaults, with the fields of an ``options`` object it takes."""
    import dataclasses
    import inspect
    import sys

    from bumpkit.io.images import current_pixel_limit

    params = inspect.signature(function).parameters
    out = {name: p.default for name, p in params.items() if p.default is not inspect.Parameter.empty}
    if "max_pixels" in out and out["max_pixels"] is None:  # None: the current limit, by default the default
        out["max_pixels"] = current_pixel_limit()
    if "options" in params:
        hint = str(params["options"].annotation).split(" | ")[0]
        out.pop("options")
        out.update(dataclasses.asdict(getattr(sys.modules[function.__module__], hint)()))
    return out


@pytest.mark.parametrize("argv,function,renames", [
    # --alpha none|height is the library's alpha=False|True
    (["normals", "h.png"], "bumpkit.maps.normalmap:height_to_normal_map", {"alpha": "alpha_channel"}),
    (["height", "n.png"], "bumpkit.maps.integrate:normal_to_height", {}),
    (["normals", "h.png"], "bumpkit.io.images:read_image", {}),
    (["filter", "i.png", "--op", "blur", "-o", "o.png"], "bumpkit.maps.filters:apply_filters", {}),
    (["bake", "m.obj", "-o", "o.png"], "bumpkit.bake.pattern_atlas:bake_pattern", {}),
    (["tangents", "m.obj"], "bumpkit.mesh.tangents:primitive_tangents", {}),
    (["unwrap", "m.obj"], "bumpkit.mesh.unwrap:unwrap", {}),
    # --light X,Y,Z builds the library's Light (light=None is that same default); render_mesh passes
    # its keywords to render_frames, where they and their defaults are declared
    (["render", "m.obj", "-o", "o.png"], "bumpkit.render.pipeline:render_frames", {"light": "light_flag"}),
    (["verify", "m.obj", "--height", "h.png"], "bumpkit.verify.run:run_verification",
     {"normal_convention": "convention", "views": "n_views", "output": "report_dir"}),
])
def test_cli_defaults_are_the_library_functions_defaults(argv, function, renames):
    """Every option a command shares with the library function it calls has the
    function's own default: the defaults are decided once, in the library."""
    import importlib

    module, _, name = function.partition(":")
    library = _keyword_defaults(getattr(importlib.import_module(module), name))
    parsed = _parsed(argv)
    shared = {renames.get(k, k): v for k, v in parsed.items() if renames.get(k, k) in library}
    shared = {k: v for k, v in shared.items() if v is not None}  # None: "not given, use the library's"
    assert shared, f"{argv[0]} shares no option with {function}"
    for key, value in shared.items():
        default = library[key]
        if isinstance(default, tuple) and isinstance(value, str):
            value = tuple(int(v) for v in value.split("x")) * (2 if "x" not in value else 1)
        assert value == default, f"{argv[0]} --{key.replace('_', '-')}: CLI {value!r}, library {default!r}"
