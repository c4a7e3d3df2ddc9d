"""dask.distributed glue: a WorkerPlugin that warms each worker up once.

Imported only when a study runs on dask (``--scheduler`` or a Client given by the caller).  The
workers need towline installed (same version) so that they can import this module and
:mod:`towline.study.cases`.
"""

from __future__ import annotations

from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin


class WarmUp(WorkerPlugin):
    """Runs :func:`towline.study.cases.warm_up` once per worker, when the plugin is registered
    and on every worker that joins later: numba compiles (or loads its on-disk cache) there,
    not inside the first case."""

    def __init__(self, compute: str, options: dict[str, Any]):
        self.compute = compute
        self.options = options
        self.status = ""

    def setup(self, worker) -> None:
        from .cases import warm_up

        self.status = warm_up(self.compute, self.options)
