# ROS 2 parameter file of the rig graph for config/paper_example2.yaml (launch/rig.launch.py).
# Paths are relative to the working directory of ros2 launch; outputs go to ./rig_example2/.
/**:
  ros__parameters:
    config_file: config/paper_example2.yaml
    overrides: [""]                 # section.key=value overrides, e.g. "sweep.record_length_s=0.05"
    use_sim_time: true
spindle_sim:
  ros__parameters:
    use_sim_time: false             # the simulator publishes /clock
    real_time: false                # as fast as the subscribers allow
    idle_real_time: true            # no sweep running (before it, after it): paced by the wall clock
    wait_for_command: true
    max_blocks_ahead: 8
    ack_topics: ["/analyzer/ldv_ack", "/recorder/ldv_ack"]
sweep:
  ros__parameters:
    autostart: true
    stall_timeout_s: 10.0
    wait_for_subscribers: 2
analyzer:
  ros__parameters:
    # FRF settings (record_length_s, pre_trigger_s, impacts_per_step, estimator, hv_noise_ratio, window,
    # exponential_end_value, force_window_s, modal_fit, visible_mode_threshold) default to the config's frf and
    # sweep sections; set one here to differ (docs/frf_settings.md; n_averages: the old name of impacts_per_step)
    modal_fit: true
recorder:
  ros__parameters:
    bag_path: rig_example2/bag
    rrd_path: rig_example2/rig.rrd  # the Rerun view, built from the bag when the recorder stops ('' = none)
    flush_interval_s: 1.0
    chunk_size_bytes: 1048576
    compression: lz4                # MCAP chunk compression: zstd, lz4 or none
    max_bag_size_bytes: 0           # split into a new file at this size, as ros2 bag record --max-bag-size (0 = never)
    max_bag_duration_s: 0.0         # split after this much sim time per file, as --max-bag-duration (0 = never)
    min_free_disk_bytes: 104857600  # /diagnostics: error below this free disk at the bag, warning below 10x
