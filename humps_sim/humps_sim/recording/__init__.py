"""Recording and replay: rosbag2-compatible MCAP written by the recorder
node, read offline (``reader``), repaired (``recover``) and played back onto
the topics (``replay``).  See humps_sim/doc/recording.md for the format."""
