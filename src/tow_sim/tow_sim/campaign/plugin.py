"""The Dask worker plugin of a campaign (imports distributed; the rest of the package does not need it)."""
from __future__ import annotations

import os

from distributed import WorkerPlugin


class WarmUp(WorkerPlugin):
    """Load every numba kernel once per worker process (also on a worker the nanny restarted)."""

    name = "tow-sil-warmup"

    def setup(self, worker):
        os.environ.setdefault("MPLBACKEND", "Agg")
        from tow_sim.warmup import warm

        self.seconds = warm()
