"""The design studio: a page where a designer drags a link length and watches the workspace section, the regular
square, the RDW, eta and the 3D robot follow (``orthorobots studio``).

:class:`~orthorobots.studio.launch.Studio` starts the loopback server (:mod:`orthorobots.studio.server`) and gives the
page's URL; :class:`~orthorobots.studio.state.StudioState` is what the page's URL holds.
"""

from orthorobots.studio.launch import Studio
from orthorobots.studio.state import StudioState

__all__ = ["Studio", "StudioState"]
