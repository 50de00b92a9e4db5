# The exploration study's FixedTemperature-1: Naive (empty8x8_muzero.yaml) with the visit-count temperature
# held at 1 (no schedule).
base: empty8x8_muzero.yaml
run:
  name: minigrid-empty8x8-fixed-temperature
algorithm:
  temperature_decay_steps: 0
  temperature_schedule: [[0, 1.0]]
