name: passing_plate
description: >
  A cold plate passes through a candle flame (paper fig. 7): while it cuts through, the flame
  above it is cooled and pushed aside and the flame shrinks; after it has passed, the flame
  grows back. The plate is kinematic: its scripted path is replaced by poses on
  solids/plate/pose when the ROS node receives them.
duration_s: 4.5
physical_parameters:            # the physical model resolves the flame's mixing layer only
  particle_spacing_m: 0.0015    # from about 1.5 mm (README, "Physical model"; bench/model_gates.py)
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
  - name: plate
    shape: box
    size: [0.036, 0.024, 0.003]   # one particle layer thick
    temperature_k: 300.0
    kinematic: true
    position: [-0.05, 0.0, 0.015]
    path:                       # [t, x, y, z]: 0.1 m/s from left to right
      - [1.5, -0.05, 0.0, 0.015]
      - [2.5, 0.05, 0.0, 0.015]
probes:                         # where a robot's sensors would sit
  - name: on_plate              # a sensor on the plate's top face, carried through the flame
    position: [0.0, 0.0, 0.004]   # one spacing above the top face
    attach_to: plate
  - name: side
    position: [0.05, 0.0, 0.02]
