"""Parameters of the world: the planning box, the terrain and the no-fly zones.

Pure data, validated once by the scenario loader (``contract.scenario``). Frame: world ENU,
metres. Nothing here computes; see ``terrain.heightfield``, ``terrain.zones``, ``terrain.world``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from .ranges import COORD, FRACTION, HEIGHT, LENGTH, RELIEF, Range

# px: a raster's width and height are 32-bit integers (GDAL's), so is any window of it
PIXELS = Range("px", "a raster's size is a 32-bit integer", ge=0, le=2**31 - 1)
_BUMPS = "a million bumps: more hills than a 16-million-node grid tells apart"
# m: the height above the surface the UAVs keep, at most the whole span of HEIGHT
CLEARANCE = Range("m", RELIEF.why, ge=0.0, le=RELIEF.high)


@dataclass(frozen=True)
class GeoOrigin:
    """``[world] origin``: where the local ENU frame's (0, 0, 0) lies on the Earth (WGS84).

    x, y of the frame are the azimuthal equidistant projection about (lat, lon) (east and north,
    metres, see ``terrain.geo``); z is the height in ``datum`` minus ``alt``. ``datum`` names
    the vertical datum of the heights (a raster's own, recorded when the raster says it; absent
    when unknown: heights as the DEM stores them).
    """

    # WGS84 latitude
    lat: float = field(metadata={"range": Range("deg", "a latitude", ge=-90.0, le=90.0)})
    # WGS84 longitude
    lon: float = field(metadata={"range": Range("deg", "a longitude", ge=-180.0, le=180.0)})
    alt: float = field(default=0.0, metadata={"range": HEIGHT})  # the height of z = 0 in the datum
    # -, the heights' vertical datum, e.g. "EGM96 height"; None: unknown (heights as stored)
    datum: str | None = None


@dataclass(frozen=True)
class WorldBox:
    """The planning box; leaving it is a planner failure."""

    # the box's [min, max] east
    x: tuple[float, float] = field(metadata={"range": COORD, "ordered": True})
    # the box's [min, max] north
    y: tuple[float, float] = field(metadata={"range": COORD, "ordered": True})
    # the box's [min, max] up
    z: tuple[float, float] = field(metadata={"range": HEIGHT, "ordered": True})
    # the frame's place on the Earth; None: not geo-referenced (a raster terrain then puts it at
    # the south-west corner of the raster, or of its window, at alt 0: see terrain.raster)
    origin: GeoOrigin | None = None

    @property
    def lo(self) -> tuple[float, float, float]:
        return (self.x[0], self.y[0], self.z[0])

    @property
    def hi(self) -> tuple[float, float, float]:
        return (self.x[1], self.y[1], self.z[1])


@dataclass(frozen=True)
class Peak:
    """One Gaussian bump: height * exp(-((x - x0)^2 + (y - y0)^2) / (2 sigma^2))."""

    x: float = field(metadata={"range": COORD})  # the bump's centre, east
    y: float = field(metadata={"range": COORD})  # the bump's centre, north
    # the bump's height above base (negative: a valley)
    height: float = field(metadata={"range": RELIEF})
    sigma: float = field(metadata={"range": LENGTH})  # standard deviation of the bump


@dataclass(frozen=True)
class TerrainSpec:
    """``[terrain]``: the surface under the box.

    kind "flat": z = base everywhere. kind "peaks": z = base + sum of Gaussian bumps, listed in
    ``peaks`` or, when ``peaks`` is absent, ``count`` bumps drawn from the scenario seed (centres
    uniform in the box, height and sigma uniform in their ranges). kind "file": a 2-D ``.npy``
    array of heights (rows along y) spanning the box, resampled onto the grid; or any raster
    rasterio opens (GeoTIFF, ...) with a CRS, brought into the ENU frame of ``[world] origin``
    (``terrain.raster``): ``window`` picks a part of it, nodata cells are filled from their
    nearest valid neighbour unless more than ``nodata_max`` of the window's cells are nodata.
    """

    # the surface: a plane at base, Gaussian peaks on it, or heights read from path
    kind: Literal["flat", "peaks", "file"] = "flat"
    # the spacing of the height grid's samples; at most half the box's shorter side
    resolution: float = field(default=25.0, metadata={"range": LENGTH})
    # lowest allowed height above the surface
    clearance: float = field(default=30.0, metadata={"range": CLEARANCE})
    # the height of the flat surface / the plane the peaks stand on
    base: float = field(default=0.0, metadata={"range": HEIGHT})
    # the bumps, listed (kind = "peaks" only); None: count bumps drawn from the seed
    peaks: tuple[Peak, ...] | None = None
    # bumps drawn when peaks is absent ([caps] terrain_work bounds their cost)
    count: int = field(default=12, metadata={"range": Range("count", _BUMPS, ge=0, le=10**6)})
    # [low, high] of the drawn bumps' heights (drawn uniformly)
    height: tuple[float, float] = field(
        default=(200.0, 900.0), metadata={"range": RELIEF, "ordered": True}
    )
    # [low, high] of the drawn bumps' sigmas (drawn uniformly)
    sigma: tuple[float, float] = field(
        default=(150.0, 500.0), metadata={"range": LENGTH, "ordered": True}
    )
    # -, kind = "file" only (and needed there): a .npy or raster file, relative to the scenario's
    # folder
    path: str | None = None
    # kind = "file", a raster: the part read, [col_off, row_off, width, height] (rasterio's
    # Window; row 0 is the raster's first row, its north edge for a north-up raster); None: all
    window: tuple[int, int, int, int] | None = field(default=None, metadata={"range": PIXELS})
    # the share of the window's cells that may be nodata (filled from their nearest valid
    # cell); a raster with more is refused
    nodata_max: float = field(default=0.05, metadata={"range": FRACTION})


@dataclass(frozen=True)
class Zone:
    """``[[zones]]``: a no-fly zone.

    "radar": a dome (upper half ball) of ``radius`` standing on the terrain height at ``center``.
    "weather": a vertical cylinder of ``radius`` around ``center`` from z[0] to z[1].
    """

    kind: Literal["radar", "weather"]  # a dome standing on the terrain, or a cylinder
    # [east, north] of the dome's or the cylinder's axis
    center: tuple[float, float] = field(metadata={"range": COORD})
    radius: float = field(metadata={"range": LENGTH})  # radius of the dome or the cylinder
    # [bottom, top] of a weather cylinder (needed there; a radar dome takes none)
    z: tuple[float, float] | None = field(default=None, metadata={"range": HEIGHT, "ordered": True})
