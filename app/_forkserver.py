"""Preloaded into the pool's forkserver only: it dies with the server (app._lifecycle)."""

from ._lifecycle import die_with_parent

die_with_parent()
