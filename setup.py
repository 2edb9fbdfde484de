"""Build circuitlab; compile its numeric kernels ahead of time when numba's pycc can.

The package list is made here too: the ``circuitlab*`` packages plus ``designs/`` as the data
package ``circuitlab.designs_data`` (pyproject.toml's ``packages.find`` cannot list a package
mapped from another folder with ``package-dir``).  Everything else is in pyproject.toml.  The transient time
loop, the CSV writer and the sparse LU refactorization are compiled here, once, into the extension module
``circuitlab.analysis._precompiled_kernels`` (see
:mod:`circuitlab.analysis.precompiled`), so that a first ``tran`` on a fresh
installation does not spend 7-13 s of CPU in numba.  The step is optional:
without numba's ``pycc`` (deprecated by numba) or without a C compiler the
build goes on without the module, and numba compiles the kernels on first use.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from setuptools import find_packages, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent


def _note(message: str) -> None:
    print(f"circuitlab build: {message}", file=sys.stderr)


def _kernel_extensions() -> list:
    """The pycc extension of the kernels, or no extension when it cannot be built."""
    if os.environ.get("CIRCUITLAB_NO_AOT", "").strip() in ("1", "true", "yes"):
        _note("CIRCUITLAB_NO_AOT is set: no ahead-of-time kernels (numba compiles them on first use)")
        return []
    try:
        sys.path.insert(0, str(ROOT))
        from numba.pycc import CC

        from circuitlab.analysis import csv_kernel, precompiled, sparse_kernel, tran_kernel

        fingerprint_value = precompiled.sources_fingerprint()

        def fingerprint() -> int:
            return fingerprint_value

        compiler = CC(precompiled.EXTENSION.rsplit(".", 1)[1], source_module=precompiled)
        compiler.export("run", f"int64({', '.join(precompiled.RUN_ARGUMENTS)})")(tran_kernel.run.py_func)
        compiler.export("run_sparse", f"int64({', '.join(precompiled.RUN_SPARSE_ARGUMENTS)})")(
            tran_kernel.run_sparse.py_func)
        compiler.export("format_table", f"int64({', '.join(precompiled.FORMAT_ARGUMENTS)})")(csv_kernel._format.py_func)
        for export, (name, result, arguments) in precompiled.LU_EXPORTS.items():
            compiler.export(export, f"{result}({', '.join(arguments)})")(getattr(sparse_kernel, name).py_func)
        compiler.export("fingerprint", "int64()")(fingerprint)
        extension = compiler.distutils_extension()
        extension.optional = True
        return [extension]
    except Exception as error:  # noqa: BLE001 - any failure only costs the first run's compile time
        _note(f"no ahead-of-time kernels ({type(error).__name__}: {error}); "
              "numba compiles them on first use")
        return []


class BuildKernels(build_ext):
    """build_ext that lets pycc compile its object files first, and never fails the build."""

    def build_extension(self, extension) -> None:  # noqa: ANN001
        try:
            prepare = getattr(extension, "_prepare_object_files", None)
            if prepare is not None:
                prepare(self)
            super().build_extension(extension)
        except Exception as error:  # noqa: BLE001 - see _kernel_extensions
            _note(f"ahead-of-time kernels not built ({type(error).__name__}: {error}); "
                  "numba compiles them on first use")


setup(packages=[*find_packages(include=["circuitlab*"]), "circuitlab.designs_data"],
      ext_modules=_kernel_extensions(), cmdclass={"build_ext": BuildKernels})
