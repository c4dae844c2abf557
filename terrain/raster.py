"""Real terrain: a raster (GeoTIFF or any format rasterio opens) brought into the scenario's ENU
frame and resampled onto its grid.

``raster_heights(path, box, spec)`` reads only ``[terrain] window`` of the raster (all of it by
default), fills its nodata cells and samples it bilinearly at every node of the scenario's grid
(``terrain.heightfield.grid_axes``): each node's ENU (x, y) goes to WGS84 (``terrain.geo``),
then into the raster's CRS (projected or geographic, through pyproj), then to a fractional pixel
through the raster's affine transform; pixel values sit at the pixel centres. So any CRS lands
on the same metric surface, and the grid's ``resolution`` is the resampling.

``raster_origin(path, window)`` is the default ``[world] origin``: the south-west corner of the
window's bounds, at alt 0 (z is then the height in the raster's datum), with the vertical
datum the raster's CRS names (``None`` when it names none: heights as stored).

Refused, with one line naming the file and the key (``ScenarioError``): a file rasterio cannot
open, a raster without a CRS, a window outside the raster or of more than ``CELLS_MAX`` cells,
more than ``nodata_max`` of the window nodata (all of it included), a height outside the Earth's
relief (``terrain.relief``, after the fill), a box reaching outside the window. Nodata cells (the raster's nodata value, NaN) are filled with the value of their nearest
valid cell (Euclidean distance in pixels, ``scipy.ndimage.distance_transform_edt``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contract.errors import ScenarioError
from contract.world import GeoOrigin, TerrainSpec, WorldBox

from .geo import WGS84, to_geodetic, transformer
from .heightfield import grid_axes
from .relief import check_relief

__all__ = ["CELLS_MAX", "fill_nodata", "is_raster", "raster_heights", "raster_origin"]

CELLS_MAX = 50_000_000  # cells of one window read (400 MB as float64): larger needs a window
_KEY_PATH, _KEY_WINDOW, _KEY_NODATA = "[terrain] path", "[terrain] window", "[terrain] nodata_max"


def is_raster(path: str | Path) -> bool:
    """Whether ``path`` is read through rasterio (anything but a ``.npy`` array)."""
    return Path(path).suffix.lower() != ".npy"


def _open(path: Path):
    import rasterio
    from rasterio.errors import RasterioIOError

    if not path.exists():
        raise ScenarioError(f"no such file {str(path)!r}", key=_KEY_PATH)
    try:
        src = rasterio.open(path)
    except RasterioIOError:
        raise ScenarioError(
            f"{str(path)!r} is not a raster rasterio can open (nor a .npy array)", key=_KEY_PATH
        ) from None
    if src.crs is None:
        src.close()
        raise ScenarioError(
            f"{str(path)!r} has no coordinate reference system (CRS): its cells cannot be "
            "placed on the Earth; give it one (e.g. gdal_edit.py -a_srs EPSG:...) or use a .npy",
            key=_KEY_PATH,
        )
    return src


def _window(src, window: tuple[int, int, int, int] | None, path: Path):
    from rasterio.windows import Window

    if window is None:
        col, row, width, height = 0, 0, src.width, src.height
    else:
        col, row, width, height = window
        if width < 2 or height < 2 or col + width > src.width or row + height > src.height:
            raise ScenarioError(
                f"[{col}, {row}, {width}, {height}] (col_off, row_off, width, height) is not a "
                f"window of at least 2 x 2 pixels inside {str(path)!r} ({src.width} x "
                f"{src.height} pixels)",
                key=_KEY_WINDOW,
            )
    if width * height > CELLS_MAX:
        raise ScenarioError(
            f"{str(path)!r}: {width} x {height} = {width * height:,} cells to read, more than "
            f"{CELLS_MAX:,}: pick a part with [terrain] window = [col_off, row_off, width, height]",
            key=_KEY_WINDOW if window is not None else _KEY_PATH,
        )
    return Window(col, row, width, height)


def _datum(crs) -> str | None:
    """The vertical datum a (compound) CRS names, e.g. "EGM96 height"; None when it names none."""
    from pyproj import CRS

    pcrs = CRS.from_user_input(crs.to_wkt())
    for sub in pcrs.sub_crs_list or [pcrs]:
        if sub.is_vertical:
            return sub.name
    if pcrs.is_geographic and len(pcrs.axis_info) == 3:  # ellipsoidal heights (EPSG:4979)
        return f"{pcrs.ellipsoid.name} ellipsoid" if pcrs.ellipsoid else "ellipsoidal height"
    return None


def _horizontal_wkt(crs) -> str:
    from pyproj import CRS

    pcrs = CRS.from_user_input(crs.to_wkt())
    subs = [s for s in pcrs.sub_crs_list or [] if not s.is_vertical]
    if subs:
        return subs[0].to_wkt()
    if pcrs.is_geographic and len(pcrs.axis_info) == 3:
        return pcrs.geodetic_crs.to_2d().to_wkt()
    return pcrs.to_wkt()


def raster_origin(path: str | Path, window: tuple[int, int, int, int] | None = None) -> GeoOrigin:
    """The default ``[world] origin`` of a raster: the south-west corner of its window's bounds,
    alt 0, the raster's vertical datum."""
    from rasterio.windows import bounds

    path = Path(path)
    with _open(path) as src:
        win = _window(src, window, path)
        left, bottom, right, top = bounds(win, src.transform)
        # The south-west corner in the raster's CRS, to WGS84 (for a rotated or projected raster
        # the corner of its bounding box).
        corners_x = np.array([left, left, right, right])
        corners_y = np.array([bottom, top, bottom, top])
        lon, lat = transformer(_horizontal_wkt(src.crs), WGS84).transform(corners_x, corners_y)
        lat, lon = np.asarray(lat), np.asarray(lon)
        return GeoOrigin(lat=float(lat.min()), lon=float(lon.min()), alt=0.0, datum=_datum(src.crs))


def fill_nodata(z: np.ndarray, valid: np.ndarray, nodata_max: float, what: str) -> np.ndarray:
    """``z`` (rows, cols) with every invalid cell set to its nearest valid cell's value.

    Raises ``ScenarioError`` when the invalid share exceeds ``nodata_max`` (or all are invalid).
    """
    from scipy.ndimage import distance_transform_edt

    share = 1.0 - float(valid.mean())
    if not valid.any():
        raise ScenarioError(f"{what}: every cell is nodata", key=_KEY_PATH)
    if share > nodata_max:
        raise ScenarioError(
            f"{what}: {100 * share:.3g} % of the cells are nodata, more than nodata_max = "
            f"{nodata_max:g} ({100 * nodata_max:g} %)",
            key=_KEY_NODATA,
        )
    if share == 0.0:
        return z
    _, (rows, cols) = distance_transform_edt(~valid, return_indices=True)
    return z[rows, cols]


def read_window(path: Path, spec: TerrainSpec):
    """(heights (rows, cols) m with nodata filled, affine transform of the window, CRS WKT)."""
    with _open(path) as src:
        win = _window(src, spec.window, path)
        band = src.read(1, window=win, masked=True)
        transform = src.window_transform(win)
        crs = _horizontal_wkt(src.crs)
    z = np.asarray(band.filled(np.nan) if band.dtype.kind == "f" else band.data, dtype=float)
    valid = ~np.ma.getmaskarray(band) & np.isfinite(z)
    what = f"{str(path)!r}" + ("" if spec.window is None else f" (window {list(spec.window)})")
    return check_relief(fill_nodata(z, valid, spec.nodata_max, what), what), transform, crs


def raster_heights(
    path: str | Path, box: WorldBox, spec: TerrainSpec, origin: GeoOrigin
) -> np.ndarray:
    """(ny, nx) m: the raster's heights at every node of the grid over ``box``, in the frame of
    ``origin`` (z = height in the datum - origin.alt). See the module docstring."""
    from scipy.ndimage import map_coordinates

    path = Path(path)
    z, transform, crs = read_window(path, spec)
    gx, gy = grid_axes(box, spec.resolution)
    mx, my = np.meshgrid(gx, gy)
    geo = to_geodetic(origin, np.stack([mx, my, np.zeros_like(mx)], axis=-1))
    sx, sy = transformer(WGS84, crs).transform(geo[..., 1], geo[..., 0])
    inv = ~transform
    sx, sy = np.asarray(sx), np.asarray(sy)
    col, row = inv.a * sx + inv.b * sy + inv.c, inv.d * sx + inv.e * sy + inv.f
    # Pixel values sit at pixel centres: fractional index = pixel coordinate - 0.5.
    ci, ri = col - 0.5, row - 0.5
    rows, cols = z.shape
    slack = 1e-6
    outside = (ci < -slack) | (ci > cols - 1 + slack) | (ri < -slack) | (ri > rows - 1 + slack)
    if outside.any():
        j, i = np.argwhere(outside)[0]
        raise ScenarioError(
            f"the box reaches outside the raster {str(path)!r}"
            + ("" if spec.window is None else f" window {list(spec.window)}")
            + f" (first at x = {gx[i]:.0f} m, y = {gy[j]:.0f} m; the raster's cell centres "
            f"span it, from the origin {origin.lat:.6f}, {origin.lon:.6f})",
            key="[world] x",
        )
    heights = map_coordinates(
        z, [np.clip(ri, 0, rows - 1), np.clip(ci, 0, cols - 1)], order=1, mode="nearest"
    )
    return heights - origin.alt
