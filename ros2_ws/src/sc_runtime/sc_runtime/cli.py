"""What every command-line tool of the project does with a bad argument: one line on stderr, exit code 2."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

EXIT_BAD_ARGUMENT = 2


def fail(prog: str, message: str) -> NoReturn:
    """Print ``prog: message`` (one line) on stderr and exit with code 2."""
    print(f"{prog}: {' '.join(message.split())}", file=sys.stderr)
    raise SystemExit(EXIT_BAD_ARGUMENT)


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a bad command line gives one line (``prog: reason``, then how to get help), not a usage
    block: exit code 2."""

    def error(self, message: str) -> NoReturn:
        fail(self.prog, f"{message} (--help for the options)")


def read_yaml(path) -> object:
    """The YAML document of the file at ``path``; ValueError with one line (the file, why) when it cannot be
    read or is not YAML. What the tools' input files (goals, study specs) go through."""
    import pathlib

    import yaml

    try:
        return yaml.safe_load(pathlib.Path(path).read_text())
    except OSError as error:
        raise ValueError(f"{path}: cannot read it ({error.strerror})") from None
    except yaml.YAMLError as error:
        raise ValueError(f"{path}: not YAML ({str(error).splitlines()[0]})") from None
