"""The run figures: what each panel shows (the figure captured before it is written)."""

from pathlib import Path

import numpy as np

from auv_domp import plots


def captured_axes(monkeypatch, **kwargs):
    figures = []

    def keep(fig, path, title):
        figures.append(fig)
        return Path(path)

    monkeypatch.setattr(plots, '_save', keep)
    t = np.linspace(0.0, 100.0, 101)
    x = np.column_stack((80.0 * np.exp(-t / 30.0), np.zeros((101, 3))))
    runs = [('with', t, x, -np.ones(101)), ('without', t, x + 1.0, np.ones(101))]
    plots.plot_runs(runs, 'unused.png', N_max=10.0, **kwargs)
    return figures[0].axes


def test_the_run_figure_zooms_on_the_end_and_tells_the_runs_apart(monkeypatch):
    axes = captured_axes(monkeypatch)
    labels = [ax.get_ylabel() for ax in axes]
    assert labels[:2] == ['cross-track error e [m]', 'e, last 20% [m]']
    zoom = axes[1]
    assert zoom.get_xlim()[0] >= 75.0  # the last 20 % of 100 s, not the whole run
    styles = {line.get_linestyle() for line in axes[0].get_lines()}
    assert len(styles) == 2  # one line style per run
    legend = [text.get_text() for text in axes[-1].get_legend().get_texts()]
    assert '+-N_max' in legend and 'fin angle sent [rad]' not in labels


def test_a_fin_commanded_run_shows_the_angle_it_sent(monkeypatch):
    fins = [np.full(101, -0.2), np.full(101, 0.1)]
    axes = captured_axes(monkeypatch, fins=fins, delta_max=0.26)
    assert axes[-1].get_ylabel() == 'fin angle sent [rad]'
    lines = axes[-1].get_lines()
    assert [float(line.get_ydata()[0]) for line in lines[:2]] == [-0.2, 0.1]
    assert '+-delta_max' in [text.get_text() for text in axes[-1].get_legend().get_texts()]
