"""The Foxglove layout of the package, ``config/foxglove_layout.json``, built with the
Foxglove SDK's layout types (``foxglove.layouts``) so that it follows their schema.

Left, the 3D panel in ``odom`` (no TF is published: odom is the display and fixed frame):
route markers, the vehicle arrow, the predicted path. Right, plots of ``mpc/tracking`` (e,
psi, N within +-N_max), the estimates against the simulator's truth, and the diagnostics of
both nodes. It serves a recorded bag and a live session (``auv-domp foxglove``) alike.

Regenerate with ``python -m auv_domp.view.foxglove_layout config/foxglove_layout.json``.
"""

from __future__ import annotations

import json
from pathlib import Path
import sys

TRACKING = '/mpc/tracking.data'
"""Plot path of ``mpc/tracking``: [e, psi, v, r, N, N_max]."""


def layout_json() -> str:
    """The layout as JSON text (indented, ending in a newline)."""
    import foxglove.layouts as fl

    def plot(title: str, series: list[tuple[str, str]]) -> fl.PlotPanel:
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=value, label=label) for value, label in series]))

    three_d = fl.ThreeDeePanel(title='odom', config=fl.ThreeDeeConfig(
        follow_tf='odom', fixed_frame='odom', follow_mode='follow-none',
        topics={'/mpc/markers': fl.BaseRendererRosMarkerTopicSettings(visible=True),
                '/mpc/predicted_path': fl.BaseRendererPosesTopicSettings(
                    visible=True, type='line', line_width=0.3)}))
    plots = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=plot('cross-track error e [m], heading psi [rad]', [
            (f'{TRACKING}[0]', 'e [m]'), (f'{TRACKING}[1]', 'psi [rad]')])),
        fl.SplitItem(content=plot('rudder torque N within +-N_max [N m]', [
            (f'{TRACKING}[4]', 'N'), (f'{TRACKING}[5]', '+N_max'),
            (f'{TRACKING}[5].@negative', '-N_max')])),
        fl.SplitItem(content=plot('estimates against truth', [
            ('/disturbance/current.twist.linear.y', 'w1 estimate [m/s]'),
            ('/truth/disturbance/current.twist.linear.y', 'w1 truth [m/s]'),
            ('/disturbance/wrench.wrench.force.y', 'sway force estimate [N]'),
            ('/truth/disturbance/wrench.wrench.force.y', 'sway force truth [N]')])),
        fl.SplitItem(content=fl.DiagnosticsSummaryPanel(
            title='diagnostics', config=fl.DiagnosticsSummaryConfig(
                topic_to_render='/diagnostics', sort_by_level=True))),
    ])
    layout = fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=3, content=three_d), fl.SplitItem(proportion=2, content=plots)]))
    return json.dumps(json.loads(layout.to_json()), indent=2) + '\n'


def main(argv: list[str] | None = None) -> int:
    """Write the layout to the path given (default: stdout)."""
    argv = sys.argv[1:] if argv is None else argv
    text = layout_json()
    if argv:
        Path(argv[0]).write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
