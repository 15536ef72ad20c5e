# Dask settings of the humps workspace (read through DASK_CONFIG, which
# ros_ws/env.sh sets unless you set it; humps_optimiser/doc/cluster.md).
distributed:
  nanny:
    pre-spawn-environ:
      # Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536, which
      # turns off glibc's adaptive mmap threshold: every 128-256 KB array of a
      # run is then mapped and unmapped again, and the core runs about 1.5x
      # slower in a worker than in-process. null leaves glibc's defaults (the
      # same speed as in-process; tests/bench/bench_cluster.py measures it).
      MALLOC_TRIM_THRESHOLD_: null
