"""A conformation script open in the studio: metamorphoses of the head the facial script
plays on [SPEC 10].

The script's metamorphoses morph between heads named in it: workspace files only
('current' is the studio's head, 'default' the built-in one). The animation over the
studio's head is rebuilt whenever that head changes shape.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from faces_core.head.head import Head
from rig.studio.workspace import Workspace


class ConformationScript:
    """One open conformation script; `open` checks its heads lie inside the workspace."""

    def __init__(self, name: str, sequence: Any, heads: dict[str, Head]):
        self.name = name
        self.sequence = sequence          # the script's ConformationSequence
        self.heads = heads                # the heads it names, but the studio's own
        self._animation: tuple[int, Any] | None = None

    @classmethod
    def open(cls, workspace: Workspace, name: str, head: Head) -> ConformationScript:
        from faces_core.animate.animation import HEAD_SUFFIXES, load_animation
        from faces_core.animate.script import read_script

        path = workspace.file(name, "script")
        for step in read_script(path).metamorphoses:      # the heads it names: workspace files only
            for named in (step.from_head, step.to_head):
                if named not in ("current", "default"):
                    for suffix in HEAD_SUFFIXES:
                        for folder in (Path(name).parent, Path(".")):
                            workspace.existing(folder.joinpath(named + suffix).as_posix(), "head")
        animation = load_animation([path], head=head, heads_dir=workspace.root)
        heads = {k: v for k, v in animation.heads.items() if k != "current"}
        return cls(name, animation.conformation, heads)

    @property
    def fps(self) -> float:
        return self.sequence.fps

    @property
    def first_frame(self) -> int:
        return self.sequence.first_frame

    @property
    def last_frame(self) -> int:
        return self.sequence.last_frame

    def animation(self, head: Head, head_version: int):
        """The script over the studio's current head (`head_version` says when it changed)."""
        from faces_core.animate.animation import Animation

        if self._animation is None or self._animation[0] != head_version:
            self._animation = (head_version, Animation(None, self.sequence, head=head, heads=self.heads))
        return self._animation[1]

    def morphs(self) -> list[dict[str, Any]]:
        return [{"from": m.from_head, "to": m.to_head, "start_frame": m.start_frame,
                 "end_frame": m.end_frame, "law": m.law} for m in self.sequence.metamorphoses]
