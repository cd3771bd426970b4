"""Benchmarks for `faces bench NAME`: one module per NAME, each with `register(parser)`
and `run(args) -> dict`. Figures are measured in the run that prints them, beside a
baseline measured in the same run. Three modules are not benchmarks: `report` (timing and
printing), `muscle_reference` (the per-vertex muscles the engine is timed and tested against)
and `expression_classifier` (the outside classifier `faces bench expressions` scores with)."""
