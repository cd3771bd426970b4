"""The One Euro filter (Casiez, Roussel and Vogel, CHI 2012): jitter away, little lag.

A first-order low-pass filter whose cutoff rises with the speed of the signal: slow moves
are smoothed hard (no jitter at rest), fast moves barely at all (no lag when it matters).
On each sample x at time t, with Te the time since the previous sample:

    dx      = (x - x_hat_prev) / Te                      the raw speed
    dx_hat  = dx_hat_prev + alpha(Te, d_cutoff) (dx - dx_hat_prev)
    fc      = min_cutoff + beta |dx_hat|
    x_hat   = x_hat_prev + alpha(Te, fc) (x - x_hat_prev)
    alpha(Te, fc) = 1 / (1 + tau / Te),   tau = 1 / (2 pi fc)

The filter runs on the samples' own times (a control event's arrival time), never on a
frame clock, so a replay of the same events gives the same numbers. `at(t)` is what the
filter would give if the last sample were repeated at time t: event-driven controls (a
MIDI fader sends nothing while it rests) still settle on their last value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


def alpha(te: float, cutoff: float) -> float:
    """The smoothing factor of a low-pass filter at cutoff (Hz) for a sample period te (s)."""
    tau = 1.0 / (2.0 * math.pi * cutoff)
    return 1.0 / (1.0 + tau / te)


@dataclass(frozen=True)
class OneEuro:
    """A control's One Euro settings, as its mapping entry gives them (`make` a filter of them)."""

    min_cutoff: float = 1.0
    beta: float = 0.0
    d_cutoff: float = 1.0

    def make(self) -> OneEuroFilter:
        return OneEuroFilter(self.min_cutoff, self.beta, self.d_cutoff)


@dataclass
class OneEuroFilter:
    min_cutoff: float = 1.0
    beta: float = 0.0
    d_cutoff: float = 1.0
    x_hat: float | None = None
    dx_hat: float = 0.0
    t_prev: float | None = None
    x_prev: float = 0.0

    def reset(self) -> None:
        """Forget the past: the next sample starts the filter afresh."""
        self.x_hat, self.dx_hat, self.t_prev = None, 0.0, None

    def _step(self, x: float, t: float) -> tuple[float, float]:
        if self.x_hat is None or self.t_prev is None:
            return x, 0.0
        te = t - self.t_prev
        if te <= 0.0:
            return self.x_hat, self.dx_hat   # same instant: the newest sample waits its turn
        dx = (x - self.x_hat) / te
        dx_hat = self.dx_hat + alpha(te, self.d_cutoff) * (dx - self.dx_hat)
        fc = self.min_cutoff + self.beta * abs(dx_hat)
        return self.x_hat + alpha(te, fc) * (x - self.x_hat), dx_hat

    def __call__(self, x: float, t: float) -> float:
        """Filter sample x taken at time t (seconds); returns the filtered value."""
        if self.t_prev is not None and t <= self.t_prev and self.x_hat is not None:
            # two samples at one instant: keep the state, remember the newer sample
            self.x_prev = x
            return self.x_hat
        self.x_hat, self.dx_hat = self._step(x, t)
        self.t_prev, self.x_prev = t, x
        return self.x_hat

    def at(self, t: float) -> float | None:
        """The filtered value at time t >= the last sample's, the last sample held (no state change)."""
        if self.x_hat is None or self.t_prev is None:
            return None
        if t <= self.t_prev:
            return self.x_hat
        return self._step(self.x_prev, t)[0]


@dataclass
class NoFilter:
    """filter = "none": the control's value as it came."""

    x_prev: float | None = None

    def reset(self) -> None:
        self.x_prev = None

    def __call__(self, x: float, t: float) -> float:
        self.x_prev = x
        return x

    def at(self, t: float) -> float | None:
        return self.x_prev
