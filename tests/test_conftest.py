"""The suite's own machinery (conftest.py): an ``alone`` test holds the room exclusively, any
other test holds it shared (read from the kernel's lock table, /proc/locks)."""

from __future__ import annotations

import os
from pathlib import Path

import conftest
import pytest

needs_workers = pytest.mark.skipif(conftest._RUN is None, reason="the locks are xdist's (-n 0)")


def _my_locks_on_the_room() -> list[str]:
    """The kinds (READ, WRITE) of the flock locks this process holds on the room file."""
    inode = os.fstat(conftest._ROOM).st_ino
    kinds = []
    for line in Path("/proc/locks").read_text().splitlines():
        f = line.split()
        if f[1] == "FLOCK" and int(f[4]) == os.getpid() and int(f[5].split(":")[2]) == inode:
            kinds.append(f[3])
    return kinds


@needs_workers
@pytest.mark.alone
def test_an_alone_test_holds_the_room_exclusively() -> None:
    assert _my_locks_on_the_room() == ["WRITE"]


@needs_workers
def test_any_other_test_holds_it_shared() -> None:
    assert _my_locks_on_the_room() == ["READ"]
