"""``python -m cow_coordinator.warm``: compile the numba kernels into numba's cache once, when it
is missing or stale (``make test`` runs it first: otherwise every test process and node process
that starts before the cache exists compiles the same kernels, ~35 s of CPU each). A stale
cache is deleted first (numba would keep machine code compiled before an edit of the tube law or
the elastance: :func:`cow_coordinator.run.drop_cache`). Prints what it did; a no-op of a second
when the cache is current."""
from __future__ import annotations

import sys
import time

from cow_coordinator.run import stale_kernels


def warm() -> list:
    """Compile (or load) every kernel: one short 1D cycle, a few steps of the coupled 1D
    network and one closed-loop heart cycle."""
    todo = stale_kernels(drop=True)
    if not todo:
        return []
    from cow_heart.build import build_heart
    from cow_network import oned, oned_network

    oned.warm_up()
    oned_network.warm_up()
    build_heart({"mode": "model"}, 100).cycle()
    return todo


def main():
    t0 = time.monotonic()
    done = warm()
    sys.stdout.write(f"numba kernels: compiled {', '.join(m.split('.')[-1] for m in done)} in "
                     f"{time.monotonic() - t0:.0f} s\n" if done else
                     "numba kernels: cached\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
