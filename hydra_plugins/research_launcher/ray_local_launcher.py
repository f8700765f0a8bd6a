"""``hydra/launcher=ray_local``: Hydra's Ray launcher, on a Ray instance
whose processes all listen on 127.0.0.1 only.

Where Ray's processes bind follows the node's IP address: 127.0.0.1 when it
is 127.0.0.1, every interface otherwise, and ``ray.init`` turns a
``_node_ip_address`` of 127.0.0.1 into the machine's network address on
Linux. Ray's single-machine mode (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``,
its default on macOS and Windows) keeps it 127.0.0.1. Ray reads that
variable once, as it is first imported, which ``RayLauncher.launch`` does:
the variable is set just before, in the launching process, the only place
it counts. Without the Ray extra (hydra-ray-launcher) there is no such
launcher, and Hydra's plugin scan finds nothing here.
"""

from __future__ import annotations

import os
from typing import Sequence

from hydra.core.utils import JobReturn

SINGLE_MACHINE = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"

try:
    from hydra_plugins.hydra_ray_launcher.ray_launcher import RayLauncher
except ImportError:  # the Ray extra is not installed
    RayLauncher = None

if RayLauncher is not None:

    class LocalRayLauncher(RayLauncher):
        def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
            os.environ[SINGLE_MACHINE] = "0"
            import ray

            if ray.util.get_node_ip_address() != "127.0.0.1":
                raise RuntimeError(f"hydra/launcher=ray_local: Ray was imported before {SINGLE_MACHINE}=0 could "
                                   f"keep its processes on 127.0.0.1; start the sweep in a fresh process")
            return super().launch(job_overrides, initial_job_idx)
