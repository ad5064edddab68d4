"""The dashboard: a host (`app.host.Host`: the server, the guard, the classroom, the presenter's run)
and the views it serves (`app.view.View`: one audience's panel, scene and plots).

    from app.dashboard import Dashboard
    dash = Dashboard(port=8080)      # serves until dash.close()
    dash.view.controls.applied       # the shared view (None with --sandbox: see dash.sandbox.views)
"""

from __future__ import annotations

from .files.downloads import MAX_BUILDS, MAX_DOWNLOADS, queued_download_bytes
from .host import Host as Dashboard
from .view import PRESENTER_CHARTS, View

__all__ = ["MAX_BUILDS", "MAX_DOWNLOADS", "PRESENTER_CHARTS", "Dashboard", "View", "queued_download_bytes"]
