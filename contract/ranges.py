"""The physical range of every numeric scenario key, declared once, beside the key's unit.

Every int, float or list-of-numbers field of the schema carries ``metadata={"range": R}``, R a
``Range``: the key's unit, its lowest and highest values (``ge`` or ``gt``, ``le`` or ``lt``)
and the reason for them. A fixed-length list may give one ``Range`` per element (a start's
east and north are coordinates, its up a height). The reader checks the range of each value
(``contract.convert``), ``docs/scenario.md`` shows it (``scripts/scenario_reference.py``), and
``tests/test_ranges.py`` fails on a numeric field without one.

The bounds are absolute: what no atmosphere, airframe or Earth-bound frame has (a wind of
1e300 m/s, a 100 s control period), never what one airframe can fly (that is the quadrotor's
pre-flight check). The shared ones are below, each with its reason; a key's own is written
beside its field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = [
    "HEIGHT_HIGH",
    "HEIGHT_LOW",
    "MAX_LENGTH",
    "PURE_UNITS",
    "SURFACE_HIGH",
    "SURFACE_LOW",
    "Range",
    "number_text",
    "value_text",
]

# m: a local ENU frame reaches at most a quarter of the Earth's circumference (4.0e7 m) from its
# origin: every coordinate and length of the geometry is at most this in size.
MAX_LENGTH = 1.0e7
# m: the Earth's surface, from the deepest ocean floor (Challenger Deep, -10935 m: a DEM with
# bathymetry holds it) to the highest summit (Everest, 8849 m), both rounded outwards
SURFACE_LOW, SURFACE_HIGH = -11000.0, 9000.0
# m: heights of the frame: the surface and 3 km of flight above its highest summit
HEIGHT_LOW, HEIGHT_HIGH = SURFACE_LOW, SURFACE_HIGH + 3000.0
# units of a pure number: a refusal writes the value without a unit
PURE_UNITS = ("-", "count", "fraction", "factor", "ratio")


def number_text(v: float) -> str:
    """A bound as the messages and the reference write it, exactly: ``1e7``, ``0.01``, ``-120``,
    ``2147483647``."""
    if isinstance(v, int) and not isinstance(v, bool):
        power = round(math.log10(abs(v))) if v else 0
        return f"{'-' if v < 0 else ''}1e{power}" if abs(v) == 10**power >= 10**5 else str(v)
    if v.is_integer() and abs(v) < 1e5:
        return str(int(v))
    if v.is_integer():
        mantissa, exp = f"{v:.15e}".split("e")
        text = f"{mantissa.rstrip('0').rstrip('.')}e{int(exp)}"
        return text if float(text) == v else repr(v)
    text = repr(v)
    if "e" in text:
        mantissa, exp = text.split("e")
        text = f"{mantissa}e{int(exp)}"
    return text


def value_text(v: Any) -> str:
    """A value as a refusal writes it; an integer too long to print is described instead."""
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) >= 10**18:
        digits = math.floor(v.bit_length() * math.log10(2)) + 1
        return f"an integer of about {digits} digits"
    if isinstance(v, float | int) and not isinstance(v, bool):
        text = (
            f"{v:.6g}"  # 1e+300, 100; but a value just beyond a bound in full: 0.10000000000000002
        )
        return text if float(text) == v else repr(v)
    return repr(v)


@dataclass(frozen=True)
class Range:
    """One key's range: ``ge``/``gt`` ... ``le``/``lt`` in ``unit``, for the reason ``why``."""

    unit: str  # the key's unit (docs/scenario.md's unit column; PURE_UNITS: a pure number)
    why: str  # the reason for the bounds, as the refusal gives it
    ge: float | None = None  # the lowest value allowed ...
    gt: float | None = None  # ... or the bound every value lies above
    le: float | None = None  # the highest value allowed ...
    lt: float | None = None  # ... or the bound every value lies below

    def __post_init__(self) -> None:
        if (self.ge is None) == (self.gt is None) or (self.le is None) == (self.lt is None):
            raise TypeError(f"a Range needs one of ge, gt and one of le, lt: {self}")
        if not self.low < self.high:
            raise TypeError(f"a Range needs low < high: {self}")

    @property
    def low(self) -> float:
        return self.ge if self.ge is not None else self.gt

    @property
    def high(self) -> float:
        return self.le if self.le is not None else self.lt

    def holds(self, v: float) -> bool:
        low = v >= self.ge if self.ge is not None else v > self.gt
        return bool(low and (v <= self.le if self.le is not None else v < self.high))

    def text(self, name: str = "x") -> str:
        """``0 < name <= 0.1``: the bounds, each with its comparison."""
        lo = "<=" if self.ge is not None else "<"
        hi = "<=" if self.le is not None else "<"
        return f"{number_text(self.low)} {lo} {name} {hi} {number_text(self.high)}"

    def refusal(self, value: Any, name: str) -> str:
        """The problem of a refusal: the value, the range with its unit, the reason."""
        unit = "" if self.unit in PURE_UNITS else f" {self.unit}"
        return f"{value_text(value)}{unit} is outside the physical range {self.text(name)}{unit} ({self.why})"


_FRAME = "a local frame reaches at most 1e7 m, a quarter of the Earth's circumference"
_RELIEF = "the Earth's relief: the deepest ocean floor (-10935 m) to 3 km above Everest (8849 m)"
_TIME = "a multirotor flies for hours; a mission of 1e6 s (11.6 days) is none"
_WIND = "the strongest surface gust measured is 113 m/s"

# m, an east or north coordinate (or an offset of them) in the local frame
COORD = Range("m", _FRAME, ge=-MAX_LENGTH, le=MAX_LENGTH)
# m, a length that must be positive: a radius, a spacing, a grid's cell, a tolerance
LENGTH = Range("m", _FRAME, gt=0.0, le=MAX_LENGTH)
# m, a length that may be 0: a margin, a clearance band, a jitter
DISTANCE = Range("m", _FRAME, ge=0.0, le=MAX_LENGTH)
# m, a height (up) in the local frame: the box's z, a start's or the target's up, a zone's z
HEIGHT = Range("m", _RELIEF, ge=HEIGHT_LOW, le=HEIGHT_HIGH)
# m, a difference of heights: a bump (negative: a valley), at most the whole span of HEIGHT
RELIEF = Range(
    "m",
    "no bump spans more than the Earth's relief with flight above it (23000 m)",
    ge=HEIGHT_LOW - HEIGHT_HIGH,
    le=HEIGHT_HIGH - HEIGHT_LOW,
)
# s, a duration of the mission: its longest time, a hold, a horizon, a time constant
DURATION = Range("s", _TIME, gt=0.0, le=1.0e6)
# s, as DURATION, where 0 is allowed (a hold of none, a filter switched off)
WAIT = Range("s", _TIME, ge=0.0, le=1.0e6)
# fraction, a share of a whole
FRACTION = Range("fraction", "a share of the whole, 0 ... 1", ge=0.0, le=1.0)
# m/s, a speed of the vehicle (a limit, a threshold)
SPEED = Range("m/s", "no multirotor flies 200 m/s (720 km/h)", gt=0.0, le=200.0)
# m/s^2, an acceleration of the vehicle
ACCEL = Range(
    "m/s^2",
    "30 g: beyond every multirotor's thrust (racing quadrotors' thrust is under 20 weights)",
    gt=0.0,
    le=300.0,
)
# m/s, a steady wind's component or speed
WIND = Range("m/s", _WIND, ge=-120.0, le=120.0)
WIND_SPEED = Range("m/s", _WIND, ge=0.0, le=120.0)
# m/s, the rms of each gust axis
GUST = Range(
    "m/s",
    "at 50 m/s rms a 2.3-sigma gust already passes the strongest measured, 113 m/s",
    ge=0.0,
    le=50.0,
)
# fraction, an error of the true airframe's value against the nominal one: true = (1 + e) nominal
ERROR = Range(
    "fraction", "an error beyond +100 % (or of -100 %) is another airframe", gt=-1.0, le=1.0
)
# Sensing noise (std per axis) and latency
NOISE_POSITION = Range(
    "m", "an unaided GNSS errs by metres; 100 m is no position fix", ge=0.0, le=100.0
)
NOISE_VELOCITY = Range("m/s", "a velocity error of 50 m/s is no velocity fix", ge=0.0, le=50.0)
NOISE_ATTITUDE = Range("rad", "an angle errs by at most half a turn", ge=0.0, le=math.pi)
NOISE_RATE = Range(
    "rad/s", "gyroscopes of multirotors read up to 35 rad/s (2000 deg/s)", ge=0.0, le=100.0
)
LATENCY = Range("s", "a state 10 s old is no state to fly on", ge=0.0, le=10.0)
# count, a ceiling of [caps] on the work of a stage
WORK = Range(
    "count", "1e15 steps are months of a core's work: a ceiling above is none", gt=0.0, le=1e15
)
