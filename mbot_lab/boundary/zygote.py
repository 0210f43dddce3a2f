"""The warm parent of the student processes: one Python, its imports done, that forks each of them.

Starting Python and importing numpy, scipy and the components costs about 0.8 s of CPU, as much
as a small grading stage, and the grader starts a student process per stage (and again after each
failure). So `mbot_lab.boundary.client` starts this process once (``python -m
mbot_lab.boundary.zygote``, with the student's scrubbed environment), it imports what a student
process imports (`mbot_lab.boundary.child.preload`), and then forks a student process per request.
A forked process does what a freshly started one did: its own session, /dev/null for input, the
client's output file for its prints, no other descriptor, the scratch directory as its working
directory and its own environment, then `mbot_lab.boundary.child.run` (confinement, Landlock,
the student's files). Nothing of a student's code ever runs in this process.

This process is the student processes' parent and their subreaper (a fork that leaves its
student's session is reparented here, not to init), so it reaps them and reports how they ended.
Requests come one at a time on a SOCK_SEQPACKET socket, a JSON object per message:

    {"spawn": SPEC, "cwd": DIR, "env": {...}} + 3 descriptors (the child's two pipe ends, its
        output)                                   → {"pid": PID}
    {"end": PID, "timeout": S}                    → {"status": CODE or null, "maxrss": BYTES or null}

"end" kills PID's session unless PID has ended, then waits for it. Only this process reaps its
children, so a PID not yet reaped here is still the student's: a kill from the client, which
cannot know whether PID was reaped (and perhaps reused), could hit another process. CODE is as
`subprocess` gives it (negative for a signal); null when PID had not ended within S seconds.

When the socket closes (the client's process is gone, whatever ended it) every student process
still here is killed with its session and this process exits.
"""

from __future__ import annotations

import atexit
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

#: the largest request or reply (a SPEC names the student's components, paths and limits)
MESSAGE_BYTES = 1 << 16
_PR_SET_CHILD_SUBREAPER = 36


class Zygote:
    """The client's end: the warm parent of this process's student processes, started on first use
    (and again in a fork of this process, or after it died)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._sock: socket.socket | None = None
        self._proc: subprocess.Popen | None = None
        self._owner = 0
        self._children: set[int] = set()     # forked by the running parent, not yet ended

    def spawn(self, spec: dict, cwd: Path, env: dict[str, str], fds: tuple[int, int, int],
              timeout: float) -> int:
        """Fork a student process for `spec` (its pipe ends and output: `fds`); its pid."""
        pid = int(self._ask({"spawn": spec, "cwd": str(cwd), "env": env}, list(fds), timeout)["pid"])
        self._children.add(pid)
        return pid

    def end(self, pid: int, timeout: float) -> tuple[int | None, int | None]:
        """Kill student process `pid` and its session unless it has ended; (exit code, peak
        resident bytes) once it has (waiting up to `timeout` s), (None, None) if it has not.

        Raises OSError when the parent that forked `pid` is gone: its children are orphans then,
        which only the caller can still try to kill."""
        with self._lock:
            alive = self._sock is not None and self._owner == os.getpid() and self._proc.poll() is None
            if not alive or pid not in self._children:
                raise OSError("the parent of that student process has stopped")
            self._children.discard(pid)
        reply = self._ask({"end": pid, "timeout": timeout}, [], timeout + 10.0, retry=False)
        return reply.get("status"), reply.get("maxrss")

    def close(self) -> None:
        with self._lock:
            self._stop()

    def _ask(self, request: dict, fds: list[int], timeout: float, retry: bool = True) -> dict:
        with self._lock:
            for attempt in ((0, 1) if retry else (0,)):
                self._ensure(timeout)
                self._sock.settimeout(timeout)
                try:
                    socket.send_fds(self._sock, [json.dumps(request).encode()], fds)
                    reply = self._sock.recv(MESSAGE_BYTES)
                except OSError:
                    reply = b""
                if reply:
                    return json.loads(reply)
                self._stop()    # it died (or was killed): a new one, once
            raise OSError("the parent of the student processes stopped")

    def _ensure(self, timeout: float) -> None:
        if self._sock is not None and self._owner == os.getpid() and self._proc.poll() is None:
            return
        if self._owner != os.getpid():
            self._sock = self._proc = None      # the parent process's: not ours to use or stop
        self._stop()
        from mbot_lab.boundary.sandbox import child_environment

        home = Path(tempfile.mkdtemp(prefix="mbot-lab-zygote-"))
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "mbot_lab.boundary.zygote", str(theirs.fileno())],
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                cwd=home, env=child_environment(home), pass_fds=(theirs.fileno(),),
                start_new_session=True, close_fds=True)
        finally:
            theirs.close()
        self._sock, self._owner, self._home = ours, os.getpid(), home
        ours.settimeout(timeout)
        try:
            ready = json.loads(ours.recv(MESSAGE_BYTES) or b"{}")
        except (OSError, ValueError):
            ready = {}
        finally:
            ours.settimeout(None)
        if not ready.get("ready"):
            self._stop()
            raise OSError(ready.get("message", "it did not start"))

    def _stop(self) -> None:
        sock, proc, self._sock, self._proc = self._sock, self._proc, None, None
        self._children.clear()
        if sock is not None:
            sock.close()            # it kills its children and exits
        if proc is not None:
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            shutil.rmtree(self._home, ignore_errors=True)


_SHARED = Zygote()
atexit.register(_SHARED.close)


def shared() -> Zygote:
    """This process's `Zygote`."""
    return _SHARED


def serve(sock: socket.socket) -> int:
    """Answer the client's requests until the socket closes; then end every child and return."""
    children = Children()
    while True:
        try:
            data, fds, _, _ = socket.recv_fds(sock, MESSAGE_BYTES, 3)
        except OSError:
            data, fds = b"", []
        if not data:
            break
        request = json.loads(data)
        if "spawn" in request:
            pid = _spawn(request, fds, sock)
            children.running.add(pid)
            sock.send(json.dumps({"pid": pid}).encode())
        elif "end" in request:
            status, maxrss = children.end(int(request["end"]), float(request.get("timeout", 0.0)))
            sock.send(json.dumps({"status": status, "maxrss": maxrss}).encode())
        children.collect()
    children.kill_all()
    return 0


class Children:
    """The student processes forked here, and how those that ended ended."""

    def __init__(self) -> None:
        self.running: set[int] = set()
        self.ended: dict[int, tuple[int, int]] = {}

    def collect(self) -> None:
        """Reap every process that ended here: a student process's status is kept for `reap`;
        an orphan (a student's fork, reparented to this subreaper) is only buried."""
        while True:
            try:
                pid, wait_status, usage = os.wait4(-1, os.WNOHANG)
            except ChildProcessError:
                return
            if not pid:
                return
            if pid in self.running:
                self.running.discard(pid)
                # ru_maxrss is in KiB on Linux
                self.ended[pid] = (os.waitstatus_to_exitcode(wait_status), usage.ru_maxrss * 1024)

    def end(self, pid: int, timeout: float) -> tuple[int | None, int | None]:
        """Kill student process `pid` and its session unless it has ended (not yet reaped, so the
        pid is still its own); (exit code, peak resident bytes) once it has, waiting up to
        `timeout` s; (None, None) if it has not (or is not one of these)."""
        self.collect()
        if pid in self.running:
            try:
                os.killpg(pid, signal.SIGKILL)
            except OSError:
                pass
        deadline = time.monotonic() + timeout
        while True:
            self.collect()
            if pid in self.ended:
                return self.ended.pop(pid)
            if pid not in self.running or time.monotonic() >= deadline:
                return None, None
            time.sleep(0.005)

    def kill_all(self) -> None:
        for pid in self.running:
            try:
                os.killpg(pid, signal.SIGKILL)
            except OSError:
                pass


def _spawn(request: dict, fds: list[int], sock: socket.socket) -> int:
    """Fork one student process: it becomes what `python -m mbot_lab.boundary.child` was."""
    to_child, to_parent, output = fds
    pid = os.fork()
    if pid:
        for fd in fds:
            os.close(fd)
        return pid
    status = 1
    try:
        os.setsid()
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(output, 1)
        os.dup2(output, 2)
        keep = {0, 1, 2, to_child, to_parent}
        for fd in (int(name) for name in os.listdir("/proc/self/fd")):
            if fd not in keep:
                try:
                    os.close(fd)
                except OSError:
                    pass
        sock.detach()           # its descriptor was closed above: never close that number again
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        cwd = request["cwd"]
        os.chdir(cwd)
        os.environ.clear()
        os.environ.update(request["env"])
        tempfile.tempdir = None                 # TMPDIR is the scratch directory's now
        if sys.path and sys.path[0] == _STARTED_IN:
            sys.path[0] = cwd                   # as `python -m` started in the scratch directory
        spec = dict(request["spawn"], fds=[to_child, to_parent])
        from mbot_lab.boundary import child
        sys.stdout.flush()
        status = child.run(spec)
        sys.stdout.flush()
        sys.stderr.flush()
    except BaseException:  # noqa: B036 - whatever happens here, this fork never returns
        status = 1
    os._exit(status)


_STARTED_IN = os.getcwd()


def main() -> int:
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
    sock = socket.socket(fileno=int(sys.argv[1]))
    try:
        from mbot_lab.boundary import child
        child.preload()
    except BaseException as exc:  # noqa: B036 - say why, whatever it was
        sock.send(json.dumps({"ready": False, "message": f"{type(exc).__name__}: {exc}"}).encode())
        return 1
    sock.send(json.dumps({"ready": True}).encode())
    return serve(sock)


if __name__ == "__main__":
    sys.exit(main())
