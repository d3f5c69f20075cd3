"""Type stub of the compiled core snake._core (kept in sync by tests/python/test_stub.py)."""

import numpy as np
import numpy.typing as npt

__version__: str
NUM_BODIES: int
NUM_LINKS: int
SENSORS_PER_SIDE: int

_Array = npt.NDArray[np.float64]

class MatsuokaParams:
    a: float
    b: float
    tau_r: float
    tau_a: float
    c: float
    a_psi: float
    w_desc: float
    w_asc: float
    def __init__(
        self,
        *,
        a: float = 4.6062,
        b: float = 10.0355,
        tau_r: float = 0.7696,
        tau_a: float = 1.7728,
        c: float = 0.5,
        a_psi: float = 2.0935,
        w_desc: float = 8.8669,
        w_asc: float = 0.7844,
    ) -> None: ...
    def validate(self) -> None: ...
    def as_dict(self) -> dict[str, float]: ...
    def __eq__(self, arg0: object) -> bool: ...
    def __getstate__(self) -> tuple[float, ...]: ...
    def __setstate__(self, arg0: tuple[float, ...]) -> None: ...

def default_coupling(n_links: int = 4, params: MatsuokaParams | None = None) -> _Array: ...
def head_leading_coupling(n_links: int = 4, params: MatsuokaParams | None = None) -> _Array: ...

class MatsuokaNetwork:
    def __init__(
        self,
        n_links: int = 4,
        params: MatsuokaParams | None = None,
        feedback: str = "af",
        coupling: npt.ArrayLike | None = None,
    ) -> None: ...
    @property
    def n_links(self) -> int: ...
    @property
    def feedback(self) -> str: ...
    @property
    def params(self) -> MatsuokaParams: ...
    @property
    def coupling(self) -> _Array: ...
    @property
    def state(self) -> _Array: ...
    @state.setter
    def state(self, arg1: npt.ArrayLike) -> None: ...
    @property
    def output(self) -> _Array: ...
    def reset(self) -> None: ...
    def step(
        self,
        dt: float,
        u_e: npt.ArrayLike,
        u_f: npt.ArrayLike,
        p_e: npt.ArrayLike | None = None,
        p_f: npt.ArrayLike | None = None,
        kf: float = 1.0,
    ) -> _Array: ...
    def rollout(
        self,
        dt: float,
        n_steps: int,
        u_e: npt.ArrayLike,
        u_f: npt.ArrayLike,
        p_e: npt.ArrayLike | None = None,
        p_f: npt.ArrayLike | None = None,
        kf: npt.ArrayLike = 1.0,
    ) -> _Array: ...

class ContactGate:
    def __init__(self, sensors: int, on_force: float, off_force: float) -> None: ...
    def apply(self, force: npt.ArrayLike) -> _Array: ...
    def reset(self) -> None: ...
    @property
    def sensors(self) -> int: ...
    @property
    def on_force(self) -> float: ...
    @property
    def off_force(self) -> float: ...
    @property
    def touching(self) -> npt.NDArray[np.bool_]: ...

class MatsuokaBatch:
    def __init__(
        self,
        batch: int,
        n_links: int = 4,
        params: MatsuokaParams | None = None,
        feedback: str = "af",
        coupling: npt.ArrayLike | None = None,
    ) -> None: ...
    @property
    def batch(self) -> int: ...
    @property
    def n_links(self) -> int: ...
    @property
    def feedback(self) -> str: ...
    @property
    def params(self) -> MatsuokaParams: ...
    @property
    def coupling(self) -> _Array: ...
    @property
    def state(self) -> _Array: ...
    @state.setter
    def state(self, arg1: npt.ArrayLike) -> None: ...
    @property
    def output(self) -> _Array: ...
    def reset(self) -> None: ...
    def step(
        self,
        dt: float,
        u_e: npt.ArrayLike,
        u_f: npt.ArrayLike,
        p_e: npt.ArrayLike | None = None,
        p_f: npt.ArrayLike | None = None,
        kf: npt.ArrayLike = 1.0,
    ) -> _Array: ...

def normalize_force(F: npt.ArrayLike, a: float) -> float | _Array: ...
def contact_vector(left: npt.ArrayLike, right: npt.ArrayLike) -> _Array: ...
def local_reflex(N: npt.ArrayLike, delta: float = 1e-06) -> tuple[_Array, _Array]: ...
def regulator_action_size(mapping: str) -> int: ...
def decode_regulator_action(a: npt.ArrayLike, mapping: str = "paper") -> tuple[_Array, _Array]: ...
def encode_regulator_action(
    p_e: npt.ArrayLike, p_f: npt.ArrayLike, mapping: str, q_min: float = 0.02
) -> _Array: ...
def contact_triggered(f: npt.ArrayLike, eps: float) -> bool | npt.NDArray[np.bool_]: ...
def link_contact_triggered(
    left: npt.ArrayLike, right: npt.ArrayLike, eps: float
) -> npt.NDArray[np.bool_]: ...
def regulator_gate(
    left: npt.ArrayLike, right: npt.ArrayLike, eps: float, trigger: str = "global"
) -> npt.NDArray[np.bool_]: ...
def regulator_feedback(
    a: npt.ArrayLike,
    left: npt.ArrayLike,
    right: npt.ArrayLike,
    eps: float,
    trigger: str = "global",
    mapping: str = "paper",
) -> tuple[_Array, _Array]: ...

# ---- simulation mechanics (bind_sim.cpp) ----
class PlanarSnakeKernel:
    def __init__(
        self,
        joint_offset: npt.ArrayLike,
        com_offset: npt.ArrayLike,
        body_link: list[int],
        joints_per_link: int,
        joint_stiffness: float,
        joint_damping: float,
        normal_force: npt.ArrayLike,
        stick: npt.ArrayLike,
        wheel_mu: float,
        backward_mu: float,
        ground_mu: float,
        body_force: npt.ArrayLike,
        field_body: list[int],
        field_xy: npt.ArrayLike,
        field_side: npt.ArrayLike,
        field_sensor: list[int],
        field_radius: float,
        field_stiffness: float,
        obstacle_radius: float,
        bend_limit: float = ...,
        limit_stiffness: float = 0.0,
        field_mu: float = 0.0,
        field_slip: float = 0.05,
    ) -> None: ...
    @property
    def num_dofs(self) -> int: ...
    def set_obstacles(self, centers: npt.ArrayLike) -> None: ...
    def set_external(self, forces: npt.ArrayLike | None) -> None: ...
    def set_moment_schedule(self, moments: npt.ArrayLike) -> None: ...
    def update(self, joint_states: tuple) -> None: ...
    def torques(self, joint_states: tuple, substep: int) -> list[float]: ...
    def compute_readings(self) -> None: ...
    @property
    def body_pos(self) -> _Array: ...
    @property
    def body_vel(self) -> _Array: ...
    @property
    def body_fwd(self) -> _Array: ...
    @property
    def q(self) -> _Array: ...
    @property
    def qd(self) -> _Array: ...
    @property
    def readings(self) -> _Array: ...

# ---- tactile sensing (bind_tactile.cpp) ----
TACTILE_MAX_ORDER: int

def tactile_basis_size(order: int) -> int: ...
def tactile_basis(bz: float, br: float, order: int) -> _Array: ...

class Mlx90393Config:
    gain_sel: int
    res_x: int
    res_y: int
    res_z: int
    hallconf: int
    osr: int
    dig_filt: int
    tref: float
    osr2: int
    burst_data_rate: int
    def __init__(
        self,
        gain_sel: int = 3,
        res_x: int = 2,
        res_y: int = 2,
        res_z: int = 2,
        hallconf: int = 0xC,
        osr: int = 2,
        dig_filt: int = 2,
        tref: float = 46696.0,
        osr2: int = 0,
        burst_data_rate: int = 0,
    ) -> None: ...
    def validate(self) -> None: ...
    def sensitivity(self) -> _Array: ...
    def word_range(self) -> _Array: ...
    def conversion_time_us(self) -> float: ...
    def to_microtesla(self, raw: npt.ArrayLike) -> _Array: ...
    def to_words(self, B: npt.ArrayLike) -> _Array: ...
    def saturated(self, raw: npt.ArrayLike) -> bool | _Array: ...
    def temperature(self, word: npt.ArrayLike) -> _Array: ...

class TactileConditioning:
    baseline: _Array
    drift: _Array
    t_ref: float
    alpha: float
    use_temperature: bool
    def __init__(self) -> None: ...
    @staticmethod
    def from_no_contact(
        B: npt.ArrayLike,
        temperature: npt.ArrayLike | None = None,
        alpha: float = 0.0,
        min_span: float = 1.0,
    ) -> TactileConditioning: ...
    def rezero(self, B: npt.ArrayLike, temperature: npt.ArrayLike | None = None) -> None: ...
    def apply(self, B: npt.ArrayLike, temperature: npt.ArrayLike | None = None) -> _Array: ...

class TactileForceModel:
    @staticmethod
    def fit(
        B: npt.ArrayLike,
        F: npt.ArrayLike,
        method: str = "mls",
        order: int = 3,
        h: float = 0.25,
        weight: str = "wendland",
        grid: int = 0,
        min_support: float = 3.0,
        weights: npt.ArrayLike | None = None,
    ) -> tuple[TactileForceModel, dict]: ...
    @staticmethod
    def from_state(state: dict) -> TactileForceModel: ...
    def state(self) -> dict: ...
    @property
    def method(self) -> str: ...
    @property
    def order(self) -> int: ...
    @property
    def h(self) -> float: ...
    @property
    def coefficients(self) -> int: ...
    def predict(self, B: npt.ArrayLike) -> _Array: ...
    def magnitude(self, B: npt.ArrayLike) -> float | _Array: ...
    def evaluate_zr(self, bz: float, br: float) -> tuple[float, float]: ...
    def paper_coefficients(self) -> tuple[_Array, _Array]: ...
