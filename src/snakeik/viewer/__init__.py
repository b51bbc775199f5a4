"""Interactive 3-D viewer in the browser (optional extra ``viewer``: viser).

``snakeik view [SCENE | ROBOT | RESULT_FILE]`` or :func:`show` from code.  The
logic (:class:`~snakeik.viewer.session.ViewerSession`) needs numpy only and is
testable without a browser; :mod:`snakeik.viewer.app` wires it to viser, which is
imported only when a viewer starts.  See ``docs/viewer.md``.
"""

from snakeik.viewer.api import ViewerHandle, show
from snakeik.viewer.results import Playback, ViewerInput, load_input
from snakeik.viewer.session import View, ViewerSession

__all__ = ["Playback", "View", "ViewerHandle", "ViewerInput", "ViewerSession", "load_input", "show"]
