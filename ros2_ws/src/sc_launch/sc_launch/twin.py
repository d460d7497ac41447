"""A real-time run's lock-step twin: the same run (its nodes' parameters, goals and events) in the reference loop,
which the lock-step deployments give bit for bit; where the real-time run ends against it says what the real
network and the machine's timing did beyond the link's model (sc_model.link applies in both)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sc_launch.options import RunOptions



def lockstep_twin(options: RunOptions, params: dict[str, dict[str, object]]) -> dict[str, float]:
    """The twin's final slider position [m] and final error [m] (the reference loop, ``options.duration``)."""
    from sc_controller.goals import load_goals
    from sc_system.events import load_events, setups_at
    from sc_system.parameters import LINK_PREFIX, node_parameter_tables
    from sc_system.reference_loop import run_reference

    controller = {k: v for k, v in params["controller"].items() if not k.startswith(LINK_PREFIX)}
    overrides = {"plant": params["plant"], "controller": controller,
                 "foc": {k: v for k, v in params["foc"].items() if not k.startswith(LINK_PREFIX)},
                 "link": {k[len(LINK_PREFIX):]: v for k, v in params["foc"].items() if k.startswith(LINK_PREFIX)}}
    events = load_events(options.events, node_parameter_tables()) if options.events else []
    events = [event._replace(outage=0.0) for event in events]  # (their outages are in the link's already)
    setup, changes = setups_at(events, str(controller.get("mode", options.controller)), options.case, overrides)
    goals = load_goals(options.goals, setup.nominal) if options.goals else ()
    trace = run_reference(setup, float(options.duration), goals, None, changes)
    final = float(trace["slider_position"][-1])
    return {"final_slider_position": final, "final_error": final - float(trace["desired_position"][-1])}
