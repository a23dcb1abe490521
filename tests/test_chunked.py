"""Point sets deformed chunk by chunk (in process, Zarr/HDF5, Dask) equal the in-memory path bitwise."""

from __future__ import annotations

import numpy as np
import pytest

import shapeparam as sp
from shapeparam.chunked import deform_chunks, deform_dask, open_points, write_npy_stream
from shapeparam.errors import EmbeddingError, InputError


def _problem(dim=3, n=20_000, shape=None, convention="clamped", seed=0):
    rng = np.random.default_rng(seed)
    pts = rng.random((n, dim)) * np.array([2.0, 1.0, 0.5][:dim])
    lat = sp.Lattice.around(pts, shape=shape or (5,) * dim, padding=0.05, convention=convention)
    D = rng.normal(scale=0.05, size=(lat.n_control, dim))
    return lat, D, pts


@pytest.mark.parametrize(
    "dim, shape, convention",
    [(3, (4, 4, 4), "clamped"), (3, (9, 7, 6), "blender"), (2, (12, 5), "clamped")],
)
@pytest.mark.parametrize("chunk", [1, 999, 7_000, 50_000])
def test_chunks_equal_the_in_memory_deformation_bitwise(dim, shape, convention, chunk):
    lat, D, pts = _problem(dim, 8_000 if chunk == 1 else 20_000, shape, convention)
    pts = pts[:2_000] if chunk == 1 else pts
    whole = lat.deform(pts, D)
    out = np.full_like(pts, np.nan)
    seen = []
    deform_chunks(lat, D, pts, out, chunk=chunk, progress=lambda a, b: seen.append((a, b)))
    assert np.array_equal(out, whole)
    assert seen[-1] == (len(pts), len(pts))
    np.testing.assert_allclose(whole, pts + lat.basis(pts) @ D, atol=1e-13)


def test_npy_stream_zarr_and_hdf5(tmp_path):
    zarr = pytest.importorskip("zarr")
    h5py = pytest.importorskip("h5py")
    lat, D, pts = _problem()
    whole = lat.deform(pts, D)
    np.save(tmp_path / "in.npy", pts)
    src = open_points(tmp_path / "in.npy")
    with write_npy_stream(tmp_path / "out.npy", pts.shape) as write:
        deform_chunks(lat, D, src, write, chunk=3_000)
    assert np.array_equal(np.load(tmp_path / "out.npy"), whole)
    z = zarr.open_array(
        str(tmp_path / "in.zarr"), mode="w", shape=pts.shape, chunks=(4096, 3), dtype="f8"
    )
    z[:] = pts
    zout = zarr.open_array(
        str(tmp_path / "out.zarr"), mode="w", shape=pts.shape, chunks=(4096, 3), dtype="f8"
    )
    deform_chunks(lat, D, open_points(tmp_path / "in.zarr"), zout, chunk=4096)
    assert np.array_equal(zout[:], whole)
    with h5py.File(tmp_path / "in.h5", "w") as f:
        f.create_dataset("points", data=pts, chunks=(5000, 3))
    src = open_points(tmp_path / "in.h5")
    out = np.empty_like(pts)
    deform_chunks(lat, D, src, out, chunk=5000)
    src.file.close()
    assert np.array_equal(out, whole)


def test_a_failed_stream_leaves_no_file(tmp_path):
    lat, D, pts = _problem()
    bad = pts.copy()
    bad[12_345] = 99.0  # outside the clamped lattice
    with pytest.raises(EmbeddingError, match="chunk offset 10000"):
        with write_npy_stream(tmp_path / "out.npy", bad.shape) as write:
            deform_chunks(lat, D, bad, write, chunk=5_000)
    assert not (tmp_path / "out.npy").exists()
    assert list(tmp_path.iterdir()) == []


def test_bad_inputs_name_the_culprit(tmp_path):
    lat, D, pts = _problem()
    with pytest.raises(InputError, match="`chunk` must be a positive integer"):
        deform_chunks(lat, D, pts, np.empty_like(pts), chunk=0)
    with pytest.raises(InputError, match=r"`source` must have shape \(n, 3\)"):
        deform_chunks(lat, D, pts[:, :2], np.empty_like(pts))
    with pytest.raises(InputError, match="`target` has 10 rows"):
        deform_chunks(lat, D, pts, np.empty((10, 3)))
    with pytest.raises(InputError, match="expected .npy, .zarr or .h5"):
        open_points(tmp_path / "points.csv")
    with pytest.raises(InputError, match="1 of 3 rows written"):
        with write_npy_stream(tmp_path / "short.npy", (3, 3)) as write:
            write(np.zeros((1, 3)))
    assert not (tmp_path / "short.npy").exists()


def test_dask_chunk_parallel_on_a_local_cluster_is_bitwise_identical(tmp_path):
    da = pytest.importorskip("dask.array")
    distributed = pytest.importorskip("dask.distributed")
    lat, D, pts = _problem(n=30_000)
    whole = lat.deform(pts, D)
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        arr = da.from_array(pts, chunks=(4_000, 3))
        out = deform_dask(lat, D, arr)
        graph = dict(out.__dask_graph__())
        # the deformer enters the graph once, not once per chunk
        assert sum(1 for v in graph.values() if v is lat) <= 1
        got = client.compute(out).result()
        assert np.array_equal(got, whole)
        # streamed to a chunked store
        pytest.importorskip("zarr")
        out.to_zarr(str(tmp_path / "deformed.zarr"))
        stored = da.from_zarr(str(tmp_path / "deformed.zarr")).compute()
        assert np.array_equal(stored, whole)
