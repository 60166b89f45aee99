"""Thin adapters from ``treeik.Objective`` to the interfaces optimisers already speak, each an optional
extra: ``cma`` (pycma's ask/tell; ``pip install 'treeik[cma]'``), ``nevergrad`` (a bounded array
parametrisation; ``treeik[nevergrad]``), ``pymoo`` (a ``Problem`` with violations as an inequality
constraint; ``treeik[pymoo]``) and ``qd`` (pyribs-style batch scoring with measures; ``treeik[qd]`` for
pyribs itself). The problem stays treeik's own ``Objective``; see docs/extending.md."""

from __future__ import annotations

from typing import Any

from treeik._core import ConfigError


def need(module: str, extra: str) -> Any:
    """Import ``module`` or refuse with the extra that installs it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ConfigError(f"this needs the {module.split('.')[0]} package: pip install 'treeik[{extra}]'") from None
