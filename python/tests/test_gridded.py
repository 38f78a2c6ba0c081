"""The command line's netCDF files through xarray (CF-1.8 attributes, the
grid's shape, the status as a flag variable) against its CSV of the same
run."""

import subprocess

import numpy as np
import pandas as pd
import pytest

from _cli import ROOT, cli_binary

xr = pytest.importorskip("xarray")
pytest.importorskip("scipy")  # xarray's netCDF-3 engine

DATA = ROOT / "examples" / "data" / "demo_omega.csv"


def run(*args):
    out = subprocess.run([cli_binary(), *map(str, args)], capture_output=True, text=True)
    return out


def test_residual_netcdf_opens_in_xarray_with_units_and_error_bars(tmp_path):
    nc, csv = tmp_path / "r.nc", tmp_path / "r.csv"
    out = run("residual", "--data", DATA, "--height", "0.6", "--grid", "0.85:1.05:11,0.1:0.5:9",
              "--netcdf", nc, "--csv", csv, "--length-unit", "m")
    assert out.returncode in (0, 1), out.stderr
    ds = xr.open_dataset(nc)
    assert ds.sizes == {"r": 11, "z": 9}
    assert ds["theta"].dims == ("r", "z")
    np.testing.assert_allclose(ds["r"].values, np.linspace(0.85, 1.05, 11))
    table = pd.read_csv(csv, comment="#")
    np.testing.assert_array_equal(ds["theta"].values.ravel(), table["theta"].to_numpy())
    np.testing.assert_array_equal(ds["kappa1_std"].values.ravel(), table["kappa1_std"].to_numpy())
    np.testing.assert_array_equal(ds["status"].values.ravel(), table["status_code"].to_numpy())
    assert ds["theta"].attrs["ancillary_variables"] == "theta_std"
    assert ds["kappa1"].attrs["units"] == "m-1"
    assert ds["r"].attrs["units"] == "m"
    assert ds["R2"].attrs["units"] == "rho_g"
    meanings = ds["status"].attrs["flag_meanings"].split()
    values = list(ds["status"].attrs["flag_values"])
    undefined = int(ds["status"].values.ravel()[0])
    assert len(meanings) == len(values) and meanings[values.index(0)] == "ok"
    assert undefined != 0 and table["status"][0] == "undefined"
    assert np.isnan(ds["theta"].values.ravel()[0])
    assert ds.attrs["Conventions"] == "CF-1.8"
    assert "residual" in ds.attrs["history"]
    assert ds.attrs["geometry"] == "axisymmetric"


def test_coarse_grain_netcdf_matches_its_npz(tmp_path):
    dumps = sorted((ROOT / "tests" / "data" / "lammps").glob("*.lammpstrj.gz"))
    nc, npz = tmp_path / "f.nc", tmp_path / "f.npz"
    out = run("coarse-grain", *dumps, "--geometry", "planar", "--grid", "-8:8:17,0:8:9",
              "--width", "1.5", "--netcdf", nc, "--npz", npz)
    assert out.returncode == 0, out.stderr
    ds = xr.open_dataset(nc)
    arrays = np.load(npz)
    assert ds["s_xz"].shape == (17, 9)
    for name in ("phi", "v_y", "s_xz", "s_xz_std"):
        np.testing.assert_array_equal(ds[name].values, arrays[name])
    assert ds["v_y"].attrs["units"] == "L T-1"
    assert ds.attrs["length_unit"].startswith("L: the data's length unit")
    assert int(ds.attrs["snapshots"]) == len(dumps)


def test_to_xarray_has_the_netcdf_attributes(tmp_path):
    import shearfree as sf

    r, z = np.linspace(0.85, 1.05, 6), np.linspace(0.1, 0.5, 5)
    omega = "0.5*erfc((r-1+z^2.5)/0.08)"
    res = sf.residual(r[:, None], z[None, :], omega=omega)
    ds = sf.to_xarray(res, r, z, length_unit="mm")
    nc = tmp_path / "r.nc"
    out = run("residual", "--omega", omega, "--grid", "0.85:1.05:6,0.1:0.5:5", "--netcdf", nc,
              "--length-unit", "mm")
    assert out.returncode == 0, out.stderr
    cli = xr.open_dataset(nc)
    for name in ("theta", "kappa1", "kappa3", "P_prime", "P", "tau"):
        assert ds[name].attrs["units"] == cli[name].attrs["units"], name
        assert ds[name].attrs["long_name"] == cli[name].attrs["long_name"], name
        np.testing.assert_allclose(ds[name].values, cli[name].values, rtol=1e-13)
    assert ds["R"].attrs["units"] == "rho_g" and ds["R"].dims == ("r", "z", "component")
    np.testing.assert_allclose(ds["R"].values[..., 1], cli["R2"].values, rtol=1e-13)
    assert ds["r"].attrs["units"] == "mm" and ds.attrs["Conventions"] == "CF-1.8"
    assert list(ds["status"].attrs["flag_values"]) == list(cli["status"].attrs["flag_values"])
    assert ds["status"].attrs["flag_meanings"] == cli["status"].attrs["flag_meanings"]


def test_to_dataframe_flattens_points_with_the_csv_names():
    import shearfree as sf

    r, z = np.linspace(0.85, 1.05, 4), np.linspace(0.1, 0.5, 3)
    res = sf.residual(r[:, None], z[None, :], omega="0.5*erfc((r-1+z^2.5)/0.08)")
    df = sf.to_dataframe(res, length_unit="m")
    assert len(df) == 12
    assert {"theta", "kappa1", "R1", "R2", "R3", "norm", "status"} <= set(df.columns)
    np.testing.assert_array_equal(df["R2"].to_numpy(), res["R"][..., 1].ravel())
    np.testing.assert_array_equal(df["theta"].to_numpy(), res["theta"].ravel())
    assert df.attrs["units"]["kappa1"] == "m-1"
    fr = sf.to_dataframe(sf.frame(r[:, None], z[None, :], omega="0.5*erfc((r-1+z^2.5)/0.08)"))
    assert {"e1_1", "e1_3", "e3_1"} <= set(fr.columns) and "connection" not in fr.columns

