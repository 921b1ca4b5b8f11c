import math

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, campbell, cycloidal_torque, simulate, stability_map
from armocp.plotting import plot_growth_rates, plot_sweep, plot_tip, plot_trajectory


def test_plots_write_png(tmp_path):
    m = ArmModel(ArmParameters.paper(), (1,))
    tr = simulate(m, cycloidal_torque(m, math.radians(22.5), 2.0), 3.0)
    plot_trajectory([tr, tr], tmp_path / "a.png", labels=["one", "two"], title="t")
    plot_tip([tr], ["tip"], tmp_path / "b.png")
    campbell(m, np.linspace(0, 5, 11)).plot(tmp_path / "c.png")
    rigid = lambda psi: ArmModel(ArmParameters.paper(setting_angle=psi, S1=math.inf, S2=math.inf), (1,))  # noqa: E731
    stability_map(rigid, np.linspace(0, 5, 6), "Psi", [0.0, 1.0]).plot(tmp_path / "d.png")
    for name in "abcd":
        data = (tmp_path / f"{name}.png").read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_campbell_plot_has_a_legend_for_the_speed_lines():
    m = ArmModel(ArmParameters.paper(), (1,))
    ax = campbell(m, np.linspace(0, 5, 6)).plot()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[-2:] == ["ω = Ω (once per revolution)", "ω = 2Ω (twice per revolution)"]
    assert labels[0] == "branch 1: 5.362 rad/s at Ω = 0"        # the clamped arm's beta p_1^2, not "mode 1" of the model
    assert ax.get_lines()[-2].get_linestyle() != ax.get_lines()[-1].get_linestyle()   # told apart by style too


def test_growth_rate_and_sweep_plots(tmp_path):
    fig = plot_growth_rates([5.0, 7.5, 10.0], [-1e-9, 6.7, math.nan], tmp_path / "g.png", title="f")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["growth rate", "no periodic orbit found"]
    assert ax.get_title() == "f (dotted: no periodic orbit found)" and ax.get_ylabel() == "growth rate ln|μ|/T [1/s]"
    fig = plot_sweep([0.0, 45.0], {"manoeuvre.residual_tip_amplitude_m": [1e-3, 2e-3], "a.b_rad_s": [1.0, 2.0]},
                     tmp_path / "s.png", parameter="parameters.setting_angle_deg", title="sw")
    assert [a.get_ylabel() for a in fig.axes] == ["residual_tip_amplitude_m", "b_rad_s"]
    assert fig.axes[-1].get_xlabel() == "parameters.setting_angle_deg"
    for name in "gs":
        assert (tmp_path / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="at least one column"):
        plot_sweep([1.0], {})


def test_a_figure_written_to_a_file_is_drawn_outside_pyplot(tmp_path):
    """A written figure has a canvas of its own (a thread may draw it, nothing is left open in pyplot); one without
    a path is pyplot's, to be shown."""
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    before = plt.get_fignums()
    fig = plot_growth_rates([5.0, 7.5], [1.0, 2.0], tmp_path / "g.png")
    assert isinstance(fig.canvas, FigureCanvasAgg) and plt.get_fignums() == before
    shown = plot_growth_rates([5.0, 7.5], [1.0, 2.0])
    assert shown.number in plt.get_fignums()
    plt.close(shown)
