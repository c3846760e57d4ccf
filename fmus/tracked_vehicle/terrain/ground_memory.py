"""The ground memory: rut, compaction and soil shear kept in a sparse tiled field.

:class:`GroundMemory` owns the arrays of a :class:`~.memory_kernel.GroundField` (the compiled
functions read and write them, see :mod:`.memory_kernel`): it allocates tiles within a memory
budget (checked before every allocation), grows the pool between steps, copies the field
exactly (FMU state), and writes and reads it as bytes and as ``ground_state.npz``.

Numerical choices (cell side, budget, pool margin) come from ``data/ground_memory.toml``.
"""

from __future__ import annotations

import io
import math
import struct
import tomllib
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataFileError, ParameterError
from .memory_kernel import (
    C_OVERFLOW,
    C_TILES,
    EMPTY,
    FIELD_NAMES,
    G_DEPTH_MAX,
    G_RUT,
    M_CELL,
    M_INV_CELL,
    N_COUNTERS,
    N_FIELDS,
    N_META,
    TILE,
    GroundField,
    clear_shear,
    missing_tiles_near,
    read_many,
    rehash,
    rut_band_mean_of,
    rut_profile_of,
    write_many,
)
from .rut_outputs import RUT_BAND, RUT_GAP, RUT_WIDTH_SHARE

DATA_FILE = Path(__file__).resolve().parents[1] / "data" / "ground_memory.toml"
FORMAT_VERSION = 1
#: ``shear_memory`` settings: the ground remembers (default), or the paper's per-contact ground
SHEAR_MEMORY = ("soil", "per_contact")
_MAGIC = b"GRNDMEM1"
_HEADER = struct.Struct("<8sdqqq")  # magic, cell side, tile cells, fields, tiles
TILE_BYTES = TILE * TILE * N_FIELDS * 4 + 2 * 8  # float32 values + the tile's two indices


@dataclass(frozen=True)
class MemorySettings:
    """Numerical settings of the ground memory (from ``data/ground_memory.toml``).

    Parameters
    ----------
    cell : float
        Cell side [m].
    max_bytes : int
        Largest size of the tile pool [bytes].
    initial_tiles : int
        Tiles allocated at the start.
    margin : int
        Free tiles kept before every step.
    """

    cell: float
    max_bytes: int
    initial_tiles: int
    margin: int

    @property
    def max_tiles(self) -> int:
        """Tiles the budget allows."""
        return max(1, self.max_bytes // TILE_BYTES)


def default_settings(cell: float | None = None) -> MemorySettings:
    """Settings from the data file, optionally with another cell side [m]."""
    with DATA_FILE.open("rb") as f:
        data = tomllib.load(f)
    side = float(data["cell_m"] if cell is None else cell)
    if not (math.isfinite(side) and 1.0e-3 <= side <= 1.0):
        raise ParameterError("ground memory", "cell_m", f"must be in [0.001, 1] m, got {side!r}")
    return MemorySettings(cell=side, max_bytes=int(float(data["max_memory_MiB"]) * 2**20),
                          initial_tiles=int(data["initial_tiles"]),
                          margin=int(data["free_tiles_margin"]))


def _table_size(capacity: int) -> int:
    return 1 << max(4, int(2 * capacity - 1).bit_length())


def _empty_field(cell: float, capacity: int) -> GroundField:
    size = _table_size(capacity)
    meta = np.zeros(N_META)
    meta[M_CELL] = cell
    meta[M_INV_CELL] = 1.0 / cell
    return GroundField(meta=meta, keys=np.full(size, EMPTY, dtype=np.int64),
                       slots=np.zeros(size, dtype=np.int64),
                       coords=np.zeros((capacity, 2), dtype=np.int64),
                       cells=np.zeros((capacity, TILE, TILE, N_FIELDS), dtype=np.float32),
                       count=np.zeros(N_COUNTERS, dtype=np.int64))


class GroundMemory:
    """A sparse ground field over the ground the tracks touch.

    Parameters
    ----------
    settings : MemorySettings, optional
        Cell side and budget; the data file's by default.
    """

    def __init__(self, settings: MemorySettings | None = None) -> None:
        self.settings = settings or default_settings()
        self.field = _empty_field(self.settings.cell,
                                  min(self.settings.initial_tiles, self.settings.max_tiles))

    # --- size -----------------------------------------------------------------------------
    @property
    def cell(self) -> float:
        """Cell side [m]."""
        return float(self.field.meta[M_CELL])

    @property
    def n_tiles(self) -> int:
        """Tiles in use."""
        return int(self.field.count[C_TILES])

    @property
    def nbytes(self) -> int:
        """Bytes held by the arrays (pool, table, counters)."""
        return int(sum(a.nbytes for a in self.field))

    def _grow(self, capacity: int) -> None:
        if capacity > self.settings.max_tiles:
            raise ParameterError(
                "ground memory", "max_memory_MiB",
                f"the ground driven over needs {capacity} tiles of {TILE_BYTES} bytes "
                f"({capacity * TILE_BYTES / 2**20:.0f} MiB), more than the budget of "
                f"{self.settings.max_bytes / 2**20:.0f} MiB; raise max_memory_MiB in "
                f"{DATA_FILE.name} or drive a shorter run")
        old = self.field
        new = _empty_field(self.cell, capacity)
        n = self.n_tiles
        new.coords[:n] = old.coords[:n]
        new.cells[:n] = old.cells[:n]
        new.count[:] = old.count
        rehash(new, new.keys, new.slots)
        self.field = new

    def ensure_margin(self) -> bool:
        """Grow the pool so that at least ``margin`` tiles are free; True if it grew.

        Raises
        ------
        ParameterError
            When the budget does not allow it.
        """
        free = self.field.coords.shape[0] - self.n_tiles
        if free >= self.settings.margin:
            return False
        want = max(2 * self.field.coords.shape[0], self.n_tiles + 2 * self.settings.margin)
        want = min(want, self.settings.max_tiles)
        if want - self.n_tiles < 1:
            self._grow(self.n_tiles + self.settings.margin)  # raises: over budget
        self._grow(want)
        return True

    def ensure_room(self, reach: float) -> bool:
        """Keep enough free tiles for both tracks of a vehicle to drive ``reach`` [m] over
        fresh ground (one step), with the pool's margin on top; True if the pool grew.

        Raises
        ------
        ParameterError
            When the budget does not allow it.
        """
        return self.keep_free(6 * (math.ceil(max(reach, 0.0) / (TILE * self.cell)) + 1))

    def ensure_room_near(self, points: np.ndarray, rows: tuple[slice, ...],
                         grow: float) -> bool:
        """Keep free every tile not made yet that a write near the points could create, and
        at least the pool's margin; True if the pool grew.

        Parameters
        ----------
        points : numpy.ndarray
            float [n, >= 2]: world points, x and y first [m].
        rows : tuple of slice
            Groups of rows (contiguous, step 1), one box each (a track's links).
        grow : float
            Every write lies within ``grow`` [m] of its group's box of points.

        Raises
        ------
        ParameterError
            When the budget does not allow it.
        """
        need = sum(int(missing_tiles_near(self.field, points, r.start, r.stop, grow))
                   for r in rows)
        return self.keep_free(need)

    def keep_free(self, need: int) -> bool:
        """Grow the pool so that max(``need``, margin) tiles are free; True if it grew.

        Raises
        ------
        ParameterError
            When the budget does not allow it.
        """
        want = max(need, self.settings.margin)
        cap = self.field.coords.shape[0]
        if cap - self.n_tiles >= want:
            return False
        target = max(2 * cap, self.n_tiles + want)
        if target > self.settings.max_tiles:
            target = (self.settings.max_tiles if self.settings.max_tiles > cap
                      else self.n_tiles + want)  # at the budget: _grow names it
        self._grow(target)
        return True

    def overflowed(self) -> bool:
        """True if a write since the last call found the pool full (and clears the flag)."""
        hit = bool(self.field.count[C_OVERFLOW])
        self.field.count[C_OVERFLOW] = 0
        return hit

    # --- values ---------------------------------------------------------------------------
    def read(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Values at world points [m]: float64[n, 4] (rut, depth_max, jx, jy)."""
        x = np.ascontiguousarray(x, dtype=float).ravel()
        y = np.ascontiguousarray(y, dtype=float).ravel()
        out = np.empty((x.size, N_FIELDS))
        read_many(self.field, x, y, out)
        return out

    def write(self, points: np.ndarray, frames: np.ndarray, sizes: np.ndarray,
              values: np.ndarray, write_shear: bool = True) -> None:
        """Write footprints (see :func:`.memory_kernel.write_footprint`), growing as needed.

        Parameters
        ----------
        points, frames, sizes : float64[n, 2]
            Centres (x, y) [m], unit length directions, half length and half width [m].
        values : float64[n, 4]
            rut [m], depth_max [m], jx, jy [m].
        write_shear : bool
            Replace the stored shear displacement too.
        """
        arrays = [np.ascontiguousarray(a, dtype=float).reshape(-1, w)
                  for a, w in ((points, 2), (frames, 2), (sizes, 2), (values, 4))]
        self.ensure_margin()
        write_many(self.field, *arrays, bool(write_shear))
        while self.overflowed():  # more new ground than the margin in one call: grow, redo
            self._grow(min(2 * self.field.coords.shape[0], self.settings.max_tiles)
                       if self.field.coords.shape[0] < self.settings.max_tiles
                       else self.field.coords.shape[0] + 1)
            write_many(self.field, *arrays, bool(write_shear))

    def clear_shear(self) -> None:
        """Forget the shear displacement (a new passage); rut and compaction stay."""
        clear_shear(self.field)

    def used(self) -> tuple[np.ndarray, np.ndarray]:
        """Tile indices int64[n, 2] and values float32[n, TILE, TILE, 4] of the tiles in use
        (views)."""
        n = self.n_tiles
        return self.field.coords[:n], self.field.cells[:n]

    def rut_grid(self) -> tuple[float, float, np.ndarray]:
        """The rut depth [m] on a dense grid over the tiles in use (for maps).

        Returns
        -------
        x0, y0 : float
            World position of cell (0, 0)'s corner [m].
        grid : float64[nx, ny]
            Rut depth per cell [m] (0 where untouched); grid[i, j] covers
            [x0 + i h, x0 + (i+1) h) × [y0 + j h, ...).
        """
        coords, cells = self.used()
        if coords.shape[0] == 0:
            return 0.0, 0.0, np.zeros((1, 1))
        lo = coords.min(axis=0)
        hi = coords.max(axis=0)
        shape = ((hi - lo + 1) * TILE).astype(int)
        if shape[0] * shape[1] > 50_000_000:
            raise ParameterError("ground memory", "rut map",
                                 f"the driven area spans {shape[0]} x {shape[1]} cells, "
                                 "too large for a dense map")
        grid = np.zeros(tuple(shape))
        for (tx, ty), tile in zip(coords - lo, cells, strict=True):
            grid[tx * TILE:(tx + 1) * TILE, ty * TILE:(ty + 1) * TILE] = tile[:, :, G_RUT]
        return float(lo[0] * TILE * self.cell), float(lo[1] * TILE * self.cell), grid

    def rut_cells(self, min_depth: float = 5e-4) -> np.ndarray:
        """Cells with a rut deeper than ``min_depth`` [m], for display and pose files.

        Returns
        -------
        float32[m, 3]
            Rows (x, y, rut depth) [m]: the world position of each cell's centre and its rut.
        """
        coords, cells = self.used()
        rut = cells[..., G_RUT]
        tile, i, j = np.nonzero(rut > min_depth)
        h = self.cell
        x = (coords[tile, 0] * TILE + i + 0.5) * h
        y = (coords[tile, 1] * TILE + j + 0.5) * h
        return np.column_stack([x, y, rut[tile, i, j]]).astype(np.float32)

    def max_depth(self) -> float:
        """Largest loaded depth anywhere [m]."""
        _, cells = self.used()
        return float(cells[..., G_DEPTH_MAX].max()) if cells.size else 0.0

    # --- exact copies, bytes, files -------------------------------------------------------
    def copy(self) -> GroundMemory:
        """An independent exact copy."""
        other = GroundMemory.__new__(GroundMemory)
        other.settings = self.settings
        other.field = GroundField(*(a.copy() for a in self.field))
        return other

    def to_bytes(self) -> bytes:
        """The field as bytes (tiles in use only); :meth:`from_bytes` restores it exactly."""
        coords, cells = self.used()
        head = _HEADER.pack(_MAGIC, self.cell, TILE, N_FIELDS, coords.shape[0])
        return (head + np.ascontiguousarray(coords, dtype="<i8").tobytes()
                + np.ascontiguousarray(cells, dtype="<f4").tobytes())

    @classmethod
    def from_bytes(cls, data: bytes, settings: MemorySettings | None = None,
                   where: str = "ground state") -> GroundMemory:
        """Rebuild a field from :meth:`to_bytes`; sizes are checked before allocating.

        Raises
        ------
        DataFileError
            Naming ``where``, when the bytes are not a ground state of this build or ask for
            more than the budget.
        """
        if len(data) < _HEADER.size:
            raise DataFileError(where, "too short to be a ground state")
        magic, cell, tile, fields, n = _HEADER.unpack_from(data)
        if magic != _MAGIC or tile != TILE or fields != N_FIELDS:
            raise DataFileError(where, f"not a ground state of this version (tile {tile}, "
                                       f"fields {fields}; expected {TILE}, {N_FIELDS})")
        base = settings or default_settings(cell)
        settings = MemorySettings(cell, base.max_bytes, base.initial_tiles, base.margin)
        return cls._from_arrays(where, settings, n, data[_HEADER.size:])

    @classmethod
    def _from_arrays(cls, where: str, settings: MemorySettings, n: int,
                     payload: bytes) -> GroundMemory:
        if n < 0 or n > settings.max_tiles:
            raise DataFileError(where, f"holds {n} tiles, more than the budget of "
                                       f"{settings.max_tiles} ({settings.max_bytes / 2**20:.0f}"
                                       " MiB, ground_memory.toml max_memory_MiB)")
        expect = n * (16 + TILE * TILE * N_FIELDS * 4)
        if len(payload) != expect:
            raise DataFileError(where, f"{len(payload)} bytes of tiles, expected {expect} "
                                       f"for {n} tiles")
        coords = np.frombuffer(payload, dtype="<i8", count=2 * n).reshape(n, 2)
        cells = np.frombuffer(payload, dtype="<f4", offset=16 * n).reshape(
            n, TILE, TILE, N_FIELDS)
        return cls._from_tiles(where, settings, coords, cells)

    @classmethod
    def _from_tiles(cls, where: str, settings: MemorySettings, coords: np.ndarray,
                    cells: np.ndarray) -> GroundMemory:
        if not np.all(np.isfinite(cells)):
            raise DataFileError(where, "contains NaN or inf values")
        if np.any(cells[..., G_RUT] < 0.0) or np.any(cells[..., G_DEPTH_MAX] < 0.0):
            raise DataFileError(where, "contains a negative rut depth or loaded depth")
        if len({(int(a), int(b)) for a, b in coords}) != coords.shape[0]:
            raise DataFileError(where, "holds the same tile twice")
        mem = cls(MemorySettings(settings.cell, settings.max_bytes,
                                 max(settings.initial_tiles, coords.shape[0]), settings.margin))
        n = coords.shape[0]
        mem.field.coords[:n] = coords
        mem.field.cells[:n] = cells
        mem.field.count[C_TILES] = n
        rehash(mem.field, mem.field.keys, mem.field.slots)
        return mem

    def save(self, path: str | Path) -> Path:
        """Write ``ground_state.npz`` (or ``path``): cell side, tile indices, values."""
        coords, cells = self.used()
        path = Path(path)
        with path.open("wb") as f:
            np.savez_compressed(f, format_version=np.int64(FORMAT_VERSION),
                                cell_m=np.float64(self.cell), tile_cells=np.int64(TILE),
                                fields=np.array(FIELD_NAMES), tile_index=coords.copy(),
                                values=cells.copy())
        return path

    @classmethod
    def load(cls, path: str | Path, settings: MemorySettings | None = None) -> GroundMemory:
        """Read a file written by :meth:`save`; every size is checked before it is read.

        Raises
        ------
        DataFileError
            Naming the file and what is wrong with it.
        """
        path = Path(path)
        where = str(path)
        try:
            with zipfile.ZipFile(path) as z:
                sizes = {i.filename: i.file_size for i in z.infolist()}
                need = {"format_version.npy", "cell_m.npy", "tile_cells.npy", "fields.npy",
                        "tile_index.npy", "values.npy"}
                if not need <= set(sizes):
                    raise DataFileError(where, "not a ground state file: missing "
                                        + ", ".join(sorted(need - set(sizes))))
                base = settings or default_settings()
                limit = base.max_tiles * TILE_BYTES + 4096
                if sum(sizes.values()) > limit:
                    raise DataFileError(where, f"unpacks to {sum(sizes.values())} bytes, more "
                                        f"than the ground memory budget ({limit} bytes)")
                arrays = {name[:-4]: np.load(io.BytesIO(z.read(name)), allow_pickle=False)
                          for name in need}
        except (OSError, zipfile.BadZipFile, ValueError) as exc:
            if isinstance(exc, DataFileError):
                raise
            raise DataFileError(where, f"cannot be read as a ground state: {exc}") from None
        if int(arrays["format_version"]) != FORMAT_VERSION or int(arrays["tile_cells"]) != TILE \
                or tuple(str(s) for s in arrays["fields"]) != FIELD_NAMES:
            raise DataFileError(where, f"ground state format {int(arrays['format_version'])}, "
                                f"tile {int(arrays['tile_cells'])}, fields "
                                f"{list(arrays['fields'])}; this build reads format "
                                f"{FORMAT_VERSION}, tile {TILE}, fields {list(FIELD_NAMES)}")
        cell = float(arrays["cell_m"])
        if not (math.isfinite(cell) and 1.0e-3 <= cell <= 1.0):
            raise DataFileError(where, f"cell side {cell!r} m is outside [0.001, 1] m")
        coords = np.asarray(arrays["tile_index"])
        cells = np.asarray(arrays["values"])
        n = coords.shape[0] if coords.ndim == 2 else -1
        if coords.shape != (n, 2) or cells.shape != (n, TILE, TILE, N_FIELDS) \
                or coords.dtype != np.int64 or cells.dtype != np.float32:
            raise DataFileError(where, f"tile_index {coords.shape} {coords.dtype} and values "
                                f"{cells.shape} {cells.dtype} do not match (n, 2) int64 and "
                                f"(n, {TILE}, {TILE}, {N_FIELDS}) float32")
        settings = MemorySettings(cell, base.max_bytes, base.initial_tiles, base.margin)
        if n > settings.max_tiles:
            raise DataFileError(where, f"holds {n} tiles, more than the budget of "
                                       f"{settings.max_tiles}")
        return cls._from_tiles(where, settings, coords, cells)


def rut_depth_behind(memory: GroundMemory, rear: np.ndarray, heading: np.ndarray,
                     width: float, gap: float, band: float, width_share: float) -> float:
    """Mean rut depth [m] over a band behind a track's rear contact.

    Parameters
    ----------
    memory : GroundMemory
    rear : float[2]
        World (x, y) of the track's rear contact, on its centre line [m].
    heading : float[2]
        Unit forward direction of the track in world X, Y.
    width : float
        Track width [m].
    gap, band : float
        The band starts ``gap`` behind ``rear`` and is ``band`` long [m].
    width_share : float
        Share of the track width sampled, centred (the rut's edges are not sampled).
    """
    return rut_band_mean_of(tuple(memory.field), float(rear[0]), float(rear[1]),
                            float(heading[0]), float(heading[1]), float(width), float(gap),
                            float(band), float(width_share))


def rut_profile_behind(memory: GroundMemory, rear: np.ndarray, heading: np.ndarray,
                       width: float, out: np.ndarray) -> float:
    """Rut profile behind a track's rear contact into ``out`` [m]; returns the band mean.

    Parameters
    ----------
    memory : GroundMemory
    rear : float[2]
        World (x, y) of the track's rear hub, on its centre line [m].
    heading : float[2]
        Unit forward direction of the track in world X, Y.
    width : float
        Track width [m].
    out : float64[K]
        Receives the rut depth [m] at the stations of :mod:`.rut_outputs` (K >=
        ``RUT_BACK_SAMPLES``; a view into the outputs is fine).

    Returns
    -------
    float
        ``rut_depth_*`` [m]: :func:`rut_depth_behind` with the band of :mod:`.rut_outputs`,
        bit for bit, from the same reads.
    """
    return rut_profile_of(tuple(memory.field), float(rear[0]), float(rear[1]),
                          float(heading[0]), float(heading[1]), float(width), RUT_GAP,
                          RUT_BAND, RUT_WIDTH_SHARE, out)


def start_memory(shear_memory: str, ground_state: str | GroundMemory | None
                 ) -> GroundMemory | None:
    """The ground memory a vehicle starts with (None for the paper's per-contact ground).

    Raises
    ------
    ParameterError
        Unknown ``shear_memory``, or a ground state given with ``per_contact``.
    DataFileError
        Unreadable ground state file.
    """
    if shear_memory not in SHEAR_MEMORY:
        raise ParameterError("create_vehicle", "shear_memory",
                             f"must be one of {', '.join(SHEAR_MEMORY)}, got "
                             f"{shear_memory!r}")
    if shear_memory == "per_contact":
        if ground_state:
            raise ParameterError("create_vehicle", "ground_state_file",
                                 "a saved ground state needs shear_memory = 'soil' (the "
                                 "paper's per-contact ground keeps no memory)")
        return None
    if not ground_state:
        return GroundMemory()
    memory = (ground_state.copy() if isinstance(ground_state, GroundMemory)
              else GroundMemory.load(ground_state))
    memory.clear_shear()  # a new passage: rut and compaction stay, shear starts afresh
    return memory


def state_bytes_per_metre(memory: GroundMemory, distance: float) -> float:
    """Serialized ground state per metre driven [bytes/m]."""
    return len(memory.to_bytes()) / max(distance, 1e-9)


__all__ = [
    "DATA_FILE",
    "RUT_BAND",
    "RUT_GAP",
    "RUT_WIDTH_SHARE",
    "SHEAR_MEMORY",
    "GroundMemory",
    "MemorySettings",
    "default_settings",
    "rut_depth_behind",
    "rut_profile_behind",
    "start_memory",
    "state_bytes_per_metre",
]
