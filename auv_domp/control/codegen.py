"""CasADi functions compiled to C once and cached: the one compile-and-cache routine of the
solvers (the condensed SQP's function, the native step's library); and :class:`Buffered`, a
CasADi function (compiled or not) evaluated in place on NumPy arrays.

The C code is generated into a temporary directory of its own (never through the working
directory: a controller is rebuilt in a thread beside the running one, and chdir is
process-wide), compiled with gcc (or cc) into ``cache_dir()`` under a name keyed by the code's
sha256, and moved into place atomically, so that parallel builders never load half a file.
The compiler runs at the lowest CPU priority (``nice`` 19 where ``nice`` is installed): a new
solver is compiled beside the running controller, whose steps must keep the CPU.
``AUV_DOMP_NO_CODEGEN`` set, or no C compiler: nothing is compiled (:func:`compiler` is None).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
import shutil
import subprocess
import tempfile
from typing import Iterable

import casadi as ca
import numpy as np
import numpy.typing as npt


COMPILE_NICENESS = 19
"""Niceness of the compiler: on two cores a build at the node's own priority, beside its
steps and another busy process, left a gap of 0.36 s in mpc_node's commands."""


class BuildFailed(RuntimeError):
    """The C compiler refused the code; the message holds the end of its output."""


def cache_dir() -> Path:
    """Where compiled solvers are kept: ``$AUV_DOMP_CACHE`` or ``~/.cache/auv_domp``."""
    return Path(os.environ.get('AUV_DOMP_CACHE') or Path.home() / '.cache' / 'auv_domp')


def compiler() -> str | None:
    """The C compiler to use, or None (none installed, or ``AUV_DOMP_NO_CODEGEN`` set)."""
    if os.environ.get('AUV_DOMP_NO_CODEGEN'):
        return None
    return shutil.which('gcc') or shutil.which('cc')


def generate(functions: Iterable[ca.Function], name: str) -> str:
    """The C code of ``functions`` in one file (CasADi's CodeGenerator, no header)."""
    generator = ca.CodeGenerator(f'{name}.c', {'with_header': False})
    for function in functions:
        generator.add(function)
    with tempfile.TemporaryDirectory() as tmp:
        return Path(generator.generate(tmp + os.sep)).read_text()


def build_library(code: str, name: str, flags: Iterable[str], key: str = '') -> Path:
    """The shared library of C ``code``, compiled once with ``flags`` and cached.

    Parameters
    ----------
    code : the whole C source.
    name : stem of the library's file name (``NAME_<digest>.so``).
    flags : compiler flags (``-shared`` among them).
    key : added to the code for the cache key (flags and host of a ``-march=native`` build).

    Raises
    ------
    BuildFailed
        when there is no compiler or it refuses the code.
    """
    cc = compiler()
    if cc is None:
        raise BuildFailed('no C compiler (or AUV_DOMP_NO_CODEGEN is set)')
    digest = hashlib.sha256((code + key).encode()).hexdigest()[:16]
    library = cache_dir() / f'{name}_{digest}.so'
    if library.is_file():
        return library
    library.parent.mkdir(parents=True, exist_ok=True)
    partial = library.with_suffix(f'.{os.getpid()}.tmp')
    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / f'{name}.c'
        source.write_text(code)
        result = subprocess.run(_lowest_priority([cc, *flags, str(source), '-o', str(partial),
                                                  '-lm']), capture_output=True, text=True)
    if result.returncode != 0:
        raise BuildFailed(result.stderr[-2000:])
    partial.replace(library)  # atomic: parallel builders never load half a file
    return library


def _lowest_priority(command: list[str]) -> list[str]:
    """``command`` run through ``nice`` at :data:`COMPILE_NICENESS`, where it is installed."""
    nice = shutil.which('nice')
    return [nice, '-n', str(COMPILE_NICENESS), *command] if nice else command


def compile_function(function: ca.Function) -> ca.Function:
    """``function`` compiled to a shared library, cached by its code; the CasADi virtual
    machine version when no C compiler is available or the build fails (same results,
    slower)."""
    if compiler() is None:
        return function
    try:
        library = build_library(generate([function], function.name()), function.name(),
                                ('-O2', '-fPIC', '-shared'))
    except BuildFailed:
        return function
    return ca.external(function.name(), str(library))


class Buffered:
    """``function`` evaluated in place on NumPy arrays allocated once: ``inputs`` and
    ``outputs``, one array per argument and result, each holding its nonzeros in CasADi's
    column-major order (so a (rows, cols) argument is a (cols, rows) array here). A call
    copies the values into the inputs, runs, and returns copies of the outputs.

    The same arithmetic as calling ``function`` (the results equal to the bit), without the
    conversions of NumPy arrays to CasADi matrices and back, which cost several times the
    evaluation itself: a step of the simulated plant takes about 15 us so, against 70-90 us
    called as ``function(...)``. Not reentrant: one caller at a time.
    """

    def __init__(self, function: ca.Function, inputs: list[npt.NDArray[np.float64]],
                 outputs: list[npt.NDArray[np.float64]]) -> None:
        self.function, self.outputs = function, outputs
        self._buffer, self._run = function.buffer()
        self._flat = [array.reshape(-1) for array in inputs]
        for k, flat in enumerate(self._flat):
            self._buffer.set_arg(k, memoryview(flat))
        for k, array in enumerate(outputs):
            self._buffer.set_res(k, memoryview(array.reshape(-1)))

    def __call__(self, *values) -> list[npt.NDArray[np.float64]]:
        for flat, value in zip(self._flat, values):
            # A number or a vector goes in as it is (a number fills its array); anything
            # else by np.ravel (a microsecond an argument: a third of a plant step's time).
            flat[:] = (value if isinstance(value, (float, int)) or getattr(value, 'ndim', 2) < 2
                       else np.ravel(value))
        self._run()
        return [array.copy() for array in self.outputs]

    @classmethod
    def of(cls, function: ca.Function) -> Buffered:
        """``function`` with an array of the size of each argument and result (the
        arguments and results flat: vectors, or a matrix's column-major nonzeros)."""
        return cls(function, [np.zeros(function.nnz_in(k)) for k in range(function.n_in())],
                   [np.zeros(function.nnz_out(k)) for k in range(function.n_out())])
