"""The student's process: it imports the student's files and answers calls from the parent.

Forked for `mbot_lab.boundary.client.StudentProcess` by the warm parent of student processes,
`mbot_lab.boundary.zygote` (or started alone as ``python -m mbot_lab.boundary.child SPEC``), with
two pipes. It confines itself first (`mbot_lab.boundary.sandbox`), then serves requests —
``load`` a component, ``call`` a function or method, ``getattr`` / ``setattr`` on an object it
holds — one at a time, each answered by one frame (`mbot_lab.boundary.wire`). Student code runs
behind the in-process guard (`mbot_lab.boundary.guard`), so a failure comes back as the same
sentence a student sees when their code runs in the parent. Objects that cannot cross by value
stay here, in a table of handles. The reply to a call carries the CPU time the call took here
(``cpu_s``), for timings that a CPU quota does not distort (`mbot_lab.boundary.client.cpu_clock`).
"""

from __future__ import annotations

import importlib
import inspect
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from mbot_lab.boundary import sandbox
from mbot_lab.boundary.in_process import StudentModules
from mbot_lab.boundary.wire import Codec, FrameReader, WireError, send
from mbot_lab.catalog import component_names, public_api, reference_module

# This thread's CPU clock, taken before any student code is imported (which could replace the
# time module's). The thread's and not the process's: with RLIMIT_CPU set the kernel keeps the
# process's CPU clock only to the scheduler tick (1–4 ms), the thread's to the nanosecond.
_thread_cpu = time.thread_time
_BIT_GENERATORS = ("PCG64", "PCG64DXSM", "Philox", "SFC64", "MT19937")


class Server:
    """Serve one parent over (rfd, wfd) with the student components of `registry` (a StudentModules)."""

    def __init__(self, registry, rfd: int, wfd: int):
        self.registry, self.rfd, self.wfd = registry, rfd, wfd
        self.handles: dict[int, Any] = {}
        self.next_handle = 1
        self.rngs: dict[int, np.random.Generator] = {}
        self.codec = Codec(self._new_handle, {
            "$h": lambda t: self._handle(t["$h"]),
            "$rng": self._rng,
            "$registry": lambda t: self.registry,
            "$component": lambda t: self.registry.load(str(t["$component"])),
            "$module": self._reference_module,
            "$attr": lambda t: getattr(self.registry.load(str(t["$attr"][0])), str(t["$attr"][1])),
            "$ref": self._reference_class,
        })

    # -- values ------------------------------------------------------------------------------------

    def _new_handle(self, obj: Any) -> dict:
        number = self.next_handle
        self.next_handle += 1
        self.handles[number] = obj
        return {"$h": number, "type": type(obj).__name__ if not inspect.isclass(obj) else obj.__name__,
                "callable": callable(obj)}

    def _handle(self, number) -> Any:
        try:
            return self.handles[int(number)]
        except (KeyError, ValueError, TypeError):
            raise WireError(f"no object {number!r} in the student's process") from None

    def _rng(self, tree: dict) -> np.random.Generator:
        number = int(tree["$rng"])
        rng = self.rngs.get(number)
        if rng is None:
            bits = tree.get("bits")
            if bits not in _BIT_GENERATORS:
                raise WireError(f"unknown bit generator {bits!r}")
            rng = self.rngs[number] = np.random.Generator(getattr(np.random, bits)())
        rng.bit_generator.state = tree["state"]
        return rng

    @staticmethod
    def _reference_class(tree: dict):
        module, _, qualname = str(tree["$ref"]).partition(":")
        if not module.startswith("mbot_lab."):
            raise WireError(f"{module!r} is not a module of the project")
        obj = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
        return obj

    @staticmethod
    def _reference_module(tree: dict):
        name = str(tree["$module"])
        if not name.startswith("mbot_lab."):
            raise WireError(f"{name!r} is not a module of the project")
        return importlib.import_module(name)

    # -- requests ----------------------------------------------------------------------------------

    def serve(self) -> None:
        from mbot_lab.boundary.guard import OutOfMemory
        from mbot_lab.errors import MbotLabError, StubNotImplemented

        reader = FrameReader(self.rfd)
        while True:
            try:
                header, buffers = reader.receive()
            except (EOFError, OSError):
                return
            for number in header.get("release", ()):
                self.handles.pop(number, None)
            out: list[bytes] = []
            try:
                states = {n: r.bit_generator.state for n, r in self.rngs.items()}
                reply = getattr(self, "op_" + str(header.get("op")))(header, buffers, out)
                changed = {str(n): r.bit_generator.state for n, r in self.rngs.items()
                           if states.get(n) != r.bit_generator.state}
                reply = {"ok": True, "rngs": changed, **reply}
            except StubNotImplemented as exc:
                reply, out = {"ok": False, "kind": "stub", "message": str(exc),
                              "component": exc.component}, []
            except OutOfMemory as exc:      # the process is stopped: what it held may be broken
                reply, out = {"ok": False, "kind": "memory", "message": str(exc)}, []
            except MbotLabError as exc:
                reply, out = {"ok": False, "kind": "component", "message": str(exc)}, []
            except AttributeError as exc:
                reply, out = {"ok": False, "kind": "attribute", "message": str(exc)}, []
            except BaseException as exc:  # noqa: B036 - a request must always be answered
                reply, out = {"ok": False, "kind": "internal",
                              "message": f"{type(exc).__name__}: {exc}"}, []
            send(self.wfd, reply, out)

    def op_load(self, header, buffers, out) -> dict:
        name = str(header["component"])
        module = self.registry.load(name)
        own = getattr(module, "_module", module)
        reference = reference_module(name)
        try:    # what the course's stub itself takes from the reference is given, not copied
            stub = importlib.import_module(f"assignments.{name}")
        except ImportError:
            stub = None
        api, copied = {}, []
        for attr, ref_obj in public_api(reference).items():
            obj = getattr(own, attr, None)
            if obj is None:
                api[attr] = {"kind": "missing"}
            elif obj is ref_obj or not (inspect.isfunction(obj) or inspect.isclass(obj)) \
                    or _is_interface(ref_obj):
                api[attr] = {"kind": "reference"}
                if obj is ref_obj and _is_answer(reference, ref_obj) \
                        and getattr(stub, attr, None) is not ref_obj:
                    copied.append(attr)
            else:
                api[attr] = {"kind": "class" if inspect.isclass(obj) else "function",
                             "line": _first_line(obj)}
        return {"file": getattr(module, "__file__", None), "api": api, "copied": copied}

    def op_call(self, header, buffers, out) -> dict:
        target = header["target"]
        if "component" in target:
            fn = getattr(self.registry.load(str(target["component"])), str(target["attr"]))
        elif "method" in target:
            fn = getattr(self._handle(target["handle"]), str(target["method"]))
        else:
            fn = self._handle(target["handle"])
        args = self.codec.decode(header.get("args", []), buffers)
        kwargs = {str(k): self.codec.decode(v, buffers) for k, v in header.get("kwargs", {}).items()}
        before = {i: _snapshot(a) for i, a in enumerate(args) if _snapshot(a) is not None}
        before.update({k: _snapshot(v) for k, v in kwargs.items() if _snapshot(v) is not None})
        # the CPU time of the call alone (none of the decoding above): what the parent's timings
        # add up, unmoved by a CPU quota's throttling
        started = _thread_cpu()
        value = fn(*args, **kwargs)
        cpu_s = _thread_cpu() - started
        mutated = []
        for key, snapshot in before.items():
            arg = args[key] if isinstance(key, int) else kwargs[key]
            if _snapshot(arg) != snapshot:
                mutated.append([key, self.codec.encode(arg, out)])
        return {"value": self.codec.encode(value, out), "mutated": mutated, "cpu_s": cpu_s}

    def op_getattr(self, header, buffers, out) -> dict:
        from mbot_lab.boundary.guard import failure

        obj, name = self._handle(header["handle"]), str(header["name"])
        try:
            value = getattr(obj, name)
        except AttributeError:
            raise
        except BaseException as exc:  # noqa: B036 - a student's property failed
            module = type(obj).__module__
            component = module.split(".", 1)[1] if module.startswith("_submission_") else module
            raise failure(component, f"{type(obj).__name__}.{name}",
                          getattr(sys.modules.get(module), "__file__", None), exc) from None
        if callable(value) and (inspect.ismethod(value) or inspect.isfunction(value)):
            return {"callable": True, "line": _first_line(getattr(value, "__func__", value))}
        return {"value": self.codec.encode(value, out)}

    def op_setattr(self, header, buffers, out) -> dict:
        setattr(self._handle(header["handle"]), str(header["name"]),
                self.codec.decode(header["value"], buffers))
        return {}

    def op_ping(self, header, buffers, out) -> dict:
        return {}


def _snapshot(value):
    """What a call may change in place: an array's bytes, a grid's cells and stamp."""
    if isinstance(value, np.ndarray):
        return value.shape, value.tobytes()
    cells = getattr(value, "cells", None)
    if isinstance(cells, np.ndarray) and hasattr(value, "meters_per_cell"):
        return cells.shape, cells.tobytes(), getattr(value, "utime", None)
    return None


def _is_interface(obj) -> bool:
    """Parameter and result dataclasses belong to the interface, not to the student's answer."""
    from mbot_lab.boundary.wire import known_dataclasses

    return inspect.isclass(obj) and f"{obj.__module__}.{obj.__qualname__}" in known_dataclasses()


def _is_answer(reference, obj) -> bool:
    return (inspect.isfunction(obj) or inspect.isclass(obj)) and not _is_interface(obj) \
        and getattr(obj, "__module__", None) == reference.__name__


def _first_line(obj) -> int | None:
    code = getattr(inspect.unwrap(obj), "__code__", None)
    if code is not None:
        return code.co_firstlineno
    try:
        return inspect.getsourcelines(obj)[1]
    except (OSError, TypeError):
        return None


def preload() -> None:
    """Import everything the stack imports, before Landlock closes the rest of the filesystem
    (`mbot_lab.boundary.zygote` does it once for all the student processes it forks)."""
    import scipy.ndimage, scipy.sparse, scipy.sparse.csgraph  # noqa: E401,F401
    for name in component_names():
        importlib.import_module(f"mbot_lab.{name}")


def run(spec: dict) -> int:
    """Confine this process (imports done: `preload`), load the student's modules and serve the
    parent over the two pipes of ``spec["fds"]``."""
    rfd, wfd = spec["fds"]
    try:
        scratch = Path.cwd()
        limits = sandbox.Limits(**{k: tuple(v) if k == "readable" else v
                                   for k, v in spec["limits"].items()})
        sandbox.enter(limits, scratch)
        if limits.landlock:
            sandbox.restrict_filesystem(scratch, limits.readable)
        submission = spec.get("submission")
        from mbot_lab.boundary.guard import show_paths_from
        show_paths_from(spec["cwd"], spec.get("aliases"))
        registry = StudentModules(spec["student"], Path(submission) if submission else None)
    except BaseException as exc:  # noqa: B036 - say why, whatever it was
        send(wfd, {"ready": False, "message": f"{type(exc).__name__}: {exc}"}, [])
        return 1
    send(wfd, {"ready": True}, [])
    Server(registry, rfd, wfd).serve()
    return 0


def main(argv: list[str]) -> int:
    """``python -m mbot_lab.boundary.child SPEC``: one student process started on its own."""
    spec = json.loads(argv[0])
    try:
        preload()
    except BaseException as exc:  # noqa: B036 - say why, whatever it was
        send(spec["fds"][1], {"ready": False, "message": f"{type(exc).__name__}: {exc}"}, [])
        return 1
    return run(spec)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
