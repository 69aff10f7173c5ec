"""Build bumpkit's C kernels; all other metadata is in pyproject.toml.

Every C source under ``bumpkit/csrc/`` is compiled into the one extension module
``bumpkit._native`` (``bumpkit/csrc/native.c`` is its init and documents the entry
points). The kernels run in a few hundred milliseconds on million-triangle meshes,
where a JIT's start-up alone would cost as much. Flags: the MikkTSpace port must
round exactly as the reference's C ``float`` code does, so no -ffast-math and no
FMA contraction. Threads are plain pthreads started per call (bumpkit/csrc/bk.h),
not OpenMP, whose thread pool hangs a forked child.

Building needs a C compiler (gcc or clang); without one the build stops with one
sentence saying so instead of the compiler driver's traceback. A built wheel needs
no compiler.
"""

import os
import shutil
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).parent
CSRC = Path("bumpkit") / "csrc"
FLAGS = ["-O3", "-std=c11", "-pthread", "-ffp-contract=off", "-fno-math-errno"]
NO_COMPILER = ("bumpkit: building from source needs a C compiler (gcc or clang): install one "
               "or point CC at it, or install a prebuilt bumpkit wheel")


class BuildExt(build_ext):
    """build_ext that compiles the sources on every core and turns a compiler that
    cannot be started into one sentence."""

    def build_extension(self, ext):
        compile_one = self.compiler.compile

        def compile_all(sources, *args, **kwargs):
            jobs = min(len(sources), os.cpu_count() or 1)
            if jobs < 2:
                return compile_one(sources, *args, **kwargs)
            with ThreadPoolExecutor(jobs) as pool:
                objects = pool.map(lambda src: compile_one([src], *args, **kwargs), sources)
                return [obj for objs in objects for obj in objs]

        self.compiler.compile = compile_all
        try:
            super().build_extension(ext)
        finally:
            del self.compiler.compile

    def build_extensions(self):
        from distutils.errors import CCompilerError, DistutilsPlatformError

        try:
            super().build_extensions()
        except DistutilsPlatformError:  # no compiler known for this platform at all
            raise SystemExit(NO_COMPILER) from None
        except CCompilerError:
            # a compiler that ran and failed has printed its messages: keep its error.
            # Only a compiler that cannot be started becomes the one sentence (the
            # wording of the error itself differs between setuptools versions)
            if shutil.which(self.compiler.compiler_so[0]) is not None:
                raise
            raise SystemExit(NO_COMPILER) from None


def sources():
    return sorted(str(p.relative_to(ROOT)) for p in (ROOT / CSRC).rglob("*.c"))


def headers():
    return sorted(str(p.relative_to(ROOT)) for p in (ROOT / CSRC).rglob("*.h"))


setup(
    ext_modules=[Extension("bumpkit._native", sources=sources(), include_dirs=[str(CSRC)],
                           depends=headers(), extra_compile_args=FLAGS,
                           extra_link_args=["-pthread"])],
    cmdclass={"build_ext": BuildExt},
)
