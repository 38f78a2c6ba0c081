"""Type stubs of shearfree (the Python bindings of the Rust library)."""

from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
Angle = Union[float, str]
Result = Dict[str, Any]

__version__: str
STATUS: Dict[int, str]

class StudyFailed(RuntimeError): ...

class SampledFoliation:
    """A P-spline fitted to samples of omega (from :func:`fit`)."""

    @property
    def geometry(self) -> str: ...
    @property
    def model(self) -> str: ...
    @property
    def criterion(self) -> str: ...
    @property
    def smoothing(self) -> Tuple[float, float]: ...
    @property
    def noise_std(self) -> float: ...
    @property
    def edf(self) -> float: ...
    @property
    def segments(self) -> Tuple[int, int]: ...
    @property
    def grid(self) -> Optional[Tuple[int, int]]: ...
    @property
    def samples(self) -> int: ...
    @property
    def range(self) -> Tuple[Tuple[float, float], Tuple[float, float]]: ...
    @property
    def edge_margin(self) -> Tuple[float, float]: ...
    @property
    def noise_gate(self) -> float: ...
    @property
    def smoothing_at_search_edge(self) -> bool: ...
    def evaluate(
        self, h: ArrayLike, z: ArrayLike, outputs: Optional[Sequence[str]] = None
    ) -> Dict[str, npt.NDArray[np.float64]]: ...

def forward(
    r: ArrayLike,
    z: ArrayLike,
    *,
    mu: str = "0.4*(1 - 1.5*theta^2/2)",
    geometry: str = "axisymmetric",
    height: float = 0.6,
    rs: Optional[float] = None,
    start: float = 0.02,
    params: Optional[Mapping[str, float]] = None,
) -> Result: ...
def centre(
    *,
    mu: str = "0.4*(1 - 0.3*theta^2/2)",
    height: float = 0.6,
    rs: float = 1.0,
    params: Optional[Mapping[str, float]] = None,
    transition: bool = False,
) -> Result: ...
def fit_centre(
    *,
    mu: str,
    free: Mapping[str, float],
    target: Any = "fenistein",
    height: float = 0.6,
    rs: float = 1.0,
    params: Optional[Mapping[str, float]] = None,
    widths: Optional[Mapping[str, Any]] = None,
) -> Result: ...
def width_exponent(z: ArrayLike, w: ArrayLike, w_std: Optional[ArrayLike] = None) -> Result: ...
def frame(
    r: ArrayLike,
    z: ArrayLike,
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
) -> Result: ...
def residual(
    r: ArrayLike,
    z: ArrayLike,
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
    height: float = 0.6,
    rho_g: float = 1.0,
    incline: Angle = 0.0,
    outputs: Optional[Sequence[str]] = None,
) -> Result: ...
def check(
    r: ArrayLike,
    z: ArrayLike,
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
) -> Result: ...
def fit(
    r: ArrayLike,
    z: ArrayLike,
    omega: ArrayLike,
    *,
    model: str = "spline",
    smoothing: Optional[Tuple[float, float]] = None,
    criterion: str = "gcv",
    segments: Optional[Tuple[int, int]] = None,
    noise_gate: Optional[float] = None,
    geometry: str = "axisymmetric",
    velocity: bool = False,
) -> SampledFoliation: ...
def unger(
    height: float,
    rs: float = 1.0,
    *,
    branch: str = "auto",
    inner_radius: Optional[float] = None,
    outer_radius: Optional[float] = None,
    tol: float = 1e-11,
) -> Result: ...
def balance(
    r: ArrayLike,
    z: ArrayLike,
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
    height: float = 0.6,
    rho_g: float = 1.0,
    incline: Angle = 0.0,
    pp: Optional[str] = None,
    p: Optional[str] = None,
    tau: Optional[str] = None,
    weights: Tuple[float, float, float] = (1.0, 1.0, 1.0),
    scale: str = "absolute",
    tol: float = 1e-12,
    max_evaluations: int = 400,
    noise_draws: int = 40,
) -> Result: ...
def measure(
    r: ArrayLike,
    z: ArrayLike,
    omega: ArrayLike,
    stress: ArrayLike,
    *,
    geometry: str = "axisymmetric",
    stress_sign: str = "compression",
    bins: int = 10,
    binning: str = "equal-count",
    rho_g: float = 1.0,
    incline: Angle = 0.0,
) -> Result: ...
def to_xarray(
    result: Mapping[str, Any], r: ArrayLike, z: ArrayLike, *, geometry: str = "axisymmetric",
    length_unit: Optional[str] = ...,
) -> Any: ...
def to_dataframe(result: Mapping[str, Any], *, length_unit: Optional[str] = ...) -> Any: ...
