"""Structured config of the flocking experts (``flocking=`` group). Stdlib only.

``flocking.expert`` picks the model; the top-level gains are the paper's Reynolds model (eq. 1-5)
and stay exactly as they were, the other experts read their own nested block. ``r_max_m``,
``vmax_ms`` and ``max_neighbours`` are shared by every expert.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from i2sl.errors import check
from i2sl.targets import check_spec

EXPERTS = ("reynolds", "reynolds_safe", "olfati_saber", "vasarhelyi")  # i2sl's own (i2sl.flocking.experts)
EXPERT_CHOICES = (*EXPERTS, "custom")  # flocking.expert; custom: the user's function named by flocking.target


def _positive(block: str, obj: object, names: tuple[str, ...], strict: bool = True) -> None:
    for name in names:
        v = getattr(obj, name)
        check(v > 0 if strict else v >= 0, f"flocking.{block}.{name}", v, "must be > 0" if strict else "must be >= 0")


@dataclass(kw_only=True)
class ReynoldsSafeParams:
    """Reynolds with the leader as a separation neighbour and undiluted repulsion (issue 9)."""

    k_sep: float = 3.0  # follower separation gain [m^2/s], summed over neighbours (not / |N_i|)
    k_sep_leader: float = 5.0  # leader separation gain [m^2/s]; 3 let a follower drawn across the leader's path be hit (docs/experts.md)
    r_sep_m: float = 4.0  # separation acts on neighbours closer than this [m]
    k_coh: float = 0.3  # cohesion gain [1/s], on the neighbours' mean offset (as eq. 3)
    k_mig: float = 1.0  # migration gain [m/s] (eq. 4)

    def __post_init__(self) -> None:
        _positive("reynolds_safe", self, ("k_sep", "k_sep_leader", "k_coh", "k_mig"), strict=False)
        _positive("reynolds_safe", self, ("r_sep_m",))


@dataclass(kw_only=True)
class OlfatiSaberParams:
    """Olfati-Saber 2006, Algorithm 2 (alpha-lattice, the leader as gamma-agent), velocity setpoints."""

    d_m: float = 1.8  # desired lattice spacing d [m] (paper example 7 m, scaled to this swarm)
    r_ratio: float = 1.2  # interaction range r = r_ratio d (paper: 1.2)
    a: float = 5.0  # action-function gain a of phi (paper: 5)
    b: float = 5.0  # action-function gain b of phi (paper: 5; a = b is symmetric)
    eps: float = 0.1  # sigma-norm parameter epsilon [1/m] (paper: 0.1)
    h: float = 0.2  # bump-function plateau h (paper: 0.2)
    c_alpha_q: float = 1.0  # gain c1^alpha of the lattice gradient term [1/s]
    c_alpha_p: float = 0.3  # gain c2^alpha of the velocity-consensus term [1]
    c1: float = 1.2  # gamma-agent position gain c1 [m/s] (sigma_1 saturates at 1 m)
    c2: float | None = None  # gamma-agent velocity gain c2 [1]; None: 2 sqrt(c1) (paper)

    def __post_init__(self) -> None:
        _positive("olfati_saber", self, ("d_m", "a", "b", "eps", "c1"))
        _positive("olfati_saber", self, ("c_alpha_q", "c_alpha_p"), strict=False)
        check(self.r_ratio > 1, "flocking.olfati_saber.r_ratio", self.r_ratio, "must be > 1 (r beyond d)")
        check(0 < self.h < 1, "flocking.olfati_saber.h", self.h, "must be in (0, 1)")
        check(self.b >= self.a, "flocking.olfati_saber.b", self.b, "must be >= a (0 < a <= b, Olfati-Saber eq. 15)")
        if self.c2 is not None:
            check(self.c2 >= 0, "flocking.olfati_saber.c2", self.c2, "must be >= 0 (or null: 2 sqrt(c1))")

    @property
    def c2_value(self) -> float:
        """c2 [1], 2 sqrt(c1) unless set (Olfati-Saber 2006, Algorithm 2)."""
        return 2.0 * self.c1**0.5 if self.c2 is None else self.c2


@dataclass(kw_only=True)
class VasarhelyiParams:
    """Vasarhelyi et al. 2018 (Sci. Robotics), robotsim's defaults with distances scaled to this swarm."""

    v_flock_ms: float = 1.0  # self-propulsion speed toward the leader [m/s]
    r0_rep_m: float = 2.4  # repulsion range r0_rep [m] (robotsim 25.7 m)
    p_rep: float = 2.0  # repulsion gain p_rep [1/s] (robotsim 0.4 at 25.7 m)
    r0_frict_m: float = 1.0  # friction stopping-point offset r0_frict [m] (robotsim 10 m)
    c_frict: float = 0.05  # friction coefficient C_frict [1] (robotsim 0.0238)
    v_frict_ms: float = 0.5  # friction slack v_frict [m/s] (robotsim 0.5)
    p_frict: float = 2.0  # braking-curve gain p_frict [1/s] (robotsim 0.4 at 10 m)
    a_frict: float = 2.5  # braking-curve acceleration a_frict [m/s^2] (robotsim 2.5)

    def __post_init__(self) -> None:
        _positive("vasarhelyi", self, ("v_flock_ms", "r0_rep_m", "p_frict", "a_frict"))
        _positive("vasarhelyi", self, ("p_rep", "r0_frict_m", "c_frict", "v_frict_ms"), strict=False)


@dataclass(kw_only=True)
class FlockingConfig:
    """The expert pi* of the followers; top-level gains are the paper's Reynolds model."""

    expert: str = "reynolds"  # which model: reynolds, reynolds_safe, olfati_saber, vasarhelyi, custom
    target: str | None = None  # expert=custom: pkg.module:function, (FlockingConfig, Surroundings) -> FlockingCommand
    k_sep: float = 7.0  # reynolds separation gain [m^2/s] (eq. 2)
    k_coh: float = 1.0  # reynolds cohesion gain [1/s] (eq. 3)
    k_mig: float = 1.0  # reynolds migration gain [m/s] (eq. 4)
    r_max_m: float = 100.0  # neighbourhood radius [m] (eq. 1; never binding in the paper), every expert
    vmax_ms: float = 2.0  # norm bound of the command [m/s] (eq. 5), every expert
    max_neighbours: int = 0  # eq. 1 keeps only the k nearest followers within r_max_m, sensed the same way (0: all, the paper)
    reynolds_safe: ReynoldsSafeParams = field(default_factory=ReynoldsSafeParams)  # expert=reynolds_safe
    olfati_saber: OlfatiSaberParams = field(default_factory=OlfatiSaberParams)  # expert=olfati_saber
    vasarhelyi: VasarhelyiParams = field(default_factory=VasarhelyiParams)  # expert=vasarhelyi

    def __post_init__(self) -> None:
        check(self.expert in EXPERT_CHOICES, "flocking.expert", self.expert,
              f"must be one of {', '.join(EXPERT_CHOICES)}")
        if self.expert == "custom":
            check_spec("flocking.target", self.target)
        check(self.target is None or self.expert == "custom", "flocking.target", self.target,
              f"is set but flocking.expert={self.expert!r}; add flocking.expert=custom (or flocking=custom)")
        for name in ("k_sep", "k_coh", "k_mig"):
            check(getattr(self, name) >= 0, f"flocking.{name}", getattr(self, name), "must be >= 0")
        check(self.r_max_m > 0, "flocking.r_max_m", self.r_max_m, "must be > 0")
        check(self.vmax_ms > 0, "flocking.vmax_ms", self.vmax_ms, "must be > 0")
        check(self.max_neighbours >= 0, "flocking.max_neighbours", self.max_neighbours, "must be >= 0 (0: all)")

    def neighbour_cap(self, followers: int) -> int:
        """k of the cut-off for a swarm of ``followers`` followers, 0 when every follower is kept."""
        return self.max_neighbours if 0 < self.max_neighbours < followers - 1 else 0
