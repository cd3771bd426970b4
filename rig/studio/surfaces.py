"""Motorised surfaces that follow the script the studio plays.

While the studio shows its script (played, scrubbed, edited), each face is sent to the
feedback devices (`feedback = true`) of a mapping, through the same path as a show's and
a replayed take's (rig.show.feedback.FaderFeedback): those of the rig running then (its
own frames wait while the script leads, and lead again once the studio shows the rig),
else those of the mapping chosen for it (`choose`: the mapping's feedback devices alone
are opened; `close` forgets the choice; before a rig starts, which opens the same devices
itself, `suspend` closes them, and the next face with no rig running opens them again).
"""
from __future__ import annotations

from pathlib import Path
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from faces_base.errors import UserError

if TYPE_CHECKING:
    from faces_core.animate.sequence import FrameState
    from rig.show.feedback import FaderFeedback


class ScriptSurfaces:
    """See the module docstring."""

    def __init__(self) -> None:
        self.name: str | None = None                 # the mapping chosen, as the workspace names it
        self._path: Path | None = None
        self.feedback: FaderFeedback | None = None   # its feedback devices'
        self._devices: dict[str, Any] = {}
        self.warnings: list[str] = []
        self._led: FaderFeedback | None = None       # the feedback the script leads now

    def choose(self, mapping: Path, name: str) -> None:
        """Open the feedback devices of `mapping` (workspace name `name`) for the script to lead."""
        from rig.mapping.file import resolved_devices
        from rig.mapping.state import load_mapping
        from rig.show.feedback import feedback_for
        from rig.show.loop import open_mapping_devices

        loaded = load_mapping(mapping)
        if not loaded.feedback:
            raise UserError(f"{name}: no device has feedback = true; nothing can follow the script")
        self.close()
        urls = resolved_devices(loaded)
        warnings: list[str] = []
        devices = open_mapping_devices({d: urls[d] for d in sorted(loaded.feedback)}, keep_going=True,
                                       warn=warnings.append, mapping=loaded)
        feedback = feedback_for(loaded, devices, warn=warnings.append)
        if feedback is None or not feedback.surfaces:
            for device in devices.values():
                device.close()
            raise UserError(f"{name}: none of its feedback devices would open" +
                            (f" ({warnings[0]})" if warnings else ""))
        self.name, self._path = name, mapping
        self.feedback, self._devices, self.warnings = feedback, devices, warnings

    def close(self) -> None:
        """Forget the chosen mapping and close its devices (only a running rig follows the script)."""
        self.suspend()
        self.name, self._path = None, None

    def suspend(self) -> None:
        """Close the chosen mapping's devices (a rig is starting on them); they open again for
        the next face the script shows with no rig running."""
        devices, self._devices = self._devices, {}
        if self._led is self.feedback:
            self._led = None
        self.feedback, self.warnings = None, []
        for device in devices.values():
            device.close()

    def follow(self, frame_state: Callable[[], FrameState], rig: FaderFeedback | None,
               rig_running: bool = False) -> None:
        """Send the script's face (`frame_state()`, made only when a surface is there to take
        it): to the running rig's feedback (`rig`), else, with no rig running, to the chosen
        mapping's."""
        from rig.mapping.targets import gaze_targets
        from rig.show.overdub_pass import script_values

        if rig is None and rig_running:
            return                  # a show without surfaces: the chosen ones wait until it ends
        if rig is None and self.feedback is None and self._path is not None and self.name is not None:
            try:
                self.choose(self._path, self.name)       # after a rig: the chosen devices again
            except UserError as exc:
                self.close()
                self.warnings = [str(exc)]
        feedback = rig if rig is not None else self.feedback
        if feedback is None:
            return
        if self._led is not None and self._led is not feedback:
            self._led.release()
        self._led = feedback
        feedback.lead(script_values(frame_state(), gaze_targets()))

    def release(self) -> None:
        """The studio no longer shows the script: a running rig's frames lead its surfaces again."""
        if self._led is not None:
            self._led.release()
            self._led = None

    def json(self) -> dict[str, Any] | None:
        """The chosen mapping and what each of its devices was sent, for the page."""
        if self.name is None:
            return {"mapping": None, "warnings": list(self.warnings)} if self.warnings else None
        sent = dict(self.feedback.sent) if self.feedback is not None else {}
        return {"mapping": self.name, "sent": sent, "warnings": list(self.warnings)}
