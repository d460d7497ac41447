"""composed: plant_node, foc_node and position_controller_node as three nodes of one process.

    ros2 run sc_system composed [COMPONENT ...] --ros-args --params-file plant.yaml --params-file controller.yaml

The nodes exchange the same topics as when they run one per process, directly inside the process (a
publication goes into its readers' inboxes; over DDS only for readers in other processes: sc_runtime.hot),
driven by one runtime (sc_runtime.executor); their parameter files are the same. COMPONENTs name other registered
components to add (``recorder``, say) or replace the default three.
"""

from __future__ import annotations

import sys

from sc_runtime.process import container_main

DEFAULT = ("plant_node", "foc_node", "position_controller_node")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run sc_system composed``."""
    argv = list(sys.argv if argv is None else argv)
    return container_main(argv, default=DEFAULT)


if __name__ == "__main__":
    sys.exit(main())
