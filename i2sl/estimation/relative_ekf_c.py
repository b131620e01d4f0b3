"""The C99 port of the relative EKF (``c_src/relative_ekf.c``): its host build, a ctypes binding, and
the numpy filter run on the same inputs, for the checks and the MCU row (``make mcu``).

The port is ONE observer's step over its P pairs (the leader and the other followers), float32,
the algorithm of :mod:`i2sl.estimation.relative_ekf` line for line. Its inputs, in the flat layout
the binding, the tests and the MCU harness share (float32 throughout):

- ``own``: (T, 4) per step the observer's own [vx m/s, vy m/s, yaw rate rad/s, height m];
- ``links``: (T, P, 6) per step and pair [received (1/0), range m, sent vx m/s, vy m/s, yaw rate
  rad/s, height m]; a lost exchange's other entries are not read (may be nan).

:func:`numpy_steps` runs the batched numpy filter on B such sequences (observer row 0 of an
N = P + 1 swarm), so the two are compared on exactly the same arithmetic inputs.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import tempfile
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np

from i2sl.atomic import compile_shared_library
from i2sl.errors import UserError
from i2sl.estimation import relative_ekf
from i2sl.estimation.relative_ekf import EkfInputs, RelativeEkfParams, RelativeEkfState

OWN_FIELDS, LINK_FIELDS = 4, 6  # [vx, vy, r, h]; [received, range, vx, vy, r, h]
MAX_PAIRS = 16  # I2SL_EKF_MAX_PAIRS of the host build (relative_ekf.h's default)
STRICT = ("-std=c99", "-pedantic", "-O2", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion")

PARAMS_DTYPE = np.dtype([("estimate_yaw", "<i4"), *((k, "<f4") for k in (
    "vel_sigma_mps", "yaw_rate_sigma_radps", "range_sigma_m", "init_pos_var_m2", "init_yaw_var_rad2",
    "range_bias_slope", "range_bias_offset_m", "median_jump_m", "gate_nis", "stale_after_s", "min_range_m"))])
PAIR_DTYPE = np.dtype([("mean", "<f4", (3,)), ("cov", "<f4", (3, 3)), ("msg_vel_mps", "<f4", (2,)),
                       ("msg_yaw_rate_radps", "<f4"), ("msg_height_m", "<f4"), ("height_diff_m", "<f4"),
                       ("age_s", "<f4"), ("range_hist_m", "<f4", (3,)), ("nis", "<f4"), ("range_count", "<i4"),
                       ("next_slot", "<i4"), ("heard", "<i4"), ("updated", "<i4")])  # i2sl_ekf_pair


def source_dir() -> Path:
    """``relative_ekf.c`` and ``relative_ekf.h`` (package data)."""
    return Path(str(files("i2sl.estimation") / "c_src"))


def params_record(params: RelativeEkfParams) -> np.ndarray:
    """The ``i2sl_ekf_params`` struct of ``params`` (a switch that is None is 0: off), as a 1-element record."""
    rec = np.zeros(1, PARAMS_DTYPE)
    for name in PARAMS_DTYPE.names:
        value = getattr(params, name)
        rec[name] = 0.0 if value is None else value
    return rec


def build_host(out: str | Path, *, cc: str = "gcc") -> Path:
    """Compile the port into a host shared library at ``out`` with ``cc`` and the strict flags (:data:`STRICT`)."""
    if shutil.which(cc) is None:
        raise UserError(f"the EKF's C port needs a C compiler ({cc} is not on PATH)")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    error = compile_shared_library([cc, *STRICT], source_dir() / "relative_ekf.c", out)
    if error is not None:
        raise UserError(f"relative_ekf.c: {cc} failed: {error}")
    return out


def _load(library: Path) -> ctypes.CDLL:
    """The library from a private copy (glibc hands back a library already loaded under the same path)."""
    fd, tmp = tempfile.mkstemp(prefix="i2sl-ekf-", suffix=".so")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(library.read_bytes())
        return ctypes.CDLL(tmp)
    finally:
        os.unlink(tmp)


class CRelativeEkf:
    """One observer's filter in the host build of the C port, driven through ctypes."""

    def __init__(self, library: str | Path, params: RelativeEkfParams, pairs: int) -> None:
        if not 1 <= pairs <= MAX_PAIRS:
            raise UserError(f"the EKF's C port tracks 1 .. {MAX_PAIRS} pairs, not {pairs}")
        self.lib = _load(Path(library))
        for fn, args in (("i2sl_ekf_init", [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32]),
                         ("i2sl_ekf_step", [ctypes.c_void_p] * 4 + [ctypes.c_float]),
                         ("i2sl_ekf_estimate", [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32, ctypes.c_void_p])):
            getattr(self.lib, fn).argtypes, getattr(self.lib, fn).restype = args, ctypes.c_int
        self.params = params  # the filter's, as given
        self._record = params_record(params)  # its i2sl_ekf_params
        self.pairs = pairs
        self._state = np.zeros(4 + MAX_PAIRS * PAIR_DTYPE.itemsize, np.uint8)  # i2sl_ekf_state: int32 pairs, pairs
        self._rel = np.zeros(3, np.float32)
        self.reset()

    def _p(self, a: np.ndarray) -> int:
        return a.ctypes.data

    def reset(self) -> None:
        """Every pair back at Li et al.'s prior (``i2sl_ekf_init``)."""
        if self.lib.i2sl_ekf_init(self._p(self._record), self._p(self._state), self.pairs) != 0:
            raise UserError(f"i2sl_ekf_init refused {self.pairs} pairs")

    @property
    def pair_state(self) -> np.ndarray:
        """(P,) records of :data:`PAIR_DTYPE`: a view of the C state (write to it to set the state)."""
        return self._state[4:].view(PAIR_DTYPE)[: self.pairs]

    def load(self, state: RelativeEkfState, world: int, observer: int) -> None:
        """Set every pair to the numpy filter's pairs (observer, j != observer) of ``world``, in float32."""
        n = state.mean.shape[1]
        if n - 1 != self.pairs:
            raise UserError(f"a state of {n} agents has {n - 1} pairs per observer, this filter {self.pairs}")
        e, i, js = world, observer, [j for j in range(n) if j != observer]
        ps = self.pair_state
        for name in ("mean", "cov", "msg_vel_mps", "msg_yaw_rate_radps", "msg_height_m", "height_diff_m", "age_s",
                     "range_hist_m", "nis", "heard", "updated"):
            ps[name] = getattr(state, name)[e, i, js]
        count = state.range_count[e, i, js]
        ps["range_count"], ps["next_slot"] = np.minimum(count, relative_ekf.HISTORY), count % relative_ekf.HISTORY

    def step(self, own: np.ndarray, links: np.ndarray, dt_s: float) -> None:
        """One ``i2sl_ekf_step``: ``own`` (4,), ``links`` (P, 6) in the module's flat layout."""
        o = np.ascontiguousarray(own, np.float32)
        lk = np.zeros(self.pairs, np.dtype([("received", "<i4"), ("rest", "<f4", (5,))]))  # i2sl_ekf_link
        lk["received"] = np.asarray(links)[:, 0] > 0.5
        lk["rest"] = np.asarray(links, np.float32)[:, 1:]
        if self.lib.i2sl_ekf_step(self._p(self._record), self._p(self._state), self._p(o), self._p(lk), dt_s) != 0:
            raise UserError("i2sl_ekf_step refused its state")

    def estimates(self) -> tuple[np.ndarray, np.ndarray]:
        """(P, 3) float32 estimated p_j - p_i [m] ([x, y, h_j - h_i]) and (P,) bool fresh (``i2sl_ekf_estimate``)."""
        rel, fresh = np.zeros((self.pairs, 3), np.float32), np.zeros(self.pairs, bool)
        for j in range(self.pairs):
            fresh[j] = self.lib.i2sl_ekf_estimate(self._p(self._record), self._p(self._state), j, self._p(self._rel)) == 1
            rel[j] = self._rel
        return rel, fresh


@dataclass(frozen=True, slots=True)
class Track:
    """What a filter made of a sequence, every step: T steps, B sequences, P pairs.

    Attributes:
        rel_m: (T, B, P, 3) estimated p_j - p_i [m], [x, y, h_j - h_i].
        fresh: (T, B, P) bool, the pair is fresh.
        cov_m2: (T, B, P, 3, 3) each pair's covariance.
    """

    rel_m: np.ndarray
    fresh: np.ndarray
    cov_m2: np.ndarray


def c_steps(library: str | Path, params: RelativeEkfParams, own: np.ndarray, links: np.ndarray, dt_s: float) -> Track:
    """The C port on B sequences, one filter each from the prior: ``own`` (T, B, 4), ``links`` (T, B, P, 6)."""
    t, b, p, _ = links.shape
    ekf = CRelativeEkf(library, params, p)
    rel, fresh, cov = np.zeros((t, b, p, 3), np.float32), np.zeros((t, b, p), bool), np.zeros((t, b, p, 3, 3), np.float32)
    for s in range(b):
        ekf.reset()
        for k in range(t):
            ekf.step(own[k, s], links[k, s], dt_s)
            rel[k, s], fresh[k, s] = ekf.estimates()
            cov[k, s] = ekf.pair_state["cov"]
    return Track(rel, fresh, cov)


def observer_inputs(own: np.ndarray, links: np.ndarray) -> EkfInputs:
    """The batched filter's inputs for B observers at row 0 of an N = P + 1 swarm, pairs at columns 1..P.

    Args:
        own: (B, 4) one step's own state; links: (B, P, 6) its links (the module's flat layout).
    """
    b, p, _ = links.shape
    lk = np.asarray(links, np.float64)
    grid = np.zeros((b, p + 1, p + 1, LINK_FIELDS))  # (B, N, N, 6): only row 0 (the observer) is used
    grid[:, 0, 1:] = lk
    rows = np.zeros((b, p + 1, OWN_FIELDS))
    rows[:, 0] = own
    return EkfInputs(own_vel_mps=rows[..., :2], own_yaw_rate_radps=rows[..., 2], own_height_m=rows[..., 3],
                     received=grid[..., 0] > 0.5, range_m=grid[..., 1], msg_vel_mps=grid[..., 2:4],
                     msg_yaw_rate_radps=grid[..., 4], msg_height_m=grid[..., 5])


def numpy_steps(params: RelativeEkfParams, own: np.ndarray, links: np.ndarray, dt_s: float,
                state: RelativeEkfState | None = None) -> tuple[Track, RelativeEkfState]:
    """The numpy filter (float64) on the same B sequences: (its track, its final state)."""
    t, b, p, _ = links.shape
    st = state if state is not None else relative_ekf.init_state(params, b, p + 1)
    rel, fresh, cov = np.zeros((t, b, p, 3)), np.zeros((t, b, p), bool), np.zeros((t, b, p, 3, 3))
    for k in range(t):
        st = relative_ekf.step(params, st, observer_inputs(own[k], links[k]), dt_s)
        rel[k] = relative_ekf.relative_position(st)[:, 0, 1:]
        fresh[k] = relative_ekf.fresh(params, st)[:, 0, 1:]
        cov[k] = st.cov[:, 0, 1:]
    return Track(rel, fresh, cov), st


def flat_inputs(inputs: EkfInputs, observer: int) -> tuple[np.ndarray, np.ndarray]:
    """One step of the batched filter's ``inputs`` for ``observer`` i, in the flat layout: its pairs are the
    other agents j != i in ascending order.

    Returns:
        own (E, 4) and links (E, N - 1, 6) float32.
    """
    n = inputs.received.shape[-1]
    js = [j for j in range(n) if j != observer]
    i = observer
    own = np.stack([inputs.own_vel_mps[:, i, 0], inputs.own_vel_mps[:, i, 1], inputs.own_yaw_rate_radps[:, i],
                    inputs.own_height_m[:, i]], -1)
    links = np.stack([inputs.received[:, i, js], inputs.range_m[:, i, js], inputs.msg_vel_mps[:, i, js, 0],
                      inputs.msg_vel_mps[:, i, js, 1], inputs.msg_yaw_rate_radps[:, i, js],
                      inputs.msg_height_m[:, i, js]], -1)
    return own.astype(np.float32), links.astype(np.float32)
