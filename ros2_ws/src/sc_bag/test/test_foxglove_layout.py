"""The shipped Foxglove layout: every panel placed, every plotted field a field the recorder records."""

from __future__ import annotations

import json
import pathlib

from sc_bag.topics import RUN_TOPICS, message_class

LAYOUT = pathlib.Path(__file__).resolve().parents[1] / "config" / "foxglove_layout.json"


def _panels(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _panels(node["first"]) + _panels(node["second"])


def test_the_layout_places_every_panel_and_plots_recorded_fields():
    layout = json.loads(LAYOUT.read_text())
    placed = _panels(layout["layout"])
    assert sorted(placed) == sorted(layout["configById"]) and len(placed) == len(set(placed))
    plotted = [path["value"] for panel, config in layout["configById"].items() if panel.startswith("Plot!")
               for path in config["paths"]]
    assert len(plotted) >= 12
    for value in plotted:
        topic, field = value.rsplit(".", 1)
        assert topic in RUN_TOPICS, value
        fields = message_class(RUN_TOPICS[topic]).get_fields_and_field_types()
        assert field in fields, value
    assert {"/controller/state.crank_angle", "/controller/state.sliding_surface", "/controller/state.slider_position",
            "/controller/state.iq_ref", "/drive/state.i_a"} <= set(plotted)  # the paper's four panels, the currents
    assert layout["configById"]["DiagnosticSummary!drive"]["topicToRender"] == "/diagnostics"
