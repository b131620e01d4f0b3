"""Wireless sensor models (numpy only): Wi-Fi RSS + AoA, UWB ranging + PDoA, CSI + MUSIC."""

from i2sl.sensors.channel import SensorState
from i2sl.sensors.config import CsiConfig, SensorConfig, UwbConfig
from i2sl.sensors.step import sense_step
from i2sl.sensors.wireless import RadioModel, invert_range_m, mean_rss_dbm, radio_model, sense

__all__ = ["CsiConfig", "RadioModel", "SensorConfig", "SensorState", "UwbConfig", "invert_range_m", "mean_rss_dbm",
           "radio_model", "sense", "sense_step"]
