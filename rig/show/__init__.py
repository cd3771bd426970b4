"""The show: the performance loop, its outputs (window, video, HUD, OSC, Live Link) and setting a show up."""
