"""The CLI shell: version, help, error reporting without tracebacks, cheap import."""

import subprocess
import sys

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
    code = ("import sys, bumpkit; heavy = [m for m in ('numba', 'moderngl', 'trimesh', 'xatlas', 'scipy') "
            "if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == ""
