name: wind
description: >
  A candle in a strong side wind (paper fig. 8): the wind rises to 2.5 m/s along +x, holds,
  and falls again. While it blows, the flame bends downwind and shrinks as its heat is carried
  away; afterwards it stands up again. A wind on the ROS topic replaces the schedule.
duration_s: 4.5
physical_parameters:            # the physical model resolves the flame's mixing layer only
  particle_spacing_m: 0.0015    # from about 1.5 mm (README, "Physical model"; bench/model_gates.py)
wind:                           # [t, vx, vy, vz] m/s, piecewise linear
  - [0.0, 0.0, 0.0, 0.0]
  - [1.5, 0.0, 0.0, 0.0]
  - [1.7, 2.5, 0.0, 0.0]
  - [3.0, 2.5, 0.0, 0.0]
  - [3.2, 0.0, 0.0, 0.0]
solids:
  - name: wick
    shape: cylinder
    size: [0.003, 0.006]
    position: [0.0, 0.0, 0.003]
    temperature_k: 1500.0
    fuel: 1.0
    heat_release_w: 72.0      # physical model: the fuel it releases, as heat: 0.1 g/min of
                              # paraffin at 43 kJ/g (REFERENCE_DATA.md, "Candle")
  - name: wax
    shape: cylinder
    size: [0.010, 0.006]
    position: [0.0, 0.0, -0.0045]
    temperature_k: 330.0
    fuel: 0.0
probes:                         # where a robot's sensors would sit
  - name: downwind              # 3 cm downwind, low: the bent flame reaches it in the gust
    position: [0.03, 0.0, 0.01]
  - name: side
    position: [0.0, -0.05, 0.02]
