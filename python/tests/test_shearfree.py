"""Tests of the Python bindings against the command line's JSON (the Rust
library through another front end), of shapes and broadcasting, of every
error path, of the GIL release and of memory use over repeated calls."""

import json
import math
import os
import pathlib
import subprocess
import threading
import time

import numpy as np
import pytest

import shearfree as sf

from _cli import ROOT, cli_binary


def cli_json(*args):
    out = subprocess.run([cli_binary(), *args, "--json"], capture_output=True, text=True)
    assert out.returncode in (0, 1), out.stderr
    return json.loads(out.stdout)


def close(a, b, tol=1e-14):
    """Equal to tol relative to the larger magnitude (absolute below 1)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = np.maximum(1.0, np.maximum(np.abs(a), np.abs(b)))
    return np.all(np.abs(a - b) <= tol * scale)


# (CLI flags, Python keywords, points) for several kinds of foliation.
SCENES = [
    (["--omega", "0.5*erfc((r - 1 + 0.4*z^2)/0.15)"],
     dict(omega="0.5*erfc((r - 1 + 0.4*z^2)/0.15)"),
     [(0.9, 0.3), (1.05, 0.5), (0.8, 0.1)]),
    (["--theta", "0.3*z - 0.1*r"], dict(theta="0.3*z - 0.1*r"),
     [(0.7, 0.2), (1.3, 0.45)]),
    (["--family", "A + c*z^2", "--param", "c=0.5"], dict(family="A + c*z^2", params={"c": 0.5}),
     [(0.9, 0.3), (1.2, 0.1)]),
    (["--omega", "x + 0.3*z^2", "--geometry", "planar"],
     dict(omega="x + 0.3*z^2", geometry="planar"), [(0.2, 0.3), (-0.4, 0.5)]),
]


def at_flags(points):
    out = []
    for h, z in points:
        out += ["--at", f"{h!r},{z!r}"]
    return out


@pytest.mark.parametrize("flags,kw,points", SCENES)
def test_frame_and_check_equal_the_cli(flags, kw, points):
    doc = cli_json("check", *flags, *at_flags(points))
    h = np.array([p[0] for p in points])
    z = np.array([p[1] for p in points])
    f = sf.frame(h, z, **kw)
    c = sf.check(h, z, **kw)
    assert c["agree"] == doc["summary"]["agree"]
    assert c["summary"]["points"] == doc["summary"]["points"] == len(points)
    for i, pt in enumerate(doc["points"]):
        assert pt["status"] == "ok"
        assert f["status"][i] == 0
        for k in ("theta", "kappa1", "kappa3"):
            assert close(f[k][i], pt[k]), (k, f[k][i], pt[k])
            assert close(c[k][i], pt[k])
        for k in ("e1", "e2", "e3"):
            assert close(f[k][i], pt[k]), k
        assert close(f["connection"][i], pt["connection"])
        for k in ("div_closed_form", "div_frame", "div_cartesian", "digits_lost"):
            assert close(c[k][i], pt[k]), k


@pytest.mark.parametrize("flags,kw,points", SCENES)
def test_residual_equals_the_cli(flags, kw, points):
    law = ["--mu", "0.4*(1 - 0.75*theta^2)", "--nu", "1.1", "--height", "0.7"]
    doc = cli_json("residual", *flags, *law, *at_flags(points))
    h = np.array([p[0] for p in points])
    z = np.array([p[1] for p in points])
    res = sf.residual(h, z, mu="0.4*(1 - 0.75*theta^2)", nu="1.1", height=0.7, **kw)
    for i, pt in enumerate(doc["points"]):
        assert pt["status"] == "ok"
        assert close(res["R"][i], pt["residual"])
        assert close(res["norm"][i], pt["norm"])
        assert close(res["relative"][i], pt["relative"])
        assert close([res["P_prime"][i], res["P"][i], res["tau"][i]], pt["stress"])
        assert close(res["theta"][i], pt["theta"])


def test_data_foliation_equals_the_cli_on_the_same_samples(tmp_path):
    r = np.linspace(0.5, 1.5, 41)
    z = np.linspace(0.0, 0.6, 25)
    R, Z = np.meshgrid(r, z, indexing="ij")
    rng = np.random.default_rng(7)
    omega = 0.5 * np.vectorize(__import__("math").erfc)((R - 1 + 0.5 * Z**2) / 0.2)
    omega = omega + 0.002 * rng.standard_normal(omega.shape)
    path = tmp_path / "zone.csv"
    np.savetxt(path, np.column_stack([R.ravel(), Z.ravel(), omega.ravel()]),
               delimiter=",", header="r,z,omega", comments="")
    points = [(0.95, 0.3), (1.0, 0.25)]
    doc = cli_json("residual", "--data", str(path), *at_flags(points))
    fol = sf.fit(R, Z, omega)
    assert fol.model == "spline" and fol.geometry == "axisymmetric"
    assert "noise_std" in repr(fol) and 0.001 < fol.noise_std < 0.004
    h = np.array([p[0] for p in points])
    zz = np.array([p[1] for p in points])
    res = sf.residual(h, zz, data=fol)
    for i, pt in enumerate(doc["points"]):
        assert close(res["R"][i], pt["residual"], 1e-12), (res["R"][i], pt["residual"])
        assert close(res["theta"][i], pt["theta"], 1e-12)
        bars = pt["uncertainty"]
        assert close(res["R_std"][i], bars["residual"], 1e-10)
        assert close(res["theta_std"][i], bars["theta"], 1e-10)
    # The fitted values and their noise come back too.
    ev = fol.evaluate(np.array([1.0]), np.array([0.3]))
    assert abs(ev["omega"][0] - 0.5 * __import__("math").erfc((1.0 - 1 + 0.5 * 0.09) / 0.2)) < 0.01
    assert 0 < ev["omega_std"][0] < fol.noise_std



def test_data_without_height_take_the_top_of_the_data_with_a_warning():
    # Issue 41, item 7: the default H was the demo's 0.6 whatever the data's unit.
    r = np.linspace(0.5, 1.5, 41)
    z = np.linspace(0.0, 0.5, 21)
    R, Z = np.meshgrid(r, z, indexing="ij")
    omega = 0.5 * np.vectorize(__import__("math").erfc)((R - 1 + 0.5 * Z**2) / 0.2)
    fol = sf.fit(R, Z, omega)
    h, zz = np.array([0.95]), np.array([0.3])
    with pytest.warns(UserWarning, match="H = 0.5 is the top of the data"):
        res = sf.residual(h, zz, data=fol)
    assert close(res["R"], sf.residual(h, zz, data=fol, height=0.5)["R"], 1e-14)
    assert not close(res["R"], sf.residual(h, zz, data=fol, height=0.6)["R"], 1e-3)
    with pytest.warns(UserWarning, match="top of the data"):
        sf.balance(h, zz, data=fol, mu="m", free={"m": 0.4})


def test_the_scene_rules_are_the_librarys():
    # H and rho_g are names of the law's scene; a second value for one is refused.
    h, zz = np.array([0.95]), np.array([0.3])
    omega = "0.5*erfc((r - 1 + z^2)/0.1)"
    a = sf.residual(h, zz, omega=omega, height=0.7, rho_g=2.0)
    b = sf.residual(h, zz, omega=omega, height=0.7, rho_g=2.0, pressure="rho_g*(H - z)")
    assert close(a["R"], b["R"], 1e-14)
    with pytest.raises(ValueError, match="`H` is given twice"):
        sf.residual(h, zz, omega=omega, height=0.7, params={"H": 0.5})
    # Angles as the command line reads them.
    x = np.array([0.3])
    planar = dict(omega="0.2*z - x", geometry="planar")
    deg = sf.residual(x, zz, incline="30deg", **planar)
    rad = sf.residual(x, zz, incline=math.pi / 6, **planar)
    assert close(deg["R"], rad["R"], 1e-14)
    assert not close(deg["R"], sf.residual(x, zz, **planar)["R"], 1e-6)
    with pytest.raises(ValueError, match="not an angle"):
        sf.residual(x, zz, incline="thirty", **planar)


def test_balance_on_data_takes_its_noise_from_refits_or_the_propagation():
    rng = np.random.default_rng(3)
    r = np.linspace(0.5, 1.5, 41)[:, None]
    z = np.linspace(0.05, 0.5, 21)[None, :]
    erfc = np.vectorize(math.erfc)
    w = 0.5 * erfc((r - 1 + 0.5 * z**2) / (0.1 + 0.2 * z)) + 0.005 * rng.standard_normal((41, 21))
    fol = sf.fit(r, z, w)
    R, Z = np.meshgrid(np.linspace(0.85, 1.1, 6), np.linspace(0.15, 0.35, 5), indexing="ij")
    kw = dict(data=fol, mu="0.4*(1 - q*theta^2/2)", free={"q": 0.5}, height=0.5)
    drawn = sf.balance(R.ravel(), Z.ravel(), noise_draws=12, **kw)["data"]
    linear = sf.balance(R.ravel(), Z.ravel(), noise_draws=0, **kw)["data"]
    assert drawn["noise_draws"] == 12 and linear["noise_draws"] == 0
    assert drawn["noise_draws_failed"] == 0
    # The propagation's noise is reported beside the refits' in both.
    assert close(drawn["noise_linear"][0], linear["noise"][0], 1e-9)
    assert drawn["noise"][0] > 0 and drawn["noise"][0] != linear["noise"][0]

def test_nan_and_masked_samples_on_a_grid_are_missing_nodes():
    # Issue 41, item 6: NaN was refused; dropping the rows made it scattered.
    r = np.linspace(0.6, 1.2, 41)[:, None]
    z = np.linspace(0.0, 0.6, 31)[None, :]
    erfc = np.vectorize(math.erfc)
    w = 0.5 * erfc((r - 1 + z**2) / (0.05 + 0.1 * z))
    full = sf.fit(r, z, w)
    hole = (np.abs(r - 0.9) < 0.05) & (np.abs(z - 0.3) < 0.05)
    holed = np.where(hole, np.nan, w)
    masked = np.ma.masked_array(w, mask=hole)
    for fol in (sf.fit(r, z, holed), sf.fit(r, z, masked)):
        assert fol.grid == (41, 31) and fol.samples == 41 * 31 - int(hole.sum())
        out = sf.frame([0.9, 1.05], [0.3, 0.3], data=fol)
        assert [sf.STATUS[int(s)] for s in out["status"]] == ["sparse_data", "ok"]
        ref = sf.frame(1.05, 0.3, data=full)
        assert abs(out["theta"][1] - ref["theta"]) < 1e-3

def test_unger_and_balance_equal_the_cli():
    doc = cli_json("unger", "--height", "0.4")
    u = sf.unger(0.4)
    assert u["branch"] == doc["branch"]
    assert close(u["torque"], doc["torque"]) and close(u["rc"], doc["rc"])
    assert len(u["curve"]) == len(doc["curve"])
    open_doc = cli_json("unger", "--height", "0.4", "--branch", "open")
    assert close(sf.unger(0.4, branch="open")["rc"], open_doc["rc"])
    with pytest.raises(sf.StudyFailed):
        sf.unger(0.9, branch="open")

    # An inclined plane with curved sheets: both parameters are determined.
    omega = "z + 0.3*x^2"
    flags = ["--geometry", "planar", "--incline", "0.3", "--omega", omega,
             "--mu", "m*(1 - q*theta^2/2)", "--free", "m=0.3", "--free", "q=0.5",
             "--grid", "0.05:0.5:5,0.1:0.4:4"]
    doc = cli_json("balance", *flags)
    x = np.linspace(0.05, 0.5, 5)[:, None]
    z = np.linspace(0.1, 0.4, 4)[None, :]
    b = sf.balance(x, z, omega=omega, geometry="planar", incline=0.3,
                   mu="m*(1 - q*theta^2/2)", free={"m": 0.3, "q": 0.5})
    assert b["converged"] == doc["converged"] is True
    assert b["parameter_order"] == doc["parameter_order"] == ["m", "q"]
    for name in ("m", "q"):
        assert close(b["parameters"][name]["value"], doc["parameters"][name]["value"], 1e-12)
        assert close(b["parameters"][name]["std"], doc["parameters"][name]["std"], 1e-9)
    assert close(b["residual_rms"], doc["residual_rms"], 1e-10)
    # Upright erfc sheets balance with mu = 0 (the frictionless hydrostatic
    # state), where q is undetermined: both say so in the same way.
    omega = "0.5*erfc((r - 1 + z^2)/0.2)"
    flags = ["--omega", omega, "--mu", "m*(1 - q*theta^2/2)", "--free", "m=0.3",
             "--free", "q=0.5", "--grid", "0.8:1.2:5,0.1:0.4:4"]
    doc = cli_json("balance", *flags)
    r = np.linspace(0.8, 1.2, 5)[:, None]
    z = np.linspace(0.1, 0.4, 4)[None, :]
    b = sf.balance(r, z, omega=omega, mu="m*(1 - q*theta^2/2)", free={"m": 0.3, "q": 0.5})
    assert b["converged"] == doc["converged"]
    assert abs(b["parameters"]["m"]["value"]) < 1e-12 and abs(doc["parameters"]["m"]["value"]) < 1e-12
    assert b["undetermined"] == doc["undetermined"]
    assert (b["parameters"]["q"]["value"] is None) == (doc["parameters"]["q"]["value"] is None)


def test_shapes_broadcasting_and_layout():
    omega = "-r + 0.3*z^2"
    r = np.linspace(0.5, 1.0, 4)[:, None]
    z = np.linspace(0.1, 0.4, 3)[None, :]
    f = sf.frame(r, z, omega=omega)
    assert f["theta"].shape == (4, 3) and f["e1"].shape == (4, 3, 3)
    assert f["connection"].shape == (4, 3, 3, 3, 3) and f["status"].shape == (4, 3)
    for v in f.values():
        if isinstance(v, np.ndarray):
            assert v.flags["C_CONTIGUOUS"] and v.dtype in (np.float64, np.int8)
    # Point for point the same as one call per point.
    one = sf.frame(float(r[2, 0]), float(z[0, 1]), omega=omega)
    assert one["theta"].shape == () and one["e1"].shape == (3,)
    assert one["theta"] == f["theta"][2, 1]
    assert np.array_equal(one["connection"], f["connection"][2, 1])
    # Non-contiguous and Fortran-ordered input give the same values.
    R, Z = np.meshgrid(np.linspace(0.5, 1.0, 8), np.linspace(0.1, 0.4, 6), indexing="ij")
    base = sf.residual(R, Z, omega=omega)
    strided = sf.residual(R[::2, ::3], Z[::2, ::3], omega=omega)
    assert np.array_equal(strided["R"], base["R"][::2, ::3])
    fortran = sf.residual(np.asfortranarray(R), np.asfortranarray(Z), omega=omega)
    assert np.array_equal(fortran["R"], base["R"])
    # Lists and ints are arrays too; an empty input is an empty result.
    assert sf.frame([0.6, 0.7], 0.2, omega=omega)["theta"].shape == (2,)
    empty = sf.frame(np.zeros((0, 3)), 0.2, omega=omega)
    assert empty["theta"].shape == (0, 3) and empty["e1"].shape == (0, 3, 3)


def test_undefined_points_have_a_status_and_a_reason_and_nan_values():
    f = sf.frame(np.array([[0.0, 0.5], [0.6, -1.0]]), 0.3, omega="-r + z^2")
    assert f["status"].tolist() == [[1, 0], [0, 1]]
    assert sf.STATUS[1] == "on_axis" and sf.STATUS[0] == "ok"
    assert set(f["reason"]) == {(0, 0), (1, 1)}
    assert "axis" in f["reason"][(0, 0)]
    assert np.isnan(f["theta"][0, 0]) and np.all(np.isnan(f["e1"][1, 1]))
    assert np.isfinite(f["theta"][0, 1])
    flat = sf.frame(0.5, 0.3, omega="z - z + 1")
    assert flat["status"] != 0 and sf.STATUS[int(flat["status"])] == "flat_or_underflow"
    assert list(flat["reason"]) == [()]
    # Outside fitted data.
    r = np.linspace(0.5, 1.5, 21)[:, None]
    z = np.linspace(0.0, 0.6, 13)[None, :]
    fol = sf.fit(r, z, -r + 0.4 * z**2 + 0.0 * r * z)
    out = sf.frame([2.0, 1.5, 1.0], [0.3, 0.3, 0.3], data=fol)
    assert [sf.STATUS[int(s)] for s in out["status"]] == ["outside_data", "near_data_edge", "ok"]
    assert np.isfinite(out["theta_std"][2]) and np.isnan(out["theta_std"][0])


def test_orientation_follows_the_reference_and_warns_when_it_reverses():
    with pytest.warns(UserWarning, match="reversed"):
        f = sf.frame(0.8, 0.3, omega="r")
    assert abs(f["theta"]) < 1e-15 and f["orientation"]["flipped"]
    g = sf.frame(0.8, 0.3, omega="r", orientation="as-given")
    assert abs(abs(g["theta"]) - np.pi) < 1e-15


ERRORS = [
    (lambda: sf.frame(1, 1, omega="r+*z"), "column 3"),
    (lambda: sf.frame(1, 1, omega="r + k*z"), "params="),
    (lambda: sf.frame(1, 1), "exactly one"),
    (lambda: sf.frame(1, 1, omega="r", theta="z"), "exactly one"),
    (lambda: sf.frame(np.ones(3), np.ones(2), omega="r"), "broadcast"),
    (lambda: sf.frame(["a"], 1, omega="r"), "numbers"),
    (lambda: sf.frame(1, 1, omega="r", geometry="spherical"), "geometry"),
    (lambda: sf.frame(1, 1, omega="r", orientation="up"), "orientation"),
    (lambda: sf.frame(1, 1, data="zone.csv"), "SampledFoliation"),
    (lambda: sf.frame(1, 1, family="A + z", label="z"), "label"),
    (lambda: sf.frame(1, 1, omega="r", params={"c": "x"}), "params"),
    (lambda: sf.residual(1, 0.3, omega="-r", mu="-0.4"), "mu"),
    (lambda: sf.residual(1, 0.3, omega="-r", height=-0.6), "height"),
    (lambda: sf.residual(1, 0.3, omega="-r", rho_g=-1), "rho_g"),
    (lambda: sf.residual(1, 0.3, omega="-r", incline="30 degrees"), "incline"),
    (lambda: sf.residual(1, 0.3, omega="-r", pressure="hydrostatik"), "pressure"),
    (lambda: sf.residual(1, 0.3, omega="-r", mu="0.4*H", params={"H": 2}, height=0.6), "twice"),
    (lambda: sf.check(1, 0.3, omega="-r", tol=0), "tol"),
    (lambda: sf.check(1, 0.3, omega="-r", tau="0.4*"), "tau"),
    (lambda: sf.fit([1, 2], [1, 2], [0, np.nan]), "samples"),
    (lambda: sf.fit(np.linspace(0, 1, 5)[:, None], np.linspace(0, 1, 5)[None, :], np.ones((5, 5))),
     "samples"),
    (lambda: sf.fit([1, 2, 3], [1, 2, 3], [1, 2]), "broadcast"),
    (lambda: sf.fit([1, 2], [1, 2], [1, 2], model="erfc"), "model"),
    (lambda: sf.fit([1, 2], [1, 2], [1, 2], smoothing=(-1, 1)), "smoothing"),
    (lambda: sf.fit([1, 2], [1, 2], [1, 2], criterion="aic"), "criterion"),
    (lambda: sf.unger(-0.3), "height"),
    (lambda: sf.unger(0.3, branch="closed"), "branch"),
    (lambda: sf.balance(1, 0.3, omega="-r", free={}), "free"),
    (lambda: sf.balance(1, 0.3, omega="-r", free={"q": 0.1}), "q"),
    (lambda: sf.balance(1, 0.3, omega="-r", mu="m", free={"m": 0.1}, bounds={"q": (0, 1)}), "bounds"),
    (lambda: sf.balance(1, 0.3, omega="-r", mu="m", free={"m": 2.0}, bounds={"m": (0, 1)}), "bound"),
    (lambda: sf.balance(1, 0.3, omega="-r", mu="m", free={"m": 0.1}, pp="1"), "all three"),
    (lambda: sf.balance(1, 0.3, omega="-r", mu="m", free={"m": 0.1}, scale="log"), "scale"),
    (lambda: sf.balance(1, 0.3, omega="-r", mu="m", free={"m": 0.1}, noise_draws=-1), "noise_draws"),
    (lambda: sf.balance(1, 0.3, omega="-r", mu="m", free={"m": 0.1}, noise_draws=2.5), "noise_draws"),
]


@pytest.mark.parametrize("call,needle", ERRORS)
def test_bad_input_raises_value_error_with_a_message(call, needle):
    with pytest.raises(ValueError) as e:
        call()
    assert needle in str(e.value), str(e.value)


def test_fit_data_in_the_wrong_scene_is_refused():
    r = np.linspace(0.5, 1.5, 21)[:, None]
    z = np.linspace(0.0, 0.6, 13)[None, :]
    fol = sf.fit(r, z, -r + 0.4 * z**2 + 0.0 * r * z)
    with pytest.raises(ValueError, match="scene"):
        sf.frame(1.0, 0.3, data=fol, geometry="planar")


def test_the_gil_is_released_while_computing():
    """While one thread is inside a long native call, Python code in another
    thread keeps running: the longest pause the main thread sees is a small
    part of the call's duration (with the GIL held it would be all of it)."""
    n = 400_000
    r = np.linspace(0.5, 1.5, n)
    z = np.full(n, 0.3)
    omega = "0.5*erfc((r - 1 + 0.4*z^2)/0.15)"
    sf.residual(r[:1000], z[:1000], omega=omega)  # warm up
    span = {}

    def work():
        # Calls until 0.3 s have passed, whatever the machine's speed.
        span["start"] = time.perf_counter()
        while time.perf_counter() - span["start"] < 0.3:
            sf.residual(r, z, omega=omega)
        span["end"] = time.perf_counter()

    t = threading.Thread(target=work)
    ticks = []
    t.start()
    while t.is_alive():
        ticks.append(time.perf_counter())
        time.sleep(0.001)
    t.join()
    duration = span["end"] - span["start"]
    inside = [x for x in ticks if span["start"] <= x <= span["end"]]
    assert duration > 0.1, duration
    assert len(inside) > 10, (len(inside), duration)
    gaps = np.diff([span["start"], *inside, span["end"]])
    assert gaps.max() < 0.25 * duration, (gaps.max(), duration)


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc")
def test_repeated_calls_do_not_grow_memory():
    n = 100_000
    r = np.linspace(0.5, 1.5, n)
    z = np.full(n, 0.3)
    omega = "0.5*erfc((r - 1 + 0.4*z^2)/0.15)"
    for _ in range(5):
        sf.residual(r, z, omega=omega)
        sf.frame(r, z, omega=omega)
    before = rss_bytes()
    for _ in range(40):
        sf.residual(r, z, omega=omega)
        sf.frame(r, z, omega=omega)
    grown = rss_bytes() - before
    # One call's results are ~40 MB (frame: 42 doubles per point); keeping
    # any of 40 calls' results would show as hundreds of MB.
    assert grown < 30e6, grown


def test_to_xarray_has_the_grid_coordinates():
    xr = pytest.importorskip("xarray")
    r = np.linspace(0.5, 1.0, 4)
    z = np.linspace(0.1, 0.4, 3)
    f = sf.frame(r[:, None], z[None, :], omega="-r + z^2")
    ds = sf.to_xarray(f, r, z)
    assert isinstance(ds, xr.Dataset)
    assert ds["theta"].dims == ("r", "z") and ds["e1"].dims == ("r", "z", "component")
    assert float(ds["theta"].sel(r=r[1], z=z[2])) == f["theta"][1, 2]


def test_the_worked_example_in_docs_python_md_runs(tmp_path, monkeypatch):
    """Every ```python block of docs/python.md, in order, in one namespace."""
    text = (ROOT / "docs" / "python.md").read_text()
    blocks = []
    inside = False
    for line in text.splitlines():
        if line.strip() == "```python":
            inside, block = True, []
        elif inside and line.strip() == "```":
            inside = False
            blocks.append("\n".join(block))
        elif inside:
            block.append(line)
    assert len(blocks) >= 3
    pytest.importorskip("matplotlib")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace = {}
    for b in blocks:
        exec(compile(b, "docs/python.md", "exec"), namespace)
    assert (tmp_path / "kappa1.png").stat().st_size > 10_000


def test_measure_equals_the_cli_on_the_same_file():
    path = ROOT / "examples" / "data" / "synthetic_dem.csv"
    doc = cli_json("measure", "--data", str(path), "--bins", "6")
    d = np.genfromtxt(path, delimiter=",", names=True, comments="#")
    cols = ["s_rr", "s_pp", "s_zz", "s_rz", "s_rp", "s_zp"]
    stress = np.column_stack([d[c] for c in cols])
    m = sf.measure(d["r"], d["z"], d["omega"], stress, bins=6)
    assert len(m["bins"]) == len(doc["bins"]) == 6
    for a, b in zip(m["bins"], doc["bins"]):
        assert a["count"] == b["count"]
        for k in ("theta", "mu", "mu_std", "nu", "nu_std"):
            assert close(a[k], b[k], 1e-12), (k, a[k], b[k])
    for k, v in doc["sfs_form"].items():
        assert close(m["sfs_form"][k], v, 1e-12), k
    assert m["theta_alone"]["consistent"] == doc["theta_alone"]["consistent"]
    p = m["points"]
    ok = p["status"] == 0
    assert ok.sum() == doc["defined"]
    assert p["departures"].shape == (p["mu"].size, 3)
    assert np.all(np.isfinite(p["mu_std"][ok])) and np.all(np.isnan(p["mu"][~ok]))
    with pytest.raises(ValueError, match="stress"):
        sf.measure(d["r"], d["z"], d["omega"], stress[:, :5])
    with pytest.raises(ValueError, match="sign"):
        sf.measure(d["r"], d["z"], d["omega"], -stress)
    # theta_range bins as --theta-range does.
    doc = cli_json("measure", "--data", str(path), "--bins", "6", "--theta-range", "-0.3:0.1")
    m = sf.measure(d["r"], d["z"], d["omega"], stress, bins=6, theta_range=(-0.3, 0.1))
    assert m["theta_range"] == doc["theta_range"] == [-0.3, 0.1]
    for a, b in zip(m["bins"], doc["bins"]):
        assert a["count"] == b["count"] and close(a["mu"], b["mu"], 1e-12)
        assert -0.3 <= a["theta_range"][0] and a["theta_range"][1] <= 0.1
    with pytest.raises(ValueError, match="theta range"):
        sf.measure(d["r"], d["z"], d["omega"], stress, theta_range=(0.3, 0.1))


def test_fit_takes_scattered_points_and_masks_their_gaps():
    rng = np.random.default_rng(5)
    r = rng.uniform(0.6, 1.2, 4000)
    z = rng.uniform(0.0, 0.6, 4000)
    keep = np.hypot(r - 0.75, z - 0.3) > 0.1
    r, z = r[keep][:900], z[keep][:900]
    omega_formula = "0.5*erfc((r - (1 - z^2.5))/(0.05 + 0.05*z))"
    w0 = 0.5 * np.array([math.erfc((a - (1 - b**2.5)) / (0.05 + 0.05 * b)) for a, b in zip(r, z)])
    w = w0 + 0.005 * rng.standard_normal(w0.shape)
    fol = sf.fit(r, z, w)
    assert fol.grid is None and fol.samples == 900
    assert "scattered=900" in repr(fol)
    assert abs(fol.noise_std / 0.005 - 1) < 0.15
    out = sf.frame([0.95, 0.75], [0.3, 0.3], data=fol)
    assert [sf.STATUS[int(s)] for s in out["status"]] == ["ok", "sparse_data"]
    exact = sf.frame(0.95, 0.3, omega=omega_formula)
    for k in ("theta", "kappa1", "kappa3"):
        sd = out[k + "_std"][0]
        assert sd > 0 and abs(out[k][0] - exact[k]) < 3 * sd, (k, out[k][0], exact[k], sd)


def test_measure_and_evaluate_keep_the_input_grid_shape():
    """Grid-shaped input (here z-major, meshgrid's 'xy' indexing) gives
    grid-shaped results: each node's values where that node sits in the
    input, equal to the flat call's."""
    path = ROOT / "examples" / "data" / "synthetic_dem.csv"
    d = np.genfromtxt(path, delimiter=",", names=True, comments="#")
    cols = ["s_rr", "s_pp", "s_zz", "s_rz", "s_rp", "s_zp"]
    stress = np.column_stack([d[c] for c in cols])
    flat = sf.measure(d["r"], d["z"], d["omega"], stress, bins=6)["points"]
    r, z = np.unique(d["r"]), np.unique(d["z"])
    R, Z = np.meshgrid(r, z)  # shape (nz, nr): z major
    index = {(a, b): i for i, (a, b) in enumerate(zip(d["r"], d["z"]))}
    at = np.array([[index[(a, b)] for a, b in zip(ra, za)] for ra, za in zip(R, Z)])
    grid = sf.measure(R, Z, d["omega"][at], stress[at], bins=6)["points"]
    assert grid["mu"].shape == R.shape and grid["departures"].shape == R.shape + (3,)
    assert np.array_equal(grid["r"], R) and np.array_equal(grid["z"], Z)
    for k in ("theta", "mu", "mu_std", "nu", "P", "departures", "status"):
        assert np.array_equal(grid[k], flat[k][at], equal_nan=True), k
    for (i, j), why in grid["reason"].items():
        assert flat["reason"][int(at[i, j])] == why
    fol = sf.fit(R, Z, d["omega"][at])
    ev = fol.evaluate(R[:3, :4], Z[:3, :4])
    assert ev["omega"].shape == (3, 4) and ev["omega_std"].shape == (3, 4)
    row = fol.evaluate(R[1, :4], 0.3)
    assert row["omega"].shape == (4,)
    assert np.array_equal(fol.evaluate(R[1, :4], Z[1, :4])["omega"], ev["omega"][1])


def test_plot_helpers_label_units_and_centre_signed_scales(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    import matplotlib

    matplotlib.use("Agg")
    import shearfree.plot as sp

    r = np.linspace(0.6, 1.3, 36)
    z = np.linspace(0.05, 0.55, 26)
    omega = "0.5*erfc((r - 1 + z^2.5)/0.08)"
    res = sf.residual(r[:, None], z[None, :], omega=omega, mu="0.4", height=0.6)
    ax = sp.field(r, z, res, "kappa1", length_unit="mm")
    assert ax.get_xlabel() == "r [mm]" and ax.get_ylabel() == "z [mm]"
    mesh = ax.collections[0]
    assert mesh.norm.vmin == -mesh.norm.vmax > -np.inf
    assert np.isclose(mesh.norm.vmax, np.nanmax(np.abs(res["kappa1"])))
    bar = ax.figure.axes[-1]
    assert "[mm-1]" in bar.get_ylabel()
    from matplotlib.collections import LineCollection

    lines = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert lines and len(lines[0].get_segments()) > 10  # the sheets: streamlines of e1
    ax.figure.savefig(tmp_path / "kappa1.png")
    assert (tmp_path / "kappa1.png").stat().st_size > 10_000
    ax = sp.field(r, z, res, "R", component=1)
    assert ax.figure.axes[-1].get_ylabel().startswith("R[2]:")
    with pytest.raises(ValueError, match="shape"):
        sp.field(r[:-1], z, res, "theta")
    path = ROOT / "examples" / "data" / "synthetic_dem.csv"
    d = np.genfromtxt(path, delimiter=",", names=True, comments="#")
    stress = np.column_stack([d[c] for c in ["s_rr", "s_pp", "s_zz", "s_rz", "s_rp", "s_zp"]])
    m = sf.measure(d["r"], d["z"], d["omega"], stress, bins=6)
    ax = sp.mu_theta(m, law=lambda t: 0.4 * (1 - 0.75 * t**2), law_label="0.4 (1 - 0.75 theta^2)")
    labels = ax.get_legend_handles_labels()[1]
    assert any(x.endswith("(6 bins)") for x in labels) and "0.4 (1 - 0.75 theta^2)" in labels
    ax.figure.savefig(tmp_path / "mu.png")


def test_forward_equals_the_cli_and_balances_with_its_own_law(tmp_path):
    csv = tmp_path / "f.csv"
    doc = cli_json("forward", "--mu", "0.4*(1 - q*theta^2/2)", "--param", "q=1.5",
                   "--height", "0.5", "--grid", "0.8:1.2:9,0.05:0.3:6", "--csv", str(csv))
    d = np.genfromtxt(csv, delimiter=",", names=True, comments="#", dtype=None, encoding="utf-8")
    r = np.linspace(0.8, 1.2, 9)
    z = np.linspace(0.05, 0.3, 6)
    f = sf.forward(r[:, None], z[None, :], mu="0.4*(1 - q*theta^2/2)", params={"q": 1.5}, height=0.5)
    assert f["theta"].shape == (9, 6) and f["R"].shape == (9, 6, 3)
    ok = f["status"] == 0
    assert ok.sum() == doc["nodes_reached"] > 10
    assert np.allclose(f["theta"].ravel(), d["theta"], rtol=0, atol=1e-12, equal_nan=True)
    assert np.nanmax(f["norm"]) <= doc["self_consistency"]["max_residual"] * (1 + 1e-9) < 1e-9
    assert abs(f["q"] - 1.5) < 1e-12 and abs(f["width_exponent"] - 0.4) < 1e-3
    assert all(isinstance(k, tuple) for k in f["reason"])
    with pytest.raises(ValueError, match="mu = -0.1"):
        sf.forward(r, 0.1, mu="-0.1")
    with pytest.raises(ValueError, match="curvature q"):
        sf.forward(r, 0.1, mu="0.4*(1 + theta^2)")


def test_centre_and_its_fit_equal_the_cli():
    mu = "0.4*(1 - q*theta^2/2)"
    doc = cli_json("forward", "--mu", mu, "--param", "q=0.3", "--height", "0.4",
                   "--grid", "0.8:1.2:3,0.05:0.3:3")
    c = sf.centre(mu=mu, params={"q": 0.3}, height=0.4)
    assert c["rc_surface"] == pytest.approx(doc["centre"]["rc_surface"], abs=1e-12)
    assert c["curve"].shape[1] == 2 and c["curve"][0, 0] == pytest.approx(1.0, abs=1e-9)
    assert c["curve"][-1, 1] == pytest.approx(0.4)
    with pytest.raises(ValueError, match="Legendre"):
        sf.centre(mu=mu, params={"q": 1.5})
    # Surface radii of q = 0.3 itself, with errors: q back within its error.
    hs = [0.1, 0.15, 0.2, 0.25, 0.3, 0.35]
    rc = [sf.centre(mu=mu, params={"q": 0.3}, height=h)["rc_surface"] for h in hs]
    f = sf.fit_centre(mu=mu, free={"q": 0.0}, target={"H": hs, "rc": rc, "rc_std": [1e-3] * 6})
    q = f["parameters"]["q"]
    assert abs(q["value"] - 0.3) < 1e-5 and q["std"] > 0 and f["errors_from"] == "given errors"
    assert f["converged"] and f["alpha"][0] == pytest.approx(1 / 1.3, rel=1e-4)
    fen = sf.fit_centre(mu=mu, free={"q": 0.0})
    doc = cli_json("forward", "--mu", mu, "--fit", "fenistein", "--free", "q=0",
                   "--grid", "0.8:1.2:3,0.05:0.3:3")
    assert fen["parameters"]["q"]["value"] == pytest.approx(doc["fit"]["parameters"]["q"]["value"], abs=1e-12)
    with pytest.raises(ValueError, match="not both"):
        sf.fit_centre(mu=mu, free={"q": 0.0}, target={"H": hs, "z": hs, "rc": rc})


def test_the_dome_and_the_transition_equal_the_cli():
    mu = "0.4*(1 - q*sin(theta)^2/2)"
    doc = cli_json("forward", "--mu", mu, "--param", "q=0.3", "--height", "0.7", "--transition",
                   "--grid", "0.8:1.2:3,0.05:0.3:3")
    c = sf.centre(mu=mu, params={"q": 0.3}, height=0.7, transition=True)
    assert c["branch"] == doc["centre"]["branch"] == "dome"
    assert c["rc_surface"] is None and c["apex_cone_angle"] == 0.0
    assert c["apex_height"] == pytest.approx(doc["centre"]["apex_height"], abs=1e-12)
    assert c["transition"]["height"] == pytest.approx(doc["centre"]["transition"]["height"], abs=1e-12)
    assert 0.05 < c["transition"]["height"] < 0.7
    # The curve runs from the slit up to the apex on the axis.
    assert c["curve"][0] == pytest.approx([1.0, 0.0], abs=1e-9)
    assert c["curve"][-1] == pytest.approx([0.0, c["apex_height"]], abs=1e-12)
    # Below the switch the open band is selected, the dome metastable or absent.
    low = sf.centre(mu=mu, params={"q": 0.3}, height=0.5)
    assert low["branch"] == "open" and low["apex_height"] is None
    # The reference's law (q > 0) has no regular dome, and says why.
    with pytest.raises(ValueError, match="no regular dome"):
        sf.centre(mu="0.4*(1 - 0.25*theta^2/2)", height=0.8)


def test_width_exponent_and_the_centres_alpha_equal_the_cli(tmp_path):
    mu = "0.4*(1 - q*theta^2/2)"
    z = np.linspace(0.04, 0.4, 10)
    w = 0.05 * z**0.45 * (1 + 0.02 * np.sin(3 * np.arange(10)))
    e = sf.width_exponent(z, w, 0.02 * 0.05 * z**0.45)
    assert abs(e["value"] - 0.45) < 3 * e["std"] and e["errors_from"] == "given errors"
    assert sf.width_exponent(z, 0.05 * z**0.45)["value"] == pytest.approx(0.45, abs=1e-12)
    table = tmp_path / "w.csv"
    table.write_text("z,w,w_std\n" + "".join(f"{float(a)!r},{float(b)!r},{float(0.02 * 0.05 * a**0.45)!r}\n" for a, b in zip(z, w)))
    doc = cli_json("forward", "--mu", mu, "--fit", "fenistein", "--free", "q=0", "--widths", str(table),
                   "--grid", "0.8:1.2:3,0.05:0.3:3")
    f = sf.fit_centre(mu=mu, free={"q": 0.0}, widths={"z": z, "w": w, "w_std": 0.02 * 0.05 * z**0.45})
    assert f["widths"]["value"] == pytest.approx(doc["fit"]["alpha"]["widths"]["value"], abs=1e-12)
    assert f["widths"]["one_q_explains_both"] is False
    assert doc["fit"]["alpha"]["one_q_explains_both"] is False
    with pytest.raises(ValueError, match="widths"):
        sf.width_exponent([0.1, 0.2, 0.3], [0.01, -0.02, 0.03])


def _zone_fit():
    r = np.linspace(0.5, 1.5, 41)
    z = np.linspace(0.0, 0.6, 25)
    R, Z = np.meshgrid(r, z, indexing="ij")
    rng = np.random.default_rng(3)
    omega = 0.5 * np.vectorize(math.erfc)((R - 1 + 0.5 * Z**2) / 0.2)
    return sf.fit(R, Z, omega + 0.002 * rng.standard_normal(omega.shape))


def test_outputs_select_the_arrays_and_keep_their_values():
    fol = _zone_fit()
    h = np.linspace(0.8, 1.2, 30)
    z = np.full(30, 0.3)
    for call, kw, wanted in [
        (sf.frame, dict(omega="0.5*erfc((r - 1 + 0.4*z^2)/0.15)"), ("kappa1", "kappa3")),
        (sf.frame, dict(data=fol), ("kappa3", "theta_std")),
        (sf.residual, dict(data=fol, height=0.6), ("R", "R_std")),
        (sf.residual, dict(data=fol, height=0.6), ("kappa1_std",)),
    ]:
        whole = call(h, z, **kw)
        part = call(h, z, outputs=wanted, **kw)
        arrays = {k for k, v in part.items() if isinstance(v, np.ndarray)}
        assert arrays == {"theta", "status", *wanted}, (call.__name__, arrays)
        assert np.array_equal(part["status"], whole["status"])
        for k in ("theta", *wanted):
            assert np.array_equal(part[k], whole[k], equal_nan=True), (call.__name__, k)
        assert np.any(np.isfinite(part[wanted[0]]))
    ev = fol.evaluate(h, z, outputs=("omega",))
    assert set(ev) == {"omega"}
    assert np.array_equal(ev["omega"], fol.evaluate(h, z)["omega"])


@pytest.mark.parametrize("call,kw,name,needle", [
    (sf.frame, dict(omega="r - z"), "kappa2", "expected some of theta"),
    (sf.frame, dict(omega="r - z"), "theta_std", "error bars come with data="),
    (sf.residual, dict(omega="r - z"), "R_std", "error bars come with data="),
])
def test_an_unknown_output_is_a_value_error(call, kw, name, needle):
    with pytest.raises(ValueError, match=needle):
        call([1.0], [0.3], outputs=[name], **kw)
    with pytest.raises(ValueError, match="not an output of evaluate"):
        _zone_fit().evaluate([1.0], [0.3], outputs=["theta"])
