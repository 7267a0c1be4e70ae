"""JIT compilation of CasADi functions: C code generation and the C compiler as a child process.

The generated sources and shared libraries live in the ``jit_dir`` of a
``flightval.models.session.ModelSession`` (removed by its ``close()``).
"""

from __future__ import annotations

import shutil
import tempfile
from typing import TYPE_CHECKING

import casadi as ca

if TYPE_CHECKING:
    from flightval.models.session import ModelSession


def _jit_available(compiler: str) -> bool:
    return shutil.which(compiler) is not None


JIT_FLAGS: tuple[str, ...] = ("-O3", "-march=native", "-fno-math-errno", "-fno-trapping-math")


def _stop_process_group(proc) -> None:
    """SIGTERM the compiler's process group (gcc removes its temporary files), SIGKILL it
    after 1 s."""
    import os
    import signal
    import subprocess

    for sig, wait_s in ((signal.SIGTERM, 1.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(wait_s)
            break
        except subprocess.TimeoutExpired:
            continue


def compile_function(
    fn: ca.Function, compiler: str = "gcc", *, session: ModelSession | None = None
) -> ca.Function:
    """``fn`` compiled to a shared library (CasADi C code generation + the C compiler) and
    loaded back as an external Function: what CasADi's ``jit`` option does, but with the
    compiler run as a child process that this (Python) thread waits for.

    CasADi's shell JIT runs the compiler through ``system()``, which ignores SIGINT in the
    caller while the compiler runs: a SIGINT sent to the process was lost, and a terminal
    Ctrl-C (which kills the compiler too) came back as a "compilation failed" error. Here a
    signal's exception is raised while waiting, the compiler is killed and the exception goes
    on (no fallback to the virtual machine on an interrupt).

    Parameters
    ----------
    fn : the function to compile
    compiler : C compiler command
    session : the session whose ``jit_dir`` keeps the files (None: a private folder, removed
        once the library is loaded)

    Raises RuntimeError when the compiler fails.
    """
    if session is None:
        with tempfile.TemporaryDirectory(prefix="flightval-jit-") as d:
            return _compile_in(fn, compiler, d + "/", 1)
    return _compile_in(fn, compiler, session.jit_dir(), session.next_jit_number())


def _compile_in(fn: ca.Function, compiler: str, jdir: str, number: int) -> ca.Function:
    """``compile_function`` with the files in ``jdir`` (ending in '/'), named by ``number``."""
    import subprocess

    base = f"{fn.name()}_{number}"
    gen = ca.CodeGenerator(f"{base}.c")
    gen.add(fn)
    gen.generate(jdir)
    src, lib = f"{jdir}{base}.c", f"{jdir}{base}.so"
    cmd = [compiler, *JIT_FLAGS, "-fPIC", "-shared", src, "-o", lib, "-lm"]
    # own process group: stopped here, as a whole (driver, cc1, as), on an interrupt
    proc = subprocess.Popen(
        cmd,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        out, _ = proc.communicate()
    except BaseException:  # a signal (RunAborted, KeyboardInterrupt): stop the compiler too
        _stop_process_group(proc)
        raise
    if proc.returncode != 0:
        first = (out or b"").decode(errors="replace").strip().splitlines()
        raise RuntimeError(
            f"{compiler} exited with status {proc.returncode}" + (f": {first[0]}" if first else "")
        )
    return ca.external(fn.name(), lib)
