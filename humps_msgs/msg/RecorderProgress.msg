# RecorderProgress: how far the recorder has got with the pipeline's output.
# A recorder's reliable subscriptions hold a finite history (and the pipeline's
# writers keep the last 500 messages per topic): a requester that outruns the
# recorder by more than that makes it lose messages. A requester that waits,
# before sending its next batch, until the recorder has taken the last
# ComfortMetrics of its previous batch cannot. Published by the recorder on
# recorder_progress in the pipeline's namespace (reliable, transient local,
# depth 1) every 50 ms while it changes.

builtin_interfaces/Time stamp               # time of publication [s, ns]
builtin_interfaces/Time last_metrics_stamp  # header.stamp of the last ComfortMetrics taken; 0 before the first [s, ns]
uint64 metrics_taken                        # ComfortMetrics messages taken since the recorder started [1]
uint64 messages_taken                       # messages of every recorded topic taken since the recorder started [1]
