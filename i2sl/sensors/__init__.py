"""Wireless sensor models (numpy only)."""

from i2sl.sensors.config import SensorConfig
from i2sl.sensors.wireless import RadioModel, invert_range_m, mean_rss_dbm, radio_model, sense

__all__ = ["RadioModel", "SensorConfig", "invert_range_m", "mean_rss_dbm", "radio_model", "sense"]
