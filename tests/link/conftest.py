"""Every link test must leave no emulator thread and no pty directory behind."""

import glob
import os
import threading
import time

import pytest


@pytest.fixture(autouse=True)
def no_leftovers():
    before_dirs = set(glob.glob(f"/tmp/mbot-lab-emu-{os.getpid()}-*"))
    yield
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        alive = [t for t in threading.enumerate() if t.name in ("PicoEmulator", "RplidarEmulator")]
        if not alive:
            break
        time.sleep(0.02)
    assert not alive, f"emulator threads left running: {alive}"
    left = set(glob.glob(f"/tmp/mbot-lab-emu-{os.getpid()}-*")) - before_dirs
    assert not left, f"pty directories left behind: {left}"
