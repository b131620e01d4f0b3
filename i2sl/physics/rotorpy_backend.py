"""RotorPy rigid-body physics behind :class:`i2sl.physics.interface.Physics` (torch, imported lazily).

All E × N vehicles are one ``BatchedMultirotor`` (RotorPy 3.0, Folk et al. 2023). The 10 Hz
world-frame velocity setpoints are held for a control period and tracked by a PX4-like velocity
loop (PI on velocity, acceleration/tilt envelope; PX4 ``MulticopterPositionControl``) that runs at
every integration step and hands RotorPy a thrust-vector command (``cmd_acc``); RotorPy's
geometric attitude loop, rotor dynamics and aerodynamics do the rest. RotorPy's own ``cmd_vel`` is
a bare P loop (k_v = 10 1/s) without integral or envelope, so a 2 m/s step would ask for
20 m/s^2 (about 64° of tilt); that is not how an autopilot tracks velocity.

Gusts (``sim.rotorpy.gust``): RotorPy's ``BatchedDrydenGust``, one gust per world shared by its
agents (Dryden length scales of metres to hundreds of metres exceed the swarm). Its filter memory is
carried in the state and its torch random draws are seeded from the step's numpy generator in a
forked torch RNG, so ``step`` stays a pure function of (state, setpoints, rng).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import torch
from rotorpy.vehicles.multirotor import BatchedMultirotor, BatchedMultirotorParams
from rotorpy.wind.dryden_winds import BatchedDrydenGust

from i2sl.physics.vehicles import vehicle_params
from i2sl.sim.config import RotorPyConfig, SimConfig
from i2sl.sim.downwash import downwash_accel
from i2sl.sim.dynamics import sanitize_setpoint
from i2sl.sim.state import GRAVITY, SimParams, SwarmState

_GUST_AXES = ("wx_gust", "wy_gust", "wz_gust")
_GUST_MEMORY = ("u_km1", "u_km2", "y_km1", "y_km2")
_CPU = torch.device("cpu")


@dataclass(frozen=True, slots=True)
class RigidState(SwarmState):
    """:class:`SwarmState` plus what the rigid body and its autopilot remember.

    Attributes:
        quat: (E, N, 4) attitude quaternion (i, j, k, w), body to world.
        omega: (E, N, 3) body rates [rad/s].
        rotor: (E, N, 4) rotor speeds [rad/s].
        vel_int: (E, N, 3) integral of the velocity error [m].
        gust: (E, 3, 4) Dryden filter memory per world and axis (u_k-1, u_k-2, y_k-1, y_k-2).
    """

    quat: np.ndarray = field(default=None)
    omega: np.ndarray = field(default=None)
    rotor: np.ndarray = field(default=None)
    vel_int: np.ndarray = field(default=None)
    gust: np.ndarray = field(default=None)


def dryden_intensity(sigma_ms: float, altitude_m: float, dt: float) -> np.ndarray:
    """RotorPy Dryden intensities (3,) whose gusts have stationary standard deviation ``sigma_ms``.

    RotorPy's ``BatchedGustModel`` drives its Tustin-discretised Dryden filter (airspeed V = 1 m/s,
    MIL-F-8785C length scales at ``altitude_m``) with one uniform(-1, 1) sample per step, without
    the 1/sqrt(dt) of a white-noise density, so its ``sig_wind`` is not the resulting standard
    deviation (at dt 0.01 s it gives about 2 % of it). The filter is linear in sig_wind, so the
    stationary std of intensity 1 is sqrt(sum h_k^2 / 3) over its impulse response h.
    """
    from scipy.signal import lfilter

    lz = altitude_m  # [m], the expressions of rotorpy.wind.dryden_utils.BatchedDrydenWind
    lx = 3.281 * lz / ((0.177 + 0.000823 * 3.281 * lz) ** 1.2) / 3.281
    out = np.empty(3)
    for i, length in enumerate((lx, lx, lz)):
        v = 1.0
        b_, c_ = 2 * np.sqrt(3.0) * length / v, 2 * length / v
        alpha = np.sqrt(2 * length / np.pi / v)
        beta, delta, gamma = alpha * b_, 2 * c_, c_ * c_
        c1 = 1.0 + 2 * delta / dt + 4 * gamma / dt ** 2
        num = np.array([alpha + 2 * beta / dt, 2 * alpha, alpha - 2 * beta / dt]) / c1
        den = np.array([1.0, (2.0 - 8 * gamma / dt ** 2) / c1, (1.0 - 2 * delta / dt + 4 * gamma / dt ** 2) / c1])
        impulse = np.zeros(int(40 * c_ / dt) + 1000)
        impulse[0] = 1.0
        h = lfilter(num, den, impulse)
        out[i] = sigma_ms / np.sqrt(np.sum(h ** 2) / 3.0)
    return out


def _t(a: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(a, dtype=np.float64))


@dataclass(frozen=True)
class RotorPyPhysics:
    """RotorPy engine of one world configuration (``sim.engine=rotorpy``).

    The torch vehicle and gust objects are built once per batch size and kept in ``_cache``; they
    hold only constants (the gust's filter memory is overwritten from the state on every step).
    """

    cfg: RotorPyConfig
    params: SimParams  # for the per-agent speed limits and the control period
    control_dt: float  # [s]
    name: str = "rotorpy"
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def substeps(self) -> int:
        """Integration steps per control period."""
        return int(round(self.control_dt / self.cfg.dt_s))

    def _vehicle(self, r: int) -> BatchedMultirotor:
        if ("vehicle", r) not in self._cache:
            p = vehicle_params(self.cfg.vehicle)
            p["motor_noise_std"] = self.cfg.motor_noise_rad_s
            bp = BatchedMultirotorParams([p] * r, r, _CPU)
            x0 = self._torch_state(self._hover_arrays(np.zeros((1, r, 3)), bp))
            self._cache["vehicle", r] = BatchedMultirotor(bp, r, x0, _CPU, control_abstraction="cmd_acc",
                                                          aero=self.cfg.aero, integrator=self.cfg.integrator)
        return self._cache["vehicle", r]

    def _gust(self, e: int) -> BatchedDrydenGust:
        if ("gust", e) not in self._cache:
            mean = torch.tensor([self.cfg.gust_mean_ms] * e, dtype=torch.float64)
            sig = dryden_intensity(self.cfg.gust_sigma_ms, self.cfg.gust_altitude_m, self.cfg.dt_s)
            sigma = torch.tensor(np.tile(sig, (e, 1)), dtype=torch.float64)
            # a float64 altitude: RotorPy's default float32 one puts the filter's near-unit poles in
            # float32 (its coefficients reach 4 L^2 / dt^2 ~ 1e7) and visibly changes the gust variance
            alt = torch.full((e,), self.cfg.gust_altitude_m, dtype=torch.float64)
            self._cache["gust", e] = BatchedDrydenGust(dt=self.cfg.dt_s, avg_wind=mean, sig_wind=sigma,
                                                       altitude=alt, device=_CPU)
        return self._cache["gust", e]

    @staticmethod
    def _hover_arrays(pos: np.ndarray, bp: BatchedMultirotorParams) -> dict[str, np.ndarray]:
        r = pos.shape[0] * pos.shape[1]
        tm = torch.zeros(r, 4, 1, dtype=torch.float64)
        tm[:, 0, 0] = bp.mass[:, 0].double() * bp.g  # collective thrust = weight, no moment
        f = (bp.TM_to_f.double() @ tm)[..., 0]  # (R, 4) rotor thrusts [N]
        w = torch.sqrt(f / bp.k_eta.double()).numpy()
        quat = np.zeros((r, 4))
        quat[:, 3] = 1.0
        return {"x": pos.reshape(r, 3), "v": np.zeros((r, 3)), "q": quat, "w": np.zeros((r, 3)),
                "wind": np.zeros((r, 3)), "rotor_speeds": w}

    @staticmethod
    def _torch_state(a: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        return {k: _t(v) for k, v in a.items()}

    def hover(self, pos: np.ndarray) -> RigidState:
        """Hovering, level, yaw 0, rotors at hover speed, wind at the gust mean.

        Args:
            pos: (E, N, 3) position [m].
        """
        e, n, _ = pos.shape
        veh = self._vehicle(e * n)
        a = self._hover_arrays(np.asarray(pos, dtype=float), veh.params)
        wind = np.broadcast_to(np.asarray(self.cfg.gust_mean_ms, float) if self.cfg.gust else np.zeros(3), (e, 3))
        return RigidState(pos=np.array(pos, dtype=float), vel=np.zeros((e, n, 3)), acc=np.zeros((e, n, 3)),
                          wind=wind.copy(), rejected=np.zeros(e, dtype=np.int64),
                          quat=a["q"].reshape(e, n, 4), omega=np.zeros((e, n, 3)),
                          rotor=a["rotor_speeds"].reshape(e, n, 4), vel_int=np.zeros((e, n, 3)),
                          gust=np.zeros((e, 3, 4)))

    def with_max_speed(self, max_speed: np.ndarray) -> RotorPyPhysics:
        return replace(self, params=replace(self.params, max_speed=np.asarray(max_speed, dtype=float)),
                       _cache=self._cache)

    def _constants(self, r: int) -> dict[str, torch.Tensor]:
        """Per-batch constant tensors of the velocity loop, built once per batch size ``r``.

        ``idxs`` is the all-vehicles index as a tensor: RotorPy indexes every parameter and state
        with it several times per derivative, and its default (a Python list) is converted to a
        tensor at each of those indexings (half of a step at E = 20 before).
        """
        if ("const", r) not in self._cache:
            c = self.cfg
            i_gain = np.array([c.vel_i_xy, c.vel_i_xy, c.vel_i_z])
            self._cache["const", r] = {
                "idxs": torch.arange(r),
                "p": torch.tensor([c.vel_p_xy, c.vel_p_xy, c.vel_p_z], dtype=torch.float64),
                "i": _t(i_gain),
                # anti-windup: the integral term alone never exceeds the envelope
                "int_cap": _t(np.array([c.acc_max_xy, c.acc_max_xy, c.acc_max_up]) / np.maximum(i_gain, 1e-12)),
                "g": torch.tensor([0.0, 0.0, GRAVITY], dtype=torch.float64),
            }
        return self._cache["const", r]

    def _velocity_loop(self, sp: torch.Tensor, v: torch.Tensor, integ: torch.Tensor,
                       k: dict[str, torch.Tensor]) -> torch.Tensor:
        """PX4-like velocity PI (MPC_*_VEL_P/I_ACC) inside the acceleration/tilt envelope.

        Args:
            sp, v, integ: (R, 3) setpoint [m/s], velocity [m/s], error integral [m].
            k: the constants of :meth:`_constants`.

        Returns:
            (R, 3) demanded acceleration [m/s^2] (without gravity).
        """
        c = self.cfg
        a = k["p"] * (sp - v) + k["i"] * integ  # (R, 3)
        acc_xy = min(c.acc_max_xy, GRAVITY * np.tan(np.radians(c.tilt_max_deg)))
        norm = torch.linalg.norm(a[:, :2], dim=-1, keepdim=True).clamp_min(1e-12)
        xy = a[:, :2] * torch.clamp(acc_xy / norm, max=1.0)  # tilt limit (clamp_norm)
        z = a[:, 2:].clamp(-c.acc_max_down, c.acc_max_up)
        return torch.cat([xy, z], dim=-1)

    def step(self, state: RigidState, vel_sp: np.ndarray, rng: np.random.Generator) -> RigidState:
        """Advance one control period (``substeps`` RotorPy steps of ``sim.rotorpy.dt_s``).

        Args:
            state: current state (from :meth:`hover` or a previous step).
            vel_sp: (E, N, 3) velocity setpoint [m/s], world frame, held for the period.
            rng: generator seeding the gusts' (and motor noise's) torch draws.

        Returns:
            the state one control period later; ``acc`` holds the last demanded acceleration [m/s^2].
        """
        sp_np, refused = sanitize_setpoint(vel_sp, self.params, state.pos)
        e, n, _ = state.pos.shape
        r = e * n
        veh = self._vehicle(r)
        k = self._constants(r)
        c, dt = self.cfg, self.cfg.dt_s
        gust = self._gust(e) if c.gust else None
        gust_mem = state.gust.copy()
        seeded = c.gust or c.motor_noise_rad_s > 0
        seed = int(rng.integers(2**62)) if seeded else 0
        # inference mode: no autograd bookkeeping on RotorPy's few hundred small ops per step
        with torch.inference_mode(), torch.random.fork_rng(devices=[], enabled=seeded):
            s = self._torch_state({"x": state.pos.reshape(r, 3), "v": state.vel.reshape(r, 3),
                                   "q": state.quat.reshape(r, 4), "w": state.omega.reshape(r, 3),
                                   "wind": np.repeat(state.wind, n, axis=0),
                                   "rotor_speeds": state.rotor.reshape(r, 4)})
            sp = _t(sp_np.reshape(r, 3))
            integ = _t(state.vel_int.reshape(r, 3))
            wind = _t(state.wind)
            if seeded:
                torch.manual_seed(seed)
            if gust is not None:
                for ax, name in enumerate(_GUST_AXES):
                    model = getattr(gust.wind, name)
                    for j, mem in enumerate(_GUST_MEMORY):
                        setattr(model, mem, _t(gust_mem[:, ax, j]))
            a = torch.zeros(r, 3, dtype=torch.float64)
            ext = None  # the downwash push, held over the period, added after each rigid-body step
            if self.params.downwash is not None:
                ext = _t(downwash_accel(state.pos, self.params.downwash).reshape(r, 3))
            for _ in range(self.substeps):
                if gust is not None:
                    wind = gust.update(0.0, None).double()  # (E, 3) [m/s]
                    s["wind"] = wind.repeat_interleave(n, dim=0)
                integ = torch.clamp(integ + (sp - s["v"]) * dt, -k["int_cap"], k["int_cap"])
                a = self._velocity_loop(sp, s["v"], integ, k)
                s = veh.step(s, {"cmd_acc": a + k["g"]}, dt, idxs=k["idxs"])
                if ext is not None:
                    s["x"] = s["x"] + 0.5 * dt * dt * ext
                    s["v"] = s["v"] + dt * ext
            if gust is not None:
                for ax, name in enumerate(_GUST_AXES):
                    model = getattr(gust.wind, name)
                    for j, mem in enumerate(_GUST_MEMORY):
                        gust_mem[:, ax, j] = getattr(model, mem).double().numpy()
        return replace(state, pos=s["x"].numpy().reshape(e, n, 3), vel=s["v"].numpy().reshape(e, n, 3),
                       acc=a.numpy().reshape(e, n, 3), wind=wind.numpy().copy(), rejected=state.rejected + refused,
                       quat=s["q"].numpy().reshape(e, n, 4), omega=s["w"].numpy().reshape(e, n, 3),
                       rotor=s["rotor_speeds"].numpy().reshape(e, n, 4), vel_int=integ.numpy().reshape(e, n, 3),
                       gust=gust_mem)


def rotorpy_physics(sim: SimConfig, params: SimParams) -> RotorPyPhysics:
    """The :data:`~i2sl.physics.interface.PhysicsFactory` of RotorPy."""
    return RotorPyPhysics(cfg=sim.rotorpy, params=params, control_dt=sim.control_dt)
