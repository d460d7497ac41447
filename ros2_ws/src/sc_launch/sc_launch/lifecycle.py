"""The launcher as the drive's manager (a run with scripted goals): plant_node and foc_node start unconfigured
(``autostart: false``) and are brought up here through their lifecycle services, the goals sent before the power
stage is enabled. (Without goals the drive brings itself up: no wait for the discovery of its services.)"""

from __future__ import annotations

from collections.abc import Callable

from sc_launch.parameters import START_TIMEOUT


def bring_up_drive(node, executor, namespace: str, alive: Callable[[], bool], timeout: float = START_TIMEOUT,
                   before_activate: Callable[[], None] | None = None,
                   phase: Callable[[str], None] = lambda name: None) -> None:
    """Configure the FOC and the plant, (``before_activate``, e.g. send the scripted goals), then activate the
    FOC and, last, the plant's power stage; ``phase(name)`` marks each step's end (the run's start-up phases).
    LifecycleError when a node does not come up within ``timeout`` [s] (or a process has died: ``alive()`` false)
    or refuses a transition."""
    from sc_runtime.lifecycle_client import LifecycleClient

    prefix = namespace.rstrip("/")
    clients = [LifecycleClient(node, f"{prefix}/{name}", executor) for name in ("foc_node", "plant_node")]
    for client in clients:
        client.wait(timeout, alive)
    phase("drive's lifecycle services discovered")
    for client in clients:
        client.change("configure")
    phase("drive configured")
    if before_activate is not None:
        before_activate()
        phase("goals sent")
    for client in clients:
        client.change("activate")
    phase("drive active")
