"""Type stubs of kanegen's Python extension (the compiled module `kanegen`)."""

from typing import Any, Callable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

Value = Union[float, int, bool, str, Sequence[float]]
"""A value for `set=` or `with_parameters`: a number, a bool, a TOML value as text, or a
sequence of numbers (an array key such as `initial.transverse`)."""

TorqueFn = Callable[[float, float, float, npt.NDArray[np.float64], npt.NDArray[np.float64]], float]
"""`torque(t, theta, omega, q, u) -> float`, N m."""

TorqueJacobianFn = Callable[
    [float, float, float, npt.NDArray[np.float64], npt.NDArray[np.float64]],
    Tuple[float, float, Sequence[float], Sequence[float]],
]
"""`torque_jacobian(t, theta, omega, q, u) -> (d_theta, d_omega, d_q, d_u)`."""

class ModelError(ValueError):
    """A model file that does not validate, located by its first problem."""

    file: str
    line: Optional[int]
    column: Optional[int]
    key: Optional[str]

def models() -> list[str]:
    """The models compiled into the extension, sorted by name."""

def load(name_or_path: str) -> Model:
    """A compiled model by name, or a model file (`*.toml`) by path."""

def sweep(
    models: Union[str, Sequence[str]],
    vary: Mapping[str, Union[Tuple[float, float, int], str]],
    threads: Optional[int] = None,
    t_end: Optional[float] = None,
    method: Optional[str] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    step: Optional[float] = None,
    set: Optional[Mapping[str, Value]] = None,
    force: bool = False,
) -> dict[str, Any]:
    """A grid of runs as `kanegen sweep`: the sweep CSV's columns as NumPy arrays."""

class Model:
    """A model ready to run (compiled, or derived from a file and interpreted)."""

    @property
    def name(self) -> str: ...
    @property
    def order(self) -> str:
        """"zero", "first" or "full"."""
    @property
    def motion(self) -> str:
        """"spin_up" (prescribed) or "free"."""
    @property
    def dof(self) -> int: ...
    @property
    def coordinates(self) -> list[str]:
        """`theta` (free hub), then `q_<family>_<m>_<n>`: the CSV names."""
    @property
    def parameters(self) -> list[str]:
        """The run-time parameters (`[parameters] runtime`)."""
    @property
    def interpreted(self) -> bool: ...
    @property
    def parameter_values(self) -> dict[str, str]: ...
    def with_parameters(
        self, values: Optional[Mapping[str, Value]] = None, **kwargs: Value
    ) -> Model:
        """The model with run-time parameters set: `{"plate.thickness": 0.003}`, a
        panel's `{"panel.right.length": 5.5}`, or as keywords with `__` for the dot
        (`panel__right__length=5.5`) or the key's last part when it is unique."""
    def simulate(
        self,
        t_end: Optional[float] = None,
        method: Optional[str] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        step: Optional[float] = None,
        dt_out: Optional[float] = None,
        torque: Optional[TorqueFn] = None,
        set: Optional[Mapping[str, Value]] = None,
        torque_jacobian: Optional[TorqueJacobianFn] = None,
        theta: Optional[float] = None,
        rho_inf: Optional[float] = None,
        hht_alpha: Optional[float] = None,
    ) -> Run: ...
    def rhs(
        self,
        t: float,
        q: Sequence[float],
        u: Sequence[float],
        set: Optional[Mapping[str, Value]] = None,
    ) -> npt.NDArray[np.float64]: ...
    def frequencies(
        self, omega: Optional[float] = None, set: Optional[Mapping[str, Value]] = None
    ) -> dict[str, Any]: ...
    def linearize(
        self,
        omega: Optional[float] = None,
        inputs: Optional[Sequence[str]] = None,
        outputs: Optional[Sequence[str]] = None,
        closed_loop: bool = False,
        set: Optional[Mapping[str, Value]] = None,
    ) -> dict[str, Any]:
        """The plant: `a`, `b`, `c`, `d` (NumPy), `states`, `inputs`, `outputs`, poles, zeros."""

class Run:
    """A run's rows by column name: `run["tip"]`, `run["q"]` (rows × coordinates)."""

    def __getitem__(self, name: str) -> npt.NDArray[np.float64]: ...
    def __contains__(self, name: str) -> bool: ...
    def __len__(self) -> int: ...
    @property
    def columns(self) -> list[str]: ...
    @property
    def csv_columns(self) -> list[str]: ...
    @property
    def diverged(self) -> bool: ...
    @property
    def t_diverged(self) -> Optional[float]: ...
    @property
    def interrupted(self) -> bool: ...
    @property
    def outcome(self) -> str: ...
    @property
    def stats(self) -> dict[str, Any]: ...
    def to_pandas(self) -> Any:
        """A pandas.DataFrame of the columns (pandas must be installed)."""
