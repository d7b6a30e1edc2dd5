# A small design sweep (docs/sweeps.md): phantomx with three femur and three tibia lengths;
# per variant the θ–φ workspace area and the quintic's minimal T to the bench goal.
robots:
  - preset: phantomx
    vary:
      femur: [0.060, 0.065, 0.070]      # m
      tibia: [0.125, 0.133, 0.140]      # m
goals:
  list:
    - [0.0524, 0.1047, -0.1222]         # (3°, 6°, −7°), rad
backends: [quintic]
compute: [plan, workspace]
workspace: {range: 0.4, num: 21}
batch_size: 4
