"""Simulated devices speaking the real wire protocols, played from scenario files.

Importing `sim` registers the ``sim+`` schemes with the device registry (sim.schemes);
then open one like a real device, by URL: ``devices.open_device("sim+summa://?scenario=take.scn")``.
The scenario format is described in `sim.scenario` and sim/README.md.
"""
from sim import schemes
from sim.scenario import Scenario, load_scenario, parse_scenario

schemes.register()

__all__ = ["Scenario", "load_scenario", "parse_scenario"]
