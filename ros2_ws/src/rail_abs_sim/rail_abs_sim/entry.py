"""Console-script entry points of rail_abs_sim's nodes (rail_abs_controller.entry says why)."""

from __future__ import annotations

from rail_abs_controller.entry import start

plant = start("rail_abs_sim.nodes.plant")
driver = start("rail_abs_sim.nodes.driver")
recorder = start("rail_abs_sim.nodes.recorder")
player = start("rail_abs_sim.nodes.player")
live_view = start("rail_abs_sim.nodes.live_view")
