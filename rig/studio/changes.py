"""What one studio message changed, for the server to send on (rig/studio/server.py)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class Changes:
    """What one message changed: the face (a new frame), the head's shape, the state the
    pages show (`values`: only the control values, cheap to send on every slider move),
    the library; `controls` are (control, value) pairs for studio:// devices."""

    frame: bool = False
    head: bool = False
    state: bool = False
    values: bool = False
    library: bool = False
    reply: dict[str, Any] = field(default_factory=dict)
    controls: list[tuple[str, float]] = field(default_factory=list)
