"""The show: the performance loop, its outputs (window, video, HUD, OSC) and setting a show up."""
