"""Every table kind the generator writes is a plain zarr v3 store that other
readers open as they are: xarray with named dimensions and coordinates, and
tensorstore (an independent zarr v3 implementation, in C++) bit for bit."""

import numpy as np
import pytest
import zarr


@pytest.fixture
def table(any_table):
    return any_table


def _zarr_arrays(path):
    g = zarr.open_group(str(path), mode="r")
    return {name: (a.metadata.dimension_names, np.asarray(a[...])) for name, a in g.arrays()}


def test_xarray_opens_every_kind_with_named_dimensions(table):
    xr = pytest.importorskip("xarray")
    # chunks=None: numpy arrays, not dask ones (whose scheduler another test may have set)
    ds = xr.open_zarr(str(table), chunks=None)
    ref = _zarr_arrays(table)
    assert set(ds.variables) == set(ref), "every array is a variable of the dataset"
    for name, (dims, values) in ref.items():
        assert dims is not None and None not in dims, f"{name} has unnamed dimensions"
        assert ds[name].dims == dims, name
        got = ds[name].values
        assert got.dtype == values.dtype and got.tobytes() == values.tobytes(), name
    # the axes are coordinates, so label-based selection works
    axes = list(zarr.open_group(str(table), mode="r").attrs["grid"])
    for ax in axes:
        assert ax in ds.coords and ds[ax].attrs["units"]
    pick = {ax: float(ds[ax][1]) for ax in axes[2:]}
    assert ds["T_s0"].sel(pick, method="nearest").dims == tuple(axes[:2])


def test_tensorstore_reads_every_array_bit_for_bit(table):
    ts = pytest.importorskip("tensorstore")
    for name, (dims, values) in _zarr_arrays(table).items():
        arr = ts.open({"driver": "zarr3", "kvstore": {"driver": "file",
                                                      "path": str(table / name)}},
                      open=True, read=True).result()
        got = arr.read().result()
        assert tuple(arr.domain.labels) == dims, name
        assert got.dtype == values.dtype and got.tobytes() == values.tobytes(), name
