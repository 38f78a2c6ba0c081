"""Figures of shearfree's results on matplotlib (an optional dependency:
``pip install matplotlib``).

* :func:`field` maps one quantity of a gridded result (:func:`shearfree.frame`,
  :func:`shearfree.residual`, :func:`shearfree.check`, or the ``points`` of
  :func:`shearfree.measure` on a grid) with its long name and units on the
  colour bar, the length unit on the axes, a signed scale centred on 0 where
  the sign matters, the undefined nodes hatched, and the sheets (streamlines
  of e1, or contours of a level function) drawn over it.
* :func:`mu_theta` draws :func:`shearfree.measure`'s mu(theta) bins with
  their standard errors over the measured points, and a fitted law.

Each returns the matplotlib ``Axes`` it drew on, and draws on ``ax`` when
given. The labels come from the same table as the netCDF files' attributes.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, Optional

import numpy as np

from . import _attributes

#: Quantities whose sign matters: drawn on a diverging scale symmetric about 0.
_SIGNED = {"theta", "kappa1", "kappa3", "R1", "R2", "R3", "tau", "departures"}


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError:
        raise ImportError("shearfree.plot needs matplotlib: pip install matplotlib") from None
    return plt


def _label(name: str, length_unit: Optional[str]) -> str:
    a = _attributes([name], length_unit).get(name, {})
    long, units = a.get("long_name", name), a.get("units", "")
    return f"{name}: {long}" + (f" [{units}]" if units and units != "1" else "")


def field(
    r: Any,
    z: Any,
    result: Mapping[str, Any],
    name: str,
    *,
    component: Optional[int] = None,
    omega: Any = None,
    ax: Any = None,
    geometry: str = "axisymmetric",
    length_unit: Optional[str] = None,
    sheets: bool = True,
):
    """Map ``result[name]`` over the grid of the 1D axes ``r`` (or x) and
    ``z`` (the result computed at ``r[:, None], z[None, :]``, shape
    (len(r), len(z))). ``component`` picks one of a vector's three (0-based:
    ``name="R", component=1`` is R2). The sheets: contours of ``omega``
    (an array of the grid's shape) where given, else streamlines of e1
    (from ``e1``, or ``theta``: e1 = (sin theta, cos theta)) when the result
    has it (``sheets=False``: none)."""
    plt = _pyplot()
    r = np.asarray(r, dtype=np.float64).reshape(-1)
    z = np.asarray(z, dtype=np.float64).reshape(-1)
    if name not in result:
        raise ValueError(f"the result has no {name!r}; it has {sorted(k for k in result)}")
    v = np.asarray(result[name], dtype=np.float64)
    if component is not None:
        v = v[..., component]
    if v.shape != (r.size, z.size):
        raise ValueError(
            f"{name} has shape {v.shape}; a map needs ({r.size}, {z.size}) (len(r), len(z))"
        )
    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 5.5), layout="constrained")
    signed = name in _SIGNED
    finite = v[np.isfinite(v)]
    if signed:
        top = float(np.max(np.abs(finite))) if finite.size else 1.0
        top = top if top > 0 else 1.0
        mesh = ax.pcolormesh(r, z, v.T, shading="nearest", cmap="RdBu_r", vmin=-top, vmax=top)
    else:
        mesh = ax.pcolormesh(r, z, v.T, shading="nearest", cmap="viridis")
    undefined = ~np.isfinite(v)
    if undefined.any():
        ax.contourf(r, z, undefined.T.astype(float), levels=[0.5, 1.5], colors="none", hatches=["xx"])
    label = _label(name, length_unit)
    if component is not None:
        label = f"{name}[{component + 1}]: " + label.split(": ", 1)[-1]
    plt.colorbar(mesh, ax=ax, label=label)
    unit = f" [{length_unit}]" if length_unit else ""
    hname = "r" if geometry == "axisymmetric" else "x"
    ax.set_xlabel(hname + unit)
    ax.set_ylabel("z" + unit)
    if sheets and omega is not None:
        w = np.asarray(omega, dtype=np.float64)
        cs = ax.contour(r, z, w.T, levels=9, colors="k", linewidths=0.8)
        ax.clabel(cs, fontsize=8, fmt="%.2g")
    elif sheets and ("e1" in result or "theta" in result):
        if "e1" in result:
            e1 = np.asarray(result["e1"], dtype=np.float64)
            u, w = e1[..., 0], e1[..., 2]
        else:
            t = np.asarray(result["theta"], dtype=np.float64)
            u, w = np.sin(t), np.cos(t)
        ax.streamplot(r, z, np.ma.masked_invalid(u.T), np.ma.masked_invalid(w.T), color="k",
                      linewidth=0.6, density=0.8, arrowstyle="-")
    ax.set_xlim(r.min(), r.max())
    ax.set_ylim(z.min(), z.max())
    return ax


def mu_theta(
    measured: Mapping[str, Any],
    *,
    law: Optional[Callable[[np.ndarray], np.ndarray]] = None,
    law_label: str = "fitted law",
    ax: Any = None,
):
    """mu(theta) of :func:`shearfree.measure`: each bin's mean with one
    standard error, the measured nodes faintly behind, and ``law`` (a
    function of theta in radians) as a line; the legend outside the data."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4.8), layout="constrained")
    p = measured["points"]
    ok = np.asarray(p["status"]) == 0
    ax.plot(np.asarray(p["theta"])[ok], np.asarray(p["mu"])[ok], ".", ms=2, color="0.75",
            label="measured nodes")
    bins = measured["bins"]
    theta = np.array([b["theta"] for b in bins])
    ax.errorbar(theta, [b["mu"] for b in bins], yerr=[b["mu_std"] for b in bins], fmt="o",
                color="C0", capsize=3, label=f"bin mean +/- 1 standard error ({len(bins)} bins)")
    if law is not None:
        lo = min(b["theta_range"][0] for b in bins)
        hi = max(b["theta_range"][1] for b in bins)
        t = np.linspace(lo, hi, 200)
        ax.plot(t, law(t), color="C3", label=law_label)
    ax.set_xlabel("theta [rad]")
    ax.set_ylabel("mu = tau / P")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=3, frameon=False, fontsize=8)
    return ax
