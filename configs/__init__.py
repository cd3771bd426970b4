"""The files faces-rig ships for its users to start from, as package data: the mappings
(demo.toml, midi_faders.toml, livelink.toml, ...), the ARKit -> FACS table, the CAN slider
box's DBC and the studio page's mapping (studio/page.toml). Found with
`faces_base.shipped.shipped_path("configs/NAME")`; nothing here is code."""
