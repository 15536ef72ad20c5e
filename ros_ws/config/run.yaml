# Run defaults: the paper-compatible run (8 s at 0.5 ms: 16001 samples; RMS over the whole run).
# duration_s [s], sample_rate_hz [Hz], window_start_s / window_end_s [s] (end <= 0: end of run),
# unilateral_tyre: true: tyres cannot pull on the road, for every vehicle; false: the vehicle's
# tyre (the paper's bilateral one for paper, unilateral for every other; humps_sim/doc/vehicles.md);
# seat_dof: add the seat mass;
# head_gravity: add the head's pendulum term of Eq. 41.
/**:
  ros__parameters:
    run:
      duration_s: 8.0
      sample_rate_hz: 2000.0
      unilateral_tyre: false
      seat_dof: false
      head_gravity: false
      window_start_s: 0.0
      window_end_s: 0.0
