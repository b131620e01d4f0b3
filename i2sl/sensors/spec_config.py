"""Config of the parametric "spec" radio (``sensor.family=spec``): range and AoA errors set directly.

Stdlib only (imported by :mod:`i2sl.sensors.config`); the model is in :mod:`i2sl.sensors.spec`.
"""

from __future__ import annotations

from dataclasses import dataclass

from i2sl.errors import check

RANGE_MODELS = ("lognormal", "gaussian", "absolute")


@dataclass(kw_only=True)
class SpecConfig:
    """A radio described by its datasheet errors, for choosing hardware (``i2sl specmap``).

    Range (d the true distance, w ~ N(0, 1) per reading):

    - ``lognormal``: d_hat = d exp(s w), s = ``range_sigma_pct`` / 100 (what RSS ranging gives:
      log-normal shadowing of sigma_dB is s = sigma_dB ln(10) / (10 n));
    - ``gaussian``: d_hat = d (1 + s w) (a relative error, clipped at the encoding floor);
    - ``absolute``: d_hat = d + ``range_sigma_m`` w (UWB-like two-way ranging).

    Angles: azimuth + N(0, ``az_sigma_deg``) wrapped to [0, 2 pi), elevation + N(0,
    ``el_sigma_deg``) clipped to +-90 deg. Angle errors are i.i.d. per reading; the range's w is
    i.i.d. too, or with ``decorr_m`` > 0 correlated over each link's relative displacement as
    Gudmundson's shadowing (AR(1), rho = exp(-delta / decorr_m), one w per unordered pair, so a
    hovering pair keeps its range error: what RSS ranging under shadowing does).

    The range rides in the RSS channel as the encoding radio's mean reading at d_hat,
    P_0 - 10 n log10(max(d_hat, floor)) - ``rss_offset_db`` (n, floor, P_0 from the sensor
    config), which :func:`~i2sl.sensors.wireless.invert_range_m` inverts exactly (it adds the
    offset back as the radio's mean noise loss). With the paper radio's numbers and offset
    6 sqrt(2/pi) dB (its folded noise mean), a model trained under ``sensor=paper`` reads it in
    its own units.
    """

    range_model: str = "lognormal"  # "lognormal" or "gaussian" (sigma in % of distance), "absolute" (sigma in m)
    range_sigma_pct: float = 10.0  # relative range error sigma [% of distance] (lognormal, gaussian)
    range_sigma_m: float = 0.25  # absolute range error sigma [m] (absolute)
    az_sigma_deg: float = 5.0  # azimuth error sigma [deg]
    el_sigma_deg: float = 5.0  # elevation error sigma [deg]
    rss_offset_db: float = 0.0  # mean loss subtracted from the encoded RSS, added back on inversion [dB]
    decorr_m: float = 0.0  # range error decorrelation distance over the link's displacement [m] (0: i.i.d.)

    def __post_init__(self) -> None:
        check(self.range_model in RANGE_MODELS, "sensor.spec.range_model", self.range_model,
              f"must be one of {RANGE_MODELS}")
        check(self.range_sigma_pct >= 0, "sensor.spec.range_sigma_pct", self.range_sigma_pct, "must be >= 0")
        check(self.range_sigma_m >= 0, "sensor.spec.range_sigma_m", self.range_sigma_m, "must be >= 0")
        check(self.az_sigma_deg >= 0, "sensor.spec.az_sigma_deg", self.az_sigma_deg, "must be >= 0")
        check(self.el_sigma_deg >= 0, "sensor.spec.el_sigma_deg", self.el_sigma_deg, "must be >= 0")
        check(self.decorr_m >= 0, "sensor.spec.decorr_m", self.decorr_m, "must be >= 0 (0: i.i.d.)")
        check(self.rss_offset_db >= 0, "sensor.spec.rss_offset_db", self.rss_offset_db, "must be >= 0")

    @property
    def correlated(self) -> bool:
        """Whether the range error is carried across steps (``decorr_m`` > 0)."""
        return self.decorr_m > 0

    @property
    def range_unit(self) -> str:
        """The unit of this model's range sigma: "%" or "m"."""
        return "m" if self.range_model == "absolute" else "%"
