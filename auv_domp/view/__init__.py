"""The live view: what a viewer draws of a run (route, legs, vehicle), the Foxglove layout, and
the live view's command-line options."""

from auv_domp.view.foxglove_layout import layout_json
from auv_domp.view.options import add_foxglove_arguments, DEFAULT_PORT
from auv_domp.view.scene import Scene, scene

__all__ = ['add_foxglove_arguments', 'DEFAULT_PORT', 'layout_json', 'Scene', 'scene']
