name: merge
description: >
  A two-wick candle (paper fig. 9): the wicks stand 6 mm apart (3 mm of air between them) on
  one wax block; their two flames lean together and merge into one taller flame. Flames merge
  only where the gap between them is narrower than they are wide: two candle flames 0.8 cm
  wide on wicks 20 mm apart (this scene's first spacing) burn side by side
  (README, "Physical model").
duration_s: 3.0
physical_parameters:            # the physical model resolves the flame's mixing layer only
  particle_spacing_m: 0.0015    # from about 1.5 mm (README, "Physical model"; bench/model_gates.py)
solids:
  - name: wick_left
    shape: cylinder
    size: [0.003, 0.006]
    position: [-0.003, 0.0, 0.003]
    temperature_k: 1500.0
    fuel: 1.0
    heat_release_w: 72.0      # physical model: a candle's 0.1 g/min of paraffin, as heat
  - name: wick_right
    shape: cylinder
    size: [0.003, 0.006]
    position: [0.003, 0.0, 0.003]
    temperature_k: 1500.0
    fuel: 1.0
    heat_release_w: 72.0      # physical model: a candle's 0.1 g/min of paraffin, as heat
  - name: wax
    shape: box
    size: [0.040, 0.020, 0.006]
    position: [0.0, 0.0, -0.0045]
    temperature_k: 330.0
probes:                         # where a robot's sensors would sit
  - name: between               # above the gap between the wicks, where the flames merge
    position: [0.0, 0.0, 0.03]
  - name: side
    position: [0.0, -0.05, 0.02]
