name: merge
description: >
  Two candles side by side (paper fig. 9): their flames lean together and merge smoothly into
  one larger flame.
duration_s: 3.0
solids:
  - name: wick_left
    shape: cylinder
    size: [0.003, 0.006]
    position: [-0.012, 0.0, 0.003]
    temperature_k: 1500.0
    fuel: 1.0
  - name: wick_right
    shape: cylinder
    size: [0.003, 0.006]
    position: [0.012, 0.0, 0.003]
    temperature_k: 1500.0
    fuel: 1.0
