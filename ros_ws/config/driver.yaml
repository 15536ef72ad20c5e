# Seated driver (paper Table 2, 10-DOF Harsha model with head pitch), SI units:
# masses kg, stiffness N/m (kr: N m/rad), damping N s/m (cr: N m s/rad), inertia kg m^2, lever m.
# k43 = 748859 and c4v = c5v = 324.5 as in Table 2 (the MATLAB listing's 748895, 334.5 are typos).
# seat_stiffness_npm and seat_damping_nspm are assumptions (Table 2 has only the seat mass);
# they matter only with run.seat_dof = true.
/**:
  ros__parameters:
    driver:
      m1: 15.13
      m2: 8.95
      m3: 12.92
      m4: 20.0
      m5: 6.04
      head_inertia_kgm2: 0.02497
      head_lever_m: 0.1727
      k1v: 1600.0
      k1h: 15.0
      k2v: 151625.0
      k2h: 905.0
      k4v: 17200.0
      k4h: 2300.0
      k5v: 17200.0
      k5h: 2300.0
      k21: 2300.0
      k32: 177934.0
      k42: 7628.02
      k43: 748859.0
      k54: 5123.28
      k34: 25000.0
      kr: 772.4
      c1v: 104.35
      c1h: 14.0
      c2v: 47.0
      c2h: 15.0
      c4v: 324.5
      c4h: 154.0
      c5v: 324.5
      c5h: 154.0
      c21: 61.0
      c32: 4464.47
      c42: 832.77
      c43: 14440.2
      c54: 137.6
      c34: 266.0
      cr: 18.9
      seat_mass_kg: 20.0
      seat_stiffness_npm: 80000.0
      seat_damping_nspm: 1500.0
