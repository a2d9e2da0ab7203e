"""Whether the controllers run their ticks through the numba-compiled kernels, and loading
them: numba is imported only when a kernel is first asked for, so a controller built with
``compiled=False`` (or under ``MOBILE_OSF_COMPILED=0``) never needs it."""

import importlib
import os
import warnings
from types import ModuleType

COMPILED_ENV = "MOBILE_OSF_COMPILED"
"""Environment variable read by :func:`compiled_default`."""


def compiled_default() -> bool:
    """Whether a controller built without ``compiled`` runs its tick through the compiled
    kernel (:mod:`mobile_osf.controllers.osf_kernel`, :mod:`~.tick_kernels`): yes unless the
    environment variable ``MOBILE_OSF_COMPILED`` is 0, false, no or off."""
    value = os.environ.get(COMPILED_ENV, "1").strip().lower()
    return value not in ("0", "false", "no", "off")


def load_kernel(compiled: bool | None, who: str, module: str = "tick_kernels") -> ModuleType | None:
    """The kernel module ``mobile_osf.controllers.<module>``, or None for the numpy reference.
    ``compiled`` None follows :func:`compiled_default` and falls back to numpy (with a
    warning naming ``who``) if numba is missing; True raises then."""
    explicit = compiled is not None
    if not explicit:
        compiled = compiled_default()
    if not compiled:
        return None
    try:
        return importlib.import_module(f"mobile_osf.controllers.{module}")
    except ImportError as e:
        if explicit:
            raise
        warnings.warn(
            f"{who}: the compiled kernel is unavailable ({e}); running the numpy reference",
            RuntimeWarning,
            stacklevel=3,
        )
        return None
