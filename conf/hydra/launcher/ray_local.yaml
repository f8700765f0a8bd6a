# A Ray instance started on this machine for the sweep (pip install -e ".[ray]"),
# reachable from this machine only: tests/hydra_plugins/test_ray_loopback.py
# lists what its processes listen on.
# Set RAY_USAGE_STATS_ENABLED=0 to keep Ray from asking to send usage stats.
#
# Every Ray process listens on 127.0.0.1 only: the launcher
# (hydra_plugins/research_launcher/ray_local_launcher.py) starts Ray in its
# single-machine mode, since where Ray's processes bind follows the node's IP
# address and ray.init cannot make that 127.0.0.1 on Linux.
defaults:
  - ray

_target_: hydra_plugins.research_launcher.ray_local_launcher.LocalRayLauncher

ray:
  init:
    address: null   # start a local instance
    num_cpus: null  # null: every core
    # no web UI: a sweep does not need one, and Ray starts about 3 s sooner
    # on two cores; its host stated (Ray's default) for include_dashboard=true
    include_dashboard: false
    dashboard_host: 127.0.0.1
