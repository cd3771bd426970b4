"""Digitising a photograph with the tablet and puck [SPEC 11, thesis 3.3.3].

A mesh drawn on the subject (the thesis used a theatre mask) is photographed from the
front and from the side; each photograph is laid on the tablet and its numbered mesh
points are clicked with the puck, in the same order on both photographs. The first two
clicks set the frame: the bounding box of the half face in that photograph. Puck buttons:

    button 1  record the point under the cross-hair (the first two: the frame corners)
    button 2  undo the last click
    button 3  the next point is hidden in this photograph (skip it; it is estimated later)
    button 4  finish the view

(On a Summagraphics puck a 1+2 chord reads as code 3: press buttons one at a time.)

A `Digitiser` turns a tablet's events into plain values: the two frame corners and the
numbered points, in tablet counts (None for a hidden point). What they mean on the face
(a view's angle, its model ranges, merging two views into a head) is the head's business:
``faces_core.head.photographs`` (`View`, `read_view`, `write_view`, `merge_views`).
"""
from __future__ import annotations

from collections.abc import Callable

from devices.base import ControlEvent

RECORD, UNDO, HIDDEN, FINISH = "button:1", "button:2", "button:3", "button:4"

Point = tuple[float, float]
Frame = tuple[Point, Point]
#: where a click lands in the caller's own coordinates, for the messages: (frame, point) -> (h, v)
Placer = Callable[[Frame, Point], tuple[float, float]]


def spans_a_frame(first: Point, second: Point) -> bool:
    """Two frame corners make a frame when they differ across and down (the mapping from
    the frame to the face divides by both differences)."""
    return first[0] != second[0] and first[1] != second[1]


class Digitiser:
    """Collects a photograph's frame and points from a tablet's events; `feed` says what each click did."""

    def __init__(self, name: str = "front", place: Placer | None = None):
        #: the photograph's name, for messages
        self.name = name
        #: the two frame corners, tablet counts, once both are clicked
        self.frame: Frame | None = None
        #: the numbered points, tablet counts; None for a point hidden in this photograph
        self.points: dict[int, Point | None] = {}
        self._place = place
        self.x: float | None = None
        self.y: float | None = None
        self.finished = False
        self._corners: list[Point] = []
        self._order: list[int] = []  # point numbers in click order, for undo
        self._next = 1

    @classmethod
    def resume(cls, name: str, frame: Frame | None, points: dict[int, Point | None],
               place: Placer | None = None) -> Digitiser:
        """Go on with a view begun elsewhere (its file read back): the next click is the
        point after the last one; undo takes the points back in number order."""
        digitiser = cls(name, place)
        if frame is not None:
            digitiser._corners = [frame[0], frame[1]]
            digitiser.frame = frame
        digitiser.points = dict(points)
        digitiser._order = sorted(points)
        digitiser._next = max(points, default=0) + 1
        return digitiser

    @property
    def corners(self) -> list[Point]:
        """The frame corners clicked so far (0, 1 or 2)."""
        return list(self._corners)

    @property
    def next_point(self) -> int | None:
        """The number of the point the next record gives, None while the frame is being set."""
        return self._next if len(self._corners) == 2 else None

    def move(self, number: int, point: Point) -> None:
        """Put a clicked point (a number) somewhere else: it was dragged on screen."""
        if self.points.get(number) is None:
            raise ValueError(f"point {number} is not placed in view {self.name}")
        self.points[number] = point

    def move_corner(self, corner: int, point: Point) -> None:
        """Put frame corner 1 or 2 somewhere else (it must still differ from the other across and down)."""
        if not 1 <= corner <= len(self._corners):
            raise ValueError(f"frame corner {corner} is not set in view {self.name}")
        other = self._corners[2 - corner] if len(self._corners) == 2 else None
        if other is not None and not spans_a_frame(other, point):
            raise ValueError("the frame corners must differ across and down")
        self._corners[corner - 1] = point
        if len(self._corners) == 2:
            self.frame = (self._corners[0], self._corners[1])

    def prompt(self) -> str:
        """What to click next."""
        if self.finished:
            return "view finished"
        if len(self._corners) == 0:
            return "click frame corner 1 (button 1)"
        if len(self._corners) == 1:
            return "click frame corner 2, the opposite corner of the half face (button 1)"
        return f"click point {self._next} (1 record, 2 undo, 3 hidden, 4 finish)"

    def feed(self, event: ControlEvent) -> str | None:
        """Take one event; returns a message when a click changed the view."""
        if self.finished:
            return None
        if event.control == "x" and event.kind == "axis":
            self.x = float(event.raw)
        elif event.control == "y" and event.kind == "axis":
            self.y = float(event.raw)
        elif event.kind == "button" and event.pressed:
            return self._click(event.control)
        return None

    def _click(self, button: str) -> str | None:
        if button == RECORD:
            if self.x is None or self.y is None:
                return "no position yet: bring the puck onto the tablet"
            here = (self.x, self.y)
            if len(self._corners) < 2:
                if self._corners and not spans_a_frame(self._corners[0], here):
                    return "frame corner 2 must differ from corner 1 across and down: click it again"
                self._corners.append(here)
                if len(self._corners) == 2:
                    self.frame = (self._corners[0], self._corners[1])
                return f"frame corner {len(self._corners)} at {here[0]:g} {here[1]:g}"
            return self._add(here)
        if button == HIDDEN and len(self._corners) == 2:
            return self._add(None)
        if button == UNDO:
            if self._order:
                number = self._order.pop()
                del self.points[number]
                self._next = number
                return f"undid point {number}"
            if self._corners:
                self._corners.pop()
                self.frame = None
                return f"undid frame corner {len(self._corners) + 1}"
            return "nothing to undo"
        if button == FINISH:
            self.finished = True
            return f"view {self.name} finished with {len(self.points)} points"
        return None

    def _add(self, point: Point | None) -> str:
        number = self._next
        self.points[number] = point
        self._order.append(number)
        self._next += 1
        if point is None:
            return f"point {number} hidden"
        if self._place is None or self.frame is None:
            return f"point {number} at {point[0]:g} {point[1]:g}"
        h, v = self._place(self.frame, point)
        return f"point {number} at {h:.4f} {v:.4f}"
