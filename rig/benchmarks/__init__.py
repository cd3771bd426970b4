"""Benchmarks for `faces bench NAME`: one module per NAME, each with `register(parser)`
and `run(args) -> dict`. Figures are measured in the run that prints them, beside a
baseline measured in the same run. Two modules are not benchmarks: `report` (timing and
printing) and `muscle_reference` (the per-vertex muscles the engine is timed and tested against)."""
