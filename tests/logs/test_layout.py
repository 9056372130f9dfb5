"""logs/foxglove_layout.json: a Foxglove layout whose panels show what wrapsim logs write."""

from __future__ import annotations

import json
from pathlib import Path

from wrapsim.logs import CHANNELS, OBSTACLES_TOPIC, SCENE_TOPIC, STATE_TOPIC
from wrapsim.logs.state import STATE_FIELDS

LAYOUT = Path(__file__).resolve().parents[2] / "logs" / "foxglove_layout.json"


def _panels(node):
    if isinstance(node, str):
        return [node]
    return _panels(node["first"]) + _panels(node["second"])


def test_layout_panels_exist_and_use_the_log_topics():
    layout = json.loads(LAYOUT.read_text())
    panels = _panels(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"])
    three_d = [p for p in panels if p.startswith("3D!")]
    plots = [p for p in panels if p.startswith("Plot!")]
    assert len(three_d) == 1 and len(plots) == 2
    topics = layout["configById"][three_d[0]]["topics"]
    assert set(topics) == {SCENE_TOPIC, OBSTACLES_TOPIC} and all(t["visible"] for t in topics.values())
    assert all(CHANNELS[t][0] == "foxglove.SceneUpdate" for t in topics)
    floats = {f.name for f in STATE_FIELDS if f.kind == "float"}
    plotted = []
    for p in plots:
        for path in layout["configById"][p]["paths"]:
            topic, field = path["value"].split(".")
            assert topic == STATE_TOPIC and field in floats, path["value"]
            if path["enabled"]:
                plotted.append(field)
    # the two comparisons the layout exists for
    assert {"length", "length_ref", "length_rate_fd", "length_rate_scholz"} <= set(plotted)
