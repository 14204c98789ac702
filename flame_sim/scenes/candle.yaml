name: candle
description: >
  A single candle in still air (paper fig. 6): a hot, fuelled wick on a cold wax body.
  The flame forms by itself and settles into a steady state a few centimetres tall.
duration_s: 3.0
physical_parameters:            # the physical model resolves the flame's mixing layer only
  particle_spacing_m: 0.00145   # from about 1.5 mm (README, "Physical model"); the paper's
                                # 1.45 mm, since the node holds it in real time with a 1.85x
                                # margin (bench/results/node_summary.txt, engine 666d4e9)
solids:
  - name: wick
    shape: cylinder
    size: [0.003, 0.006]       # radius, height [m]
    position: [0.0, 0.0, 0.003]
    temperature_k: 1500.0      # the wick's pyrolysis zone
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
  - name: side                  # a heat-flux sensor 5 cm beside the flame
    position: [0.05, 0.0, 0.02]
  - name: tip                   # a thermocouple 3 cm up, in the flame's upper part (the
    position: [0.0, 0.0, 0.03]  # physical flame reaches about 4 cm, its simulated gas 5-8 cm)
