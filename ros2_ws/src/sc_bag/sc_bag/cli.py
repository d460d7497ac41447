"""``sc_bag play|analyze ...``: one command for the bag tools (``ros2 run sc_bag play`` etc. also work)."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    commands = {"play": "sc_bag.play", "analyze": "sc_bag.analyze"}
    if not argv or argv[0] not in commands:
        print("usage: sc_bag {play,analyze} BAG [options]   (sc_bag COMMAND --help for the options)", file=sys.stderr)
        return 2
    import importlib

    return importlib.import_module(commands[argv[0]]).main(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
