"""i2sl package."""
