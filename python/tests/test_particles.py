"""coarse_grain from Python against the command line's CSV of the same
dumps, and its errors."""

import gzip
import pathlib
import subprocess

import numpy as np
import pandas as pd
import pytest

import shearfree as sf

from _cli import ROOT, cli_binary

FIXTURES = sorted((ROOT / "tests" / "data" / "lammps").glob("*.lammpstrj.gz"))


def test_coarse_grain_matches_the_cli_table(tmp_path):
    grid = ((-8.0, 8.0, 17), (0.0, 8.0, 9))
    r = sf.coarse_grain(FIXTURES, "planar", grid, width=1.5)
    csv = tmp_path / "f.csv"
    out = subprocess.run(
        [cli_binary(), "coarse-grain", *map(str, FIXTURES), "--geometry", "planar",
         "--grid", "-8:8:17,0:8:9", "--width", "1.5", "--csv", str(csv)],
        capture_output=True, text=True,
    )
    assert out.returncode == 0, out.stderr
    table = pd.read_csv(csv, comment="#")
    assert r["x"].shape == (17,) and r["z"].shape == (9,)
    for name in ("phi", "rho", "v_y", "s_xz", "s_yz", "v_y_std", "inertial_number"):
        assert r[name].shape == (17, 9)
        np.testing.assert_allclose(r[name].ravel(), table[name].to_numpy(), rtol=1e-13, atol=0)
    np.testing.assert_allclose(np.repeat(r["x"], 9), table["x"].to_numpy())
    assert r["snapshots"] == len(FIXTURES)
    assert r["units"]["s_xz"] == "M L-1 T-2"
    assert r["blocks"]["plateau"] == "untested"


def test_a_bad_dump_is_a_value_error_with_file_and_line(tmp_path):
    bad = tmp_path / "bad.lammpstrj"
    text = gzip.open(FIXTURES[0], "rt").read().splitlines()
    bad.write_text("\n".join(text[:20]) + "\n")
    with pytest.raises(ValueError, match=r"bad.lammpstrj:20"):
        sf.coarse_grain(bad, "planar", "-8:8:17,0:8:9", width=1.5)
    with pytest.raises(ValueError, match="width"):
        sf.coarse_grain(FIXTURES[:1], "planar", "-8:8:17,0:8:9")
    with pytest.raises(ValueError, match="kernel"):
        sf.coarse_grain(FIXTURES[:1], "planar", "-8:8:17,0:8:9", kernel="tophat", width=1.0)


def test_the_npz_holds_the_csv_fields_on_the_grid(tmp_path):
    csv, npz = tmp_path / "f.csv", tmp_path / "f.npz"
    out = subprocess.run(
        [cli_binary(), "coarse-grain", *map(str, FIXTURES), "--geometry", "planar",
         "--grid", "-8:8:17,0:8:9", "--width", "1.5", "--csv", str(csv), "--npz", str(npz)],
        capture_output=True, text=True,
    )
    assert out.returncode == 0, out.stderr
    table = pd.read_csv(csv, comment="#")
    with np.load(npz) as d:
        assert d["x"].shape == (17,) and d["z"].shape == (9,)
        for name in table.columns:
            if name in ("x", "z"):
                continue
            assert d[name].shape == (17, 9), name
            np.testing.assert_array_equal(d[name].ravel(), table[name].to_numpy(), err_msg=name)


def _fixture_fields():
    """The fixture dumps coarse-grained in Python: the fields, the grid's
    x and z, the stress (six components last) and its per-node errors."""
    grid = ((-8.0, 8.0, 33), (0.0, 8.0, 17))
    r = sf.coarse_grain(FIXTURES, "planar", grid, width=1.5)
    names = ["s_xx", "s_yy", "s_zz", "s_xz", "s_xy", "s_yz"]
    x, z = np.meshgrid(r["x"], r["z"], indexing="ij")
    stress = np.stack([r[n] for n in names], axis=-1)
    std = np.stack([r[n + "_std"] for n in names], axis=-1)
    return r, x, z, stress, std


def _fixture_csv(tmp_path):
    """The same fields written by the CLI's coarse-grain."""
    csv = tmp_path / "f.csv"
    subprocess.run(
        [cli_binary(), "coarse-grain", *map(str, FIXTURES), "--geometry", "planar",
         "--grid", "-8:8:33,0:8:17", "--width", "1.5", "--csv", str(csv)],
        check=True, capture_output=True,
    )
    return csv


def test_measure_takes_the_coarse_grained_errors_as_the_cli_does(tmp_path):
    r, x, z, stress, std = _fixture_fields()
    py = sf.measure(x, z, r["v_y"], stress, geometry="planar", bins=4,
                    stress_std=std, correlation_length=r["correlation_length"],
                    omega_std=r["v_y_std"])
    csv = _fixture_csv(tmp_path)
    out = subprocess.run(
        [cli_binary(), "measure", "--geometry", "planar", "--data", str(csv), "--bins", "4", "--json"],
        capture_output=True, text=True,
    )
    assert out.returncode in (0, 1), out.stderr
    import json
    cli = json.loads(out.stdout)
    assert py["stress_errors_given"] and cli["stress_errors_given"]
    assert py["correlated_nodes"] == pytest.approx(cli["correlated_nodes"], rel=1e-12)
    assert py["correlated_nodes"] > 5
    assert cli["omega_errors_given"]["rms"] > 0
    assert py["omega_errors_given"] == pytest.approx(cli["omega_errors_given"], rel=1e-12)
    assert py["sheets"] == cli["sheets"] == "spline"
    for a, b in zip(py["bins"], cli["bins"]):
        assert a["mu"] == pytest.approx(b["mu"], rel=1e-9)
        assert a["mu_std"] == pytest.approx(b["mu_std"], rel=1e-9)


def test_measure_with_the_erfc_model_is_the_clis(tmp_path):
    r, x, z, stress, std = _fixture_fields()
    py = sf.measure(x, z, r["v_y"], stress, geometry="planar", bins=3,
                    stress_std=std, correlation_length=r["correlation_length"],
                    omega_std=r["v_y_std"], data_model="erfc")
    csv = _fixture_csv(tmp_path)
    out = subprocess.run(
        [cli_binary(), "measure", "--geometry", "planar", "--data", str(csv), "--bins", "3",
         "--data-model", "erfc", "--json"],
        capture_output=True, text=True,
    )
    assert out.returncode in (0, 1), out.stderr
    import json
    cli = json.loads(out.stdout)
    assert py["sheets"] == cli["sheets"] == "erfc"
    assert py["erfc_model"]["omega"] == cli["erfc_model"]["omega"]
    assert py["defined"] == cli["defined"] > 0
    for a, b in zip(py["bins"], cli["bins"]):
        assert a["mu"] == pytest.approx(b["mu"], rel=1e-9)
        assert a["mu_std"] == pytest.approx(b["mu_std"], rel=1e-9)
    with pytest.raises(ValueError, match="data_model"):
        sf.measure(x, z, r["v_y"], stress, geometry="planar", data_model="tanh")
