# bag_recorder parameters (moto_sim_node/bag/recorder.py documents each one).
# Use: bag_recorder --ros-args --params-file config/bag_recorder.yaml
# Command-line flags (-o, --chunk-size, ...) override these values.
# Keyed '/**' so it applies whatever the node's namespace or name (a key with the bare node
# name is ignored silently under -r __ns:=/bike1). Keep it for this node only: each node
# refuses parameters it does not declare.
/**:
  ros__parameters:
    use_sim_time: false        # true: stamp with /clock (held until the first /clock)
    output: ''                 # bag directory; '' -> rosbag2_<date>-<time> in the working dir
    topics: ['']               # topics to record; [''] or [] -> every topic with a publisher
    exclude_topics: ['']       # topics never recorded
    include_hidden_topics: false
    discovery_period: 0.2      # graph poll for new topics [s]
    chunk_size: 1048576        # MCAP chunk size, uncompressed [byte]; 1024..1048576
    chunk_duration: 1.0        # the open chunk goes to disk at least this often [s]; 0 only when full
    compression: none          # none | zstd (zstd-compressed chunks)
    max_bag_size: 0            # split to <bag>_<i>.mcap after this many bytes [byte]; 0 never
    max_bag_duration: 0.0      # split after this much log time [s]; 0 never
    status_period: 5.0         # status line with message counts [s]; 0 never
    drain_timeout: 2.0         # at SIGINT/SIGTERM, time to take still-queued messages [s]
