# Paper §IV.B.2: multi-body simulation ascending a 10 deg inclined deformable terrain (Figs 12, 14-17).
schema: rover_scenario/1
name: slope_10deg
description: "level soft soil, then a 10 deg soft-soil slope; the run ends when the rear axle is 0.5 m up the slope"
source: "paper §IV.B.2 (geometry of the approach and slope length: project choice; the paper gives only the 10 deg inclination)"
soil: null                      # default soil of config/soils.yaml (lunar_regolith_simulant); rover-sim --soil overrides
wheel_speed_rad_s: {value: 0.5, source: "project choice (the paper does not state the simulation speed): 0.04 m/s rim speed, the top speed of NASA's Curiosity rover on flat ground"}
duration_s: {value: 150.0, source: "project choice: the rear axle reaches finish_x_m after about 70 s on lunar_regolith_simulant and 97 s on toyoura_sand (20 ms step, both modes); 70 s ended before it in the mock stack and on Toyoura sand"}
dt_s: {value: 0.02, source: "step convergence (scripts/step_convergence.py, docs/study.md): the peak torques agree with 10 and 5 ms within 3 %; at 50 ms the soil forces chattered at full slip (a 4.05 N m spike against 2.1 N m)"}
start_x_m: {value: 0.5, source: "hub abscissa at t = 0: front axle 0.2 m before the slope foot"}
finish_x_m: {value: 1.5, source: "slope foot (1.0 m) + 0.5 m"}
terrain:
  segments:
    - {length_m: 1.0, slope_deg: 0.0, material: soil}
    - {length_m: 2.5, slope_deg: 10.0, material: soil}
    - {length_m: 1.0, slope_deg: 0.0, material: soil}
