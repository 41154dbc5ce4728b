"""The app's only door to the engine: a single worker thread that owns the ``model.session.Session``.

Design
------
* ``Engine.submit(kind, fn, channel)`` queues ``fn(holder)`` for the worker; ``holder.session``
  is the session, which only the worker thread touches (the GUI never calls it directly, so no
  locking is needed and the GUI thread never waits on inference). Jobs run one at a time, in
  order, so the session's state changes in the order the user asked for them.
* Every request gets a generation number. ``Engine.latest[channel]`` is the number of the most
  recent request on that channel; a reply whose number is older is *stale* and is dropped (it was
  computed, because the session must stay in step, but it is not shown). ``invalidate()`` makes
  every outstanding reply stale (category switch, new session).
* Replies come back as ``Reply`` objects through the ``replied`` signal, on the GUI thread
  (queued connection). Exceptions in a job become ``Reply.error`` (a message for the user) and
  the worker goes on.
* ``sync=True`` (or the environment variable ``GA_SKETCHING_SYNC=1``) runs every job at once in
  the calling thread; tests use it to stay deterministic.
* ``busyChanged(bool)`` drives the busy indicator.
* ``shutdown()`` (the window closing) sets ``holder.closing``: a job of many steps (opening a session
  replays them) checks it between steps (``Holder.check_closing``) and stops; the running job is waited
  for however long it takes, since Qt aborts the process when a running thread's QThread is destroyed.

Jobs return plain values built from the session's results (``ShapeState`` for shape steps), so
the GUI never reads the session's attributes from its own thread.
"""

from __future__ import annotations

import logging
import os
import threading
import time
import traceback
import weakref
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from PySide6 import QtCore

log = logging.getLogger(__name__)

SYNC_ENV = "GA_SKETCHING_SYNC"


class Closing(Exception):
    """A job of many steps stopped between two of them: the window is closing (``Engine.shutdown``)."""


@dataclass
class Holder:
    """What the worker thread owns: the session (None until loaded, or when loading failed), the flag a
    closing window sets (``closing``) for jobs of many steps to stop between them, and whether the window
    shows the mesh's size without its small pieces (``pieces_wanted``: set by the GUI thread while Export
    options drop pieces; ``shape_state`` then works the pieces out in the worker)."""

    session: Any = None
    category: str = ""
    closing: threading.Event = field(default_factory=threading.Event)
    pieces_wanted: bool = False

    def check_closing(self, *_) -> None:
        """Raise ``Closing`` once the window is closing (a job calls this between its steps)."""
        if self.closing.is_set():
            raise Closing("the window is closing")


@dataclass
class Reply:
    gen: int
    kind: str
    channel: str
    value: Any = None
    error: str | None = None
    exc_type: str = ""
    seconds: float = 0.0
    meta: dict = field(default_factory=dict)


@dataclass
class ShapeState:
    """A snapshot of the session after a shape step, made in the worker thread."""

    mesh: Any  # trimesh.Trimesh
    kind: str
    seconds: float
    n_views: int
    scale: float
    can_undo: bool
    can_redo: bool
    points: np.ndarray
    colors: np.ndarray
    timings: dict
    normals: np.ndarray | None = None
    """(V, 3) vertex normals for shading, computed in the worker."""
    cloud: np.ndarray | None = None
    """The session's point cloud (M, 3) (scale-1 frame; read-only), None without one."""
    mirror: str | None = None
    """The session's mirror symmetry setting after the step (``Session.mirror``)."""
    timeline: tuple = ()
    """The session's shape history after the step (``Session.timeline``: a dict per state)."""
    extents: tuple | None = None
    """The mesh's bounding-box size (x, y, z) in the shapes' frame (width, height, depth), or None."""
    edit_cells: int | None = None
    """A masked edit's cells of the 3D grid that it could change (its dilated 3D mask; 0: the mask reached no part
    of the shape or of the new strokes, so nothing changed), None for other steps."""

    @property
    def pieces(self) -> tuple:
        """The mesh's connected pieces, (area, lowest corner, highest corner) each, largest first
        (``model.session.piece_bounds``): its size once Export options drop the small ones. Worked out
        once per mesh and kept with it (``mesh_pieces``): in the worker by ``shape_state(..., pieces=True)``
        (while Export options drop pieces: only then does the status bar ask), else on first use here
        (``scripts/piece_bounds_cost.py``)."""
        return mesh_pieces(self.mesh)

    @property
    def n_faces(self) -> int:
        return 0 if self.mesh is None else int(len(self.mesh.faces))


CUE_POINTS = 1500
"""Points sampled from each shape for the canvas's spatial cue."""


_PIECES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_PIECES_LOCK = threading.Lock()


def mesh_pieces(mesh) -> tuple:
    """``model.session.piece_bounds(mesh)`` (``()`` without a mesh or faces), worked out once per mesh: kept
    while the mesh lives and is not changed (a trimesh's hash is that of its data, so a changed mesh misses
    and is worked out again). An undo back to a mesh seen before finds it."""
    if mesh is None or not len(mesh.faces):
        return ()
    with _PIECES_LOCK:
        hit = _PIECES.get(mesh)
    if hit is None:
        from model.session import piece_bounds

        hit = piece_bounds(mesh)
        with _PIECES_LOCK:
            _PIECES[mesh] = hit
    return hit


def shape_state(session, step, n_points: int = CUE_POINTS, pieces: bool = False) -> ShapeState:
    """Snapshot of ``session`` after ``step`` (a ``StepResult``), including the spatial-cue points; with
    ``pieces`` (``Holder.pieces_wanted``) the mesh's pieces too (``mesh_pieces``, kept with the mesh), so that the
    GUI thread does not work them out (else ``ShapeState.pieces`` does, when asked for)."""
    mesh = getattr(step, "mesh", None)
    if mesh is None:
        mesh = session.mesh
    n_views = int(session.n_views)
    if mesh is not None and len(mesh.faces) and n_views > 0:
        try:
            pts, cols = session.surface_points(n=n_points, seed=0)
        except ValueError:
            pts, cols = np.zeros((0, 3)), np.zeros((0, 3))
    else:
        pts, cols = np.zeros((0, 3)), np.zeros((0, 3))
    has_mesh = mesh is not None and len(mesh.faces) > 0
    normals = np.asarray(mesh.vertex_normals, np.float32) if has_mesh else None
    if pieces and has_mesh:
        mesh_pieces(mesh)
    return ShapeState(
        mesh=mesh,
        kind=str(getattr(step, "kind", "")),
        seconds=float(getattr(step, "seconds", 0.0) or 0.0),
        n_views=n_views,
        scale=float(session.scale),
        can_undo=bool(session.can_undo),
        can_redo=bool(session.can_redo),
        points=np.asarray(pts, np.float64),
        colors=np.asarray(cols, np.float64),
        timings=dict(getattr(step, "timings", {}) or {}),
        normals=normals,
        cloud=getattr(session, "points", None),
        mirror=getattr(session, "mirror", None),
        timeline=tuple(session.timeline()) if hasattr(session, "timeline") else (),
        extents=tuple(float(v) for v in mesh.extents) if has_mesh else None,
        edit_cells=None if getattr(step, "edit_mask", None) is None else int(np.count_nonzero(step.edit_mask)),
    )


_CPU_OOM = ("DefaultCPUAllocator: can't allocate memory", "DefaultCPUAllocator: not enough memory")


def _size_text(n: int) -> str:
    for unit, k in (("GiB", 2 ** 30), ("MiB", 2 ** 20)):
        if n >= k:
            return f"{n / k:.2f} {unit}"
    return f"{n} bytes"


def _out_of_memory(e: BaseException, text: str) -> str | None:
    """A job that ran out of memory, in one line for the user (torch's CUDA message is a paragraph of allocator
    advice, its CPU one "[enforce fail at alloc_cpu.cpp:127] err == 0. DefaultCPUAllocator: ..."), else None.
    A failed step changes nothing in the session (``Session._commit``), which the line says."""
    import re

    gpu = "CUDA out of memory" in text or type(e).__name__ == "OutOfMemoryError"
    if not (gpu or isinstance(e, MemoryError) or any(m in text for m in _CPU_OOM)):
        return None
    m = re.search(r"[Tt]ried to allocate ([\d.]+ \w+)", text)
    b = re.search(r"you tried to allocate (\d+) bytes", text)
    size = _size_text(int(b.group(1))) if b else m.group(1) if m else ""
    where = "the GPU" if gpu else "this computer"  # (after "Generation failed: ")
    return (f"{where} ran out of memory{f' (the step needed {size} more)' if size else ''}; the shape is as it was. "
            "A lower mesh resolution (Edit > Preferences) or closing other programs may help.")


def _message(e: BaseException) -> str:
    text = str(e).strip() or type(e).__name__
    oom = _out_of_memory(e, text)
    if oom:
        return oom
    if isinstance(e, (ValueError, OSError, RuntimeError, KeyError, TypeError)):
        return text
    return f"{type(e).__name__}: {text}" if text != type(e).__name__ else text


class _Worker(QtCore.QObject):
    replied = QtCore.Signal(object)

    def __init__(self, holder: Holder):
        super().__init__()
        self.holder = holder

    @QtCore.Slot(object)
    def run(self, job) -> None:
        self.replied.emit(_execute(job, self.holder))


def _execute(job, holder: Holder) -> Reply:
    gen, kind, channel, fn = job
    t0 = time.perf_counter()
    try:
        value = fn(holder)
        return Reply(gen, kind, channel, value=value, seconds=time.perf_counter() - t0)
    except Exception as e:  # every engine error reaches the user as a message
        # a bad input or a missing file is the user's message; anything else (an IndexError, an AttributeError: a
        # bug) is logged with its traceback where a bug report finds it (it was at debug level: never shown)
        expected = isinstance(e, (ValueError, OSError, RuntimeError, KeyError, TypeError, MemoryError, Closing))
        (log.debug if expected else log.error)("job %s failed:\n%s", kind, traceback.format_exc())
        return Reply(gen, kind, channel, error=_message(e), exc_type=type(e).__name__,
                     seconds=time.perf_counter() - t0)


class Engine(QtCore.QObject):
    """GUI-side handle on the worker (see the module docstring)."""

    replied = QtCore.Signal(object)
    """A fresh (not stale) ``Reply``."""
    dropped_reply = QtCore.Signal(object)
    """A stale ``Reply`` (computed, not to be shown)."""
    busyChanged = QtCore.Signal(bool)
    _post = QtCore.Signal(object)

    def __init__(self, parent: QtCore.QObject | None = None, sync: bool | None = None):
        super().__init__(parent)
        if sync is None:
            sync = os.environ.get(SYNC_ENV, "") not in ("", "0", "false", "no")
        self.sync = bool(sync)
        self.holder = Holder()
        self._gen = 0
        self.latest: dict[str, int] = {}
        self._floor = 0  # replies at or below this generation are stale on every channel
        self.pending: dict[str, int] = {}
        self._outstanding: dict[int, tuple[str, str]] = {}  # generation -> (kind, channel), until its reply
        self.dropped = 0
        self._thread: QtCore.QThread | None = None
        if not self.sync:
            self._thread = QtCore.QThread()
            self._thread.setObjectName("ga-sketching-engine")
            self._worker = _Worker(self.holder)
            self._worker.moveToThread(self._thread)
            self._post.connect(self._worker.run, QtCore.Qt.ConnectionType.QueuedConnection)
            self._worker.replied.connect(self._on_reply, QtCore.Qt.ConnectionType.QueuedConnection)
            self._thread.start()

    # -- requests -------------------------------------------------------------------------------

    def submit(self, kind: str, fn: Callable[[Holder], Any], channel: str | None = None) -> int:
        """Queue ``fn(holder)``; returns the request's generation number."""
        channel = channel or kind
        self._gen += 1
        gen = self._gen
        self.latest[channel] = gen
        was_busy = self.busy
        self.pending[channel] = self.pending.get(channel, 0) + 1
        self._outstanding[gen] = (kind, channel)
        if not was_busy:
            self.busyChanged.emit(True)
        job = (gen, kind, channel, fn)
        if self.sync:
            self._on_reply(_execute(job, self.holder))
        else:
            self._post.emit(job)
        return gen

    def invalidate(self) -> None:
        """Every reply to a request made so far is stale."""
        self._floor = self._gen

    @property
    def floor(self) -> int:
        """The generation of the last ``invalidate`` (New, Open, a category switch): what was made before it, e.g. an
        opened mesh's size, belongs to a session gone since when the floor has moved."""
        return self._floor

    def is_stale(self, reply: Reply) -> bool:
        return reply.gen <= self._floor or reply.gen < self.latest.get(reply.channel, 0)

    @property
    def busy(self) -> bool:
        return any(self.pending.values())

    def busy_on(self, channel: str) -> bool:
        return self.pending.get(channel, 0) > 0

    def pending_kinds(self, channel: str) -> list[str]:
        """The kinds of the requests on ``channel`` whose replies have not come yet, oldest first."""
        return [k for _, (k, c) in sorted(self._outstanding.items()) if c == channel]

    def _on_reply(self, reply: Reply) -> None:
        self.pending[reply.channel] = max(0, self.pending.get(reply.channel, 0) - 1)
        self._outstanding.pop(reply.gen, None)
        if self.is_stale(reply):
            self.dropped += 1
            log.debug("dropped stale reply %s #%d", reply.kind, reply.gen)
            self.dropped_reply.emit(reply)
        else:
            self.replied.emit(reply)
        if not self.busy:
            self.busyChanged.emit(False)

    def wait_for(self, channel: str, timeout_ms: int = 30000) -> bool:
        """Wait until no request on ``channel`` is outstanding (its replies delivered), handling the GUI thread's
        events meanwhile but not the user's input; False after ``timeout_ms``. For a closing window's last
        autosave, which must run before ``shutdown`` drops the queued jobs."""
        deadline = time.monotonic() + timeout_ms / 1000
        flags = QtCore.QEventLoop.ProcessEventsFlag.ExcludeUserInputEvents
        while self.busy_on(channel):
            if time.monotonic() > deadline:
                return False
            QtCore.QCoreApplication.processEvents(flags, 50)
            time.sleep(0.005)
        return True

    # -- lifetime -------------------------------------------------------------------------------

    def shutdown(self, timeout_ms: int = 10000) -> None:
        """Stop the worker thread: jobs of many steps stop at their next step (``holder.closing``), queued
        ones are not started, and the running one is waited for to its end, however long it takes: after
        ``timeout_ms`` a warning is logged and the wait goes on (dropping a running QThread aborts the
        process, and the job's session is gone with the window anyway)."""
        self.holder.closing.set()
        if self._thread is not None:
            self._thread.quit()
            if not self._thread.wait(timeout_ms):
                log.warning("engine worker still busy after %d ms; waiting for its job to end", timeout_ms)
                self._thread.wait()
            self._thread = None
