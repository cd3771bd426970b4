"""Rendering on many cores or machines with Ray: `faces farm render` (an animation's
frames split into chunks over actors, one OpenGL context each) and `faces dataset`
(labelled face images for training action-unit detectors)."""
