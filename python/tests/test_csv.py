"""Every CSV the command-line tool writes reads with numpy's genfromtxt and
pandas' read_csv as the README shows them: the right number of rows and
columns, and a numeric status code where the table is per point."""

import pathlib
import subprocess

import numpy as np
import pytest

from _cli import ROOT, cli_binary

pd = pytest.importorskip("pandas")

DATA = ROOT / "examples" / "data"

# (name, arguments before --csv): one run of each command that writes CSV,
# with undefined points among the rows where the command can have them.
COMMANDS = [
    ("check", ["check", "--omega", "0.5*erfc((r - 1 + z^2)/0.1)",
               "--grid", "0:1.1:6,0.1:0.5:3"]),
    ("residual", ["residual", "--data", str(DATA / "demo_omega.csv"), "--mu", "0.4",
                  "--grid", "0.8:1.1:11,0.05:0.55:11"]),
    ("residual_formula", ["residual", "--omega", "0.5*erfc((r - 1 + z^2)/0.1)",
                          "--grid", "0:1.1:6,0.1:0.5:3"]),
    ("fit", ["fit", "--data", str(DATA / "demo_omega.csv")]),
    ("fit_erfc", ["fit", "--data", str(DATA / "demo_omega.csv"), "--data-model", "erfc"]),
    ("balance", ["balance", "--data", str(DATA / "demo_omega.csv"), "--height", "0.6",
                 "--mu", "0.4*(1 - q*theta^2/2)", "--free", "q=1",
                 "--grid", "0.8:1.1:7,0.05:0.5:6"]),
    ("measure", ["measure", "--data", str(DATA / "synthetic_dem.csv")]),
    ("unger_sweep", ["unger", "--sweep", "0.1:0.8:4"]),
    ("family_scan", ["family-scan", "--alpha", "0,0.5"]),
    ("tension", ["tension", "--alpha", "0.5"]),
    ("small_theta", ["small-theta", "--q", "1.5"]),
]


# Runs above with undefined points (on the axis, in the data's tails).
UNDEFINED = {"check", "residual", "residual_formula"}


def data_lines(path):
    lines = pathlib.Path(path).read_text().splitlines()
    return lines[0].split(","), [l for l in lines[1:] if l and not l.startswith("#")]


@pytest.mark.parametrize("name,args", COMMANDS, ids=[c[0] for c in COMMANDS])
def test_every_csv_reads_with_numpy_and_pandas(tmp_path, name, args):
    path = tmp_path / f"{name}.csv"
    out = subprocess.run([cli_binary(), *args, "--csv", str(path)],
                         capture_output=True, text=True)
    assert out.returncode in (0, 1), out.stderr
    header, rows = data_lines(path)
    assert rows, f"{name}: no rows"
    assert all("#" not in r and '"' not in r for r in rows), name
    d = np.genfromtxt(path, names=True, delimiter=",", comments="#", dtype=None,
                      encoding="utf-8")
    d = np.atleast_1d(d)
    assert d.shape == (len(rows),), (name, d.shape, len(rows))
    assert len(d.dtype.names) == len(header), (name, d.dtype.names, header)
    f = pd.read_csv(path, comment="#")
    assert f.shape == (len(rows), len(header)), (name, f.shape)
    assert list(f.columns) == header
    if "status" in header:
        codes = f["status_code"].to_numpy()
        assert codes.dtype.kind in "iu", (name, codes.dtype)
        assert np.array_equal(codes == 0, (f["status"] == "ok").to_numpy()), name
    if name in UNDEFINED:
        bad = f[f["status"] != "ok"]
        assert len(bad) > 0, name
        assert bad["reason"].str.len().min() > 10, name

