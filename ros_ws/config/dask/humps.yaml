# Dask settings of the humps workspace (read through DASK_CONFIG, which
# ros_ws/env.sh sets unless you set it; humps_optimiser/doc/cluster.md).
distributed:
  nanny:
    pre-spawn-environ:
      # Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536, which
      # turns off glibc's adaptive mmap threshold: every 128-256 KB array of a
      # run is then mapped and unmapped again, and the core ran about 1.5x
      # slower in a worker than in-process (measured: 25-32 against 16-21
      # ms per run). null leaves glibc's defaults (same speed as in-process).
      MALLOC_TRIM_THRESHOLD_: null
