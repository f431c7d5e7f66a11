"""The Foxglove layout of the package, ``config/foxglove_layout.json``, built with the
Foxglove SDK's layout types (``foxglove.layouts``) so that it follows their schema.

Left, the 3D panel in ``odom`` (no TF is published: odom is the display and fixed frame):
route markers, the vehicle arrow, the predicted path. Right, plots of ``mpc/tracking`` (e,
psi, N within +-N_max), the estimates against the simulator's truth, and the diagnostics of
both nodes. It serves a recorded bag and a live session (``auv-domp foxglove``) alike.

Regenerate both committed viewer files with ``auv-domp layout --out config``;
``auv-domp layout --namespace /auv1 --out DIR`` writes them for a loop in a namespace (every
topic but ``/diagnostics``, which is global, under it).
"""

from __future__ import annotations

import json

TRACKING = '/mpc/tracking.data'
"""Plot path of ``mpc/tracking``: [e, psi, v, r, N, N_max] (in the root namespace)."""


def layout_json(namespace: str = '') -> str:
    """The layout as JSON text (indented, ending in a newline) for the loop in ``namespace``
    (``/auv1``; ``''``: the root)."""
    import foxglove.layouts as fl

    ns = namespace.rstrip('/')
    tracking = ns + TRACKING

    def plot(title: str, series: list[tuple[str, str]]) -> fl.PlotPanel:
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=value, label=label) for value, label in series]))

    three_d = fl.ThreeDeePanel(title='odom', config=fl.ThreeDeeConfig(
        follow_tf='odom', fixed_frame='odom', follow_mode='follow-none',
        topics={f'{ns}/mpc/markers': fl.BaseRendererRosMarkerTopicSettings(visible=True),
                f'{ns}/mpc/predicted_path': fl.BaseRendererPosesTopicSettings(
                    visible=True, type='line', line_width=0.3)}))
    plots = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=plot('cross-track error e [m], heading psi [rad]', [
            (f'{tracking}[0]', 'e [m]'), (f'{tracking}[1]', 'psi [rad]')])),
        fl.SplitItem(content=plot('rudder torque N within +-N_max [N m]', [
            (f'{tracking}[4]', 'N'), (f'{tracking}[5]', '+N_max'),
            (f'{tracking}[5].@negative', '-N_max')])),
        fl.SplitItem(content=plot('estimates against truth', [
            (f'{ns}/disturbance/current.twist.linear.y', 'w1 estimate [m/s]'),
            (f'{ns}/truth/disturbance/current.twist.linear.y', 'w1 truth [m/s]'),
            (f'{ns}/disturbance/wrench.wrench.force.y', 'sway force estimate [N]'),
            (f'{ns}/truth/disturbance/wrench.wrench.force.y', 'sway force truth [N]')])),
        fl.SplitItem(content=fl.DiagnosticsSummaryPanel(
            title='diagnostics', config=fl.DiagnosticsSummaryConfig(
                topic_to_render='/diagnostics', sort_by_level=True))),
    ])
    layout = fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=3, content=three_d), fl.SplitItem(proportion=2, content=plots)]))
    return json.dumps(json.loads(layout.to_json()), indent=2) + '\n'
