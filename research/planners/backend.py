"""Which implementation runs a planner's compiled parts: the config keys
``planner.vo.backend`` (MV, and IAPF-MVVO's union tests and field) and
``planner.backend`` (the ``iapf`` planner's field), each "auto", "numba" or
"numpy" (research.config.BACKENDS).

numba is optional at run time: "auto" falls back to the numpy reference when
it is not installed, "numba" stops with a ConfigError that says how to
install it. Nothing here imports numba; the compiled modules do, when the
planners that use them ask for them.
"""

from __future__ import annotations

import functools
import importlib.util

from research.config import ConfigError, check_backend


@functools.cache
def numba_installed() -> bool:
    return importlib.util.find_spec("numba") is not None


def use_numba(backend: str, key: str) -> bool:
    """Whether ``backend`` (the value of config key ``key``) resolves to the
    compiled code: a ConfigError for an unknown value, or for "numba"
    without numba installed."""
    check_backend(backend, key)
    if backend == "numpy":
        return False
    if not numba_installed():
        if backend == "numba":
            raise ConfigError(f"{key} 'numba' needs numba, which is not installed: pip install numba "
                              f"(or run with {key}=numpy)")
        return False
    return True
