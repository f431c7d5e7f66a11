"""The RViz2 configuration of the package, ``config/auv_domp.rviz``: everything drawn in
``odom`` (the fixed frame; no TF is published), the route and vehicle markers, the predicted
path and the odometry, for the loop in a namespace (``''``: the root, as committed).

Regenerate both committed viewer files with ``auv-domp layout --out config``;
``auv-domp layout --namespace /auv1 --out DIR`` writes them for a namespace.
"""

from __future__ import annotations


TEMPLATE = """\
# RViz2 view of the loop (docs/ros.md 'On a vehicle stack'): everything is drawn in odom, the
# fixed frame (no TF is published).
#   rviz2 -d $(ros2 pkg prefix auv_domp)/share/auv_domp/config/auv_domp.rviz
Panels:
  - Class: rviz_common/Displays
    Name: Displays
  - Class: rviz_common/Views
    Name: Views
Visualization Manager:
  Class: ""
  Displays:
    - Class: rviz_default_plugins/Grid
      Name: Grid
      Enabled: true
      Reference Frame: <Fixed Frame>
      Cell Size: 10
      Plane Cell Count: 100
    - Class: rviz_default_plugins/MarkerArray
      Name: route and vehicle
      Enabled: true
      Topic:
        Value: {ns}/mpc/markers
        Depth: 5
        Durability Policy: Volatile
        Reliability Policy: Reliable
        History Policy: Keep Last
    - Class: rviz_default_plugins/Path
      Name: predicted path
      Enabled: true
      Color: 255; 85; 255
      Line Style: Lines
      Topic:
        Value: {ns}/mpc/predicted_path
        Depth: 5
        Durability Policy: Volatile
        Reliability Policy: Reliable
        History Policy: Keep Last
    - Class: rviz_default_plugins/Odometry
      Name: odometry
      Enabled: true
      Keep: 50
      Shape:
        Value: Arrow
      Covariance:
        Value: false
      Topic:
        Value: {ns}/odom
        Depth: 5
        Durability Policy: Volatile
        Reliability Policy: Best Effort
        History Policy: Keep Last
  Enabled: true
  Global Options:
    Background Color: 48; 48; 48
    Fixed Frame: odom
    Frame Rate: 30
  Name: root
  Tools:
    - Class: rviz_default_plugins/MoveCamera
    - Class: rviz_default_plugins/Select
    - Class: rviz_default_plugins/Measure
  Value: true
  Views:
    Current:
      Class: rviz_default_plugins/TopDownOrtho
      Name: Current View
      Scale: 5
      X: 0
      Y: 0
    Saved: ~
"""
"""The configuration with ``{ns}`` before each topic."""


def rviz_config(namespace: str = '') -> str:
    """The RViz2 configuration showing the topics of the loop in ``namespace`` (``/auv1``;
    ``''``: the root)."""
    return TEMPLATE.replace('{ns}', namespace.rstrip('/'))
