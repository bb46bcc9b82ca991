"""Liveness of the loop services (scheduler, packager): a heartbeat file touched every tick.

``python -m services.health scheduler --max-age 120`` exits 0 while the file is fresh: the
container healthcheck of docker-compose.yml and the Kubernetes liveness probe of deploy/.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

SERVICES = ("scheduler", "packager")


def heartbeat_path(name: str) -> Path:
    folder = Path(os.environ.get("CADFORGE_HEARTBEAT_DIR") or tempfile.gettempdir())
    return folder / f"cadforge-{name}.heartbeat"


def beat(name: str) -> None:
    path = heartbeat_path(name)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"{os.getpid()} {time.time():.3f}\n")
    except OSError:
        pass


@contextmanager
def beating(name: str, every_s: float = 15.0) -> Iterator[None]:
    """Keep beating from a thread during one long step (packaging a large release)."""
    done = threading.Event()

    def loop() -> None:
        while not done.wait(every_s):
            beat(name)

    thread = threading.Thread(target=loop, name=f"{name}-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join(5)


def age(name: str) -> float | None:
    try:
        return time.time() - heartbeat_path(name).stat().st_mtime
    except OSError:
        return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("service", choices=SERVICES)
    parser.add_argument("--max-age", type=float, default=120.0, help="seconds")
    args = parser.parse_args(argv)
    seconds = age(args.service)
    if seconds is None or seconds > args.max_age:
        print(f"{args.service}: no heartbeat within {args.max_age:g} s", file=sys.stderr)
        return 1
    print(f"{args.service}: alive ({seconds:.1f} s ago)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
