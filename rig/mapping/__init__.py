"""Mapping controls to targets: the mapping file, curves, filters, target names, ARKit table, learn, calibrate."""
