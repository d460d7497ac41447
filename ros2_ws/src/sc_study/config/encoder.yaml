# Measurement realism: what a coarser encoder does to the final error and the current ripple. The crank
# angle (and the FOC's electrical angle) counted by an encoder of N counts per revolution, the controller's
# speed from it by a filtered difference (2 ms), the case with the 1.4 kg load; 0 counts = an ideal angle.
duration: 3.0
case: load
axes:
  controller.mode: [robust, adaptive]
  plant.encoder_resolution: [0, 16384, 4096, 1024, 256]
fixed:
  controller.speed_filter_time_constant: 0.002
