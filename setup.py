"""Build bumpkit's C kernels; all other metadata is in pyproject.toml.

Every ``bumpkit/**/NAME.c`` is compiled into the extension module ``_NAME`` of the
package it sits in, beside the Python module ``NAME.py`` that wraps it. The kernels
run in a few hundred milliseconds on million-triangle meshes, where a JIT's start-up
alone would cost as much. Flags: the MikkTSpace port must round exactly as the
reference's C ``float`` code does, so no -ffast-math and no FMA contraction. Threads
are plain pthreads started per call (bumpkit/csrc/bk.h), not OpenMP, whose thread
pool hangs a forked child.
"""

from pathlib import Path

from setuptools import Extension, setup

ROOT = Path(__file__).parent
FLAGS = ["-O3", "-std=c11", "-pthread", "-ffp-contract=off", "-fno-math-errno"]


def extensions():
    for src in sorted((ROOT / "bumpkit").rglob("*.c")):
        rel = src.relative_to(ROOT)
        name = ".".join(rel.parent.parts + (f"_{src.stem}",))
        yield Extension(name, sources=[str(rel)], include_dirs=["bumpkit/csrc"],
                        depends=["bumpkit/csrc/bk.h"], extra_compile_args=FLAGS,
                        extra_link_args=["-pthread"])


setup(ext_modules=list(extensions()))
