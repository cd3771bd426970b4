"""The studio's Digitise tab: a front and a side photograph clicked into view files, merged
into digitised points, and a whole head fitted to them [SPEC 11, thesis 3.3.3].

Each view is a `devices.digitiser.Digitiser`, as `faces digitise capture` uses, fed the
same `ControlEvent`s: a click on the page is the cursor's position (in the photograph's
pixels) and a button press; a tablet opened from the tab (`open_tablet`, any tablet URL,
`sim+summa://?scenario=...` too) drives the same cursor. The tablet's counts become
the photograph's pixels once its puck has pressed the view's two frame corners on the
photograph laid on it (`TabletMap`).

Every change writes the view's file (`faces digitise capture`'s format; a comment line
names the photograph whose pixels its coordinates are), so nothing gathered is lost. A
view file begun with the puck (tablet counts) is finished on screen after its two frame
corners are clicked on the photograph: its points are carried into that photograph's
pixels, which leaves every point's place on the face as it was. And a file the tab wrote
is read back by `faces digitise merge`, or resumed in the tab.

Merging refuses, in one line, views with too few points, views whose heights disagree
badly (`BAD_DISAGREEMENT`) and facets that name points not digitised; the views stay as
they are. Merged points that are the reference mesh's (the points `faces head fit`
matches) are rigged at once (`rig_merged`): the studio's head warped onto them, its
muscles placed anew, so the merged head animates in the viewport. "Fit whole head" fits a
rigged head (realistic by default) onto the merged points, as `faces head fit` does.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import PurePosixPath
from typing import Any

from devices.base import ControlEvent
from devices.digitiser import FINISH, HIDDEN, RECORD, UNDO, Digitiser, spans_a_frame
from faces_base.errors import UserError
from faces_core.head.head import Head
from faces_core.head.photographs import View, carry, photo_to_model, reframe, view_text
from rig.studio import photos
from rig.studio.changes import Changes
from rig.studio.workspace import Workspace

#: the two views of the tab: name, angle (degrees about the vertical axis)
VIEWS = {"front": 0.0, "side": 90.0}
BUTTONS = {"record": RECORD, "undo": UNDO, "hidden": HIDDEN, "finish": FINISH}
#: the comment line naming the photograph whose pixels a view file's coordinates are
PHOTO_NOTE = "# photograph "
#: model units (1 = 250 mm) beyond which two heights of one point are a mistake, not noise
BAD_DISAGREEMENT = 0.05
#: the disagreements marked on the photographs
WORST_SHOWN = 3
DEVICE = "page"

Point = tuple[float, float]


@dataclass
class TabletMap:
    """Tablet counts -> the photograph's pixels, from the two frame corners pressed with the puck."""

    counts: list[Point] = field(default_factory=list)
    pixels: tuple[Point, Point] | None = None

    @property
    def ready(self) -> bool:
        return len(self.counts) == 2 and self.pixels is not None

    def __call__(self, point: Point) -> Point:
        return carry(point, (self.counts[0], self.counts[1]), self.pixels)  # type: ignore[arg-type]


@dataclass
class ViewWork:
    """One view being digitised: its photograph, its file and its clicks."""

    name: str
    angle: float
    file: str
    digitiser: Digitiser
    photo: photos.Photo | None = None
    h_range: tuple[float, float] | None = None
    v_range: tuple[float, float] = (0.5, -0.5)
    #: a view read from a file in other units (a tablet's): its frame there, until the
    #: frame is clicked on the photograph (`calibration`)
    foreign_frame: tuple[Point, Point] | None = None
    calibration: list[Point] = field(default_factory=list)
    tablet: TabletMap = field(default_factory=TabletMap)
    cursor: Point | None = None
    said: str = ""

    def view(self) -> View:
        view = View(self.name, self.angle, self.h_range, self.v_range)
        view.frame = self.digitiser.frame if self.foreign_frame is None else self.foreign_frame
        view.points = dict(self.digitiser.points)
        return view

    def json(self) -> dict[str, Any]:
        d = self.digitiser
        return {"name": self.name, "angle": self.angle, "file": self.file,
                "photo": None if self.photo is None else {"name": self.photo.name, "width": self.photo.width,
                                                          "height": self.photo.height},
                "corners": [list(c) for c in (self.calibration if self.foreign_frame else d.corners)],
                "points": {str(n): (None if p is None or self.foreign_frame else list(p))
                           for n, p in sorted(d.points.items())},
                "next": d.next_point if self.foreign_frame is None else None,
                "placing_frame": self.foreign_frame is not None,
                "finished": d.finished, "prompt": self.prompt(), "said": self.said,
                "cursor": None if self.cursor is None else list(self.cursor),
                "tablet_ready": self.tablet.ready, "tablet_corners": len(self.tablet.counts)}

    def prompt(self) -> str:
        if self.foreign_frame is not None:
            return (f"this view was begun elsewhere: click frame corner {len(self.calibration) + 1} on the "
                    "photograph to place its points")
        return self.digitiser.prompt()


class Digitising:
    """The Digitise tab's state; see the module docstring."""

    def __init__(self, workspace: Workspace, notify: Callable[[str], None]):
        self.workspace = workspace
        self.notify = notify
        self.views = {name: self._fresh(name) for name in VIEWS}
        self.current = "front"
        self.tablet = None
        self.tablet_url: str | None = None
        self._tablet_at: list[float | None] = [None, None]      # the puck's last place, tablet counts
        self.merged: dict[str, Any] | None = None
        self.fitted: str | None = None
        self.error: str | None = None
        self.facets = "mask.facets"

    def _fresh(self, name: str) -> ViewWork:
        angle = VIEWS[name]
        work = ViewWork(name, angle, f"{name}.view", Digitiser(name))
        work.h_range = View(name, angle).h_range
        work.digitiser = Digitiser(name, self._placer(work))
        return work

    @staticmethod
    def _placer(work: ViewWork):
        return lambda frame, point: photo_to_model(point, frame, work.h_range, work.v_range)

    # ------------------------------------------------------------------ messages
    def act(self, msg: dict[str, Any]) -> Changes:
        """One message of the tab (`op`); refusals are UserErrors, and change nothing."""
        op = msg["op"]
        name = msg.get("view", self.current)
        work = self.views[name]
        self.error = None
        if op == "select":
            self.current = name
        elif op == "photo":
            work.photo = photos.photo(self.workspace, msg.get("photo"))
        elif op == "file":
            self._view_file(msg.get("path"))
            work.file = msg["path"]
        elif op == "open":
            self._open(work, msg.get("path"))
        elif op == "clear":
            fresh = self._fresh(name)
            fresh.photo, fresh.file = work.photo, work.file
            self.views[name] = fresh
        elif op == "press":
            if "button" not in msg:
                raise UserError("digitise press: name the button (record, undo, hidden or finish)")
            self.current = name
            at = (msg["x"], msg["y"]) if "x" in msg and "y" in msg else None
            self._press(work, msg["button"], at)
        elif op == "move":
            if "x" not in msg or "y" not in msg:
                raise UserError("digitise move: give the place (x, y) in the photograph's pixels")
            self._move(work, msg)
        elif op == "tablet":
            self.open_tablet(msg.get("url", ""))
        elif op == "tablet_close":
            self.close_tablet()
        elif op == "merge":
            return self.merge(msg.get("facets") or self.facets, msg.get("path") or "subject.pts",
                              msg.get("tolerance", 0.02))
        else:
            raise UserError(f"digitise: unknown op {op!r}")
        return Changes(state=True)

    def json(self) -> dict[str, Any]:
        return {"views": {n: w.json() for n, w in self.views.items()}, "current": self.current,
                "tablet": self.tablet_url, "merged": self.merged, "fitted": self.fitted, "error": self.error,
                "facets": self.facets}

    # ------------------------------------------------------------------ clicks and presses
    def _press(self, work: ViewWork, button: str, at: Point | None, from_tablet: bool = False) -> None:
        """A click on the photograph (`at` in its pixels) or a button; the tablet's the same."""
        if at is not None:
            if work.photo is None:
                raise UserError(f"view {work.name}: open its photograph first")
            at = (float(round(at[0])), float(round(at[1])))
            work.cursor = at
        if work.foreign_frame is not None:
            self._place_frame(work, button, at)
            return
        if button == "record" and at is None:
            raise UserError(f"view {work.name}: a record needs the cursor's place (x, y)")
        d = work.digitiser
        if d.finished and button in ("record", "hidden", "undo"):
            d.finished = False           # a finished view goes on: more points, or one taken back
        events = []
        if at is not None:
            events += [ControlEvent(DEVICE, "x", int(at[0]), 0.0, 0.0), ControlEvent(DEVICE, "y", int(at[1]), 0.0, 0.0)]
        events.append(ControlEvent.button(DEVICE, BUTTONS[button], True, 0.0))
        said = None
        for event in events:
            said = d.feed(event) or said
        work.said = said or ""
        self._write(work)

    def _place_frame(self, work: ViewWork, button: str, at: Point | None) -> None:
        """A view begun elsewhere: its two frame corners clicked on the photograph carry its
        points into the photograph's pixels."""
        if button == "undo":
            if work.calibration:
                work.calibration.pop()
            return
        if button != "record":
            raise UserError(f"view {work.name}: click its frame corners on the photograph first")
        if at is None:
            raise UserError(f"view {work.name}: a frame corner needs the cursor's place (x, y)")
        if work.calibration and not spans_a_frame(work.calibration[0], at):
            raise UserError("frame corner 2 must differ from corner 1 across and down: click it again")
        work.calibration.append(at)
        if len(work.calibration) < 2:
            return
        new = (work.calibration[0], work.calibration[1])
        points = reframe(work.digitiser.points, work.foreign_frame, new)
        work.digitiser = Digitiser.resume(work.name, new, points, self._placer(work))
        work.foreign_frame, work.calibration = None, []
        work.said = f"frame placed: {len(points)} points carried onto the photograph"
        self._write(work)

    def _move(self, work: ViewWork, msg: dict[str, Any]) -> None:
        if work.foreign_frame is not None:
            raise UserError(f"view {work.name}: click its frame corners on the photograph first")
        at = (float(round(msg["x"])), float(round(msg["y"])))
        try:
            if "corner" in msg:
                work.digitiser.move_corner(msg["corner"], at)
                work.said = f"frame corner {msg['corner']} moved"
            elif "number" in msg:
                work.digitiser.move(msg["number"], at)
                work.said = f"point {msg['number']} moved"
            else:
                raise UserError("digitise move: name the point (number) or the frame corner (corner)")
        except ValueError as exc:
            raise UserError(str(exc)) from None
        self._write(work)

    # ------------------------------------------------------------------ files
    def _view_file(self, name: object) -> str:
        if not isinstance(name, str) or not name.endswith(".view"):
            raise UserError(f"{str(name)[:60]}: a view file's name ends in .view")
        self.workspace.existing(name, "view file")
        return name

    def _write(self, work: ViewWork) -> None:
        """The view's file, as `faces digitise capture` writes it, with its photograph noted."""
        text = view_text(work.view())
        if work.photo is not None and work.foreign_frame is None:
            first, rest = text.split("\n", 1)
            text = f"{first}\n{PHOTO_NOTE}{work.photo.name} (the coordinates are its pixels)\n{rest}"
        self.workspace.write_text(work.file, text, "view file")

    def _open(self, work: ViewWork, name: object) -> None:
        """Read a view file into this view: to finish it, or to go on with it."""
        from faces_core.head.photographs import read_view

        name = self._view_file(name)
        path = self.workspace.file(name, "view file")
        view = read_view(path)
        photo_name = _noted_photo(self.workspace.read_text(name, "view file"))
        fresh = self._fresh(work.name)
        fresh.file, fresh.angle, fresh.h_range, fresh.v_range = name, view.angle, view.h_range, view.v_range
        fresh.photo = work.photo
        if photo_name is not None:
            try:
                fresh.photo = photos.photo(self.workspace, photo_name)
            except UserError:
                photo_name = None        # its photograph is gone: place the frame on another one
        if photo_name is None and view.frame is not None:
            fresh.foreign_frame = view.frame
            fresh.digitiser = Digitiser.resume(work.name, None, view.points, self._placer(fresh))
        else:
            fresh.digitiser = Digitiser.resume(work.name, view.frame, view.points, self._placer(fresh))
        fresh.said = f"opened {name}: {len(view.points)} points"
        self.views[work.name] = fresh

    # ------------------------------------------------------------------ the tablet
    def open_tablet(self, url: str) -> None:
        """Open a tablet by URL; its presses drive the current view as clicks do."""
        from devices import open_device

        url = self._checked_url(url)
        self.close_tablet()
        device = open_device(url)
        self.tablet, self.tablet_url = device, url
        self._tablet_at = [None, None]
        for work in self.views.values():
            work.tablet = TabletMap()
        device.add_listener(self._heard)
        self.notify("digitise")        # what it sent before it was listened to waits in its queue

    def close_tablet(self) -> None:
        if self.tablet is not None:
            self.tablet.close()
        self.tablet, self.tablet_url = None, None

    def _checked_url(self, url: str) -> str:
        """A tablet URL whose files (a scenario, a raw log) are the workspace's, as a studio mapping's are."""
        from rig.studio.mapping_paths import studio_device_url

        if not url:
            raise UserError("name the tablet's URL, like summa:///dev/ttyUSB0 or sim+summa://?scenario=FILE")
        return studio_device_url(self.workspace, url)

    def _heard(self, event: ControlEvent) -> None:
        """From the tablet's thread: the studio is told there are events to take
        (`take_tablet_events`)."""
        self.notify("digitise")

    def take_tablet_events(self) -> Changes:
        """The tablet's events since the last call, as clicks on the current view: from the
        device's own queue, which holds them all since it opened (those it sent before
        the listener was added too: the puck's first place, say, on a loaded machine)."""
        events = self.tablet.poll() if self.tablet is not None else []
        work = self.views[self.current]
        for event in events:
            try:
                self._tablet_event(work, event)
            except UserError as exc:
                self.error = str(exc)
        return Changes(state=True)

    def _tablet_event(self, work: ViewWork, event: ControlEvent) -> None:
        raw = self._tablet_at
        if event.kind == "axis" and event.control in ("x", "y"):
            raw[0 if event.control == "x" else 1] = float(event.raw)
            if work.tablet.ready and None not in raw:
                work.cursor = work.tablet((raw[0], raw[1]))
            return
        if event.kind != "button" or not event.pressed:
            return
        button = {v: k for k, v in BUTTONS.items()}.get(event.control)
        if button is None:
            return
        if not work.tablet.ready:
            self._map_tablet(work, button, raw)
            return
        at = work.tablet((raw[0], raw[1])) if None not in raw else None
        self._press(work, button, at if button == "record" else None)

    def _map_tablet(self, work: ViewWork, button: str, raw: list) -> None:
        """The puck's first two records are the view's frame corners on the photograph laid on it."""
        d = work.digitiser
        if work.foreign_frame is not None or len(d.corners) < 2:
            raise UserError(f"view {work.name}: set its frame on the photograph on screen first, then press "
                            "the same two corners with the puck")
        if button == "undo" and work.tablet.counts:
            work.tablet.counts.pop()
            return
        if button != "record" or None in raw:
            return
        here = (raw[0], raw[1])
        if work.tablet.counts and not spans_a_frame(work.tablet.counts[0], here):
            raise UserError("the puck's frame corner 2 must differ from corner 1 across and down")
        work.tablet.counts.append(here)
        if len(work.tablet.counts) == 2:
            work.tablet.pixels = (d.corners[0], d.corners[1])
            work.said = "the tablet is on the photograph's frame: the puck drives the cursor"
        else:
            work.said = "puck on frame corner 1; now frame corner 2"

    # ------------------------------------------------------------------ merging
    def merge(self, facets: str, out: str, tolerance: float) -> Changes:
        """Merge the two views into a mirrored head of digitised points (`out`, .pts or .head).
        Refusals say why in one line; the views are kept as they are."""
        from faces_core.head.files import write_head
        from faces_core.head.photographs import build_head, merge_views, read_facets

        if PurePosixPath(out).suffix not in (".pts", ".head"):
            raise UserError(f"{out}: the merged points are written as a .pts (or .head) file")
        front, side = self.views["front"], self.views["side"]
        views = []
        for work in (front, side):
            if work.foreign_frame is not None:
                raise UserError(f"view {work.name}: click its frame corners on the photograph first")
            if work.digitiser.frame is None:
                raise UserError(f"view {work.name}: its frame is not set (the first two clicks)")
            views.append(work.view())
        facet_list = read_facets(self.workspace.file(facets, "facets file"))
        used = sorted({i for f in facet_list for i in f})
        for view in views:
            missing = [n for n in used if n not in view.points]
            if missing:
                raise UserError(f"view {view.name} has {len(view.points)} points; the facets of {facets} use "
                                f"points up to {used[-1]} (missing: {_numbers(missing)})")
        half = merge_views(*views, tolerance=tolerance)
        bad = [d for d in half.disagreements if abs(d[1] - d[2]) > BAD_DISAGREEMENT]
        if bad:
            n, ya, yb = max(bad, key=lambda d: abs(d[1] - d[2]))
            raise UserError(f"the views disagree badly: point {n} is at height {ya:.3f} in front and {yb:.3f} in "
                            f"side (more than {BAD_DISAGREEMENT:g} apart); check its clicks and both frames")
        head = build_head(PurePosixPath(out).stem, half, facet_list)
        write_head(head, self.workspace.target(out))
        self.facets = facets
        disagreements = sorted(half.disagreements, key=lambda d: -abs(d[1] - d[2]))
        self.merged = {"path": out, "facets": facets, "tolerance": tolerance,
                       "disagreements": [{"number": n, "front": round(ya, 5), "side": round(yb, 5),
                                          "apart": round(abs(ya - yb), 5)} for n, ya, yb in disagreements],
                       "worst": [d[0] for d in disagreements[:WORST_SHOWN]],
                       "estimated": half.estimated,
                       "positions": [[round(float(c), 5) for c in p] for p in head.positions],
                       "triangles": head.triangles.tolist(), "points": len(half.points),
                       "rigged": None, "unrigged": None}
        self.fitted = None
        return Changes(state=True, reply={"saved": out})

    def rig_merged(self, base: Head) -> Head | None:
        """The merged points as a rigged head: `base` warped onto them as `faces head fit
        --to` does (its muscles placed from the warped landmarks and calibrated), so the
        merge shows in the viewport and animates. None, with the reason in the merge's
        state, when the points are not the reference mesh's (too few, or another mesh)."""
        from faces_core.head.fit import digitising_points, fit_head, read_digitised_points

        if self.merged is None:
            raise UserError("merge the two views first")
        wanted = len(digitising_points())
        if self.merged["points"] < wanted:
            self.merged["unrigged"] = (f"{self.merged['points']} points: the reference mesh's {wanted} are "
                                       "needed to rig the merge; press Fit whole head for another mesh")
            return None
        try:
            points = read_digitised_points(self.workspace.file(self.merged["path"], "digitised points"))
            head = fit_head(base, points, name=PurePosixPath(self.merged["path"]).stem)
        except UserError as exc:
            self.merged["unrigged"] = str(exc).splitlines()[0]
            return None
        self.merged["rigged"] = head.name
        return head

    def fit(self, to: str, out: str) -> tuple[Head, Changes]:
        """Fit a whole rigged head (`to`: realistic, default or a workspace head) onto the
        merged points, as `faces head fit` does, and write it to `out` (.head)."""
        from faces_core.head.files import write_head
        from faces_core.head.fit import fit_head_with_report, read_digitised_points
        from faces_core.head.load import is_built_in_head, load_head

        if self.merged is None:
            raise UserError("merge the two views first")
        if not out.endswith(".head"):
            raise UserError(f"{out}: the fitted head is written as a .head file (it keeps the rig)")
        points = read_digitised_points(self.workspace.file(self.merged["path"], "digitised points"))
        source = to if is_built_in_head(to) else str(self.workspace.file(to, "head"))
        head, report = fit_head_with_report(load_head(source), points, name=PurePosixPath(out).stem)
        write_head(head, self.workspace.target(out))
        self.fitted = out
        return head, Changes(frame=True, head=True, state=True,
                             reply={"saved": out, "report": report.lines()})

    def close(self) -> None:
        self.close_tablet()


def reference_mesh(head: Head) -> dict[str, Any]:
    """The mesh to draw on the subject, on a reference head: its numbered points (the
    landmarks `faces head fit` matches), where the front and the side photograph see each
    (x, y; and -z, y: the face's front on the left, as the side photograph has it) and
    facets joining them (a Delaunay triangulation of the front view): the tab's guide."""
    import numpy as np
    from scipy.spatial import Delaunay

    from faces_core.head.fit import digitising_points, head_points

    own = head_points(head)
    names = digitising_points()
    front = np.array([[own[n][0], own[n][1]] for n in names], dtype=np.float64)
    triangles = Delaunay(front).simplices + 1
    points = [{"number": k, "name": n, "label": n.removesuffix("_l").replace("_", " "),
               "front": [round(float(own[n][0]), 5), round(float(own[n][1]), 5)],
               "side": [round(float(-own[n][2]), 5), round(float(own[n][1]), 5)]}
              for k, n in enumerate(names, start=1)]
    lines = sorted({tuple(sorted((int(t[i]), int(t[(i + 1) % 3])))) for t in triangles for i in range(3)})
    return {"points": points, "facets": [[int(i) for i in t] for t in triangles], "lines": [list(e) for e in lines]}


def _noted_photo(text: str) -> str | None:
    """The photograph a view file's note names (the tab writes it), or None."""
    for line in text.splitlines()[:4]:
        if line.startswith(PHOTO_NOTE):
            rest = line[len(PHOTO_NOTE):].strip()
            return rest.split(" (", 1)[0] or None
    return None


def _numbers(numbers: list[int]) -> str:
    shown = ", ".join(map(str, numbers[:12]))
    return shown + (f" and {len(numbers) - 12} more" if len(numbers) > 12 else "")


