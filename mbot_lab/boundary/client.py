"""The parent's side of the student boundary: the student's process and proxies for its code.

``StudentProcess.load(name)`` returns a module-like `RemoteModule` whose functions and classes run
in the student's process (`mbot_lab.boundary.child`). Every call is one request and one reply,
with a deadline: a call that has not returned within the component's timeout is reported by name
("… has been running for 10 s") and its process is killed; a process that ends in the middle of a
call (``os._exit``, a signal, a memory limit) is reported with the function it was running; a
reply that breaks the protocol is the student's process misbehaving. Every value that comes back
is decoded without unpickling (`mbot_lab.boundary.wire`) and checked against the component's
contract here, in the parent, where the student cannot forge it. After a failure the next call
starts a fresh process; objects of the old one are gone, and using them says so.

Arrays and grids that a student function changes in place (``update_map(grid, …)``) are copied
back into the caller's objects; a numpy Generator passed in keeps drawing the same numbers as it
would in this process (its state travels both ways).
"""

from __future__ import annotations

import atexit
import contextlib
import math
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
import weakref
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

import numpy as np

from mbot_lab.boundary import guard, zygote
from mbot_lab.boundary.contracts import ContractViolation, check_result
from mbot_lab.boundary.sandbox import Limits, child_environment, remove_pids_cgroup
from mbot_lab.boundary.wire import Codec, FrameReader, WireError, send
from mbot_lab.catalog import reference_module, stub_path
from mbot_lab.component_set import ComponentSet
from mbot_lab.errors import ComponentError, MbotLabError, StubNotImplemented

__all__ = ["StudentProcess", "RemoteModule", "RemoteObject", "DEFAULT_TIMEOUT_S", "cpu_clock"]

DEFAULT_TIMEOUT_S = 10.0        # per call; generous: the slowest reference call takes ~0.1 s
STARTUP_TIMEOUT_S = 60.0        # starting Python and importing numpy/scipy on a loaded machine
LOAD_TIMEOUT_S = 30.0           # importing the student's module


class StudentProcess:
    """One student process serving the student components of a registry.

    Args:
        student: the components that are the student's.
        submission: where the student's files are (None: this checkout's `assignments/`).
        limits: the process's limits and isolation (`mbot_lab.boundary.sandbox.Limits`).
        timeouts: seconds a call of each component may take (default DEFAULT_TIMEOUT_S).
        output: where the student's prints go: None for this process's stderr, or a file path.
        copy_submission: copy the student's files into the scratch directory (needed when the
            process runs as another user or under Landlock).
    """

    def __init__(self, student: frozenset[str], submission: Path | None, limits: Limits = Limits(),
                 timeouts: dict[str, float] | None = None, output: str | Path | None = None,
                 copy_submission: bool | None = None):
        self.student = frozenset(student)
        self.submission = submission
        self.limits = limits
        self.timeouts = dict(timeouts or {})
        self.output = output
        self.copy_submission = (limits.unprivileged or limits.landlock) if copy_submission is None \
            else copy_submission
        self.generation = 0
        self.calls = 0
        # CPU seconds the student's code took in its calls (as the student's process measures
        # them), and this process's own thread spent around the calls
        self.student_cpu_s = 0.0
        self.boundary_cpu_s = 0.0
        self.peak_rss: int | None = None      # of the last process that ended
        self._oom_kills = 0
        self._pid: int | None = None
        self._scratch: Path | None = None
        self._modules: dict[str, RemoteModule] = {}
        self._release: list[int] = []
        self._lock = threading.RLock()
        self._rngs: dict[int, tuple[int, np.random.Generator]] = {}
        self._codec = Codec(self._unsendable, {"$h": self._remote_object})
        self._codec.special = [(RemoteObject, lambda o: {"$h": o._check()}),
                               (ComponentSet, lambda r: {"$registry": 1}),
                               (RemoteFunction, self._function_tree),
                               (type, self._class_tree),
                               (ModuleType, self._module_tree),
                               (np.random.Generator, self._rng_tree)]
        self._decoding_component = ""
        atexit.register(self.close)

    # -- the process -------------------------------------------------------------------------------

    @property
    def scratch(self) -> Path | None:
        return self._scratch

    @property
    def pid(self) -> int | None:
        return self._pid

    def _start(self) -> None:
        scratch = Path(tempfile.mkdtemp(prefix="mbot-lab-student-"))
        view, aliases = guard.shown_from()
        submission = self.submission
        if submission is not None and self.copy_submission:
            target = scratch / "submission"
            shutil.copytree(submission, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
            aliases[str(target)] = str(Path(submission).resolve())
            guard.alias_path(target, Path(submission).resolve())   # named here as the child names it
            submission = target
        to_child, from_parent = os.pipe()
        from_child, to_parent = os.pipe()
        limits = {k: list(v) if isinstance(v, tuple) else v for k, v in vars(self.limits).items()}
        spec = {"fds": [to_child, to_parent], "student": sorted(self.student),
                "submission": str(submission) if submission is not None else None, "limits": limits,
                "cwd": str(view or Path.cwd()), "aliases": aliases}
        # the student's prints: the output file, else this process's stderr, else nowhere
        opened = None
        try:
            if self.output is not None:
                opened = output = os.open(self.output, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            else:
                try:
                    output = sys.stderr.fileno()
                except (AttributeError, ValueError, OSError):
                    opened = output = os.open(os.devnull, os.O_WRONLY)
            self._pid = zygote.shared().spawn(spec, scratch, child_environment(scratch),
                                              (to_child, to_parent, output), STARTUP_TIMEOUT_S)
        except OSError as exc:
            for fd in (from_parent, from_child):
                os.close(fd)
            shutil.rmtree(scratch, ignore_errors=True)
            raise MbotLabError(f"the process for the student's code did not start: {exc}") from None
        finally:
            for fd in (to_child, to_parent) + ((opened,) if opened is not None else ()):
                os.close(fd)
        self._write, self._read, self._scratch = from_parent, from_child, scratch
        self._oom_kills = _oom_kills()
        self._reader = FrameReader(from_child)
        self.generation += 1
        self._modules.clear()
        self._release.clear()
        self._rngs.clear()
        try:
            header, _ = self._reader.receive(time.monotonic() + STARTUP_TIMEOUT_S)
        except (EOFError, TimeoutError, WireError, OSError):
            self._kill()
            raise MbotLabError("the process for the student's code did not start") from None
        if not header.get("ready"):
            self._kill()
            raise MbotLabError(f"the process for the student's code did not start: "
                               f"{header.get('message', '?')}")

    def _kill(self) -> int | None:
        """End the student's process (and its group); its exit status, negative for a signal."""
        pid, self._pid = self._pid, None
        status = None
        if pid is not None:
            status = self._end(pid)
            _kill_cgroup(pid)
            for fd in (self._write, self._read):
                try:
                    os.close(fd)
                except OSError:
                    pass
        if self._scratch is not None:
            shutil.rmtree(self._scratch, ignore_errors=True)
            self._scratch = None
        return status

    def _end(self, pid: int) -> int | None:
        """Have the parent of the student processes kill `pid` (its session) and wait up to 5 s;
        its exit status (negative for a signal), and the most memory it held in `self.peak_rss`
        (bytes, from the kernel's account of it). With that parent gone, its children are
        orphans that nothing here reaps: kill the session directly, as best we can."""
        try:
            status, self.peak_rss = zygote.shared().end(pid, 5.0)
        except OSError:
            status, self.peak_rss = None, None
            try:
                os.killpg(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        return status

    def close(self) -> None:
        with self._lock:
            self._kill()

    # -- requests ----------------------------------------------------------------------------------

    def _request(self, header: dict, buffers: list[bytes], component: str, what: str,
                 timeout: float) -> tuple[dict, list[memoryview]]:
        with self._lock:
            if self._pid is None:
                self._start()
            if self._release:
                header["release"], self._release = self._release, []
            started = time.monotonic()
            try:
                send(self._write, header, buffers)
                reply, replies = self._reader.receive(started + timeout)
            except TimeoutError:
                self._kill()
                raise ComponentError(f"student component {component}: {what} has been running for "
                                     f"{time.monotonic() - started:.0f} s (limit {timeout:g} s); it "
                                     "was stopped") from None
            except (EOFError, BrokenPipeError, ConnectionResetError):
                oom_before = self._oom_kills
                status = self._kill()
                if status == -signal.SIGKILL and _oom_kills() > oom_before:
                    raise guard.OutOfMemory(guard.memory_sentence(
                        component, what, self.limits.address_space, self.peak_rss,
                        killed=True)) from None
                raise ComponentError(f"student component {component}: {what} {_ended(status)}") from None
            except (WireError, OSError, ValueError) as exc:
                self._kill()
                raise ComponentError(f"student component {component}: {what} broke the link to "
                                     f"the student's process ({exc})") from None
            self.calls += 1
            if reply.get("kind") == "memory":
                self._kill()        # what the process held may be broken: the next call starts afresh
            cpu_s = reply.get("cpu_s")
            if isinstance(cpu_s, (int, float)) and math.isfinite(cpu_s):
                # no thread uses more CPU than the time it ran: a bigger figure is not believed
                self.student_cpu_s += min(max(float(cpu_s), 0.0), time.monotonic() - started)
            return reply, replies

    def timeout(self, component: str) -> float:
        return float(self.timeouts.get(component, DEFAULT_TIMEOUT_S))

    def load(self, component: str) -> "RemoteModule":
        """The student's module of `component`, as seen from this process."""
        with self._lock:
            if self._pid is None:
                self._start()
            module = self._modules.get(component)
            if module is None:
                path = guard.short_path(stub_path(component, self.submission))
                reply, _ = self._request({"op": "load", "component": component}, [], component,
                                         f"importing {path}", max(LOAD_TIMEOUT_S, self.timeout(component)))
                _raise_failure(reply)
                module = self._modules[component] = RemoteModule(self, component, reply, self.generation)
            return module

    @contextlib.contextmanager
    def _on_the_boundary(self):
        """Count this thread's CPU time inside as the boundary's own work, not the timed code's
        (`cpu_clock` leaves it out)."""
        started = time.thread_time()
        try:
            yield
        finally:
            self.boundary_cpu_s += time.thread_time() - started

    def call(self, component: str, qualname: str, target: dict, args: tuple, kwargs: dict,
             where: tuple[str | None, int | None], bind_self: bool = False) -> Any:
        """Call a student function or method in the student's process and check what it returns."""
        with self._on_the_boundary():
            return self._call(component, qualname, target, args, kwargs, where, bind_self)

    def _call(self, component, qualname, target, args, kwargs, where, bind_self) -> Any:
        path, line = where
        buffers: list[bytes] = []
        header = {"op": "call", "target": target,
                  "args": self._codec.encode(list(args), buffers),
                  "kwargs": {str(k): self._codec.encode(v, buffers) for k, v in kwargs.items()}}
        reply, replies = self._request(header, buffers, component,
                                       f"{qualname}() in {guard.short_path(path)}", self.timeout(component))
        _raise_failure(reply)
        try:
            self._decoding_component = component
            value = self._codec.decode(reply.get("value"), replies)
            for key, tree in reply.get("mutated", []):
                original = args[key] if isinstance(key, int) and key < len(args) else kwargs.get(key)
                _copy_into(original, self._codec.decode(tree, replies))
            self._apply_rngs(reply.get("rngs", {}))
        except (WireError, ValueError, TypeError, KeyError, IndexError) as exc:
            self._kill()
            raise ComponentError(f"student component {component}: {qualname}() in "
                                 f"{guard.short_path(path)} sent back what cannot be used ({exc})") from None
        try:
            arguments = guard.bind_arguments(component, qualname, (None, *args) if bind_self else args,
                                             kwargs)
            check_result(component, qualname, arguments, value)
        except ContractViolation as problem:
            raise ComponentError(guard.contract_sentence(component, qualname, path, line,
                                                         str(problem))) from None
        return value

    def getattr(self, obj: "RemoteObject", name: str) -> tuple[bool, Any]:
        """(callable, value) of attribute `name` of a remote object."""
        with self._on_the_boundary():
            return self._getattr(obj, name)

    def _getattr(self, obj: "RemoteObject", name: str) -> tuple[bool, Any]:
        reply, replies = self._request({"op": "getattr", "handle": obj._check(), "name": name}, [],
                                       obj._component, f"{obj._type}.{name}",
                                       self.timeout(obj._component))
        if not reply.get("ok") and reply.get("kind") == "attribute":
            raise AttributeError(reply.get("message", name))
        _raise_failure(reply)
        if reply.get("callable"):
            return True, reply.get("line")
        self._decoding_component = obj._component
        try:
            return False, self._codec.decode(reply.get("value"), replies)
        except WireError as exc:
            raise ComponentError(f"student component {obj._component}: {obj._type}.{name} cannot "
                                 f"be used ({exc})") from None

    def setattr(self, obj: "RemoteObject", name: str, value: Any) -> None:
        with self._on_the_boundary():
            self._setattr(obj, name, value)

    def _setattr(self, obj: "RemoteObject", name: str, value: Any) -> None:
        buffers: list[bytes] = []
        reply, _ = self._request({"op": "setattr", "handle": obj._check(), "name": name,
                                  "value": self._codec.encode(value, buffers)}, buffers,
                                 obj._component, f"{obj._type}.{name}", self.timeout(obj._component))
        _raise_failure(reply)

    # -- values ------------------------------------------------------------------------------------

    def _unsendable(self, value):
        raise TypeError(f"a {type(value).__name__} cannot be passed to a student component "
                        "running in its own process")

    def _module_tree(self, module: ModuleType) -> dict:
        component = getattr(module, "__component__", None)
        if isinstance(module, RemoteModule) or component:
            return {"$component": component}
        if module.__name__.startswith("mbot_lab."):
            return {"$module": module.__name__}
        return self._unsendable(module)

    def _function_tree(self, fn: "RemoteFunction") -> dict:
        if "component" not in fn._target:
            return self._unsendable(fn)
        return {"$attr": [fn._target["component"], fn._target["attr"]]}

    def _class_tree(self, cls: type) -> dict:
        if cls.__module__.startswith("mbot_lab.") and "<" not in cls.__qualname__:
            return {"$ref": f"{cls.__module__}:{cls.__qualname__}"}
        return self._unsendable(cls)

    def _rng_tree(self, rng: np.random.Generator) -> dict:
        entry = self._rngs.get(id(rng))
        if entry is None or entry[1] is not rng:
            entry = self._rngs[id(rng)] = (len(self._rngs) + 1, rng)
        bits = rng.bit_generator
        return {"$rng": entry[0], "bits": type(bits).__name__, "state": bits.state}

    def _apply_rngs(self, states: dict) -> None:
        by_number = {number: rng for number, rng in self._rngs.values()}
        for number, state in states.items():
            rng = by_number.get(int(number))
            if rng is not None:
                rng.bit_generator.state = state

    def _remote_object(self, tree: dict) -> "RemoteObject":
        return RemoteObject(self, int(tree["$h"]), str(tree.get("type", "object")),
                            self._decoding_component, self.generation)

    def release(self, number: int, generation: int) -> None:
        if generation == self.generation:
            self._release.append(number)


def cpu_clock(registry) -> Callable[[], float]:
    """A clock [s] of the CPU time that `registry`'s code uses, wherever it runs: this thread's
    CPU time, less what it spends passing calls to the student's process and checking their
    answers, plus the CPU time of the calls in the student's process (its serving thread's CPU
    clock around each call, sent back with the answer). The difference of two readings is the
    CPU time of the code between them: a CPU quota that throttles the container, or other
    programs beside it, lengthen the wall time of a call but not this (report Tables IV and VI,
    the grader's timing checks).

    The student's process of `registry` is looked up at each reading, so the clock may be made
    before the process starts."""
    def student() -> StudentProcess | None:
        if getattr(registry, "isolation", None) != "process" or not getattr(registry, "student", None):
            return None
        return registry.process

    def read() -> float:
        process = student()
        if process is None:
            return time.thread_time()
        return time.thread_time() - process.boundary_cpu_s + process.student_cpu_s

    return read


def _kill_cgroup(pid: int) -> None:
    """Kill what is left in the student process's pids cgroup (children that left its session)
    and remove the cgroup."""
    from mbot_lab.boundary.sandbox import _PIDS_ROOTS

    for root in _PIDS_ROOTS:
        group = root / f"mbot-lab-student-{pid}"
        if group.exists():
            for _ in range(50):
                try:
                    tasks = [int(t) for t in (group / "cgroup.procs").read_text().split()]
                except (OSError, ValueError):
                    break
                if not tasks:
                    break
                for task in tasks:
                    try:
                        os.kill(task, signal.SIGKILL)
                    except OSError:
                        pass
                time.sleep(0.02)
    remove_pids_cgroup(pid)


def _oom_kills() -> int:
    """The processes the kernel's out-of-memory killer has killed since boot (/proc/vmstat)."""
    try:
        with open("/proc/vmstat") as f:
            for line in f:
                if line.startswith("oom_kill "):
                    return int(line.split()[1])
    except (OSError, ValueError):
        pass
    return 0


def _ended(status: int | None) -> str:
    if status is None:
        return "ended the student's process"
    if status < 0:
        name = signal.Signals(-status).name if -status in signal.Signals._value2member_map_ else str(-status)
        why = {"SIGKILL": " (a memory or process limit, or killed)",
               "SIGXCPU": " (its CPU time limit)", "SIGSEGV": " (a crash)"}.get(name, "")
        return f"ended the student's process: killed by {name}{why}"
    return f"ended the student's process with exit status {status} (sys.exit or os._exit)"


def _raise_failure(reply: dict) -> None:
    if reply.get("ok"):
        return
    message = str(reply.get("message", "failed"))
    if reply.get("kind") == "stub":
        component = reply.get("component")
        raise StubNotImplemented(message, component if isinstance(component, str) else None)
    if reply.get("kind") == "component":
        raise ComponentError(message)
    if reply.get("kind") == "memory":
        raise guard.OutOfMemory(message)
    raise ComponentError(f"the student's process failed: {message}")


def _copy_into(original, new) -> None:
    """Write what a student function changed in its copy of an argument into the caller's object."""
    if isinstance(original, np.ndarray):
        if not isinstance(new, np.ndarray) or new.shape != original.shape:
            raise ValueError("an argument changed shape")
        if original.flags.writeable:
            np.copyto(original, new, casting="unsafe")
        return
    cells = getattr(original, "cells", None)
    if isinstance(cells, np.ndarray):
        new_cells = getattr(new, "cells", None)
        if not isinstance(new_cells, np.ndarray) or new_cells.shape != cells.shape:
            raise ValueError("the grid changed shape")
        np.copyto(cells, new_cells, casting="unsafe")
        original.utime = new.utime


class RemoteModule(ModuleType):
    """A student's component module whose code runs in the student's process."""

    def __init__(self, process: StudentProcess, component: str, reply: dict, generation: int):
        super().__init__(f"student:{component}", None)
        self.__component__ = component
        self.__file__ = reply.get("file")
        self.copied = list(reply.get("copied", []))
        reference = reference_module(component)
        self.__doc__ = reference.__doc__
        self._missing = []
        for attr, info in reply.get("api", {}).items():
            kind = info.get("kind")
            where = (self.__file__, info.get("line"))
            if kind == "function":
                setattr(self, attr, RemoteFunction(process, component, attr,
                                                   {"component": component, "attr": attr}, where))
            elif kind == "class":
                setattr(self, attr, RemoteClass(process, component, attr, where))
            elif kind == "reference":
                setattr(self, attr, getattr(reference, attr))
            else:
                self._missing.append(attr)

    def __getattr__(self, name: str):
        if name in self.__dict__.get("_missing", ()):
            raise ComponentError(f"student component {self.__component__}: "
                                 f"{guard.short_path(self.__file__)} does not define {name}")
        raise AttributeError(name)


class RemoteFunction:
    """A student function (or a bound method) that runs in the student's process."""

    def __init__(self, process, component, qualname, target, where, bind_self=False, owner=None):
        self._process, self._component, self._qualname = process, component, qualname
        self._target, self._where, self._bind_self, self._owner = target, where, bind_self, owner
        self.__name__ = qualname.rsplit(".", 1)[-1]
        self.__qualname__ = qualname

    def __call__(self, *args, **kwargs):
        if self._owner is not None:
            self._owner._check()
        return self._process.call(self._component, self._qualname, self._target, args, kwargs,
                                  self._where, self._bind_self)

    def __repr__(self) -> str:
        return f"<student {self._component}.{self._qualname}>"


class RemoteClass(RemoteFunction):
    """A student class: calling it makes an instance in the student's process."""

    def __init__(self, process, component, name, where):
        super().__init__(process, component, name, {"component": component, "attr": name}, where)

    def __call__(self, *args, **kwargs):
        obj = self._process.call(self._component, f"{self._qualname}.__init__", self._target,
                                 args, kwargs, self._where)
        if isinstance(obj, RemoteObject):
            object.__setattr__(obj, "_type", self._qualname)
        return obj


class RemoteObject:
    """An object that lives in the student's process; attributes and methods are fetched there."""

    def __init__(self, process: StudentProcess, handle: int, type_name: str, component: str,
                 generation: int):
        object.__setattr__(self, "_process", process)
        object.__setattr__(self, "_handle", handle)
        object.__setattr__(self, "_type", type_name)
        object.__setattr__(self, "_component", component)
        object.__setattr__(self, "_generation", generation)
        object.__setattr__(self, "_methods", {})
        weakref.finalize(self, process.release, handle, generation)

    def _check(self) -> int:
        if self._generation != self._process.generation:
            raise ComponentError(f"student component {self._component}: this {self._type} was lost "
                                 "when the student's process stopped")
        return self._handle

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        method = self._methods.get(name)
        if method is not None:
            return method
        is_callable, value = self._process.getattr(self, name)
        if is_callable:
            method = RemoteFunction(self._process, self._component, f"{self._type}.{name}",
                                    {"handle": self._handle, "method": name},
                                    (self._process.load(self._component).__file__, value),
                                    bind_self=True, owner=self)
            self._methods[name] = method
            return method
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        self._process.setattr(self, name, value)

    def __repr__(self) -> str:
        return f"<student {self._component} {self._type}>"
