"""A simulated OpenFace FeatureExtraction run: a scenario written as the CSV it appends to.

The simulator writes the header (``frame, face_id, timestamp, confidence, success``, the
gaze angles, the head rotation, the sorted ``AUxx_r`` then ``AUxx_c`` columns) into a
fresh file, then appends one row per frame at ``rate`` (30, a webcam's) in real time,
flushing each, while the real driver follows the file (``follow=1``) as it would
follow OpenFace. Scenario controls are the driver's: ``openface:AU12_r`` (0..1, written
on OpenFace's 0..5 scale), ``openface:AU28_c``, ``openface:gaze_angle_x`` ...,
``openface:confidence`` (default 0.98). Faults: ``noise`` appends a line of garbage,
``drop`` loses rows, ``unplug FROM TO`` loses the face (rows with success 0 and
confidence 0). ``spaces=1`` writes the leading-space column names of older versions.

``sim+openface://?scenario=FILE.scn[&rate=30][&spaces=1][&realtime=1]`` opens the driver.
"""
from __future__ import annotations

import random
import shutil
import tempfile
import threading
from pathlib import Path

from devices.openface import ANGLES, INTENSITY_AUS, INTENSITY_MAX, PRESENCE_AUS, PREFIX, OpenFaceDevice, _confidence
from devices.url import DeviceURL
from sim.pacing import paced
from sim.scenario import Scenario, scenario_for
from sim.simulator import attach_simulator

DEFAULT_RATE = 30.0
COLUMNS = (["frame", "face_id", "timestamp", "confidence", "success", *ANGLES]
           + [f"{au}_r" for au in INTENSITY_AUS] + [f"{au}_c" for au in PRESENCE_AUS])


def header(spaces: bool = False) -> str:
    return (", " if spaces else ",").join(COLUMNS) + "\n"


def row(frame: int, t: float, values: dict[str, float], lost: bool = False) -> str:
    """One CSV row of the scenario's values at `t` (a lost face: success 0, confidence 0)."""
    fields = [str(frame + 1), "0", f"{t:.3f}", "0" if lost else f"{values.get(PREFIX + 'confidence', 0.98):.2f}",
              "0" if lost else "1"]
    fields += [f"{values.get(PREFIX + name, 0.0):.4f}" for name in ANGLES]
    fields += [f"{INTENSITY_MAX * values.get(f'{PREFIX}{au}_r', 0.0):.2f}" for au in INTENSITY_AUS]
    fields += ["1" if values.get(f"{PREFIX}{au}_c", 0.0) >= 0.5 else "0" for au in PRESENCE_AUS]
    return ",".join(fields) + "\n"


class SimulatedOpenFace:
    """Appends a scenario's rows to `path` in real time, from `start()`."""

    def __init__(self, scenario: Scenario, rate: float = DEFAULT_RATE, *, spaces: bool = False,
                 directory: str | None = None):
        self.scenario = scenario
        self.rate = rate
        self._dir = tempfile.mkdtemp(prefix="faces-sim-openface-", dir=directory)
        self.path = Path(self._dir) / "take.csv"
        with open(self.path, "w", encoding="utf-8") as f:
            f.write(header(spaces))
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.finished = threading.Event()
        #: rows written (including garbage lines)
        self.rows = 0

    @property
    def playable(self) -> set[str]:
        return ({PREFIX + n for n in ANGLES} | {f"{PREFIX}{au}_r" for au in INTENSITY_AUS}
                | {f"{PREFIX}{au}_c" for au in PRESENCE_AUS} | {PREFIX + "confidence"})

    def lines(self):
        drop, frame = 0, 0
        for sample in self.scenario.sample(self.rate):
            out = []
            for fault in sample.faults:
                if fault.kind == "noise":
                    rng = random.Random(fault.seed)
                    out.append("".join(rng.choice("0123456789,.;x ") for _ in range(fault.count)) + "\n")
                elif fault.kind == "drop":
                    drop += fault.count
            if drop:
                drop -= 1
            else:
                out.append(row(frame, sample.t, sample.values, self.scenario.unplugged(sample.t)))
            frame += 1
            yield sample.t, out

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._play, name="simulated OpenFace", daemon=True)
            self._thread.start()

    def _play(self) -> None:
        with open(self.path, "a", encoding="utf-8") as f:
            for _, lines in paced(self.lines(), self._stop, tick=0.05):
                for line in lines:
                    # a row is written in two parts, as a writer's buffer may split it
                    half = len(line) // 2
                    f.write(line[:half])
                    f.flush()
                    f.write(line[half:])
                    f.flush()
                    self.rows += 1
        if not self._stop.is_set():
            self.finished.set()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        shutil.rmtree(self._dir, ignore_errors=True)


def open_url(url: DeviceURL) -> OpenFaceDevice:
    """``sim+openface://?scenario=FILE.scn&rate=30&spaces=1&realtime=1&confidence=0.7&log=FILE``."""
    url.check_options(["scenario", "rate", "spaces", "realtime", "confidence", "log"])
    scenario = scenario_for(url)
    rate = url.get_float("rate", DEFAULT_RATE, minimum=1.0, maximum=240.0) or DEFAULT_RATE
    simulated = SimulatedOpenFace(scenario, rate, spaces=bool(url.get_bool("spaces", False)))
    device = OpenFaceDevice(url.text, simulated.path, follow=True, realtime=bool(url.get_bool("realtime", False)),
                            confidence=_confidence(url), raw_log=url.raw_log, after_open=simulated.start)
    attach_simulator(device, simulated)
    return device
