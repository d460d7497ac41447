"""What one run is asked to do (:class:`RunOptions`, the command line's options as fields) and the checks of
those values that need nothing started (:func:`check_options`: :class:`BadArgumentError`, one line)."""

from __future__ import annotations

import math
import pathlib
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from sc_launch import names
from sc_launch.deployment import START_ORDER
from sc_launch.errors import BadArgumentError

MODES = ("lockstep", "realtime")
RECORDER_PLACEMENTS = ("own", "composed")
COMPRESSIONS = ("none", "lz4", "zstd")
NAMESPACE = re.compile(r"/|(/[A-Za-z_][A-Za-z0-9_]*)+")
RUN_FILES = ("metadata.yaml", "run.json", "params.yaml")  # what a run leaves in --out (and its .mcap, logs/)


@dataclass(frozen=True)
class RunOptions:
    """One run, as ``run_system``'s command line gives it (a field per option, ``--no-record`` as ``no_record``).

    ``duration`` and ``timeout`` are seconds (simulated; wall clock, 0 = none); ``param`` holds
    ``NODE.NAME=VALUE`` texts, ``netns`` ``NODE=NAMESPACE``, ``cpus`` ``NODE=CPU[,CPU...]``; ``extra_listeners``
    maps a topic of the run (``/joint_states``, or relative) to how many subscribers of the caller's own
    (a test's probe) its publisher waits for besides the run's (``--listen TOPIC``, once per subscriber).
    """

    controller: str = field(default_factory=names.default_controller)
    case: str = field(default_factory=names.default_case)
    duration: float = 3.0
    mode: str = "lockstep"
    deployment: str = "processes"
    out: str = "runs/latest"
    overwrite: bool = False
    no_record: bool = False
    recorder_placement: str = "composed"
    compression: str = "zstd"
    param: Sequence[str] = ()
    params_file: str | None = None
    keep_going: bool = False
    netns: Sequence[str] = ()
    cpus: Sequence[str] = ()
    pin: bool = False
    timeout: float = 0.0
    goals: str | None = None
    events: str | None = None
    namespace: str = "/"
    extra_listeners: Mapping[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("param", "netns", "cpus"):  # a list of the command line, a tuple here
            object.__setattr__(self, name, tuple(getattr(self, name)))
        object.__setattr__(self, "extra_listeners", dict(self.extra_listeners))

    @property
    def recording(self) -> bool:
        """Whether the run is recorded (the recorder is one more subscriber every publisher waits for)."""
        return not self.no_record

    @property
    def lockstep(self) -> bool:
        """Whether the run is lock-step (else real time)."""
        return self.mode == "lockstep"


def choices() -> dict[str, tuple[str, ...]]:
    """Option -> the values it may take (the controllers and cases from their YAML)."""
    return {"controller": names.controllers(), "case": names.cases(), "mode": MODES, "deployment": tuple(START_ORDER),
            "recorder_placement": RECORDER_PLACEMENTS, "compression": COMPRESSIONS}


def option_name(field_name: str) -> str:
    """The command-line spelling of a field: ``recorder_placement`` -> ``--recorder-placement``."""
    return "--" + field_name.replace("_", "-")


def check_options(options: RunOptions) -> None:
    """What can be checked before anything starts or is written (BadArgumentError); the parameters are checked
    by :func:`sc_launch.parameters.node_parameters`."""
    for name, allowed in choices().items():
        value = getattr(options, name)
        if value not in allowed:
            raise BadArgumentError(f"{option_name(name)} {value!r}: one of {', '.join(allowed)}")
    if not (_number(options.duration) and options.duration > 0 and math.isfinite(options.duration)):
        raise BadArgumentError(f"--duration must be a finite number > 0, got {options.duration}")
    if not (_number(options.timeout) and options.timeout >= 0 and math.isfinite(options.timeout)):
        raise BadArgumentError(f"--timeout must be a finite number >= 0, got {options.timeout}")
    if not NAMESPACE.fullmatch(options.namespace):
        raise BadArgumentError(f"--namespace {options.namespace!r} is not a ROS namespace (/name[/name...], "
                               "letters, digits and _, not starting with a digit)")
    out = pathlib.Path(options.out)
    if out.exists() and not out.is_dir():
        raise BadArgumentError(f"--out {out} is a file, not a directory")
    old = sorted(path.name for path in run_files(out))
    if old and not options.overwrite:
        raise BadArgumentError(f"--out {out} holds a run already ({', '.join(old)}): another --out, or --overwrite")


def _number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def run_files(out: pathlib.Path) -> list[pathlib.Path]:
    """What an earlier run left in ``out``: its bag (metadata.yaml, .mcap), run.json and params.yaml."""
    if not out.is_dir():
        return []
    return [p for p in (*(out / f for f in RUN_FILES), *out.glob("*.mcap")) if p.exists()]


def clear_run(out: pathlib.Path) -> None:
    """--overwrite: remove what an earlier run left in ``out`` (its bag, logs, params and report)."""
    import shutil

    for path in (*(out / f for f in RUN_FILES), *out.glob("*.mcap"), out / "metadata.yaml.tmp"):
        path.unlink(missing_ok=True)
    shutil.rmtree(out / "logs", ignore_errors=True)
