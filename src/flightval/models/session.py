"""``ModelSession``: the one owner of everything built once and reused within a run.

A session holds, for its lifetime:

* the model backends it built, by (name, aircraft, options) (``model``); a JSBSim FDM is not
  shared between threads, so JSBSim models are also keyed by thread;
* trims, by (model key, flight condition) (``trim``);
* compiled CasADi closed loops (or anything else built once), by key (``cached``);
* the patched bare-airframe JSBSim aircraft folder (``jsbsim_aircraft_dir``) and the folder of
  JIT-compiled shared libraries (``jit_dir``), both temporary directories removed by
  ``close()`` (or, for a session dropped without closing, when it is garbage collected);
* the one-time notices already printed (``notice``).

Lifetime: whoever creates a session closes it (``close()`` or ``with ModelSession() as s``).
The run pipeline creates one per run and passes it down; library functions take it as the
keyword argument ``session`` (None: a fresh private session for that call, correct but
slower, since nothing is reused).

Worker processes: a process-pool or Dask worker cannot receive the parent's session, so each
worker process has one explicitly named session of its own, ``worker_session()``. It is set
by the pool initializer (``set_worker_session``, called by
``flightval.simulate.montecarlo.warm_worker``) or created on first use by a task, and lives
until the worker process exits (closed then by a ``multiprocessing`` finalizer and ``atexit``).
Only the executor entry points use it; the library functions always take a session argument.
"""

from __future__ import annotations

import atexit
import shutil
import sys
import tempfile
import threading
import weakref
from collections.abc import Callable, Hashable
from pathlib import Path
from types import TracebackType
from typing import Any, TypeVar

from flightval.trim import FlightCondition, TrimResult

T = TypeVar("T")


class ModelSession:
    """Models, trims, compiled loops and temporary folders shared by the stages of one run.

    Thread-safe: the caches are guarded by one lock; JSBSim models are per thread.
    Usable as a context manager (``close()`` on exit).
    """

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._models: dict[tuple[Hashable, ...], Any] = {}
        self._trims: dict[tuple[Hashable, FlightCondition], TrimResult] = {}
        self._cached: dict[Hashable, Any] = {}
        self._noticed: set[str] = set()
        self._jsbsim_root: tuple[str, weakref.finalize] | None = None
        self._jit_root: tuple[str, weakref.finalize] | None = None
        self._jit_count = 0
        self._closed = False

    # ---- lifetime
    def __enter__(self) -> ModelSession:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        """True once ``close()`` has run."""
        return self._closed

    def close(self) -> None:
        """Drop every cached object and remove the temporary folders (idempotent)."""
        with self._lock:
            self._closed = True
            self._models.clear()
            self._trims.clear()
            self._cached.clear()
            for root in (self._jsbsim_root, self._jit_root):
                if root is not None:
                    root[1]()
            self._jsbsim_root = self._jit_root = None

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("ModelSession used after close()")

    # ---- models
    def model(self, name: str, aircraft: str | Path = "f16", **kw: Any) -> Any:
        """The backend ``get_model(name, aircraft, **kw)``, built once in this session.

        Parameters
        ----------
        name : 'casadi' or 'jsbsim'
        aircraft : bundled aircraft name or path to an aircraft folder
        **kw : backend constructor options (CasADi constant overrides; JSBSim ``dt_s`` [s])
        """
        from flightval.models import get_model

        key: tuple[Hashable, ...] = (name, str(aircraft), tuple(sorted(kw.items())))
        if name == "jsbsim":
            key += (threading.get_ident(),)
        with self._lock:
            self._check_open()
            model = self._models.get(key)
            if model is None:
                model = self._models[key] = get_model(name, aircraft, session=self, **kw)
        return model

    def trim(self, model: Any, condition: FlightCondition, model_key: Hashable) -> TrimResult:
        """``model.trim(condition)``, computed once per (``model_key``, condition).

        Parameters
        ----------
        model : the model to trim (an ``AircraftModel``)
        condition : flight condition
        model_key : identity of the model's dynamics (e.g. name and constant overrides)
        """
        key = (model_key, condition)
        with self._lock:
            self._check_open()
            t = self._trims.get(key)
        if t is None:
            t = model.trim(condition)
            with self._lock:
                t = self._trims.setdefault(key, t)
        return t

    def cached(self, key: Hashable, build: Callable[[], T]) -> T:
        """The object stored under ``key`` (e.g. a compiled closed loop), built by ``build()``
        on first use in this session."""
        with self._lock:
            self._check_open()
            if key not in self._cached:
                self._cached[key] = build()
            value: T = self._cached[key]
        return value

    # ---- folders
    def jsbsim_aircraft_dir(self) -> Path:
        """Folder holding ``f16/`` with the bare-airframe patch, built once in this session
        (removed by ``close()``)."""
        with self._lock:
            self._check_open()
            if self._jsbsim_root is None:
                from flightval.models.jsbsim_f16.airframe import write_patched_aircraft

                root = self._temporary_dir("flightval-jsbsim-")
                write_patched_aircraft(Path(root[0]))
                self._jsbsim_root = root
            return Path(self._jsbsim_root[0])

    def jit_dir(self) -> str:
        """This session's directory for JIT files, with a trailing '/' (removed by
        ``close()``)."""
        with self._lock:
            self._check_open()
            if self._jit_root is None:
                self._jit_root = self._temporary_dir("flightval-jit-")
            return self._jit_root[0] + "/"

    def _temporary_dir(self, prefix: str) -> tuple[str, weakref.finalize]:
        """A new temporary folder and the finalizer that removes it (called by ``close()``, or
        when this session is garbage collected)."""
        path = tempfile.mkdtemp(prefix=prefix)
        return path, weakref.finalize(self, shutil.rmtree, path, True)

    def next_jit_number(self) -> int:
        """A number unique in this session, for JIT file names."""
        with self._lock:
            self._jit_count += 1
            return self._jit_count

    # ---- notices
    def notice(self, msg: str) -> None:
        """Print ``flightval: msg`` on stderr, once per session."""
        with self._lock:
            if msg in self._noticed:
                return
            self._noticed.add(msg)
        print(f"flightval: {msg}", file=sys.stderr)


# ------------------------------------------------------------------ the worker process session
_WORKER: list[ModelSession] = []
_WORKER_LOCK = threading.Lock()


def _register_exit(s: ModelSession) -> None:
    import multiprocessing.util

    atexit.register(s.close)
    multiprocessing.util.Finalize(None, s.close, exitpriority=0)


def set_worker_session(session: ModelSession | None = None) -> ModelSession:
    """Make ``session`` (default: a new one) this worker process's session and return it.

    Called by pool initializers. The session lives until the process exits: it is closed by a
    ``multiprocessing`` finalizer (pool workers skip ``atexit``) and by ``atexit``. A session
    it replaces is closed.
    """
    s = session or ModelSession()
    with _WORKER_LOCK:
        old = _WORKER[:]
        _WORKER[:] = [s]
    for o in old:
        if o is not s:
            o.close()
    _register_exit(s)
    return s


def worker_session() -> ModelSession:
    """This worker process's session (see the module docstring): the one set by the pool
    initializer, or a new one made on first use and kept for the process's lifetime."""
    with _WORKER_LOCK:
        if _WORKER and not _WORKER[0].closed:
            return _WORKER[0]
        s = ModelSession()
        _WORKER[:] = [s]
    _register_exit(s)
    return s


__all__ = ["ModelSession", "set_worker_session", "worker_session"]
