"""One rule for every command: usage errors exit 2 naming the option, input errors exit 1
naming the file, and -v works wherever it is written."""

import re

import pytest

from bumpkit.cli import build_parser, main


def _usage_error(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    return err.strip()


@pytest.mark.parametrize("option, argv", [
    ("--view", ["render", "m.obj", "-o", "x.png", "--view", "nowhere"]),
    ("--view", ["render", "m.obj", "-o", "x.png", "--view", "10,95"]),
    ("--size", ["render", "m.obj", "-o", "x.png", "--size", "0"]),
    ("--size", ["render", "m.obj", "-o", "x.png", "--size", "64x"]),
    ("--size", ["verify", "m.obj", "--height", "h.png", "--size", "100000"]),
    ("--light", ["render", "m.obj", "-o", "x.png", "--light", "0,0,0"]),
    ("--light", ["render", "m.obj", "-o", "x.png", "--light", "1,0"]),
    ("--base-color", ["render", "m.obj", "-o", "x.png", "--base-color", "2,0,0"]),
    ("--emissive-factor", ["render", "m.obj", "-o", "x.png", "--emissive-factor", "-1,0,0"]),
    ("--msaa", ["render", "m.obj", "-o", "x.png", "--msaa", "3"]),
    ("--post", ["render", "m.obj", "-o", "x.png", "--post", "blur,blurr"]),
    ("--op", ["filter", "i.png", "--op", "blurr", "-o", "x.png"]),
    ("--prefilter", ["normals", "h.png", "--prefilter", "blurr"]),
    ("--kernel", ["normals", "h.png", "--kernel", "laplace"]),
    # flags that contradict each other: caught before any file is read
    ("--bands", ["render", "m.obj", "-o", "x.png", "--bands", "3"]),
    ("--procedural-center", ["render", "m.obj", "-o", "x.png", "--procedural-center"]),
    ("--roughness", ["render", "m.obj", "-o", "x.png", "--gloss", "g.png", "--roughness", "r.png"]),
    ("--displace", ["render", "m.obj", "-o", "x.png", "--displace", "0.1"]),
])
def test_bad_option_values_exit_2_naming_the_option(option, argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # none of the named files exist: the option is judged first
    err = _usage_error(argv, capsys)
    assert err.startswith(f"bumpkit: error: argument {option}: "), err


@pytest.mark.parametrize("argv", [
    ["render", "m.obj", "-o", "x.png", "--msaa", "64"],
    ["render", "m.obj", "-o", "x.png", "--msaa", "0", "--view", "-90,20", "--view", "FRONT"],
    ["render", "m.obj", "-o", "x.png", "--size", "640x480", "--light", "-1,0.5,0.5"],
])
def test_good_option_values_parse(argv):
    args = build_parser(argv).parse_args(argv)
    assert args.func is not None


def test_msaa_help_matches_what_it_accepts(capsys):
    with pytest.raises(SystemExit):
        main(["render", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "power of two" in out
    for n in (0, 1, 2, 4, 8, 16, 32, 64):
        build_parser().parse_args(["render", "m.obj", "-o", "x.png", "--msaa", str(n)])


def test_verify_help_shows_a_plain_percent(capsys):
    with pytest.raises(SystemExit):
        main(["verify", "--help"])
    out = capsys.readouterr().out
    assert "2%" in out and "%%" not in out


@pytest.mark.parametrize("argv, file", [
    (["normals", "missing.png"], "missing.png"),
    (["height", "missing.png"], "missing.png"),
    (["tangents", "missing.obj"], "missing.obj"),
    (["unwrap", "missing.obj"], "missing.obj"),
    (["filter", "missing.png", "--op", "blur", "-o", "x.png"], "missing.png"),
    (["bake", "missing.obj", "-o", "x.png"], "missing.obj"),
])
def test_input_errors_exit_1_naming_the_file(argv, file, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"bumpkit: error: {file}: "), err
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("where", ["before", "after"])
def test_verbose_works_before_and_after_the_command(where, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["normals", "missing.png"]
    argv = ["-v", *argv] if where == "before" else [*argv, "-v"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count("Traceback") == 1, err  # once, not once per layer
    assert err.strip().splitlines()[-1] == "bumpkit: error: missing.png: no such file"


def test_without_verbose_no_traceback(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["normals", "missing.png"]) == 1
    assert "Traceback" not in capsys.readouterr().err


def test_render_output_suffix_error_blames_only_given_flags(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["render", "m.obj", "-o", "r.gif"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("bumpkit: error: r.gif: ") and "--bits" not in err, err
    assert main(["render", "m.obj", "-o", "r.exr"]) == 1
    assert "add --bits 32" in capsys.readouterr().err
    assert main(["render", "m.obj", "-o", "r.gif", "--bits", "16"]) == 1
    assert re.search(r"--bits 16 writes", capsys.readouterr().err)
