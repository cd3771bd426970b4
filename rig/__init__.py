"""The live rig: controls mapped to action units, takes, replay and the `faces` CLI."""
import sim  # noqa: F401 - registers the simulated devices' sim+ schemes with the device registry
