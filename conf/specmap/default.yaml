# The sensor-spec map (i2sl specmap): sensor.family=spec over range sigma x AoA sigma, a few zigzag
# flights per cell from the random spawn, for the learned controller and the inverted baseline, with
# the oracle on the same seeds. Range sigma is in % of distance (sensor.spec.range_model=lognormal or
# gaussian) or m (absolute); the AoA sigma applies to azimuth and elevation.
range_sigmas: [2.0, 5.0, 10.0, 20.0, 40.0]
aoa_sigmas_deg: [1.0, 5.0, 10.0, 20.0, 40.0]
flights: 8
experiment: zigzag
spawn: random                  # the line spawn's 1 m start spacing caps every d_min at the oracle's (a blank map)
decorr_m: 10.0                 # range error correlated over 10 m of link displacement (sensor=realistic's d_corr); 0: i.i.d.
controllers: [learned, inverted]
figures: true
