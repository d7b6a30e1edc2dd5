"""Preloaded into the pool's forkserver only: it dies with the server (app._lifecycle), and it
warms the light lane's back-ends once (their imports: toppra's pulls in matplotlib), so that each
worker it forks starts with them loaded instead of importing them itself. The heavy lane's
warm-up (the optimal back-end's NLPs) stays in its own worker."""

from ._lifecycle import die_with_parent

die_with_parent()


def _warm_light_lane() -> None:
    from .jobs import warm_up
    from .settings import Settings

    warm_up("light", Settings())


_warm_light_lane()
