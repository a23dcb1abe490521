"""Point sets larger than memory: deform a chunked array chunk by chunk, or chunk-parallel on Dask.

A deformation ``T = T0 + W D`` is independent per point, so a point set of any size is deformed
one chunk of rows at a time: embed the chunk (its basis rows), apply ``D``, write the rows.  The
deformer and ``D`` are all a chunk needs — a lattice is a few hundred numbers — so on a cluster
they are shipped once per worker, never the basis of the whole set.

* :func:`deform_chunks` — in one process, from any array that slices by rows (a NumPy array or
  memory map, a Zarr array, an h5py dataset) into another (or an ``.npy`` stream,
  :func:`write_npy_stream`); memory is bounded by the chunk.
* :func:`deform_dask` — a ``dask.array`` of points ``(n, d)`` → the deformed ``dask.array``,
  chunk-parallel through ``map_blocks`` (needs the ``dask`` extra: ``pip install
  'shapeparam[dask]'``).  Store it with ``.to_zarr(...)`` or compute it on a cluster.

Every chunk is deformed by the same per-point arithmetic as the whole set in memory, so the
result is bitwise identical to ``deformer.deform(points, D)`` on data that fits (tested).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError
from .io.atomic import atomic_write

__all__ = [
    "DEFAULT_CHUNK",
    "deform_block",
    "deform_chunks",
    "deform_dask",
    "open_points",
    "write_npy_stream",
]

#: rows per chunk by default: 1M points = 24 MB of coordinates, ~130 MB of work space
DEFAULT_CHUNK = 1_000_000


def _require_dask() -> Any:
    try:
        import dask.array as da
    except ImportError as exc:
        raise InputError(
            "deforming a dask array needs the `dask` extra: pip install 'shapeparam[dask]'"
        ) from exc
    return da


def _check_points(shape: tuple[int, ...], dim: int, what: str = "points") -> int:
    if len(shape) != 2 or shape[1] != dim:
        raise InputError(f"`{what}` must have shape (n, {dim}), got {tuple(shape)}")
    return int(shape[0])


def deform_block(block: NDArray, deformer: Any, D: NDArray) -> NDArray:
    """Deform one chunk of rows ``(m, d)`` by ``D``: embed it, apply (float64 out)."""
    pts = np.ascontiguousarray(block, dtype=np.float64)
    if pts.shape[0] == 0:
        return pts.copy()
    return deformer.embed(pts).apply(D)


def _chunks(n: int, chunk: int) -> Iterator[tuple[int, int]]:
    for a in range(0, n, chunk):
        yield a, min(n, a + chunk)


def deform_chunks(
    deformer: Any,
    D: ArrayLike,
    source: Any,
    target: Any,
    *,
    chunk: int = DEFAULT_CHUNK,
    progress: Callable[[int, int], None] | None = None,
) -> None:
    """Deform ``source`` ``(n, d)`` into ``target`` chunk by chunk (bounded memory).

    Parameters
    ----------
    deformer : Deformer
        The deformer the deformation ``D`` belongs to (e.g. a model's ``deformer``).
    D : (n_control, d) array_like
        Control displacements.
    source : array-like (n, d)
        Anything that slices by rows: ndarray, ``np.memmap``, Zarr array, h5py dataset.
    target : array-like (n, d) or callable
        Written by rows (``target[a:b] = ...``), or called as ``target(rows)`` per chunk in
        order (e.g. :func:`write_npy_stream`'s writer).
    chunk : int
        Rows per chunk.
    progress : callable, optional
        ``progress(done, total)`` after each chunk.

    Raises
    ------
    InputError
        Wrong shapes, a non-positive ``chunk``.
    EmbeddingError
        A point outside a lattice that refuses outside points (the index is within the chunk;
        the message adds the chunk's offset).
    """
    from .errors import EmbeddingError

    if not isinstance(chunk, int | np.integer) or chunk < 1:
        raise InputError(f"`chunk` must be a positive integer, got {chunk!r}")
    Dc = deformer.check_parameters(D)
    n = _check_points(tuple(source.shape), deformer.dim, "source")
    if not callable(target):
        _check_points(tuple(target.shape), deformer.dim, "target")
        if target.shape[0] != n:
            raise InputError(f"`target` has {target.shape[0]} rows for {n} points")
    for a, b in _chunks(n, int(chunk)):
        try:
            rows = deform_block(np.asarray(source[a:b]), deformer, Dc)
        except EmbeddingError as exc:
            raise EmbeddingError(f"in rows {a}..{b - 1} (chunk offset {a}): {exc}") from exc
        if callable(target):
            target(rows)
        else:
            target[a:b] = rows
        if progress is not None:
            progress(b, n)


def write_npy_stream(path: str | Path, shape: tuple[int, int], *, overwrite: bool = True):
    """A context manager yielding ``write(rows)``: an ``.npy`` file written row block by row
    block, published atomically when the block exits without error.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "p.npy"
    >>> with write_npy_stream(out, (3, 2)) as write:
    ...     write(np.zeros((2, 2))); write(np.ones((1, 2)))
    >>> np.load(out).tolist()
    [[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]
    """
    from contextlib import contextmanager

    @contextmanager
    def _cm():
        expected = int(shape[0]) * int(shape[1])
        written = [0]
        with atomic_write(path, mode="wb", overwrite=overwrite) as fh:
            header = {"descr": "<f8", "fortran_order": False, "shape": tuple(int(s) for s in shape)}
            np.lib.format.write_array_header_2_0(fh, header)

            def write(rows: NDArray) -> None:
                arr = np.ascontiguousarray(rows, dtype="<f8")
                if arr.ndim != 2 or arr.shape[1] != shape[1]:
                    raise InputError(
                        f"rows of shape {arr.shape} for a ({shape[0]}, {shape[1]}) file"
                    )
                written[0] += arr.size
                if written[0] > expected:
                    raise InputError(f"more than {shape[0]} rows written to `{path}`")
                fh.write(arr.tobytes())

            yield write
            if written[0] != expected:
                raise InputError(
                    f"`{path}`: {written[0] // max(shape[1], 1)} of {shape[0]} rows written"
                )

    return _cm()


def open_points(path: str | Path) -> Any:
    """A point array that slices by rows without loading: ``.npy`` (memory-mapped), ``.zarr``
    (needs ``zarr``), ``.h5``/``.hdf5`` (needs ``h5py``; dataset ``points``)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".npy":
        try:
            return np.load(p, mmap_mode="r")
        except (OSError, ValueError) as exc:
            from .errors import FileFormatError

            raise FileFormatError(p, f"not a readable .npy array ({exc})") from exc
    if suffix == ".zarr":
        try:
            import zarr
        except ImportError as exc:
            raise InputError(
                "reading .zarr needs the `dask` extra: pip install 'shapeparam[dask]'"
            ) from exc
        return zarr.open_array(str(p), mode="r")
    if suffix in (".h5", ".hdf5"):
        try:
            import h5py
        except ImportError as exc:
            raise InputError(
                "reading HDF5 needs the `dask` extra: pip install 'shapeparam[dask]'"
            ) from exc
        f = h5py.File(p, "r")
        if "points" not in f:
            raise InputError(f"`{p}` has no dataset 'points' (found {sorted(f)})")
        return f["points"]
    raise InputError(
        f"point file `{p}`: expected .npy, .zarr or .h5, got {suffix or 'no suffix'!r}"
    )


def deform_dask(deformer: Any, D: ArrayLike, points: Any) -> Any:
    """Deform a ``dask.array`` of points ``(n, d)`` chunk-parallel; returns a ``dask.array``.

    The deformer and ``D`` enter the graph once, as single keys (``dask.delayed``), so a
    distributed scheduler ships them to each worker once; chunks are re-split to whole rows.

    Parameters
    ----------
    deformer : Deformer
    D : (n_control, d) array_like
    points : dask.array.Array (n, d)

    Returns
    -------
    dask.array.Array (n, d) float64
    """
    da = _require_dask()
    import dask

    Dc = deformer.check_parameters(D)
    _check_points(tuple(points.shape), deformer.dim)
    if len(points.chunks[1]) != 1:
        points = points.rechunk({1: -1})
    dfm = dask.delayed(deformer, pure=True)
    dD = dask.delayed(Dc, pure=True)
    return da.map_blocks(
        deform_block, points, dfm, dD, dtype=np.float64, meta=np.empty((0, deformer.dim))
    )
