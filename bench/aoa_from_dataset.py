"""AoA error of a collected dataset: `python bench/aoa_from_dataset.py <paths.datasets dir>`.

Compares every follower's reading of the leader (samples.leader_obs) with the true bearing from
the flight table at the same episode and step.
"""
import glob
import sys

import numpy as np
import pandas as pd

root = sys.argv[1]
v = sorted(glob.glob(f"{root}/i2sl/v*"))[0]
s = pd.concat([pd.read_parquet(p, columns=["episode", "step", "agent", "leader_obs"])
               for p in glob.glob(f"{v}/samples/*.parquet")])
f = pd.concat([pd.read_parquet(p, columns=["episode", "step", "agent", "x", "y", "z"])
               for p in glob.glob(f"{v}/flight/*.parquet")])
pos = {(e, k, a): np.array([x, y, z]) for e, k, a, x, y, z in zip(f.episode, f.step, f.agent, f.x, f.y, f.z,
                                                                    strict=True)}
obs = np.stack(s.leader_obs.to_numpy()).astype(float)
lead = np.stack([pos[(e, k, 0)] for e, k in zip(s.episode, s.step, strict=True)])
me = np.stack([pos[(e, k, a)] for e, k, a in zip(s.episode, s.step, s.agent, strict=True)])
rel = lead - me
ok = obs[:, 3] > 0
az = np.arctan2(rel[:, 1], rel[:, 0])
err = np.degrees(np.abs(np.angle(np.exp(1j * (obs[:, 1] - az)))))[ok]
el = np.arctan2(rel[:, 2], np.hypot(rel[:, 0], rel[:, 1]))
eerr = np.degrees(np.abs(obs[:, 2] - el))[ok]
d = np.linalg.norm(rel, axis=1)[ok]
print(f"{root}: readings {ok.size}, valid {ok.mean():.3f}; azimuth |error| median {np.median(err):.1f} deg, "
      f"p90 {np.percentile(err, 90):.1f}, >30 deg {np.mean(err > 30):.3f}; elevation median {np.median(eerr):.1f}, "
      f"p90 {np.percentile(eerr, 90):.1f}; leader distance median {np.median(d):.1f} m")
