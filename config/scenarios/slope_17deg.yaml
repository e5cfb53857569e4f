# Paper §V.A: slope-climbing field test on soft soil inclined at approximately 17 deg (Figs 22a, 23, 25-28).
schema: rover_scenario/1
name: slope_17deg
description: "level soft soil, then a 17 deg soft-soil slope, at the field-test wheel speed"
source: "paper §V.A (wheel speed 0.0625 rad/s, 17 deg); approach and slope length: project choice"
soil: null
wheel_speed_rad_s: {value: 0.0625, source: "paper §V.A.1: each wheel driven at a constant 0.0625 rad/s by PID"}
duration_s: {value: 420.0, source: "project choice: long enough for both axles to reach the slope in both modes on both shipped soils (20 ms step: the rear wheels meet it and the rover stalls at full slip at 245 s uncontrolled and 285 s controlled on lunar_regolith_simulant, 287 s and 353 s on toyoura_sand; docs/study.md). 240 s ended with the rear axle still on the level approach"}
dt_s: {value: 0.02, source: "step convergence (scripts/step_convergence.py, docs/study.md): as slope_10deg; 0.1 mm of travel per step at 5 mm/s"}
start_x_m: {value: 0.65, source: "hub abscissa at t = 0: front axle 0.05 m before the slope foot"}
finish_x_m: {value: 1.3, source: "slope foot (1.0 m) + 0.3 m"}
terrain:
  segments:
    - {length_m: 1.0, slope_deg: 0.0, material: soil}
    - {length_m: 2.0, slope_deg: 17.0, material: soil}
    - {length_m: 1.0, slope_deg: 0.0, material: soil}
