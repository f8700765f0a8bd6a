# A Ray instance started on this machine for the sweep (pip install -e ".[ray]").
# Set RAY_USAGE_STATS_ENABLED=0 to keep Ray from asking to send usage stats.
defaults:
  - ray

ray:
  init:
    address: null   # start a local instance
    num_cpus: null  # null: every core
