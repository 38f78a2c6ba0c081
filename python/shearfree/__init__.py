"""shearfree: shear-free sheets of slow, dense granular flow, from numpy.

Python bindings of the Rust library shearfree (Depken, van Hecke and van
Saarloos, "Continuum approach to wide shear zones in quasi-static granular
matter", Phys. Rev. E 73, 031302 (2006)). Equations are named by their
labels in the reference (``eq:euler`` is eq. (18)).

Every function takes the scene coordinates as numpy arrays (or anything
``numpy.asarray`` takes) that broadcast against each other: ``r`` and ``z``
in the axisymmetric scene (``geometry="axisymmetric"``, the default), ``x``
and ``z`` in the planar one, both passed as ``r, z``. The results are
C-ordered float64 arrays of the broadcast shape, with the vector and tensor
axes last (``e1`` has shape ``(..., 3)``, ``connection`` ``(..., 3, 3, 3)``).

The sheets (the foliation) are given by exactly one of

* ``omega=``: a level function of the coordinates (a formula, e.g.
  ``"0.5*erfc((r - 1 + z^2)/0.1)"``),
* ``theta=``: the sheet angle field (angle of e1 with the z axis),
* ``family=``: a curve family h(z; A) in ``z`` and the label ``label``,
* ``data=``: a :class:`SampledFoliation` returned by :func:`fit`.

Formulas are the command line's expression language (``+ - * / ^``,
``sqrt exp ln log sin cos tan atan atan2 erf erfc tanh abs min max pi``,
``heaviside(x)``, ``if(c, a, b)``: a where c > 0, else b);
names other than the coordinates get values from ``params``.

Conventions (docs/theory.md, conventions.md of the repository): e3 is
grad(omega)/|grad(omega)| oriented so that cos(theta) > 0 at most points
(``orientation="auto"``, the reference's convention: omega decreasing
outward); ``orientation="as-given"`` keeps e3 along grad(omega).
``connection[..., a, b, c] = e_c . (grad_{e_a} e_b)`` with 0-based indices
for e1, e2, e3. Angles are in radians.

A point where the frame is undefined (on the axis, grad omega = 0, outside
the data, ...) is not an error: its ``status`` is non-zero (see
:data:`STATUS`), its values are NaN, and ``reason`` maps its index to the
reason in words. Bad input (a formula that does not parse, an unknown
name, arrays that do not broadcast, a bad keyword value) raises
``ValueError`` with the command line's message.
"""

from __future__ import annotations

import json as _json
import math as _math
import warnings as _warnings
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

import numpy as _np

from . import _native
from ._native import SampledFoliation

__all__ = [
    "SampledFoliation",
    "STATUS",
    "StudyFailed",
    "balance",
    "check",
    "coarse_grain",
    "fit",
    "forward",
    "centre",
    "fit_centre",
    "frame",
    "measure",
    "residual",
    "to_dataframe",
    "to_xarray",
    "unger",
    "width_exponent",
]

__version__ = _native.library_version()

#: The codes of ``status``: 0 for a defined point, the others name why the
#: frame is undefined there (the ``kind`` of the command line's JSON).
STATUS: Dict[int, str] = dict(_native.status_codes())


class StudyFailed(RuntimeError):
    """A study found no solution for valid input (e.g. no Unger band reaches
    the free surface); the message says why. The command line exits 1 for
    these."""


_KINDS = ("omega", "theta", "family")


def _coordinates(r: Any, z: Any) -> Tuple[Tuple[int, ...], _np.ndarray, _np.ndarray]:
    try:
        a = _np.asarray(r, dtype=_np.float64)
        b = _np.asarray(z, dtype=_np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"the coordinates must be arrays of numbers: {e}") from None
    try:
        a, b = _np.broadcast_arrays(a, b)
    except ValueError:
        raise ValueError(
            f"the coordinate arrays do not broadcast: shapes {a.shape} and {b.shape}"
        ) from None
    shape = a.shape
    return shape, _np.ascontiguousarray(a).reshape(-1), _np.ascontiguousarray(b).reshape(-1)


def _samples(r: Any, z: Any, omega: Any) -> Tuple[_np.ndarray, _np.ndarray, _np.ndarray]:
    """r, z and omega as float64 arrays of one broadcast shape; a masked
    omega's masked entries become NaN (no sample there)."""
    if isinstance(omega, _np.ma.MaskedArray):
        omega = _np.ma.asarray(omega, dtype=_np.float64).filled(_np.nan)
    try:
        return _np.broadcast_arrays(
            _np.asarray(r, dtype=_np.float64),
            _np.asarray(z, dtype=_np.float64),
            _np.asarray(omega, dtype=_np.float64),
        )
    except ValueError as e:
        raise ValueError(f"r, z and omega do not broadcast: {e}") from None


def _foliation(omega, theta, family, data) -> Tuple[str, str, Optional[SampledFoliation]]:
    given = [(k, v) for k, v in zip(_KINDS, (omega, theta, family)) if v is not None]
    n = len(given) + (data is not None)
    if n != 1:
        raise ValueError(
            "give exactly one of omega=, theta=, family=, data= "
            f"({n} given)"
        )
    if data is not None:
        if not isinstance(data, SampledFoliation):
            raise ValueError(
                "argument `data`: expected a SampledFoliation from shearfree.fit, "
                f"got {type(data).__name__}"
            )
        return "omega", "", data
    kind, source = given[0]
    if not isinstance(source, str):
        raise ValueError(f"argument `{kind}`: expected a formula (str), got {type(source).__name__}")
    return kind, source, None


def _params(params: Optional[Mapping[str, float]]) -> Dict[str, float]:
    out: Dict[str, float] = {}
    for k, v in (params or {}).items():
        if not isinstance(k, str):
            raise ValueError(f"argument `params`: names must be str, got {k!r}")
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"argument `params`: `{k}` = {v!r} is not a number") from None
        if not _math.isfinite(x):
            raise ValueError(f"argument `params`: `{k}` = {x} is not finite")
        out[k] = x
    return out


def _angle(incline: Any) -> float:
    """``incline`` in radians: a number, or text the library reads
    (``"0.3"``, ``"0.3rad"``, ``"30deg"``)."""
    if isinstance(incline, str):
        return _native.parse_angle(incline)
    v = float(incline)
    if not _math.isfinite(v):
        raise ValueError(f"argument `incline`: {v} is not finite")
    return v


def _say_notes(notes: Sequence[Tuple[str, float]]) -> None:
    """Say the scene's notes (the library's rules: H from the data's top)."""
    for kind, value in notes:
        if kind == "height_from_data":
            _warnings.warn(
                f"height not given: H = {value} is the top of the data (their largest z), taken "
                "as the free surface for the hydrostatic pressure and for H in formulas; give "
                "height= if the surface lies elsewhere",
                stacklevel=3,
            )


_VECTORS = {
    "e1", "e2", "e3", "R", "R_std", "div_closed_form", "div_frame", "div_cartesian",
    "rel_by_component", "digits_lost", "departures", "departures_std",
}


def _shape_result(d: Dict[str, Any], shape: Tuple[int, ...]) -> Dict[str, Any]:
    """Reshape the flat arrays of the native call to the broadcast shape."""
    out: Dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, _np.ndarray):
            if k == "connection":
                tail: Tuple[int, ...] = (3, 3, 3)
            elif k in _VECTORS:
                tail = (3,)
            else:
                tail = ()
            out[k] = v.reshape(shape + tail)
        elif k == "reasons":
            if len(shape) == 1:
                out["reason"] = {int(i): why for i, why in v}
            else:
                out["reason"] = {
                    tuple(int(j) for j in _np.unravel_index(i, shape)): why for i, why in v
                }
        else:
            out[k] = v
    if "status" in out:
        out["status"] = out["status"].astype(_np.int8, copy=False)
    return out


def _outputs(outputs: Optional[Sequence[str]]) -> Optional[list]:
    """``outputs=`` as the native call takes it: None (all) or a list of
    names (a lone string is one name, not its letters)."""
    if outputs is None:
        return None
    if isinstance(outputs, str):
        return [outputs]
    return [str(o) for o in outputs]


def _note_orientation(d: Dict[str, Any]) -> None:
    o = d.get("orientation", {})
    if o.get("flipped"):
        _warnings.warn(
            "cos(theta) < -1/2 at most points as given (omega increasing outward): e1 and e3 "
            "are reversed (theta + pi, the frame of -omega) so that theta follows the "
            "reference's convention; orientation='as-given' keeps them",
            stacklevel=3,
        )


def frame(
    r: Any,
    z: Any,
    *,
    omega: Optional[str] = None,
    theta: Optional[str] = None,
    family: Optional[str] = None,
    label: str = "A",
    data: Optional[SampledFoliation] = None,
    geometry: str = "axisymmetric",
    params: Optional[Mapping[str, float]] = None,
    orientation: str = "auto",
    outputs: Optional[Sequence[str]] = None,
) -> Dict[str, Any]:
    """The shear-free-sheet frame at the points (r, z).

    Returns a dict of arrays of the broadcast shape S of ``r`` and ``z``:
    ``theta``, ``kappa1`` (d theta/dx^1, the curvature of the sheets'
    traces), ``kappa3`` (d theta/dx^3); ``e1``, ``e2``, ``e3`` of shape
    S + (3,) in the local basis (e_r, e_phi, e_z) (planar: e_x, e_y, e_z);
    ``connection`` of shape S + (3, 3, 3), ``connection[..., a, b, c] =
    e_c . (grad_{e_a} e_b)``; ``status`` (int8, 0 = defined, see
    :data:`STATUS`); ``reason`` (index -> reason, for undefined points
    only); ``orientation`` (whether e1, e3 were reversed). With ``data=``,
    also ``theta_std``, ``kappa1_std``, ``kappa3_std`` (delta method through
    the fit's posterior covariance).

    ``outputs``: the names of the arrays wanted (e.g. ``("kappa1",
    "kappa3")``); ``theta``, ``status``, ``reason`` and ``orientation``
    always come. The others are then neither computed nor stored: theta and
    the curvatures alone take about 28 bytes a point at the peak of the
    call, the whole frame about 316 (docs/performance.md), and the error
    bars are computed only when asked for.
    """
    shape, h, zz = _coordinates(r, z)
    kind, source, fol = _foliation(omega, theta, family, data)
    d = _native.frame(h, zz, geometry, kind, source, label, fol, _params(params), orientation,
                      _outputs(outputs))
    _note_orientation(d)
    return _shape_result(d, shape)



def residual(
    r: Any,
    z: Any,
    *,
    omega: Optional[str] = None,
    theta: Optional[str] = None,
    family: Optional[str] = None,
    label: str = "A",
    data: Optional[SampledFoliation] = None,
    geometry: str = "axisymmetric",
    params: Optional[Mapping[str, float]] = None,
    orientation: str = "auto",
    mu: str = "0.4",
    nu: str = "1",
    pressure: str = "hydrostatic",
    height: Optional[float] = None,
    rho_g: float = 1.0,
    incline: Any = 0.0,
    outputs: Optional[Sequence[str]] = None,
) -> Dict[str, Any]:
    """The force residual R = div(sigma) - F along (e1, e2, e3) (eq. (18))
    for the constitutive law tau = mu(theta) P, P' = nu(theta) P.

    ``mu`` and ``nu`` are formulas in ``theta`` (and the coordinates);
    ``pressure`` is ``"hydrostatic"`` (P = rho_g cos(incline) (H - z)) or a
    formula of the coordinates; ``height`` is the filling height H (free
    surface at z = H; default: with ``data=`` the top of the data, with a
    warning, else 0.6); ``incline`` in radians, or a string such as
    ``"30deg"``. Formulas may use ``H`` and ``rho_g`` by name.

    Returns ``R`` (S + (3,)), ``norm`` (|R|), ``relative`` (|R| / rho_g, the
    command line's column; NaN with rho_g = 0), ``theta``, ``kappa1``,
    ``kappa3``, the stress ``P_prime``, ``P``, ``tau``, ``status``,
    ``reason``, ``orientation``; with ``data=`` also ``R_std`` (S + (3,)),
    ``theta_std``, ``kappa1_std``, ``kappa3_std``. ``outputs``: the names
    of the arrays wanted, as for :func:`frame` (``theta`` always comes).
    """
    shape, h, zz = _coordinates(r, z)
    kind, source, fol = _foliation(omega, theta, family, data)
    d = _native.residual(
        h, zz, geometry, kind, source, label, fol, _params(params), orientation,
        str(mu), str(nu), str(pressure), None if height is None else float(height),
        float(rho_g), _angle(incline),
        # P is asked for too, to check its sign.
        _outputs(outputs if outputs is None else [*_outputs(outputs), "P"]),
    )
    _say_notes(d.pop("notes"))
    height = d.pop("height")
    _note_orientation(d)
    out = _shape_result(d, shape)
    ok = out["status"] == 0
    if _np.any(out["P"][ok] < 0):
        _warnings.warn(
            f"P < 0 at {int(_np.sum(out['P'][ok] < 0))} of {int(_np.sum(ok))} points (above the "
            f"free surface z = H = {height}, or a pressure that goes negative): a cohesionless "
            "material carries no tension there",
            stacklevel=2,
        )
    if outputs is not None and "P" not in _outputs(outputs):
        del out["P"]
    return out


def forward(
    r: Any,
    z: Any,
    *,
    mu: str = "0.4*(1 - 1.5*theta^2/2)",
    geometry: str = "axisymmetric",
    height: float = 0.6,
    rs: Optional[float] = None,
    start: float = 0.02,
    params: Optional[Mapping[str, float]] = None,
) -> Dict[str, Any]:
    """The sheets the friction law ``mu`` (a formula of theta) predicts, as
    ``shearfree forward`` solves them: d ln mu/dx^3 + d theta/dx^1 =
    sin(theta)/(H - z) + 2 cos(theta)/r (planar: without the last term) by
    characteristics from the slit's fan eq:res at ``start * height``, the
    slit at r = ``rs`` (default 1; planar x = 0).

    Returns ``theta``, ``kappa1``, ``kappa3``, the residual ``R`` (S + (3,))
    of eq. (18) of the predicted sheets with their own law (nu = 1,
    hydrostatic, rho g = 1: the self-consistency check) and ``norm``,
    ``status`` and ``reason`` (points the characteristics do not reach, or
    where they cross, are undefined), and the numbers ``q`` (=
    -mu''(0)/mu(0)), ``start_height`` and ``width_exponent`` (alpha near
    the bottom; eq:wide predicts 1/(1+q)).
    """
    shape, h, zz = _coordinates(r, z)
    p = _params(params)
    d = _native.forward(
        h, zz, str(mu), geometry, float(height), None if rs is None else float(rs),
        float(start), p,
    )
    return _shape_result(d, shape)


def centre(
    *,
    mu: str = "0.4*(1 - 0.3*theta^2/2)",
    height: float = 0.6,
    rs: float = 1.0,
    params: Optional[Mapping[str, float]] = None,
    transition: bool = False,
) -> Dict[str, Any]:
    """The centre of the zone that the law ``mu`` (a formula of theta)
    predicts in the split-bottom cell, as ``shearfree forward`` reports it
    under ``centre``: of the curves from the slit at ``rs`` that make the
    torque, integral of (H - z) mu(theta) r^2 ds, stationary, the one of
    least torque (Unger's principle for mu(theta)). It is either the open
    band, which reaches the free surface at z = ``height``, or a dome, which
    closes on the axis below it.

    Returns ``branch`` (``"open"`` or ``"dome"``) and the selected branch's
    fields, None where a field belongs to the other branch: ``rc_surface``
    (Rc at z = H), ``surface_angle`` and ``slope_at_bottom`` (open);
    ``apex_height`` and ``apex_cone_angle`` (dome: the angle below the
    horizontal at which it leaves the axis, 0 for a law smooth there);
    ``torque``, ``legendre_margin`` (the smallest (mu + mu'')/mu along the
    curve), ``other_roots`` and ``curve`` ((N, 2): r, z from the slit up);
    ``fenistein_rc``; ``alternatives`` (the other branch where it exists,
    metastable) and ``absent`` (why a branch does not exist). With
    ``transition=True`` also ``transition``: the filling ``height`` where the
    open band's and the dome's torques cross, with ``apex_height`` and
    ``torque`` there, or ``none`` with the reason (a scan of H/Rs = 0.05..2,
    a few seconds). Raises ValueError where neither branch exists (e.g.
    Legendre's condition mu + mu'' > 0 fails, for mu0 (1 - q theta^2/2) at
    every q >= 1), with both reasons.
    """
    d = _json.loads(_native.centre(str(mu), float(height), float(rs), _params(params), bool(transition)))
    if d["branch"] is None:
        raise ValueError(d["none"])
    d["curve"] = _np.asarray(d["curve"], dtype=float).reshape(-1, 2)
    return d


def fit_centre(
    *,
    mu: str,
    free: Mapping[str, float],
    target: Any = "fenistein",
    height: float = 0.6,
    rs: float = 1.0,
    params: Optional[Mapping[str, float]] = None,
    widths: Optional[Mapping[str, Any]] = None,
) -> Dict[str, Any]:
    """Fit the law's ``free`` parameters (name -> start) so that its centre
    meets ``target``: ``"fenistein"`` (1 - Rc/Rs = (H/Rs)^(5/2) at H/Rs =
    0.10..0.60, without errors: the errors are then scaled by the misfit),
    a mapping with ``H`` and ``rc`` (surface radii in units of Rs), or with
    ``z`` and ``rc`` (the centre inside one cell of ``height`` and ``rs``),
    each with an optional ``rc_std``. The same fit as ``shearfree forward
    --fit``.

    Returns ``parameters`` (name -> {value, std}), ``predicted``, ``rms``,
    ``max_misfit``, ``chi2_per_dof`` and ``p_value`` (None without errors; p < 1e-3: the law's centre does not meet the positions, and the errors are not confidence intervals), ``dof``,
    ``errors_from``, ``q`` and ``alpha`` ([value, std]; alpha = 1/(1+q)) and
    ``converged``. With ``widths`` (a mapping with ``z``, ``w`` and an
    optional ``w_std``: the zone's measured width W(z), e.g. the columns of
    ``fit --data-model erfc --csv``), also ``widths``
    (:func:`width_exponent` of them, with ``one_q_explains_both``: the
    centre's alpha within two standard errors of the difference), as
    ``--widths`` does.
    """
    free_items = [(str(k), float(v)) for k, v in free.items()]
    if isinstance(target, str):
        if target != "fenistein":
            raise ValueError(f"centre target `{target}`: expected 'fenistein' or a mapping")
        kind, x, rc, sd = "fenistein", None, None, None
    else:
        if "H" in target and "z" not in target:
            kind, x = "surface", target["H"]
        elif "z" in target and "H" not in target:
            kind, x = "curve", target["z"]
        else:
            raise ValueError("centre target: give `H` (surface radii) or `z` (a centre curve), not both")
        x = [float(v) for v in _np.ravel(x)]
        rc = [float(v) for v in _np.ravel(target["rc"])]
        sd = target.get("rc_std")
        sd = None if sd is None else [float(v) for v in _np.ravel(sd)]
    out = _native.fit_centre(
        str(mu), free_items, kind, x, rc, sd, float(height), float(rs), _params(params)
    )
    if widths is not None:
        a, s = out["alpha"]
        out["widths"] = _width_exponent(widths, (float(a), float(s)))
    return out


def width_exponent(z: Any, w: Any, w_std: Any = None) -> Dict[str, Any]:
    """The width exponent alpha of measured widths, W ~ z^alpha (eq:wide):
    the slope of ln W against ln z by weighted least squares (weights
    (W / w_std)^2; without ``w_std`` the error is scaled by the scatter).
    Returns ``value``, ``std``, ``prefactor`` (A in W = A z^alpha),
    ``points``, ``z_range``, ``chi2_per_dof`` and ``p_value`` (None without
    errors), ``errors_from`` and ``q`` = 1/alpha - 1. Heights and widths
    must be positive.
    """
    return _width_exponent({"z": z, "w": w, "w_std": w_std}, None)


def _width_exponent(widths: Mapping[str, Any], centre: Optional[Tuple[float, float]]) -> Dict[str, Any]:
    if not isinstance(widths, Mapping) or "z" not in widths or "w" not in widths:
        raise ValueError("argument `widths`: a mapping with `z` and `w` (and optionally `w_std`)")
    z = [float(v) for v in _np.ravel(widths["z"])]
    w = [float(v) for v in _np.ravel(widths["w"])]
    sd = widths.get("w_std")
    sd = None if sd is None else [float(v) for v in _np.ravel(sd)]
    return _json.loads(_native.width_exponent(z, w, sd, centre))


def check(
    r: Any,
    z: Any,
    *,
    omega: Optional[str] = None,
    theta: Optional[str] = None,
    family: Optional[str] = None,
    label: str = "A",
    data: Optional[SampledFoliation] = None,
    geometry: str = "axisymmetric",
    params: Optional[Mapping[str, float]] = None,
    orientation: str = "auto",
    pp: Optional[str] = None,
    p: Optional[str] = None,
    tau: Optional[str] = None,
    tol: float = 1e-10,
) -> Dict[str, Any]:
    """div(sigma) of the SFS stress three independent ways: eq. (18)
    (``div_closed_form``), the moving-frame formula (``div_frame``) and the
    3D Cartesian divergence of the embedded field (``div_cartesian``), each
    S + (3,), with the stress sigma = P' e1e1 + P (e2e2 + e3e3) + tau (e2e3 +
    e3e2) given by the formulas ``pp``, ``p``, ``tau`` of the coordinates
    (defaults as the command line's).

    The verdict has the command line's meaning: ``agree`` is True only when
    at least one point was compared, no point is undefined or
    ill-conditioned (rounding, from cancellation or in a component far
    smaller than the divergence, leaves fewer digits than ``tol`` needs),
    and at every point the three agree to ``tol`` in every component on the
    scale of that component. ``verdict`` is the sentence, ``summary`` the
    counts and maxima, ``digits_lost`` (S + (3,)) and ``ill_conditioned``
    the per-point conditioning.
    """
    shape, h, zz = _coordinates(r, z)
    kind, source, fol = _foliation(omega, theta, family, data)
    d = _native.check(
        h, zz, geometry, kind, source, label, fol, _params(params), orientation,
        pp, p, tau, float(tol),
    )
    _note_orientation(d)
    out = _shape_result(d, shape)
    out["summary"] = _json.loads(out.pop("summary_json"))
    return out


def fit(
    r: Any,
    z: Any,
    omega: Any,
    *,
    model: str = "spline",
    smoothing: Optional[Tuple[float, float]] = None,
    criterion: str = "gcv",
    segments: Optional[Tuple[int, int]] = None,
    noise_gate: Optional[float] = None,
    geometry: str = "axisymmetric",
    velocity: bool = False,
) -> SampledFoliation:
    """Fit a smooth level function to samples of omega, on a full grid or
    scattered.

    ``r``, ``z`` and ``omega`` broadcast against each other (e.g. ``r`` of
    shape (n, 1), ``z`` of shape (1, m) and ``omega`` (n, m), or three flat
    columns); no point may appear twice. NaN in ``omega`` (or a masked
    entry of a numpy masked array) means no sample there: on a grid such a
    node has weight 0, the fit stays a grid fit, and a gap it leaves gets
    status ``sparse_data``. Points that fill less than half of a grid are
    fitted as scattered data (GCV only, at most 625 spline coefficients;
    points in gaps of the data get status ``sparse_data``). ``velocity=True`` takes
    ``omega`` as the azimuthal velocity v_phi and divides it by r in the
    axisymmetric scene (in the planar scene the velocity is used as it is).

    ``model="spline"`` is a tensor-product P-spline (degree 5, third-order
    difference penalty) whose derivatives AD takes exactly; the smoothing
    (lambda_r, lambda_z) is chosen by ``criterion`` ("gcv" or "reml") unless
    ``smoothing`` gives it. The fit is trusted only inside the data, three
    spline segments from the edges, and where |grad omega| exceeds
    ``noise_gate`` of its standard errors (default: set by the fit's
    effective degrees of freedom so that pure noise passes nowhere, about
    4); elsewhere the status says why. Pass the result as ``data=`` to the
    other functions; they return ``*_std`` arrays: the noise propagated
    through the spline with the smoothing bias, calibrated on known zones
    (docs/data.md, "Calibration").
    """
    if model != "spline":
        raise ValueError(
            f"argument `model`: `{model}`; the smoothing model that exists is \"spline\""
        )
    a, b, w = _samples(r, z, omega)
    w = _np.array(w, dtype=_np.float64)
    if velocity and geometry == "axisymmetric":
        with _np.errstate(divide="ignore", invalid="ignore"):
            w = w / a
    flat = [_np.ascontiguousarray(x).reshape(-1) for x in (a, b, w)]
    return _native.fit(
        flat[0], flat[1], flat[2], geometry,
        None if smoothing is None else (float(smoothing[0]), float(smoothing[1])),
        None if segments is None else (int(segments[0]), int(segments[1])),
        criterion, None if noise_gate is None else float(noise_gate),
    )


def coarse_grain(
    files: Any,
    geometry: str,
    grid: Any,
    *,
    kernel: str = "lucy",
    width: Optional[float] = None,
    axis: Tuple[float, float] = (0.0, 0.0),
    map: Optional[Mapping[str, str]] = None,
) -> Dict[str, Any]:
    """LAMMPS/LIGGGHTS text dumps (plain or gzipped, one path or a list, in
    time order) coarse-grained onto a grid, as ``shearfree coarse-grain``
    does (docs/particles.md).

    ``geometry`` is ``"planar"`` (nodes x, z; averaged over y, the flow
    direction) or ``"axisymmetric"`` (nodes r, z about ``axis``); ``grid``
    is ``((a0, a1, n), (z0, z1, m))`` or the text ``"a0:a1:n,z0:z1:m"``;
    ``kernel`` is ``"lucy"`` (``width`` = cutoff radius), ``"gaussian"``
    (``width`` = standard deviation) or ``"bins"``; ``map`` renames dump
    columns (``{"mass": "c_m", "stress": "c_peratom"}``).

    Returns a dict: ``"x"``/``"r"`` and ``"z"`` (the nodes, 1-D), every
    field as a 2-D array of shape (len(h), len(z)) (``phi``, ``rho``, the
    velocity, ``omega``, the stress, compression-positive, ``count``,
    ``strain_rate``, ``inertial_number``) with ``NAME_std`` (time-block
    standard errors, absent for one snapshot), ``"units"`` (in the dump's
    L, M, T), ``"snapshots"``, ``"timesteps"``, ``"has_stress"`` and
    ``"blocks"`` (block length, count and the blocking analysis' outcome).
    Raises ``ValueError`` naming the file and line for a bad dump.
    """
    paths = [str(files)] if isinstance(files, (str, bytes)) or hasattr(files, "__fspath__") else [str(f) for f in files]
    if isinstance(grid, str):
        grid_text = grid
    else:
        (a0, a1, n), (z0, z1, m) = grid
        grid_text = f"{float(a0)!r}:{float(a1)!r}:{int(n)},{float(z0)!r}:{float(z1)!r}:{int(m)}"
    pairs = [f"{k}={v}" for k, v in (map or {}).items()]
    out = _json.loads(
        _native.coarse_grain(
            paths, geometry, grid_text,
            (kernel, None if width is None else float(width)),
            (float(axis[0]), float(axis[1])), pairs,
        )
    )
    h, z = _np.array(out["h"]), _np.array(out["z"])
    result: Dict[str, Any] = {out["coordinates"][0]: h, "z": z}
    for name, values in out["fields"].items():
        result[name] = _np.array(values, dtype=float).reshape(len(h), len(z))
    for key in ("units", "snapshots", "timesteps", "has_stress", "blocks", "correlation_length"):
        result[key] = out[key]
    return result


def unger(
    height: float,
    rs: float = 1.0,
    *,
    branch: str = "auto",
    inner_radius: Optional[float] = None,
    outer_radius: Optional[float] = None,
    tol: float = 1e-11,
) -> Dict[str, Any]:
    """Unger's torque-minimising centre curve of the split-bottom cell
    (``eq:alpha``) at filling height ``height`` and slit radius ``rs``: the
    dict of ``shearfree unger --json`` (``branch="auto"`` selects the branch
    of least torque among the open band, the dome and, with
    ``inner_radius``, the inner-wall branch; ``"open"`` and ``"dome"`` solve
    one). Raises :class:`StudyFailed` when no such curve exists and
    ``ValueError`` for bad input.
    """
    ok, text = _native.unger(
        float(height), float(rs), branch,
        None if inner_radius is None else float(inner_radius),
        None if outer_radius is None else float(outer_radius),
        float(tol),
    )
    if not ok:
        raise StudyFailed(text)
    return _json.loads(text)


def balance(
    r: Any,
    z: Any,
    *,
    free: Mapping[str, float],
    bounds: Optional[Mapping[str, Tuple[Optional[float], Optional[float]]]] = None,
    omega: Optional[str] = None,
    theta: Optional[str] = None,
    family: Optional[str] = None,
    label: str = "A",
    data: Optional[SampledFoliation] = None,
    geometry: str = "axisymmetric",
    params: Optional[Mapping[str, float]] = None,
    orientation: str = "auto",
    mu: str = "0.4",
    nu: str = "1",
    pressure: str = "hydrostatic",
    height: Optional[float] = None,
    rho_g: float = 1.0,
    incline: Any = 0.0,
    pp: Optional[str] = None,
    p: Optional[str] = None,
    tau: Optional[str] = None,
    weights: Tuple[float, float, float] = (1.0, 1.0, 1.0),
    scale: str = "absolute",
    tol: float = 1e-12,
    max_evaluations: int = 400,
    noise_draws: int = 40,
) -> Dict[str, Any]:
    """Fit the free parameters of the formulas so that the force residual
    vanishes at the points, by Levenberg-Marquardt with AD Jacobians: the
    dict of ``shearfree balance --json``.

    ``free`` maps each free name (used by any formula) to its start;
    ``bounds`` maps names to (lower, upper), None for no bound. The stress
    is the law (``mu``, ``nu``, ``pressure``, ``height``) or, when all three
    are given, the fields ``pp``, ``p``, ``tau``. ``scale="stress"``
    minimises R1/P', R2/tau, R3/P. The result has ``parameters`` (name ->
    value, std, ...), ``correlation``, ``residual_rms_start``,
    ``residual_rms``, ``iterations``, ``converged`` and ``reason``; check
    ``converged`` (the command line exits 1 when it is False). With
    ``data``, the errors are the data's (``data`` in the result); their
    noise part comes from ``noise_draws`` refits over draws of the data's
    noise added to the fitted sheets (0: the linear propagation), as
    ``--noise-draws`` does.
    """
    if isinstance(noise_draws, bool) or not isinstance(noise_draws, int) or noise_draws < 0:
        raise ValueError(f"argument `noise_draws`: {noise_draws!r}; expected a whole number >= 0")
    shape, h, zz = _coordinates(r, z)
    kind, source, fol = _foliation(omega, theta, family, data)
    if not isinstance(free, Mapping) or not free:
        raise ValueError("argument `free`: name at least one parameter to fit, {NAME: START}")
    bounds = dict(bounds or {})
    unknown = [k for k in bounds if k not in free]
    if unknown:
        raise ValueError(f"argument `bounds`: {', '.join(unknown)} not among the free parameters")
    items = []
    for name, start in free.items():
        lo, hi = bounds.get(name, (None, None))
        items.append((
            str(name), float(start),
            -_math.inf if lo is None else float(lo),
            _math.inf if hi is None else float(hi),
        ))
    fields = None
    given = [x is not None for x in (pp, p, tau)]
    if all(given):
        fields = (str(pp), str(p), str(tau))
    elif any(given):
        raise ValueError("give all three of pp=, p=, tau= for stress fields, or none for the law")
    w = tuple(float(x) for x in weights)
    if len(w) != 3:
        raise ValueError("argument `weights`: expected three numbers (W1, W2, W3)")
    _, text, notes = _native.balance(
        h, zz, geometry, kind, source, label, fol, _params(params), orientation,
        str(mu), str(nu), str(pressure), None if height is None else float(height),
        float(rho_g), _angle(incline),
        fields, items, w, scale, float(tol), int(max_evaluations), noise_draws,
    )
    _say_notes(notes)
    return _json.loads(text)


def measure(
    r: Any,
    z: Any,
    omega: Any,
    stress: Any,
    *,
    geometry: str = "axisymmetric",
    stress_sign: str = "compression",
    bins: int = 10,
    binning: str = "equal-count",
    rho_g: float = 1.0,
    incline: Any = 0.0,
    theta_range: Optional[Tuple[float, float]] = None,
    stress_std: Any = None,
    correlation_length: Optional[float] = None,
    omega_std: Any = None,
    data_model: str = "spline",
) -> Dict[str, Any]:
    """Test eq:stressr and mu(theta), nu(theta) on measured fields: the dict
    of ``shearfree measure --json`` (``bins``, ``sfs_form``,
    ``theta_alone``, ``balance``, the noise estimates) with per-node arrays
    under ``points``: ``r``/``x``, ``z``, ``theta``, ``theta_std``, ``P``,
    ``mu``, ``mu_std``, ``nu``, ``nu_std``, ``departures`` and
    ``departures_std`` (S + (3,): s12/P, s13/P, (s22 - s33)/P),
    ``status``, ``reason``, each of the input's broadcast shape S and order
    (``reason`` keyed by the input's index).

    ``r``, ``z``, ``omega`` broadcast to the grid's shape S (every node
    once); ``stress`` has shape S + (6,), the components in the scene's
    coordinates in the order s_rr, s_pp, s_zz, s_rz, s_rp, s_zp
    (axisymmetric, p = phi) or s_xx, s_yy, s_zz, s_xz, s_xy, s_yz (planar).
    ``theta_range=(lo, hi)`` (radians) bins only the nodes with theta in
    [lo, hi], as ``--theta-range`` does. ``stress_std`` (the shape of
    ``stress``, positive) gives per-node errors of the stress, as the
    ``NAME_std`` columns of a file do (e.g. :func:`coarse_grain`'s), and
    ``correlation_length`` the length over which they are correlated (the
    coarse-graining kernel's; ``result["correlation_length"]`` of
    :func:`coarse_grain`), as ``--correlation-length`` does.
    ``omega_std`` (the shape of ``omega``, positive) gives per-node errors
    of omega (e.g. :func:`coarse_grain`'s ``v_y_std``), as a file's
    ``NAME_std`` column of the level function does: the smoothing is then
    chosen by the unbiased risk with their covariance (correlated over
    ``correlation_length``) and theta's errors are propagated from them.
    ``data_model="erfc"`` takes the sheets from Fenistein's erfc profile
    at each height instead of the P-spline, as ``--data-model erfc`` does
    (no edge band, so the sheets reach the bottom rows; ``erfc_model`` in
    the result holds its tables).
    """
    a, b, w = _samples(r, z, omega)
    st = _np.asarray(stress, dtype=_np.float64)
    if st.shape != a.shape + (6,):
        raise ValueError(
            f"argument `stress`: shape {st.shape}; expected {a.shape + (6,)} (the six components last)"
        )
    flat = [_np.ascontiguousarray(x).reshape(-1) for x in (a, b, w, st)]
    rng = None if theta_range is None else (float(theta_range[0]), float(theta_range[1]))
    errs = None
    if stress_std is not None:
        e = _np.asarray(stress_std, dtype=_np.float64)
        if e.shape != st.shape:
            raise ValueError(f"argument `stress_std`: shape {e.shape}; expected {st.shape}")
        errs = _np.ascontiguousarray(e).reshape(-1)
    werr = None
    if omega_std is not None:
        e = _np.broadcast_to(_np.asarray(omega_std, dtype=_np.float64), a.shape)
        werr = _np.ascontiguousarray(e).reshape(-1)
    d = _native.measure(
        *flat, geometry, stress_sign, int(bins), binning, float(rho_g), _angle(incline), rng,
        errs, None if correlation_length is None else float(correlation_length), werr,
        str(data_model),
    )
    out = _json.loads(d.pop("json"))
    hname = "r" if geometry == "axisymmetric" else "x"
    pts = _in_input_order(d, flat[0], flat[1], a.shape)
    pts[hname] = pts.pop("h")
    out["points"] = pts
    return out


def _in_input_order(
    d: Dict[str, Any], h: _np.ndarray, z: Any, shape: Tuple[int, ...]
) -> Dict[str, Any]:
    """The per-node arrays of the native ``measure`` (one row a node, the
    grid's h-major order) put back in the order and the shape of the input
    nodes ``h``, ``z`` (flat, of the broadcast shape ``shape``), with the
    vector axes last; ``reason`` keyed by the input's index."""
    order = _np.lexsort((z, h))
    if not (_np.array_equal(h[order], d["h"]) and _np.array_equal(z[order], d["z"])):
        raise RuntimeError("measure: the nodes came back in an unexpected order")
    out: Dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, _np.ndarray):
            if v.ndim == 1 and v.size != order.size:
                v = v.reshape(order.size, -1)  # a vector per node, flat
            put = _np.empty_like(v)
            put[order] = v
            out[k] = put.reshape(shape + v.shape[1:])
        elif k == "reasons":
            out["reason"] = {
                _index(int(order[i]), shape): why for i, why in v
            }
        else:
            out[k] = v
    if "status" in out:
        out["status"] = out["status"].astype(_np.int8, copy=False)
    return out


def _index(flat: int, shape: Tuple[int, ...]) -> Any:
    """A flat index as the index of an array of ``shape`` (an int in 1-D)."""
    if len(shape) == 1:
        return flat
    return tuple(int(j) for j in _np.unravel_index(flat, shape))


def _attributes(names, length_unit: Optional[str]) -> Dict[str, Dict[str, Any]]:
    """CF attributes (long_name, units, ancillary_variables, flags) of the
    variables ``names``, as the netCDF files of the command line give them."""
    table = {n: {"long_name": long, "units": u} for n, long, u in _native.variable_attributes(length_unit)}
    out: Dict[str, Dict[str, Any]] = {}
    for k in names:
        base = k[:-4] if k.endswith("_std") else k
        a = dict(table.get(base, {}))
        if k.endswith("_std") and a:
            a["long_name"] = "standard error of " + a["long_name"]
        if k + "_std" in names:
            a["ancillary_variables"] = k + "_std"
        if k == "status":
            a = {
                "long_name": "status of the point: ok, or why it is undefined",
                "units": "1",
                "flag_values": _np.array(sorted(STATUS), dtype=_np.int8),
                "flag_meanings": " ".join(STATUS[c] for c in sorted(STATUS)),
            }
        out[k] = a
    return out


def _global_attributes(geometry: str, length_unit: Optional[str]) -> Dict[str, str]:
    return {
        "Conventions": "CF-1.8",
        "source": f"shearfree {_native.library_version()} (Python)",
        "geometry": geometry,
        "length_unit": _native.length_metadata(length_unit)[1],
    }


def to_xarray(
    result: Mapping[str, Any], r: Any, z: Any, *, geometry: str = "axisymmetric",
    length_unit: Optional[str] = None,
):
    """A result of :func:`frame`, :func:`residual` or :func:`check` on a grid
    as an ``xarray.Dataset`` with coordinates ``r`` (or ``x``) and ``z``.

    ``r`` and ``z`` are the 1D axes of the grid the result was computed on
    (``frame(r[:, None], z[None, :], ...)``); vector axes become a dimension
    ``component`` (1..3, the paper's indices for e1, e2, e3) and the
    connection's three axes ``a``, ``b``, ``c``. Each variable has the
    ``long_name`` and ``units`` of the command line's netCDF files (lengths
    in ``length_unit``, or ``L``, the data's unit), error bars are linked
    by ``ancillary_variables``, and ``status`` is a CF flag variable. Needs
    xarray (not a dependency of shearfree).
    """
    try:
        import xarray as xr
    except ImportError:
        raise ImportError("to_xarray needs xarray: pip install xarray") from None
    hname = "r" if geometry == "axisymmetric" else "x"
    r = _np.asarray(r, dtype=_np.float64).reshape(-1)
    z = _np.asarray(z, dtype=_np.float64).reshape(-1)
    grid = (r.size, z.size)
    data_vars = {}
    for k, v in result.items():
        if not isinstance(v, _np.ndarray) or v.shape[:2] != grid:
            continue
        tail = v.shape[2:]
        if tail == ():
            dims = (hname, "z")
        elif tail == (3,):
            dims = (hname, "z", "component")
        elif tail == (3, 3, 3):
            dims = (hname, "z", "a", "b", "c")
        else:
            continue
        data_vars[k] = (dims, v)
    if not data_vars:
        raise ValueError(
            f"no array of the result has the grid's shape {grid}; compute it on r[:, None], z[None, :]"
        )
    coords = {hname: r, "z": z}
    for extra in ("component", "a", "b", "c"):
        coords[extra] = _np.arange(1, 4)
    used = {d for dims, _ in data_vars.values() for d in dims}
    coords = {k: v for k, v in coords.items() if k in used}
    ds = xr.Dataset(data_vars, coords=coords, attrs=_global_attributes(geometry, length_unit))
    for k, a in _attributes(list(data_vars), length_unit).items():
        ds[k].attrs.update(a)
    symbol = _native.length_metadata(length_unit)[0]
    for c in (hname, "z"):
        ds[c].attrs.update({"units": symbol, "axis": "Z" if c == "z" else "X"})
    return ds


def to_dataframe(result: Mapping[str, Any], *, length_unit: Optional[str] = None):
    """A per-point result (:func:`frame`, :func:`residual`, :func:`check`,
    or the ``points`` of :func:`measure`) as a ``pandas.DataFrame``: one row
    a point (the arrays flattened in C order), one column a scalar, vectors
    as columns ``NAME1``, ``NAME2``, ``NAME3`` (``R1``..``R3``, as in the
    CSV files; ``e1_1``.. for the frame vectors), the connection left out.
    ``df.attrs`` holds the units and long names by column. Needs pandas."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("to_dataframe needs pandas: pip install pandas") from None
    arrays = {k: v for k, v in result.items() if isinstance(v, _np.ndarray)}
    shape = arrays["status"].shape if "status" in arrays else None
    if shape is None:
        scalars = [v.shape for v in arrays.values() if v.ndim >= 1]
        shape = min(scalars, key=len) if scalars else ()
    n = int(_np.prod(shape))
    cols: Dict[str, _np.ndarray] = {}
    for k, v in arrays.items():
        if v.shape == shape:
            cols[k] = v.reshape(n)
        elif v.shape == (*shape, 3):
            sep = "_" if k[-1].isdigit() else ""
            for c in range(3):
                cols[f"{k}{sep}{c + 1}"] = v.reshape(n, 3)[:, c]
    if not cols:
        raise ValueError("no per-point array in the result")
    df = pd.DataFrame(cols)
    table = _attributes(list(cols), length_unit)
    df.attrs = {"units": {k: a.get("units") for k, a in table.items() if a},
                "long_name": {k: a.get("long_name") for k, a in table.items() if a}}
    return df
