# Case 1 in moderate Dryden turbulence (MIL-F-8785C): at 1000 m (3281 ft) the
# medium/high-altitude model applies: sigma_u = sigma_v = sigma_w = 3.16 m/s (10.4 ft/s, the
# 1e-3 exceedance row of Fig. 7 interpolated), L = 1750 ft = 533 m. A frozen field along the
# flight path, seeded by the run's seed: the cable and the vehicle fly through the same gusts.
include: case1_lateral_maneuver.yaml
name: turbulence_moderate
description: Case 1 (45 deg lateral maneuver and stationkeeping) in moderate Dryden turbulence.
disturbance:
  # ASSUMPTION: the gust intensities and scale lengths of 1000 m (3281 ft) while the air (density,
  # speed of sound) is Case 1's sea level (Table 1, docs/physics.md "Air"): the low-altitude Dryden
  # form needs a height above ground, which the flat-Earth plant does not model.
  turbulence: {model: dryden, intensity: moderate, altitude_m: 1000.0}
